"""Pixel results onto mesh faces: ray cast through each camera pose, merge by emissivity.

Each view's pixels are cast as rays (pinhole ``intrinsics``, pose ``world_from_camera``, camera
optical frame: z forward, x right, y down; pixel ``(row i, col j)`` is at ``u = j, v = i``)
against the mesh with trimesh's embree intersector; the first face hit receives the pixel.
A face seen by several views takes the value of the view with the highest emissivity there;
the other views only verify: their disagreement with the chosen value is reported per face.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from thermal.errors import AnalysisError

__all__ = ["CameraView", "MeshMap", "cast_pixels", "map_to_mesh", "pixel_faces"]

# eps(theta_rad) -> emissivity, elementwise on an ndarray.
EmissivityFn = Callable[[np.ndarray], np.ndarray]
# (n, 2) pixel coordinates -> (n, 3) optical-frame ray directions (distortion removed).
PixelRaysFn = Callable[[np.ndarray], np.ndarray]


def _cosine_emissivity(theta_rad: np.ndarray) -> np.ndarray:
    """Default: emission falls with the cosine of the incidence (a Lambertian proxy)."""
    return np.cos(theta_rad)


@dataclass(frozen=True)
class CameraView:
    """One recorded pose and its per-pixel result.

    Attributes
    ----------
    intrinsics : ndarray, shape (3, 3) — pinhole matrix in pixels (fx, fy, cx, cy)
    world_from_camera : ndarray, shape (4, 4) — camera optical frame in the mesh/world frame, m
    values : ndarray, shape (h, w) — e.g. thickness in m; NaN pixels are skipped
    emissivity : None, ndarray (h, w) per pixel, ndarray (F,) per face, or callable eps(theta)
        None uses cos(theta) of the incidence angle.
    pixel_rays : None or callable (n, 2) pixel (u, v) -> (n, 3) ray directions in the optical
        frame, lens distortion removed (e.g. ``planning.camera.Camera.pixel_rays``); None is
        the distortion-free pinhole ``inv(intrinsics) @ (u, v, 1)``.
    """

    intrinsics: np.ndarray
    world_from_camera: np.ndarray
    values: np.ndarray
    emissivity: np.ndarray | EmissivityFn | None = None
    pixel_rays: PixelRaysFn | None = None


@dataclass(frozen=True)
class MeshMap:
    """Per-face merged result.

    Attributes (all shape (F,))
    ----------
    face_values : float64 — value of the chosen view (NaN where no view sees the face)
    face_view : int64 — index of the chosen view, -1 when unseen
    face_emissivity : float64 — emissivity of the chosen view at the face (0 unseen)
    face_pixels : int64 — pixels of the chosen view on the face
    overlap_views : int64 — other views that also see the face
    disagreement : float64 — max |other view - chosen| over the overlaps (NaN without overlap)
    """

    face_values: np.ndarray
    face_view: np.ndarray
    face_emissivity: np.ndarray
    face_pixels: np.ndarray
    overlap_views: np.ndarray
    disagreement: np.ndarray

    def summary(self, face_areas: np.ndarray | None = None) -> dict[str, Any]:
        """Seen fraction (area-weighted when areas are given) and overlap disagreement stats."""
        seen = self.face_view >= 0
        w = np.ones(seen.size) if face_areas is None else np.asarray(face_areas, dtype=float)
        over = np.isfinite(self.disagreement)
        d = self.disagreement[over]
        return {
            "faces": int(seen.size),
            "faces_seen": int(seen.sum()),
            "seen_fraction": float(w[seen].sum() / w.sum()) if w.sum() > 0 else 0.0,
            "faces_overlapping": int(over.sum()),
            "disagreement_median": float(np.median(d)) if d.size else None,
            "disagreement_p95": float(np.percentile(d, 95)) if d.size else None,
            "disagreement_max": float(d.max()) if d.size else None,
        }


def _check_view(view: CameraView, index: int) -> None:
    k = np.asarray(view.intrinsics)
    pose = np.asarray(view.world_from_camera)
    if k.shape != (3, 3) or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise AnalysisError(f"views[{index}].intrinsics must be a finite (3, 3) matrix, fx, fy > 0")
    if pose.shape != (4, 4) or not np.allclose(pose[3], [0, 0, 0, 1]):
        raise AnalysisError(f"views[{index}].world_from_camera must be a (4, 4) rigid transform")
    if np.asarray(view.values).ndim != 2:
        raise AnalysisError(f"views[{index}].values must be an (h, w) image")


def cast_pixels(
    intersector: Any,
    intrinsics: np.ndarray,
    world_from_camera: np.ndarray,
    shape: tuple[int, int],
    pixel_rays: PixelRaysFn | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """First face hit by each pixel's ray and the ray directions.

    ``pixel_rays`` (see ``CameraView``) replaces the pinhole inverse of ``intrinsics``.

    Returns
    -------
    faces : (h*w,) int64, -1 for no hit; dirs : (h*w, 3) unit ray directions (world)
    """
    h, w = shape
    v, u = np.mgrid[0:h, 0:w]
    pix = np.stack([u.ravel(), v.ravel(), np.ones(h * w)], axis=1).astype(np.float64)
    if pixel_rays is None:
        rays_cam = pix @ np.linalg.inv(intrinsics).T
    else:
        rays_cam = np.asarray(pixel_rays(pix[:, :2]), dtype=np.float64)
    dirs = rays_cam @ world_from_camera[:3, :3].T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    origins = np.broadcast_to(world_from_camera[:3, 3], dirs.shape)
    faces = np.asarray(intersector.intersects_first(origins, dirs), dtype=np.int64)
    return faces, dirs


def _intersector(mesh: trimesh.Trimesh) -> Any:
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector

        return RayMeshIntersector(mesh)
    except (ImportError, ValueError):  # embree missing: trimesh's pure-numpy fallback
        return trimesh.ray.ray_triangle.RayMeshIntersector(mesh)


def pixel_faces(mesh: trimesh.Trimesh, view: CameraView) -> np.ndarray:
    """Face (h, w) int64 of ``mesh`` each pixel of ``view`` sees first (-1: none)."""
    _check_view(view, 0)
    shape = np.asarray(view.values).shape
    faces, _ = cast_pixels(
        _intersector(mesh),
        np.asarray(view.intrinsics, float),
        np.asarray(view.world_from_camera, float),
        (int(shape[0]), int(shape[1])),
        view.pixel_rays,
    )
    return faces.reshape(shape)


def _view_faces(
    mesh: trimesh.Trimesh, intersector: Any, view: CameraView
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per face of one view: mean value, mean emissivity, pixel count, and the seen mask."""
    n_faces = len(mesh.faces)
    values = np.asarray(view.values, dtype=np.float64)
    faces, dirs = cast_pixels(
        intersector,
        np.asarray(view.intrinsics, float),
        np.asarray(view.world_from_camera, float),
        values.shape,
        view.pixel_rays,
    )
    flat = values.ravel()
    hit = (faces >= 0) & np.isfinite(flat)
    f = faces[hit]
    cos_inc = np.abs(np.einsum("ij,ij->i", dirs[hit], mesh.face_normals[f]))
    eps_src = view.emissivity
    if eps_src is None or callable(eps_src):
        fn = eps_src if callable(eps_src) else _cosine_emissivity
        eps = np.asarray(fn(np.arccos(np.clip(cos_inc, 0.0, 1.0))), dtype=np.float64)
    else:
        arr = np.asarray(eps_src, dtype=np.float64)
        if arr.shape == values.shape:
            eps = arr.ravel()[hit]
        elif arr.shape == (n_faces,):
            eps = arr[f]
        else:
            raise AnalysisError(
                f"emissivity array must have shape {values.shape} (pixels) or ({n_faces},) (faces);"
                f" got {arr.shape}"
            )
    count = np.bincount(f, minlength=n_faces)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_val = np.bincount(f, flat[hit], n_faces) / count
        mean_eps = np.bincount(f, eps, n_faces) / count
    seen = count > 0
    return np.where(seen, mean_val, np.nan), np.where(seen, mean_eps, 0.0), count, seen


