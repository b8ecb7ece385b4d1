"""Candidate camera poses: surface samples dilated along the normal, aimed back at the sample."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from api_schemas.coverage import CandidateOptionsModel
from planning.camera import Camera, look_at, roll_about_axis
from planning.viewpoints.sampling import sample_surface

__all__ = ["CandidateSet", "generate_candidates"]


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class CandidateSet:
    """Candidate poses with the surface sample each one aims at.

    poses (n, 4, 4) world_from_camera; targets (n, 3) m; target_faces (n,) int;
    sample_index (n,) int: which surface sample produced the candidate.
    """

    poses: np.ndarray
    targets: np.ndarray
    target_faces: np.ndarray
    sample_index: np.ndarray

    def __len__(self) -> int:
        return len(self.poses)

    def subset(self, keep: np.ndarray) -> CandidateSet:
        """The candidates at indices (or mask) ``keep``."""
        return CandidateSet(
            self.poses[keep], self.targets[keep], self.target_faces[keep], self.sample_index[keep]
        )


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.where(np.abs(n[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(n, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.cross(n, u)


def view_directions(normals: np.ndarray, options: CandidateOptionsModel) -> np.ndarray:
    """(n, k, 3) unit directions from the sample to the eye: the normal and its tilts."""
    u, v = _tangent_basis(normals)
    dirs = []
    for tilt in options.tilts_rad:
        azimuths = [0.0] if tilt == 0 else np.arange(options.n_tilt_azimuths)
        for a in azimuths:
            phi = 2 * np.pi * a / options.n_tilt_azimuths
            lateral = np.cos(phi) * u + np.sin(phi) * v
            dirs.append(np.cos(tilt) * normals + np.sin(tilt) * lateral)
    return np.stack(dirs, axis=1)


def generate_candidates(
    mesh_world: trimesh.Trimesh,
    camera: Camera,
    options: CandidateOptionsModel | None = None,
    seed: int = 0,
    face_mask: np.ndarray | None = None,
) -> CandidateSet:
    """Candidate poses for the part mesh in the world frame.

    Each of ``n_samples`` area-weighted surface samples yields one pose per (tilt direction,
    roll): the eye sits at ``standoff_scale * camera.ideal_standoff_m`` from the sample along
    the (tilted) normal, the optical axis aimed at the sample, image up towards world +z.
    ``seed`` seeds the surface sampling.
    """
    options = options or CandidateOptionsModel()
    pts, nrm, faces = sample_surface(mesh_world, options.n_samples, seed, face_mask)
    dirs = view_directions(nrm, options)  # (n, k, 3)
    n, k = dirs.shape[:2]
    d = options.standoff_scale * camera.ideal_standoff_m
    eyes = (pts[:, None, :] + d * dirs).reshape(-1, 3)
    targets = np.repeat(pts, k, axis=0)
    base = look_at(eyes, targets)
    poses = np.concatenate([roll_about_axis(base, r) for r in options.rolls_rad])
    m = len(options.rolls_rad)
    sample = np.tile(np.repeat(np.arange(n), k), m)
    return CandidateSet(poses, np.tile(targets, (m, 1)), faces[sample], sample)
