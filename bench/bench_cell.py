"""Cell validity and distance queries in the demo cell against raw python-fcl calls.

The robot is the KR 16-2's seven convex link hulls (ROS-Industrial) plus the four tool
boxes. The reference is raw python-fcl on the same shapes (the hulls as ``fcl.Convex``
solids), pair by pair, with no broad phase of our own.
"""

from __future__ import annotations

import fcl
import numpy as np

from bench.timing_utils import median_time
from planning.cell import build_cell
from planning.parts import bicycle_frame
from planning.robot import load_robot

N = 1000  # random configurations per timing


def _raw_fcl_distance(cell, q: np.ndarray) -> float:
    """Reference: fcl.distance over every checked pair (raw shapes), no bounds."""
    w = cell._w
    poses = cell.robot.link_poses(q)
    for p in w.prims:
        W = poses[p.link] @ p.link_from_shape
        p.raw.setTransform(fcl.Transform(W[:3, :3], W[:3, 3]))
    best = np.inf
    for p in w.prims:
        if p.link > 0:
            for t in [w.floor_obj, *cell._targets]:
                best = min(
                    best, fcl.distance(p.raw, t, fcl.DistanceRequest(), fcl.DistanceResult())
                )
    for a, b in w.self_pairs:
        d = fcl.distance(
            w.prims[a].raw, w.prims[b].raw, fcl.DistanceRequest(), fcl.DistanceResult()
        )
        best = min(best, d)
    return float(best)


def _near_part_configs(cell, rng: np.random.Generator, n_points: int = 150) -> np.ndarray:
    """IK branches of cameras 0.3-0.5 m off the frame surface, aimed at it (planning regime)."""
    mesh = cell.world_mesh_of_part()
    pts, fi = mesh.sample(n_points, return_index=True, seed=1)
    out = []
    for x, n in zip(pts, mesh.face_normals[fi], strict=True):
        cam = x + rng.uniform(0.3, 0.5) * n
        z = (x - cam) / np.linalg.norm(x - cam)
        up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        xa = np.cross(z, up)
        xa /= np.linalg.norm(xa)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([xa, np.cross(z, xa), z])
        T[:3, 3] = cam
        out.extend(cell.robot.ik(T))
    return np.array(out)


def run() -> str:
    robot = load_robot("kr16_2")
    cell = build_cell(robot, bicycle_frame())
    rng = np.random.default_rng(0)
    qs = rng.uniform(robot.limits.lower, robot.limits.upper, size=(N, 6))
    near = _near_part_configs(cell, rng)
    valid = cell.is_valid_many(qs)
    agree = np.mean(
        [cell.is_valid_exhaustive(q) == v for q, v in zip(qs[:300], valid[:300], strict=True)]
    )

    t_raw = median_time(lambda: [cell.is_valid_exhaustive(q) for q in qs], repeats=3) / N
    t_one = median_time(lambda: [cell.is_valid(q) for q in qs], repeats=3) / N
    t_many = median_time(lambda: cell.is_valid_many(qs), repeats=3) / N
    t_dist = median_time(lambda: [cell.min_distance(q) for q in qs[:200]], repeats=3) / 200
    t_raw_dist = median_time(lambda: [_raw_fcl_distance(cell, q) for q in qs[:20]], repeats=3) / 20
    d_fast = np.array([cell.min_distance(q) for q in qs[:40]])
    d_raw = np.array([_raw_fcl_distance(cell, q) for q in qs[:40]])
    free = d_raw > 0  # in contact FCL reports -1, ours a penetration depth
    d_agree = float(np.max(np.abs(d_fast[free] - d_raw[free]))) if free.any() else 0.0
    t_fk = median_time(lambda: [robot.link_poses(q) for q in qs], repeats=3) / N
    m = len(near)
    t_raw_near = median_time(lambda: [cell.is_valid_exhaustive(q) for q in near], repeats=3) / m
    t_near = median_time(lambda: [cell.is_valid(q) for q in near], repeats=3) / m
    t_near_many = median_time(lambda: cell.is_valid_many(near), repeats=3) / m
    near_valid = cell.is_valid_many(near).mean()

    def row(name: str, t: float) -> str:
        return f"| {name} | {t * 1e6:.1f} us | {1 / t:,.0f} /s | {t / t_raw:.3f} |"

    lines = [
        "## Cell collision queries (demo bicycle frame cell)",
        "",
        f"{N} random q inside the limits ({valid.mean():.0%} valid). Reference = the same "
        "python-fcl objects checked pair by pair with fcl.collide (7 convex link hulls as "
        "fcl.Convex + 4 tool boxes, inflated by the clearance, vs 5 environment boxes + the "
        f"27k-triangle part BVH, plus the self pairs); it agrees with is_valid on {agree:.1%} "
        "of 300 checked q.",
        "",
        "| query | time per q | rate | ratio vs raw fcl |",
        "|---|---|---|---|",
        f"| raw fcl.collide over all pairs (reference) | {t_raw * 1e6:.1f} us | {1 / t_raw:,.0f} /s | 1.000 |",
        row("cell.is_valid", t_one),
        row("cell.is_valid_many (per q)", t_many),
        f"| raw fcl.distance over all pairs (reference) | {t_raw_dist * 1e6:.1f} us | "
        f"{1 / t_raw_dist:,.0f} /s | {t_raw_dist / t_raw:.3f} |",
        f"| cell.min_distance (bound-pruned) | {t_dist * 1e6:.1f} us | {1 / t_dist:,.0f} /s | "
        f"{t_dist / t_raw:.3f} ({t_dist / t_raw_dist:.3f} x raw distance; max deviation "
        f"{d_agree:.1e} m on free q) |",
        row("robot.link_poses alone (FK share)", t_fk),
        "",
        f"Near the part (planning regime): {m} IK branches of cameras 0.3-0.5 m off random "
        f"surface points ({near_valid:.0%} valid).",
        "",
        "| query | time per q | rate | ratio vs raw fcl |",
        "|---|---|---|---|",
        f"| raw fcl.collide over all pairs (reference) | {t_raw_near * 1e6:.1f} us | "
        f"{1 / t_raw_near:,.0f} /s | 1.000 |",
        f"| cell.is_valid | {t_near * 1e6:.1f} us | {1 / t_near:,.0f} /s | {t_near / t_raw_near:.3f} |",
        f"| cell.is_valid_many (per q) | {t_near_many * 1e6:.1f} us | {1 / t_near_many:,.0f} /s | "
        f"{t_near_many / t_raw_near:.3f} |",
    ]
    return "\n".join(lines) + "\n"