def map_to_mesh(mesh: trimesh.Trimesh, views: Sequence[CameraView]) -> MeshMap:
    """Merge per-pixel results of all views onto the faces of ``mesh`` (see the module doc).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Part surface in the frame of the poses (m).
    views : sequence of CameraView
    """
    if not views:
        raise AnalysisError("views must hold at least one CameraView")
    for i, view in enumerate(views):
        _check_view(view, i)
    intersector = _intersector(mesh)
    per_view = [_view_faces(mesh, intersector, v) for v in views]
    vals = np.stack([p[0] for p in per_view])  # (n_views, F)
    eps = np.stack([p[1] for p in per_view])
    counts = np.stack([p[2] for p in per_view])
    seen = np.stack([p[3] for p in per_view])
    score = np.where(seen, eps, -np.inf)
    best = np.argmax(score, axis=0)
    any_seen = seen.any(axis=0)
    cols = np.arange(vals.shape[1])
    chosen = vals[best, cols]
    others = seen.copy()
    others[best, cols] = False
    diff = np.where(others, np.abs(vals - chosen[None]), -np.inf).max(axis=0)
    return MeshMap(
        face_values=np.where(any_seen, chosen, np.nan),
        face_view=np.where(any_seen, best, -1).astype(np.int64),
        face_emissivity=np.where(any_seen, eps[best, cols], 0.0),
        face_pixels=np.where(any_seen, counts[best, cols], 0).astype(np.int64),
        overlap_views=others.sum(axis=0).astype(np.int64),
        disagreement=np.where(others.any(axis=0), diff, np.nan),
    )
