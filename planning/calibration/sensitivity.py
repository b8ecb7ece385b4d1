"""What a calibration error does to the map: pixel displacement on the mesh, per-face bounds.

A camera pose error ``E`` (a hand-eye error, or the inverse of a part-pose error carried into
the camera frame) means the camera was really at ``world_from_camera @ E`` while the mapping
assumes ``world_from_camera``. ``mapping_sensitivity`` ray-casts a pixel grid from both and
measures how far each pixel's surface point moves and how many pixels change face.
``face_mapping_uncertainty`` is the first-order bound per face of the chosen view:
``sqrt(sigma_t^2 + (range * sigma_r)^2) / cos(incidence)``; ``face_value_uncertainty`` turns it
into an uncertainty of a mapped per-face value (thickness) from the value's gradient.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from planning.calibration.errors import CalibrationError
from planning.camera import Camera

__all__ = [
    "MappingSensitivity",
    "error_pose",
    "face_mapping_uncertainty",
    "face_value_uncertainty",
    "mapping_sensitivity",
    "pixel_hits",
]


@dataclass(frozen=True, eq=False)
class MappingSensitivity:
    """Displacement of mapped pixels under camera pose errors.

    Attributes
    ----------
    displacement_m : (k,) float64 surface displacement of every sampled pixel that hits the
        mesh with and without the error, over all views and error draws, m.
    face_changed_fraction : fraction of those pixels that land on another face.
    per_view_median_m : (n_views,) float64 median displacement per view (NaN if no hit).
    """

    displacement_m: np.ndarray
    face_changed_fraction: float
    per_view_median_m: np.ndarray

    def summary(self) -> dict[str, float]:
        """Median, 95th percentile and maximum displacement (m), and the face-change rate."""
        d = self.displacement_m
        if d.size == 0:
            return {"median_m": float("nan"), "p95_m": float("nan"), "max_m": float("nan"),
                    "face_changed_fraction": float("nan")}  # fmt: skip
        return {
            "median_m": float(np.median(d)),
            "p95_m": float(np.percentile(d, 95)),
            "max_m": float(d.max()),
            "face_changed_fraction": self.face_changed_fraction,
        }


def error_pose(translation_m: float, rotation_rad: float, rng: np.random.Generator) -> np.ndarray:
    """(4, 4) rigid error of the given magnitudes in random (seeded) directions."""
    u = rng.normal(size=3)
    w = rng.normal(size=3)
    E = np.eye(4)
    E[:3, :3] = Rotation.from_rotvec(w / np.linalg.norm(w) * rotation_rad).as_matrix()
    E[:3, 3] = u / np.linalg.norm(u) * translation_m
    return E


def _intersector(mesh: trimesh.Trimesh) -> Any:
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        return RayMeshIntersector(mesh)
    except (ImportError, ValueError):  # embree missing: trimesh's pure-numpy fallback
        return trimesh.ray.ray_triangle.RayMeshIntersector(mesh)


def pixel_hits(
    intersector: Any, camera: Camera, world_from_camera: np.ndarray, stride: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Face and surface point hit by every ``stride``-th pixel's ray (through the distortion).

    Returns
    -------
    faces : (k,) int64, -1 for no hit; points : (k, 3) float64 world hit points (NaN if none).
    """
    v, u = np.mgrid[0 : camera.height_px : stride, 0 : camera.width_px : stride]
    uv = np.column_stack([u.ravel() + 0.5, v.ravel() + 0.5]).astype(np.float64)
    rays = camera.pixel_rays(uv) @ world_from_camera[:3, :3].T
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    origins = np.broadcast_to(world_from_camera[:3, 3], rays.shape)
    loc, ray_idx, tri = intersector.intersects_location(origins, rays, multiple_hits=False)
    faces = np.full(len(rays), -1, dtype=np.int64)
    points = np.full((len(rays), 3), np.nan)
    faces[ray_idx] = tri
    points[ray_idx] = loc
    return faces, points


