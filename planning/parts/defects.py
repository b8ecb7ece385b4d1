"""Hidden defects of a part: delaminations, and the wall the heat sees because of them.

A delamination is a thin gap parallel to the surface at ``depth_m`` below it: heat from the
front face stops there, so over the defect the wall behaves thermally like a plate of that
depth (the gap is the back wall). The part's nominal wall (``face_thickness_m``) is unchanged;
``thermal_thickness_m`` gives the wall a simulator should use per face, and ``defect_faces``
the ground truth a detector is scored against.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planning.errors import PartError
from planning.parts.part import Part

__all__ = ["Delamination", "defect_faces", "thermal_thickness_m"]


@dataclass(frozen=True)
class Delamination:
    """A disc-shaped delamination on one labelled region of a part.

    centre_m (3,) m in the part frame, on or near the surface; radius_m m, measured along the
    surface (faces whose centroid lies within the radius in 3-D, on the given label);
    depth_m m below the front face (less than the wall there).
    """

    label: str
    centre_m: tuple[float, float, float]
    radius_m: float
    depth_m: float

    def __post_init__(self) -> None:
        if not (self.radius_m > 0 and self.depth_m > 0):
            raise PartError(
                f"Delamination radius_m and depth_m must be > 0 m, got {self.radius_m}, "
                f"{self.depth_m}"
            )


def _faces(part: Part, defect: Delamination) -> np.ndarray:
    if defect.label not in part.label_names:
        raise PartError(
            f"Delamination.label {defect.label!r}: the part has {list(part.label_names)}"
        )
    on_label = part.face_labels == part.label_names.index(defect.label)
    d = np.linalg.norm(part.mesh.triangles_center - np.asarray(defect.centre_m), axis=1)
    return np.flatnonzero(on_label & (d <= defect.radius_m))


def defect_faces(part: Part, defects: Sequence[Delamination]) -> np.ndarray:
    """(F,) bool: faces over any of ``defects``."""
    mask = np.zeros(part.n_faces, dtype=bool)
    for defect in defects:
        mask[_faces(part, defect)] = True
    return mask


def thermal_thickness_m(part: Part, defects: Sequence[Delamination]) -> np.ndarray:
    """(F,) float64, m: the nominal wall, or a delamination's depth over it."""
    wall = np.asarray(part.face_thickness_m, dtype=np.float64).copy()
    for defect in defects:
        faces = _faces(part, defect)
        if faces.size == 0:
            raise PartError(
                f"Delamination on {defect.label!r} at {defect.centre_m} covers no face; put its "
                "centre on that region's surface"
            )
        if np.any(defect.depth_m >= wall[faces]):
            raise PartError(
                f"Delamination.depth_m = {defect.depth_m} m must be less than the wall there "
                f"({float(wall[faces].min())} m)"
            )
        wall[faces] = np.minimum(wall[faces], defect.depth_m)
    return wall
