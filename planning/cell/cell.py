"""The collision world of the inspection cell and its validity / distance queries.

Validity runs the compiled broad phase (``planning.cell.kernels``: FK, primitive AABBs,
covering spheres against boxes, self pairs and the part's conservative distance field) and
sends only the surviving pairs to python-fcl: floor hits are exact already for boxes and
cylinders (the link hulls' go to fcl against the floor slab), then self pairs
and boxes (cheap primitive tests), the part's BVH last (0.1-0.4 ms per query next to the
27k-triangle bicycle frame, hence the distance-field filter). The clearance margin is realised
by the inflated robot primitives (``planning.cell.geometry``). ``_candidates`` is the plain
NumPy AABB broad phase, kept as the readable reference the kernels are tested against.
"""

from __future__ import annotations

from typing import Any

import fcl
import numpy as np
import trimesh

from api_schemas.robot import CellSpecModel
from planning.cell.geometry import Primitive
from planning.cell.kernels import broad_phase, broad_phase_many
from planning.cell.spec import default_part_pose
from planning.cell.world import PartGeometry, World
from planning.errors import CellError
from planning.robot import Robot

__all__ = ["Cell", "build_cell"]

_REQ = fcl.CollisionRequest()


def _aabb_distance(
    lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray
) -> np.ndarray:
    gap = np.maximum(np.maximum(lo_b - hi_a, lo_a - hi_b), 0.0)
    return np.sqrt(np.sum(gap * gap, axis=-1))


def _place(obj: Any, R: np.ndarray, t: np.ndarray) -> Any:
    obj.setRotation(R)
    obj.setTranslation(t)
    return obj


