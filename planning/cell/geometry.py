"""Collision primitives of the robot, tool, environment and part for python-fcl.

The clearance margin is realised by *inflated* robot primitives (cylinders and spheres grow
their radius by the clearance c, boxes grow each half-size by c, cylinders also grow c at each
end, convex link hulls move every face plane out by c) checked with boolean ``fcl.collide``
against the *raw* environment, part and (for self-collision) the other link's raw primitive.
Each inflated shape contains the Minkowski sum of the raw shape with a ball of radius c, so
every configuration accepted keeps at least c from everything; near box corners it is
conservative by up to (sqrt(3) - 1) c. An inflated hull is also cut by the 26 planes of its
k-DOP moved out by c (the Minkowski sum's exact support in those directions), so sharp hull
vertices do not push it far out.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import fcl
import numpy as np
import trimesh
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from api_schemas.robot import BoxModel
from planning.errors import CellError
from planning.robot import Robot

__all__ = ["HullData", "Primitive", "box_object", "mesh_bvh", "robot_primitives"]


@dataclass(frozen=True, eq=False)
class Primitive:
    """A robot collision primitive attached to ``link`` (index into Robot.link_poses)."""

    name: str
    link: int
    link_from_shape: np.ndarray  # (4, 4)
    half_extent: np.ndarray  # (3,) m, local half sizes of a box bounding the inflated shape
    raw: Any  # fcl.CollisionObject of the shape
    inflated: Any  # fcl.CollisionObject of the shape grown by the clearance
    kind: str  # "box" | "cylinder" | "sphere" | "mesh" (a convex hull)
    spheres: np.ndarray  # (k, 3) m, shape-frame centres of spheres covering the inflated shape
    sphere_radii: np.ndarray  # (k,) m, their radii
    hull: HullData | None = None  # kind "mesh" only


@dataclass(frozen=True, eq=False)
class HullData:
    """A link hull's other forms (shape frame). fcl's convex-vs-mesh test runs GJK, with a
    support function over every vertex, for each candidate triangle of the part (~1 ms);
    the inflated hull's surface as a BVH against the part's is ~20x faster, and a
    vertex-in-hull test covers the one case a surface test misses: a part component wholly
    inside the hull (``Cell._hull_hits_part``). Against boxes and other hulls GJK on the
    solids stays faster.

    ``*_vertices`` (m, 3) m; ``*_planes`` (f, 4): inside where ``planes @ [x, 1] <= 0``;
    ``inflated_bvh`` fcl.CollisionObject of the inflated hull's triangles.
    """

    raw_vertices: np.ndarray
    raw_planes: np.ndarray
    inflated_vertices: np.ndarray
    inflated_planes: np.ndarray
    inflated_bvh: Any


def _geom(kind: str, params: tuple[float, ...], c: float) -> tuple[Any, np.ndarray]:
    if kind == "box":
        sx, sy, sz = params
        return fcl.Box(sx + 2 * c, sy + 2 * c, sz + 2 * c), np.array([sx, sy, sz]) / 2 + c
    if kind == "cylinder":
        r, length = params
        return fcl.Cylinder(r + c, length + 2 * c), np.array([r + c, r + c, length / 2 + c])
    if kind == "sphere":
        (r,) = params
        return fcl.Sphere(r + c), np.full(3, r + c)
    raise CellError(f"collision shape kind {kind!r} unsupported (box, cylinder, sphere)")


def _cover(half: np.ndarray) -> tuple[np.ndarray, float]:
    """Spheres covering a box of half sizes ``half`` (3,): a row along its longest axis."""
    ax = int(np.argmax(half))
    others = np.delete(half, ax)
    n = max(1, math.ceil(half[ax] / max(float(others.min()), 1e-3)))
    seg = half[ax] / n
    centres = np.zeros((n, 3))
    centres[:, ax] = -half[ax] + seg * (2 * np.arange(n) + 1)
    return centres, float(math.sqrt(seg**2 + float(np.sum(others**2))))


def _prim(
    name: str, link: int, T: np.ndarray, kind: str, params: tuple[float, ...], c: float
) -> Primitive:
    raw, _ = _geom(kind, params, 0.0)
    inflated, half_inf = _geom(kind, params, c)
    T = np.array(T, dtype=np.float64)
    tf = fcl.Transform(T[:3, :3], T[:3, 3])
    if kind == "box":
        centres, radius = _cover(half_inf)
    elif kind == "cylinder":  # a row of spheres along the axis: r^2 + (segment / 2)^2
        r, hl = float(half_inf[0]), float(half_inf[2])
        n = max(1, math.ceil(hl / r))
        centres = np.zeros((n, 3))
        centres[:, 2] = -hl + (hl / n) * (2 * np.arange(n) + 1)
        radius = math.sqrt(r * r + (hl / n) ** 2)
    else:
        centres, radius = np.zeros((1, 3)), float(half_inf[0])
    return Primitive(
        name,
        link,
        T,
        half_inf,
        fcl.CollisionObject(raw, tf),
        fcl.CollisionObject(inflated, tf),
        kind,
        centres,
        np.full(len(centres), radius),
    )


# Unit directions of the 26-DOP (faces, edges and corners of a cube).
_KDOP = np.array([d for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)], dtype=np.float64) - 1.0
_KDOP /= np.linalg.norm(_KDOP, axis=1)[:, None]


def _convex(vertices: np.ndarray) -> tuple[Any, ConvexHull]:
    """fcl.Convex of the convex hull of ``vertices`` (m, 3), and the hull."""
    hull = ConvexHull(vertices)
    faces = np.hstack([np.full((len(hull.simplices), 1), 3), hull.simplices]).ravel()
    points = np.ascontiguousarray(hull.points, dtype=np.float64)
    return fcl.Convex(points, len(hull.simplices), faces), hull


def _chebyshev_centre(planes: np.ndarray) -> np.ndarray:
    """A point strictly inside {x: A x + b <= 0} (rows [A | b], |A| = 1): the centre of its
    largest inscribed ball (linear programme)."""
    A, b = planes[:, :3], planes[:, 3]
    res = linprog(
        np.array([0.0, 0.0, 0.0, -1.0]),
        A_ub=np.column_stack([A, np.linalg.norm(A, axis=1)]),
        b_ub=-b,
        bounds=[(None, None)] * 3 + [(0.0, None)],
    )
    if not res.success or res.x[3] <= 1e-9:
        raise CellError("convex hull slab without interior: degenerate collision mesh")
    return np.asarray(res.x[:3])


def _inflate_hull(hull: ConvexHull, c: float) -> np.ndarray:
    """Vertices (m, 3) of the hull's face planes and 26-DOP planes moved out by ``c``."""
    eq = hull.equations  # (f, 4): n . x + d <= 0 inside, |n| = 1
    pts = hull.points[hull.vertices]
    kdop = np.column_stack([_KDOP, -(pts @ _KDOP.T).max(axis=0)])
    planes = np.vstack([eq, kdop])
    planes[:, 3] -= c
    return HalfspaceIntersection(planes, np.zeros(3)).intersections


