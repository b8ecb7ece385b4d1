"""Synthetic depth scans with a known pose: noise, cropping and outliers.

The truth of the registration tests and benchmark: points sampled on the part's surface
where a ToF camera looking along ``view_dir`` sees it (front-facing faces; no self-occlusion),
moved to ``world_from_part``, with Gaussian noise, a crop of a slab of the part, and outliers
spread uniformly over the scan's bounding box grown by 10 cm.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

__all__ = ["perturbed_pose", "synthetic_scan"]


def perturbed_pose(
    world_from_part: np.ndarray, offset_m: float, angle_rad: float, seed: int = 0
) -> np.ndarray:
    """``world_from_part`` moved by ``offset_m`` and turned by ``angle_rad`` (random
    directions, seeded) about the part origin."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    shift = rng.normal(size=3)
    shift *= offset_m / np.linalg.norm(shift)
    D = np.eye(4)
    D[:3, :3] = Rotation.from_rotvec(axis * angle_rad).as_matrix()
    out = np.asarray(world_from_part, dtype=np.float64) @ D
    out[:3, 3] += shift
    return out


def synthetic_scan(
    mesh: trimesh.Trimesh,
    world_from_part: np.ndarray,
    n_points: int = 50_000,
    *,
    noise_m: float = 0.5e-3,
    crop_fraction: float = 0.3,
    outlier_fraction: float = 0.1,
    view_dir: tuple[float, float, float] | None = (0.0, 1.0, -0.5),
    seed: int = 0,
) -> np.ndarray:
    """(n, 3) float64 world points of a scan of ``mesh`` at ``world_from_part``.

    Parameters
    ----------
    mesh : the part, part frame, m.
    world_from_part : (4, 4) true pose.
    n_points : surface points sampled before cropping (outliers come on top).
    noise_m : standard deviation of the isotropic Gaussian noise, m.
    crop_fraction : the part of the surface points dropped: those with the largest
        coordinate along a seeded random horizontal direction (a missing end of the part).
    outlier_fraction : outliers as a fraction of the kept surface points.
    view_dir : world direction the scanner looks along (only faces turned towards it are
        sampled); None samples all around.
    seed : every random choice.
    """
    rng = np.random.default_rng(seed)
    T = np.asarray(world_from_part, dtype=np.float64)
    pts, idx = trimesh.sample.sample_surface(mesh, 3 * n_points, seed=seed)
    pts = np.asarray(pts) @ T[:3, :3].T + T[:3, 3]
    if view_dir is not None:
        nrm = np.asarray(mesh.face_normals)[idx] @ T[:3, :3].T
        facing = nrm @ np.asarray(view_dir, dtype=np.float64) < 0.0
        pts = pts[facing]
    pts = pts[rng.permutation(len(pts))[:n_points]]
    if crop_fraction > 0:
        a = rng.uniform(0, 2 * np.pi)
        along = pts[:, :2] @ np.array([np.cos(a), np.sin(a)])
        pts = pts[along <= np.quantile(along, 1.0 - crop_fraction)]
    pts = pts + rng.normal(0.0, noise_m, pts.shape)
    n_out = round(outlier_fraction * len(pts))
    lo, hi = pts.min(axis=0) - 0.1, pts.max(axis=0) + 0.1
    outliers = rng.uniform(lo, hi, (n_out, 3))
    return np.concatenate([pts, outliers])[rng.permutation(len(pts) + n_out)]
