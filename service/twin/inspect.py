"""A virtual inspection: the twin records every visited pose, the analysis turns each record
into a thickness map, the maps go onto the mesh (per face, the pose of highest emissivity, the
paper's rule), and the result is scored against the part's truth."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.provenance import PoseUncertaintyModel
from planning.mapping import FaceMappingUncertainty, mapping_uncertainty, pose_uncertainty
from planning.parts import Part
from service.twin.camera import DigitalTwin
from service.twin.evaluate import DefectScore, Table2Row, score_defect, table2_rows
from thermal.analysis import analyse
from thermal.mapping import CameraView, MeshMap, map_to_mesh
from thermal.thermogram import Thermogram

__all__ = ["DEFECT_WALL_FRACTION", "VirtualInspection", "inspect_virtually"]

Progress = Callable[[str, float, str], None]

# A face is called a defect when its measured wall is below 75 % of the CAD's nominal wall: the
# thickness methods resolve the paper's walls to a few per cent, and a delamination at half the
# wall or shallower reads as a wall of its depth. The analysis' own defect map (phase delay
# against the sound area, smoothed over a few pixels) is mapped too and reported beside it:
# on the demo frame it widened the call around the delamination (+114 % radius, position off
# by 16 mm, depth +156 %) where the wall rule gives 0.9 mm, -4 % and -0.2 %.
DEFECT_WALL_FRACTION = 0.75


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class VirtualInspection:
    """What the virtual inspection measured and how it compares with the truth.

    face_thickness_m (F,) mapped wall (NaN unmeasured); face_defect (F,) bool called defects;
    face_defect_map (F,) bool the analysis' defect map on the mesh; mesh_map the merge details
    (chosen view, its emissivity, overlaps); table2 the five locations; defect the score
    against the true defect (None without one); mapping_uncertainty per face how far its
    value may come from and the thickness spread that causes (``planning.mapping``).
    """

    mesh_map: MeshMap
    face_thickness_m: np.ndarray
    face_defect: np.ndarray
    face_defect_map: np.ndarray
    table2: tuple[Table2Row, ...]
    defect: DefectScore | None
    captures: int
    seconds: dict[str, float]
    mapping_uncertainty: FaceMappingUncertainty


def _analysed(
    thermogram: Thermogram, options: AnalysisOptionsModel
) -> tuple[np.ndarray, np.ndarray]:
    """The analysis' per-pixel wall (h, w) m and defect map (h, w) bool; the one call into
    the processing."""
    result = analyse(thermogram, options)
    return (
        np.asarray(result.thickness.thickness_m, dtype=np.float64),
        np.asarray(result.defects.defects, dtype=bool),
    )


def _best_pose_per_patch(twin: DigitalTwin, poses: Sequence[np.ndarray]) -> list[int]:
    if not poses:
        return []
    score = np.array([twin.patch_emissivity(p) for p in poses])  # (poses, patches)
    return [int(i) if score[i, j] > 0 else -1 for j, i in enumerate(np.argmax(score, axis=0))]


def inspect_virtually(
    part: Part,
    twin: DigitalTwin,
    poses: Sequence[np.ndarray],
    options: AnalysisOptionsModel,
    *,
    truth: np.ndarray | None = None,
    depth_true_m: float | None = None,
    progress: Progress | None = None,
    pose_sigma: PoseUncertaintyModel | None = None,
) -> VirtualInspection:
    """Record, analyse and map every pose; score against ``truth`` (F,) bool when given.

    Parameters
    ----------
    part : the part (its nominal wall per face is the CAD reference for defect calls).
    twin : the cell's digital twin (its mesh is the part in the world frame).
    poses : world_from_camera (4, 4) of each recorded pose, in visiting order.
    options : how each record is analysed.
    truth, depth_true_m : the true defect faces and depth, for the score.
    pose_sigma : the cell's camera-pose uncertainty (``planning.mapping.pose_uncertainty`` of its
        provenance); default: nothing measured (the stated default).
    """
    report = progress or (lambda stage, fraction, message: None)
    secs = {"capture": 0.0, "analysis": 0.0}
    # each 3-D patch is solved for the pose whose record of it the mapping will keep (highest
    # emissivity); the other poses record it with the 1-D model (they only verify there)
    best = _best_pose_per_patch(twin, poses)
    views, defect_views = [], []
    for k, pose in enumerate(poses):
        report("inspect", k / max(1, len(poses)), f"pose {k + 1} of {len(poses)}")
        t = time.perf_counter()
        cap = twin.capture(pose, k, patches=[j for j, b in enumerate(best) if b == k])
        secs["capture"] += time.perf_counter() - t
        t = time.perf_counter()
        values, defects = _analysed(cap.thermogram, options)
        secs["analysis"] += time.perf_counter() - t
        pose, rays = cap.world_from_camera, cap.pixel_rays  # the rays the twin cast (lens)
        views.append(CameraView(cap.intrinsics, pose, values, cap.emissivity, rays))
        defect_views.append(
            CameraView(cap.intrinsics, pose, defects.astype(float), cap.emissivity, rays)
        )
    t = time.perf_counter()
    mapped = map_to_mesh(twin.mesh, views)
    # the defect call of the view each face is taken from (the same highest-emissivity rule)
    mapped_defects = map_to_mesh(twin.mesh, defect_views)
    secs["mapping"] = time.perf_counter() - t
    report("inspect", 1.0, f"{int((mapped.face_view >= 0).sum())} faces measured")
    thickness = mapped.face_values
    nominal = np.asarray(part.face_thickness_m, dtype=np.float64)
    called = np.isfinite(thickness) & (thickness < DEFECT_WALL_FRACTION * nominal)
    flagged = np.nan_to_num(mapped_defects.face_values) > 0.5
    score = None
    if truth is not None:
        score = score_defect(
            part, np.asarray(truth, dtype=bool), called, depth_true_m or 0.0, thickness
        )
    return VirtualInspection(
        mesh_map=mapped,
        face_thickness_m=thickness,
        face_defect=called,
        face_defect_map=flagged,
        table2=table2_rows(part, thickness),
        defect=score,
        captures=len(views),
        seconds=secs,
        mapping_uncertainty=mapping_uncertainty(
            twin.mesh,
            np.asarray(poses),
            mapped.face_view,
            thickness,
            pose_sigma or pose_uncertainty(None),
        ),
    )