def _grid_spheres(vertices: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering the convex hull of ``vertices`` (about the origin, AABB half sizes
    ``half``): the AABB is cut into cells about 2/3 of its thinnest side wide (at most 8 per
    axis) and each cell's piece of the hull gets its bounding sphere. Small spheres let the
    broad phase drop most near-but-clear pairs (a hull's one big box would not)."""
    size = max(2.0 * float(half.min()) / 1.5, 2.0 * float(half.max()) / 8.0, 1e-3)
    counts = [max(1, math.ceil(2.0 * h / size)) for h in half]
    hull = ConvexHull(vertices)
    edges = [np.linspace(-h, h, n + 1) for h, n in zip(half, counts, strict=True)]
    centres, radii = [], []
    for cell in itertools.product(*(list(itertools.pairwise(e)) for e in edges)):
        cut = np.zeros((6, 4))
        for ax, (lo, hi) in enumerate(cell):  # closed cells, overlapping by 1 um
            cut[2 * ax, ax], cut[2 * ax, 3] = -1.0, lo - 1e-6  # x_ax >= lo
            cut[2 * ax + 1, ax], cut[2 * ax + 1, 3] = 1.0, -hi - 1e-6  # x_ax <= hi
        planes = np.vstack([hull.equations, cut])
        try:
            inner = _chebyshev_centre(planes)
        except CellError:  # the hull does not reach into this cell
            continue
        piece = HalfspaceIntersection(planes, inner).intersections
        centre = 0.5 * (piece.min(axis=0) + piece.max(axis=0))
        centres.append(centre)
        radii.append(float(np.linalg.norm(piece - centre, axis=1).max()) + 1e-9)
    return np.array(centres), np.array(radii)


def _mesh_prim(
    name: str, link: int, T: np.ndarray, path: Any, scale: tuple[float, ...], c: float
) -> Primitive:
    """A convex link hull: raw and inflated fcl.Convex, in a frame at its AABB centre."""
    mesh = trimesh.load_mesh(path)
    v = np.asarray(mesh.vertices, dtype=np.float64) * np.asarray(scale, dtype=np.float64)
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    v = v - centre
    raw, hull = _convex(v)
    inflated_v = _inflate_hull(hull, c)
    inflated, hull_inf = _convex(inflated_v)
    pts = hull_inf.points[hull_inf.vertices]
    half = np.maximum(np.abs(pts.min(axis=0)), np.abs(pts.max(axis=0)))
    centres, radii = _grid_spheres(pts, half)
    S = np.eye(4)
    S[:3, 3] = centre
    Tm = np.asarray(T, dtype=np.float64) @ S
    tf = fcl.Transform(Tm[:3, :3], Tm[:3, 3])
    data = HullData(
        hull.points[hull.vertices], hull.equations, pts, hull_inf.equations,
        fcl.CollisionObject(mesh_bvh(hull_inf.points, hull_inf.simplices), tf),
    )  # fmt: skip
    return Primitive(
        name, link, Tm, half, fcl.CollisionObject(raw, tf), fcl.CollisionObject(inflated, tf),
        "mesh", centres, radii, data,
    )  # fmt: skip


def robot_primitives(robot: Robot, clearance_m: float) -> list[Primitive]:
    """One Primitive per URDF collision element and per tool box, in link order."""
    index = {name: i for i, name in enumerate(robot.link_names)}
    prims = [
        _mesh_prim(s.name, index[s.link], s.link_from_shape, s.mesh_path, s.params, clearance_m)
        if s.kind == "mesh"
        else _prim(s.name, index[s.link], s.link_from_shape, s.kind, s.params, clearance_m)
        for s in robot.collision_shapes
    ]
    tool = index["tool"]
    for b in robot.tool.boxes:
        prims.append(
            _prim(f"tool_{b.name}", tool, b.flange_from_box, "box", tuple(b.size), clearance_m)
        )
    return prims


def box_object(box: BoxModel) -> Any:
    """fcl.CollisionObject of an axis-aligned world box."""
    return fcl.CollisionObject(
        fcl.Box(*box.size_m), fcl.Transform(np.eye(3), np.array(box.centre_m, dtype=np.float64))
    )


def mesh_bvh(vertices: np.ndarray, faces: np.ndarray) -> Any:
    """fcl.BVHModel (OBBRSS) of a triangle mesh in its own (part) frame."""
    m = fcl.BVHModel()
    m.beginModel(len(vertices), len(faces))
    m.addSubModel(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int32))
    m.endModel()
    return m