class Cell:
    """Robot + tool + environment + part, with clearance-aware validity and distance queries.

    Build with :func:`build_cell`. Attributes ``robot``, ``part``, ``part_pose`` (4, 4)
    world_from_part, ``spec``. All queries take joint vectors in rad. Not thread-safe (the fcl
    objects are posed in place); use one Cell per thread or process (Cells pickle).
    """

    def __init__(
        self,
        robot: Robot,
        part: Any,
        part_pose: np.ndarray,
        spec: CellSpecModel,
        *,
        _world: World | None = None,
        _part_geom: PartGeometry | None = None,
    ) -> None:
        self.robot, self.part, self.spec = robot, part, spec
        pose = np.array(part_pose, dtype=np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise CellError(f"part_pose: expected a finite (4, 4) pose, got shape {pose.shape}")
        R, t = pose[:3, :3], pose[:3, 3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise CellError("part_pose: rotation part must be orthonormal with det +1")
        pose.setflags(write=False)
        self.part_pose = pose
        self._w = _world if _world is not None else World(robot, spec)
        self._pg = _part_geom if _part_geom is not None else PartGeometry(part.mesh)
        self._part_obj = fcl.CollisionObject(self._pg.bvh, fcl.Transform(R, t))
        self._R_part, self._t_part = R.copy(), t.copy()
        wv = self._pg.vertices @ R.T + t
        self._part_lo, self._part_hi = wv.min(axis=0), wv.max(axis=0)
        self._part_points = self._pg.component_points @ R.T + t
        self._lower, self._upper = robot.limits.lower, robot.limits.upper
        # Targets of the box/part broad phase: the spec's boxes, then the part (world AABB).
        self._targets = [*self._w.box_objs, self._part_obj]
        self._target_names = [*(b.name for b in self._w.boxes), "part"]
        self._tlo = np.ascontiguousarray(np.vstack([self._w.box_lo, self._part_lo]))
        self._thi = np.ascontiguousarray(np.vstack([self._w.box_hi, self._part_hi]))
        self._alloc()
        self._check_static()

    def _alloc(self) -> None:
        """Scratch buffers of the compiled broad phase (reused: queries are not re-entrant)."""
        w = self._w
        P, T, S = len(w.prims), len(self._targets), len(w.self_a)
        self._LR, self._Lp = np.empty((w.n_links, 3, 3)), np.empty((w.n_links, 3))
        self._Wr, self._Wp = np.empty((P, 3, 3)), np.empty((P, 3))
        self._lo, self._hi = np.empty((P, 3)), np.empty((P, 3))
        self._floor, self._ext = np.empty(P, dtype=bool), np.empty((P, T), dtype=bool)
        self._slf = np.empty(S, dtype=bool)
        self._sph_w = np.empty((len(w.sph_r), 3))
        self._no_limit = np.full(w.k_lower.size, -np.inf)
        self._no_limit_hi = np.full(w.k_lower.size, np.inf)
        f = self._pg.field
        self._args = (
            w.k_lower, w.k_upper, w.k_origins, w.k_axis_index, w.k_axis_sign, w.k_flange,
            w.k_link, w.k_R_ls, w.k_p_ls, w.half, w.k_is_cyl, w.moving, float(w.floor_z),
            self._tlo, self._thi, w.self_a, w.self_b,
            w.sph_local, w.sph_r, w.sph_offsets, self._R_part, self._t_part,
            f.bound, f.lo, float(f.pitch), f.shape.astype(np.int64), float(f.pad),
        )  # fmt: skip

    def _q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=np.float64)
        n = self._w.k_lower.size
        if q.shape != (n,):
            raise CellError(f"q: expected a joint vector of shape ({n},) in rad, got {q.shape}")
        return q

    def _kernel(self, q: np.ndarray, limits: bool = True) -> int:
        """Compiled broad phase into the scratch buffers; candidate count, -1 outside limits
        (``limits=False`` poses the robot anyway, for diagnostics)."""
        args = self._args if limits else (self._no_limit, self._no_limit_hi, *self._args[2:])
        count = broad_phase(  # type: ignore[call-arg]
            q, *args, self._LR, self._Lp, self._Wr, self._Wp,
            self._lo, self._hi, self._sph_w, self._floor, self._ext, self._slf,
        )  # fmt: skip
        return int(count)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # fcl objects do not pickle: rebuild the collision world on the receiving side.
        return (Cell, (self.robot, self.part, np.array(self.part_pose), self.spec))

    def _check_static(self) -> None:
        """The part must not overlap the robot base or any box other than its fixture."""
        hits = [
            b.name
            for b, o in zip(self._w.boxes, self._w.box_objs, strict=True)
            if b.name != self.spec.fixture.name
            and fcl.collide(self._part_obj, o, _REQ, fcl.CollisionResult())
        ]
        for p in self._w.prims:
            if p.link == 0:
                T = p.link_from_shape
                if fcl.collide(
                    self._part_obj, _place(p.raw, T[:3, :3], T[:3, 3]), _REQ, fcl.CollisionResult()
                ):
                    hits.append(f"robot {p.name}")
        if hits:
            raise CellError(f"part_pose: the part intersects {', '.join(hits)}; move it clear")

    def with_part_pose(self, part_pose: np.ndarray) -> Cell:
        """A new cell with the same robot, part and spec, the part at ``part_pose`` (4, 4)."""
        return Cell(
            self.robot, self.part, part_pose, self.spec, _world=self._w, _part_geom=self._pg
        )

    def world_mesh_of_part(self) -> trimesh.Trimesh:
        """The part mesh transformed into the world frame (a copy)."""
        return self.part.mesh.copy().apply_transform(self.part_pose)

    # -- broad phase ------------------------------------------------------------------------
    def _poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._w.shape_poses(*self.robot.link_frames(q))

    def _candidates(
        self, Wr: np.ndarray, Wp: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Masks: floor contact (..., P) (exact), box/part candidates (..., P, B + 1), self
        pair candidates (..., S). Inflated primitives vs raw targets, so no extra margin."""
        w = self._w
        hw = w.half_widths(Wr, w.half)
        lo, hi = Wp - hw, Wp + hw
        floor = (lo[..., 2] < w.floor_z) & w.moving
        ext = ((lo[..., None, :] <= self._thi) & (hi[..., None, :] >= self._tlo)).all(axis=-1)
        ext &= w.moving[:, None]
        la, ha = lo[..., w.self_a, :], hi[..., w.self_a, :]
        lb, hb = lo[..., w.self_b, :], hi[..., w.self_b, :]
        slf = ((la <= hb) & (ha >= lb)).all(axis=-1)
        return floor, ext, slf

    def _part_clear_margin(self, Wr: np.ndarray, Wp: np.ndarray) -> np.ndarray:
        """(P,) m: lower bound of the distance from each inflated primitive to the part."""
        w = self._w
        centres = np.einsum("sij,sj->si", Wr[w.sph_prim], w.sph_local) + Wp[w.sph_prim]
        local = (centres - self._t_part) @ self._R_part
        margin = self._pg.field.lower_bound(local) - w.sph_r
        return np.minimum.reduceat(margin, w.sph_start)

    # -- narrow phase -----------------------------------------------------------------------
    def _narrow(
        self, Wr: np.ndarray, Wp: np.ndarray, masks: tuple[np.ndarray, ...], first: bool
    ) -> list[tuple[str, str]]:
        """python-fcl on the broad-phase survivors: inflated robot primitive vs raw other."""
        w = self._w
        floor, ext, slf = masks
        prims = w.prims
        hits = []
        for i in floor.nonzero()[0].tolist():
            # the AABB's lowest point is exact for boxes and cylinders; a hull only lies inside
            # its box: its lowest point is its lowest vertex
            h = prims[i].hull
            if h is None or float((h.inflated_vertices @ Wr[i][2]).min()) + Wp[i][2] < w.floor_z:
                hits.append((prims[i].name, "floor"))
                if first:
                    return hits
        for k in slf.nonzero()[0].tolist():
            a, b = w.self_pairs[k]
            if self._self_hit(prims[a], prims[b], Wr, Wp, a, b):
                hits.append((prims[a].name, prims[b].name))
                if first:
                    return hits
        # Transposed: candidates ordered by target, so the (costly) part BVH comes last.
        es, iis = ext.T.nonzero()
        part = len(self._targets) - 1
        for e, i in zip(es.tolist(), iis.tolist(), strict=True):
            if e == part and prims[i].hull is not None:
                hit = self._hull_hits_part(prims[i], Wr[i], Wp[i])
            else:
                o = _place(prims[i].inflated, Wr[i], Wp[i])
                hit = fcl.collide(o, self._targets[e], _REQ, fcl.CollisionResult())
            if hit:
                hits.append((prims[i].name, self._target_names[e]))
                if first:
                    return hits
        return hits

    def _hull_hits_part(self, p: Primitive, R: np.ndarray, t: np.ndarray) -> bool:
        """Inflated link hull vs the part: surfaces (BVH vs BVH), or a part component inside."""
        h = p.hull
        assert h is not None
        if fcl.collide(_place(h.inflated_bvh, R, t), self._part_obj, _REQ, fcl.CollisionResult()):
            return True
        return _inside(self._part_points, h.inflated_planes, R, t)

    def _self_hit(
        self, pa: Primitive, pb: Primitive, Wr: np.ndarray, Wp: np.ndarray, a: int, b: int
    ) -> bool:
        """Inflated ``pa`` vs raw ``pb`` (two hulls: GJK on the convex solids, which beats
        their surface BVHs here)."""
        oa = _place(pa.inflated, Wr[a], Wp[a])
        return bool(fcl.collide(oa, _place(pb.raw, Wr[b], Wp[b]), _REQ, fcl.CollisionResult()))

    # -- queries ----------------------------------------------------------------------------
    def is_valid(self, q: np.ndarray) -> bool:
        """True when ``q`` (6,) rad is inside the joint limits and keeps ``clearance_m`` from
        the part, the environment and itself."""
        n = self._kernel(self._q(q))
        if n <= 0:
            return n == 0
        masks = (self._floor, self._ext, self._slf)
        return not self._narrow(self._Wr, self._Wp, masks, first=True)

    def is_valid_exhaustive(self, q: np.ndarray) -> bool:
        """Reference for ``is_valid``: every checked pair through ``fcl.collide`` on the same
        objects, no broad phase (slow; for tests and benchmarks)."""
        q = self._q(q)
        if not self.robot.limits.contains(q):
            return False
        w, poses = self._w, self.robot.link_poses(q)
        for p in w.prims:
            W = poses[p.link] @ p.link_from_shape
            tf = fcl.Transform(W[:3, :3], W[:3, 3])
            p.raw.setTransform(tf)
            p.inflated.setTransform(tf)
        others = [w.floor_obj, *self._targets]
        if any(
            fcl.collide(p.inflated, t, _REQ, fcl.CollisionResult())
            for p in w.prims
            if p.link != 0
            for t in others
        ):
            return False
        return not any(
            fcl.collide(w.prims[a].inflated, w.prims[b].raw, _REQ, fcl.CollisionResult())
            for a, b in w.self_pairs
        )

    def collisions(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Every (robot primitive, other) pair closer than the clearance at ``q`` (6,) rad."""
        self._kernel(self._q(q), limits=False)
        masks = (self._floor, self._ext, self._slf)
        return self._narrow(self._Wr, self._Wp, masks, first=False)

    def is_valid_many(self, qs: np.ndarray) -> np.ndarray:
        """(n,) bool validity of the rows of ``qs`` (n, 6) rad (one compiled broad phase)."""
        qs = np.ascontiguousarray(np.atleast_2d(np.asarray(qs, dtype=np.float64)))
        if qs.ndim != 2 or qs.shape[1] != self._w.k_lower.size:
            raise CellError(f"qs: expected shape (n, {self._w.k_lower.size}), got {qs.shape}")
        m, P, T, S = len(qs), len(self._w.prims), len(self._targets), len(self._w.self_a)
        Wr, Wp = np.empty((m, P, 3, 3)), np.empty((m, P, 3))
        floor, ext = np.empty((m, P), dtype=bool), np.empty((m, P, T), dtype=bool)
        slf, counts = np.empty((m, S), dtype=bool), np.empty(m, dtype=np.int64)
        broad_phase_many(qs, *self._args, Wr, Wp, floor, ext, slf, counts)  # type: ignore[call-arg]
        ok = counts == 0
        for n in np.flatnonzero(counts > 0):
            ok[n] = not self._narrow(Wr[n], Wp[n], (floor[n], ext[n], slf[n]), first=True)
        return ok

    def min_distance(self, q: np.ndarray) -> float:
        """Smallest distance (m) between the robot and the part, the environment or itself
        (checked pairs only); <= 0 in contact (minus the penetration depth where FCL gives it)."""
        w = self._w
        Wr, Wp = self._poses(self._q(q))
        hw = w.half_widths(Wr, w.half - self.spec.clearance_m)  # raw AABBs
        lo, hi = Wp - hw, Wp + hw
        mv = np.flatnonzero(w.moving)
        # Lower bounds per pair; exact distances are computed in increasing bound order until
        # the next bound exceeds the best distance found (branch and bound).
        # Part: the better of the AABB bound and the distance field over the covering spheres
        # (spheres contain the inflated primitive, which contains raw + a ball of radius c).
        part_lb = np.maximum(
            _aabb_distance(lo[mv], hi[mv], self._part_lo, self._part_hi),
            self._part_clear_margin(Wr, Wp)[mv] + self.spec.clearance_m,
        )
        jobs: list[tuple[float, int, Any]] = []
        box_lb = _aabb_distance(lo[mv, None], hi[mv, None], w.box_lo, w.box_hi)
        for r, i in enumerate(mv.tolist()):
            jobs.append((float(lo[i, 2] - w.floor_z), i, w.floor_obj))
            jobs.extend((float(box_lb[r, k]), i, o) for k, o in enumerate(w.box_objs))
            jobs.append((float(part_lb[r]), i, self._part_obj))
        self_lb = _aabb_distance(lo[w.self_a], hi[w.self_a], lo[w.self_b], hi[w.self_b])
        for k, lb in enumerate(self_lb.tolist()):
            jobs.append((lb, int(w.self_a[k]), int(w.self_b[k])))
        jobs.sort(key=lambda j: j[0])
        best = np.inf
        for bound, i, other in jobs:
            if bound >= best:
                break
            if isinstance(other, int):
                other = _place(w.prims[other].raw, Wr[other], Wp[other])
            a = _place(w.prims[i].raw, Wr[i], Wp[i])
            d = float(fcl.distance(a, other, fcl.DistanceRequest(), fcl.DistanceResult()))
            best = min(best, d if d >= 0 else -_penetration(a, other))
        return float(best)


def _inside(points: np.ndarray, planes: np.ndarray, R: np.ndarray, t: np.ndarray) -> bool:
    """True when any of ``points`` (k, 3) world lies inside the convex hull with ``planes``
    (f, 4) in a shape frame posed at rotation ``R``, origin ``t``."""
    local = (points - t) @ R
    return bool(np.any(np.all(local @ planes[:, :3].T + planes[:, 3] <= 0.0, axis=1)))


def _penetration(a: Any, b: Any) -> float:
    res = fcl.CollisionResult()
    fcl.collide(a, b, fcl.CollisionRequest(num_max_contacts=8, enable_contact=True), res)
    return max((float(c.penetration_depth) for c in res.contacts), default=0.0)


def build_cell(
    robot: Robot, part: Any, part_pose: np.ndarray | None = None, spec: CellSpecModel | None = None
) -> Cell:
    """Assemble the cell: ``part`` (planning.parts.Part) at ``part_pose`` (4, 4) world_from_part,
    ``None`` -> :func:`default_part_pose`. Raises CellError when the part intersects the robot
    base or a box other than its fixture."""
    spec = spec if spec is not None else CellSpecModel()
    pose = default_part_pose(part, spec) if part_pose is None else part_pose
    return Cell(robot, part, pose, spec)
