"""Point-to-plane ICP of a scan against points sampled on a mesh, with outlier rejection.

The model (points on the part surface with their face normals, part frame) is fixed in a
``cKDTree``; the scan moves. Each iteration pairs every scan point with its nearest model
point, keeps the pairs closer than a bound that starts at ``max_correspondence_m`` and
shrinks to 4 robust sigmas (1.4826 x the median distance) of the kept pairs, and solves the
linearised point-to-plane least squares (6 x 6 normal equations) for a rigid increment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from planning.registration.errors import RegistrationError

__all__ = ["IcpResult", "SurfaceModel", "icp_point_to_plane"]


@dataclass(frozen=True, eq=False)
class SurfaceModel:
    """Points on a mesh surface with normals, and their k-d tree (part frame, m).

    Attributes
    ----------
    points : (m, 3) float64 surface points, m.
    normals : (m, 3) float64 unit outward normals of their faces.
    tree : cKDTree over ``points``.
    spacing_m : mean spacing of the samples, m.
    """

    points: np.ndarray
    normals: np.ndarray
    tree: cKDTree
    spacing_m: float

    @classmethod
    def from_mesh(cls, mesh: trimesh.Trimesh, spacing_m: float, seed: int = 0) -> SurfaceModel:
        """Sample ``area / spacing^2`` points (seeded, area-uniform) on ``mesh``."""
        area = float(mesh.area)
        if not area > 0:
            raise RegistrationError("part mesh has no surface area to register against")
        n = int(min(max(area / spacing_m**2, 1000), 2_000_000))
        pts, idx = trimesh.sample.sample_surface(mesh, n, seed=seed)
        nrm = np.asarray(mesh.face_normals, dtype=np.float64)[idx]
        pts = np.asarray(pts, dtype=np.float64)
        return cls(pts, nrm, cKDTree(pts), float(np.sqrt(area / n)))


@dataclass(frozen=True)
class IcpResult:
    """``part_from_scan`` (4, 4) and the last iteration's statistics."""

    part_from_scan: np.ndarray
    iterations: int
    n_pairs: int
    bound_m: float
    converged: bool


def _apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


def _step(p: np.ndarray, q: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Rigid increment (rotation vector, translation) minimising sum (n . (R p + t - q))^2."""
    r = np.einsum("ij,ij->i", p - q, n)
    J = np.hstack([np.cross(p, n), n])
    H = J.T @ J
    g = J.T @ r
    # a tiny ridge keeps a symmetric part (a tube: rotation about its axis) solvable
    H[np.diag_indices(6)] += 1e-9 * max(float(np.trace(H)), 1e-30)
    return -np.linalg.solve(H, g)


def icp_point_to_plane(
    scan: np.ndarray,
    model: SurfaceModel,
    part_from_scan: np.ndarray,
    *,
    max_iterations: int = 60,
    max_correspondence_m: float = 0.05,
    min_bound_m: float = 0.001,
    tol: float = 1e-7,
) -> IcpResult:
    """Refine ``part_from_scan`` so that the scan lies on the model surface.

    Parameters
    ----------
    scan : (n, 3) float64 scan points, m (scan/world frame).
    model : the part surface (part frame).
    part_from_scan : (4, 4) float64 initial transform.
    max_iterations, tol : stop after this many steps or when a step moves < tol (m and rad).
    max_correspondence_m : first pairing bound, m.
    min_bound_m : the shrinking bound never drops below this (about 2 noise sigmas).
    """
    T = np.asarray(part_from_scan, dtype=np.float64).copy()
    bound = float(max_correspondence_m)
    n_pairs, converged, it = 0, False, 0
    for it in range(1, max_iterations + 1):  # noqa: B007 - the count is reported
        p = _apply(T, scan)
        d, j = model.tree.query(p, distance_upper_bound=bound)
        keep = np.isfinite(d)
        n_pairs = int(keep.sum())
        if n_pairs < 6:
            break
        dk = d[keep]
        x = _step(p[keep], model.points[j[keep]], model.normals[j[keep]])
        D = np.eye(4)
        D[:3, :3] = Rotation.from_rotvec(x[:3]).as_matrix()
        D[:3, 3] = x[3:]
        T = D @ T
        bound = float(np.clip(4.0 * 1.4826 * np.median(dk), min_bound_m, bound))
        if np.abs(x).max() < tol:
            converged = True
            break
    return IcpResult(T, it, n_pairs, bound, converged)
