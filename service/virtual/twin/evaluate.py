"""Score a virtual inspection against the part's truth: the Table 2 walls, the hidden defect.

The paper reports the wall at five locations (its Table 2); here each location is a point on
its tube's axis (the "top" at 85 % of the tube's length from its lower end, the "middle" at
50 %) and the faces of that tube within ``LOCATION_RADIUS_M`` of the point on its surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.parts import Part, frame_tubes

__all__ = [
    "LOCATION_RADIUS_M",
    "TABLE2",
    "DefectScore",
    "Table2Location",
    "Table2Row",
    "location_faces",
    "score_defect",
    "table2_rows",
]

LOCATION_RADIUS_M = 0.025  # ~ one tube diameter: enough faces, one wall


@dataclass(frozen=True)
class Table2Location:
    """One row of the paper's Table 2 (real / computed wall, mm; None where not given)."""

    tube: str
    where: str  # "top" or "middle"
    paper_real_mm: float | None
    paper_computed_mm: float


TABLE2: tuple[Table2Location, ...] = (
    Table2Location("seat_tube", "top", 2.64, 2.32),
    Table2Location("head_tube", "top", 4.05, 4.05),
    Table2Location("down_tube", "middle", 2.05, 1.95),
    Table2Location("top_tube", "middle", None, 2.21),
    Table2Location("seat_stay_left", "middle", None, 3.61),  # the paper's "rear tube"
)


@dataclass(frozen=True)
class Table2Row:
    """Our figure at one Table 2 location (mm, for people)."""

    location: Table2Location
    nominal_mm: float
    computed_mm: float | None  # median of the mapped faces; None: too few were (unresolved)
    faces: int
    mapped_faces: int

    @property
    def error_mm(self) -> float | None:
        return None if self.computed_mm is None else self.computed_mm - self.nominal_mm


def location_faces(part: Part, loc: Table2Location) -> np.ndarray:
    """Faces (indices) of ``loc.tube`` near its Table 2 point, in the part frame."""
    spec = next(t for t in frame_tubes() if t.name == loc.tube)
    a, b = np.asarray(spec.start), np.asarray(spec.end)
    low, high = (a, b) if a[2] <= b[2] else (b, a)
    s = 0.85 if loc.where == "top" else 0.5
    point = low + s * (high - low)
    label = part.label_names.index(loc.tube)
    d = np.linalg.norm(part.mesh.triangles_center - point, axis=1)
    return np.flatnonzero((part.face_labels == label) & (d <= spec.radius_m + LOCATION_RADIUS_M))


# A location reads a wall only where the analysis resolved at least this share of its faces.
# One view's footprint measures 20-45 % of a location (the far side is unseen); a reading from
# a few per cent is the median of the pixels the adequacy check could not refuse, a subset the
# check itself selected (on a wall whose diffusion time exceeds the record, those are the
# pixels it cannot tell from a thinner wall): that location is unresolved, not a number.
MIN_MAPPED_SHARE = 0.10


def table2_rows(part: Part, face_thickness_m: np.ndarray) -> tuple[Table2Row, ...]:
    """The Table 2 rows from a mapped per-face thickness (F,) m (NaN where not measured);
    ``computed_mm`` is None where fewer than ``MIN_MAPPED_SHARE`` of the faces are measured.

    Empty for a part that is not the demo frame (no Table 2 tubes among its labels).
    """
    if not all(loc.tube in part.label_names for loc in TABLE2):
        return ()
    rows = []
    for loc in TABLE2:
        faces = location_faces(part, loc)
        vals = np.asarray(face_thickness_m, dtype=np.float64)[faces]
        vals = vals[np.isfinite(vals)]
        nominal = float(np.median(part.face_thickness_m[faces])) * 1e3
        enough = vals.size > 0 and vals.size >= MIN_MAPPED_SHARE * faces.size
        computed = float(np.median(vals)) * 1e3 if enough else None
        rows.append(Table2Row(loc, nominal, computed, int(faces.size), int(vals.size)))
    return tuple(rows)


@dataclass(frozen=True)
class DefectScore:
    """How well the flagged faces match the true defect (lengths in m, areas in m^2)."""

    found: bool  # the flagged region overlaps the defect
    position_error_m: float | None  # area-weighted centroid distance
    true_area_m2: float
    found_area_m2: float
    iou: float  # area intersection over union of the face sets (every flagged face counts)
    depth_true_m: float
    depth_found_m: float | None  # median mapped thickness over the flagged faces
    called_area_m2: float = 0.0  # every flagged face, frame-wide
    false_call_area_m2: float = 0.0  # flagged faces outside the true defect

    @property
    def size_error(self) -> float | None:
        """Relative error of the equivalent disc radius."""
        if not self.found:
            return None
        return float(np.sqrt(self.found_area_m2 / self.true_area_m2) - 1.0)

    @property
    def depth_error(self) -> float | None:
        """Relative error of the depth."""
        if self.depth_found_m is None:
            return None
        return self.depth_found_m / self.depth_true_m - 1.0


def score_defect(
    part: Part,
    truth: np.ndarray,
    flagged: np.ndarray,
    depth_true_m: float,
    face_thickness_m: np.ndarray,
    face_depth_m: np.ndarray | None = None,
) -> DefectScore:
    """Compare flagged faces (F,) bool with the true defect faces (F,) bool.

    Only the flagged faces connected to (touching or overlapping) the true region count as the
    detection; other flagged faces are false calls, which lower the IoU. The depth found is
    the median of ``face_depth_m`` (F,) m over the detection where it holds a value (the
    delamination map's depth), else of the mapped wall (a wall call reads the defect's depth).
    """
    area = np.asarray(part.mesh.area_faces, dtype=np.float64)
    centres = part.mesh.triangles_center
    inter = float(area[truth & flagged].sum())
    union = float(area[truth | flagged].sum())
    near = flagged & (
        np.linalg.norm(centres - _centroid(centres, area, truth), axis=1)
        <= 3.0 * np.sqrt(area[truth].sum() / np.pi)
    )
    found = bool(inter > 0 and near.any())
    depth = np.full(near.sum(), np.nan)
    if face_depth_m is not None:
        depth = np.asarray(face_depth_m, dtype=np.float64)[near]
    if not np.isfinite(depth).any():
        depth = np.asarray(face_thickness_m)[near]
    depth = depth[np.isfinite(depth)]
    return DefectScore(
        found=found,
        position_error_m=float(
            np.linalg.norm(_centroid(centres, area, near) - _centroid(centres, area, truth))
        )
        if found
        else None,
        true_area_m2=float(area[truth].sum()),
        found_area_m2=float(area[near].sum()),
        iou=inter / union if union > 0 else 0.0,
        depth_true_m=depth_true_m,
        depth_found_m=float(np.median(depth)) if found and depth.size else None,
        called_area_m2=float(area[flagged].sum()),
        false_call_area_m2=float(area[flagged & ~truth].sum()),
    )


def _centroid(centres: np.ndarray, area: np.ndarray, mask: np.ndarray) -> np.ndarray:
    w = area[mask]
    return (centres[mask] * w[:, None]).sum(axis=0) / max(float(w.sum()), 1e-300)