def mapping_sensitivity(
    mesh: trimesh.Trimesh,
    world_from_camera: np.ndarray,
    camera: Camera,
    translation_m: float,
    rotation_rad: float,
    *,
    draws: int = 4,
    stride: int = 8,
    seed: int = 0,
) -> MappingSensitivity:
    """Displacement on ``mesh`` of mapped pixels when every view's pose is off by an error of
    ``translation_m`` and ``rotation_rad`` (``draws`` random directions per view, seeded).

    Parameters
    ----------
    mesh : the part in the world frame, m.
    world_from_camera : (n, 4, 4) float64 views (optical frame), m.
    camera : intrinsics and distortion of the pixel rays.
    translation_m, rotation_rad : error magnitudes (e.g. a hand-eye residual).
    draws, stride, seed : error directions per view, pixel subsampling, seed.
    """
    if translation_m < 0 or rotation_rad < 0:
        raise CalibrationError("translation_m and rotation_rad must be >= 0 (error magnitudes)")
    poses = np.asarray(world_from_camera, dtype=np.float64).reshape(-1, 4, 4)
    rng = np.random.default_rng(seed)
    inter = _intersector(mesh)
    disp, changed, per_view = [], 0, []
    for P in poses:
        f0, x0 = pixel_hits(inter, camera, P, stride)
        view = []
        for _ in range(draws):
            f1, x1 = pixel_hits(
                inter, camera, P @ error_pose(translation_m, rotation_rad, rng), stride
            )
            both = (f0 >= 0) & (f1 >= 0)
            view.append(np.linalg.norm(x1[both] - x0[both], axis=1))
            changed += int(np.sum(f0[both] != f1[both]))
        d = np.concatenate(view)
        disp.append(d)
        per_view.append(float(np.median(d)) if d.size else np.nan)
    allv = np.concatenate(disp) if disp else np.zeros(0)
    return MappingSensitivity(
        displacement_m=allv,
        face_changed_fraction=changed / max(allv.size, 1),
        per_view_median_m=np.asarray(per_view),
    )


def face_mapping_uncertainty(
    mesh: trimesh.Trimesh,
    world_from_camera: np.ndarray,
    face_view: np.ndarray,
    translation_sigma_m: float,
    rotation_sigma_rad: float,
    *,
    max_incidence_rad: float = float(np.deg2rad(80.0)),
) -> np.ndarray:
    """First-order surface displacement (m) of each face's mapped value.

    Parameters
    ----------
    mesh : the part, world frame, m.
    world_from_camera : (n_views, 4, 4) float64 poses of the views.
    face_view : (F,) int64 view chosen per face (``thermal.mapping.MeshMap.face_view``; -1 =
        unseen).
    translation_sigma_m, rotation_sigma_rad : RMS pose error of the camera (hand-eye and
        registration residuals combined).
    max_incidence_rad : the 1 / cos(incidence) stretch is capped at this angle.

    Returns
    -------
    (F,) float64 displacement, m; NaN for unseen faces.
    """
    poses = np.asarray(world_from_camera, dtype=np.float64).reshape(-1, 4, 4)
    fv = np.asarray(face_view, dtype=np.int64)
    if fv.shape != (len(mesh.faces),):
        raise CalibrationError(f"face_view must have shape ({len(mesh.faces)},), got {fv.shape}")
    if fv.max(initial=-1) >= len(poses):
        raise CalibrationError(f"face_view indexes view {fv.max()}, only {len(poses)} poses given")
    out = np.full(len(fv), np.nan)
    seen = fv >= 0
    c = np.asarray(mesh.triangles_center)[seen]
    n = np.asarray(mesh.face_normals)[seen]
    rel = c - poses[fv[seen], :3, 3]
    rng = np.linalg.norm(rel, axis=1)
    cos_inc = np.abs(np.einsum("ij,ij->i", rel, n)) / np.maximum(rng, 1e-12)
    cos_inc = np.maximum(cos_inc, np.cos(max_incidence_rad))
    out[seen] = np.hypot(translation_sigma_m, rng * rotation_sigma_rad) / cos_inc
    return out


def face_value_uncertainty(
    mesh: trimesh.Trimesh, face_values: np.ndarray, displacement_m: np.ndarray
) -> np.ndarray:
    """Uncertainty of a mapped per-face value (e.g. thickness) from a position uncertainty.

    First order: the steepest change of the value towards an adjacent face (|dv| / centroid
    distance) times the face's displacement, capped by the largest difference to a neighbour
    (a displaced pixel takes at worst a neighbour's value).

    Parameters
    ----------
    mesh : the part, m.
    face_values : (F,) float64 mapped values (NaN unseen).
    displacement_m : (F,) float64 per-face displacement (``face_mapping_uncertainty``).

    Returns
    -------
    (F,) float64 in the unit of ``face_values``; NaN where either input is NaN.
    """
    v = np.asarray(face_values, dtype=np.float64)
    d = np.asarray(displacement_m, dtype=np.float64)
    adj = np.asarray(mesh.face_adjacency)
    c = np.asarray(mesh.triangles_center)
    dv = np.abs(v[adj[:, 0]] - v[adj[:, 1]])
    dist = np.linalg.norm(c[adj[:, 0]] - c[adj[:, 1]], axis=1)
    ok = np.isfinite(dv)
    grad = np.zeros(len(v))
    jump = np.zeros(len(v))
    for side in (0, 1):
        np.maximum.at(grad, adj[ok, side], dv[ok] / np.maximum(dist[ok], 1e-12))
        np.maximum.at(jump, adj[ok, side], dv[ok])
    out = np.minimum(grad * d, jump)
    out[~(np.isfinite(v) & np.isfinite(d))] = np.nan
    return out
