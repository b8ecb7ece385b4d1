"""A virtual inspection: the twin records every visited pose, the analysis turns each record
into a thickness map, the maps go onto the mesh (per face, the pose of highest emissivity, the
paper's rule), and the result is scored against the part's truth.

The frame-wide defect call (``face_defect``) is the delamination map of each view
(``service.virtual.twin.delamination``: each pixel's log-slope contrast against the sound
pixels of its own nominal wall around it, over the noise the record's cold frames state, a
Bonferroni threshold of 0.01 false regions per view), mapped like the wall: a face takes the
call of the view of highest emissivity among those that judged it, and the depth of its
region (the region's log contrast fitted by a scaled 1-D gap model). It needs no model of the
defect: the 1-D thickness fit refuses the 3-D patch's 50 um air gap as a model misfit. On the
quick demo (seed 0) it finds the delamination in all three views that record it in 3-D
(peak z 6-9 against a threshold of ~4.8) and calls nothing on the same frame with the patch
sound (seeds 1 and 2 alike). At the default fidelity (4 x 4 binning, the paper's 40 Hz record,
seed 0) it finds it 1.1 mm off at 0.70 mm, but also makes four false regions of 48-73 mm^2 on
sound walls, two at the Table 2 locations' 3-D patches and two on 1-D walls: at that record's
noise some systematic difference between a pixel and its ring is tens of sigma; not yet
found (neither the emissivity's curvature of the apparent temperature nor the radiance).

The wall rule is kept beside it (``face_wall_call``): a pixel is a call when its wall is
resolved (the analysis flags it ok, thin or defect, not unresolved), its view sees the face at
an emissivity of at least ``MIN_CALL_EMISSIVITY``, its wall is below ``DEFECT_WALL_FRACTION``
of the CAD's nominal wall there, and it belongs to a group of at least ``MIN_CALL_PIXELS``
such pixels (8-connected). The fraction's noise budget (``MAX_NOISE_CALLS_PER_FRAME``)
holds only for pixels whose wall scatters little enough: a pixel whose own 1-sigma (the
analysis' ``std_m``) exceeds ``max_call_sigma`` of its frame is not resolved for this
inspection (its wall is dropped, it makes no call). The rule is as good as ``std_m``: on the
quick demo's sound frame the walls scatter 2.8 times wider than it states with the
FEMU-designed record (2 s pulse, 7 s at 10 Hz) and 1.6 times with the paper's, and the rule
calls ~60 mm^2 of sound wall there, so it no longer makes the defect call. The analysis' own
defect map (thermal.defects, against the sound area of each image) is mapped beside it as
``face_defect_map``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage
from scipy.special import erfcinv

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.provenance import PoseUncertaintyModel
from planning.mapping import FaceMappingUncertainty, mapping_uncertainty, pose_uncertainty
from planning.parts import Part
from service.virtual.twin.camera import DigitalTwin, TwinCapture
from service.virtual.twin.delamination import view_delaminations
from service.virtual.twin.evaluate import DefectScore, Table2Row, score_defect, table2_rows
from service.virtual.verdict import InspectionMap, inspection_map
from thermal.analysis import analyse
from thermal.mapping import CameraView, MeshMap, map_to_mesh, pixel_faces
from thermal.thermogram import Thermogram
from thermal.thickness import UNRESOLVED

__all__ = [
    "DEFECT_WALL_FRACTION",
    "MAX_NOISE_CALLS_PER_FRAME",
    "MIN_CALL_EMISSIVITY",
    "MIN_CALL_PIXELS",
    "VirtualInspection",
    "inspect_virtually",
    "max_call_sigma",
    "noise_calls_per_frame",
    "noise_false_call_rate",
    "too_noisy",
    "wall_calls",
]

Progress = Callable[[str, float, str], None]

# A wall below 75 % of the CAD's nominal is a defect. The rule: noise alone must make fewer
# than MAX_NOISE_CALLS_PER_FRAME calls (groups of MIN_CALL_PIXELS pixels below the fraction,
# noise_calls_per_frame) in a full 160 x 128 twin frame on the noisiest Table 2 wall. Measured
# (tests/service/test_twin_inspect.py) with the twin's noise per binned pixel (NETD 50 mK / 4)
# on a 5 s + 8 s record at 10 Hz, 400 W/m^2 apparent, through the design's analysis: one
# pixel's wall scatters 5.2 % on the 4.05 mm head tube, so 0.75 is 4.8 sigma below it, a
# single-pixel rate of ~8e-7 and ~5e-8 two-pixel calls per frame. A delamination at half the
# wall or shallower reads as a wall of its depth, far below the fraction.
DEFECT_WALL_FRACTION = 0.75
# poses a delamination's 3-D patch is solved for (its best by emissivity)
DEFECT_PATCH_VIEWS = 3
MAX_NOISE_CALLS_PER_FRAME = 0.01
# Below this emissivity the view sees the face at more than ~60 deg: the tube's rim, where
# lateral flow around the curvature makes the 1-D wall read thin. On the quick demo these
# views made 62 of the 63 cm^2 of false calls (the defect itself is seen at 0.55-0.69).
MIN_CALL_EMISSIVITY = 0.5
# A call needs a neighbour. Not for the noise (at the rate above a single pixel would do):
# the fit's model-form errors (lateral flow at the rims, a pixel straddling two faces) come
# as single pixels; a 12 mm delamination covers ~50 binned pixels.
MIN_CALL_PIXELS = 2


def noise_false_call_rate(relative_sigma: float, fraction: float = DEFECT_WALL_FRACTION) -> float:
    """Probability that a sound pixel whose wall reading scatters ``relative_sigma`` (1 sigma,
    relative to the wall, Gaussian) reads below ``fraction`` of it: the noise-only call rate."""
    if not relative_sigma > 0:
        return 0.0
    return 0.5 * math.erfc((1.0 - fraction) / (relative_sigma * math.sqrt(2.0)))


def noise_calls_per_frame(
    relative_sigma: float,
    n_pixels: int,
    fraction: float = DEFECT_WALL_FRACTION,
    group: int = MIN_CALL_PIXELS,
) -> float:
    """Expected noise-only calls in a frame of ``n_pixels`` independent pixels: groups of
    ``group`` 8-connected pixels all below ``fraction``, counted as chains (each pixel starts
    ``4^(group-1)`` of them: 4 new neighbours per step), ``n p (4 p)^(group - 1)``."""
    p = noise_false_call_rate(relative_sigma, fraction)
    return float(n_pixels * p * (4.0 * p) ** (group - 1))


def max_call_sigma(
    n_pixels: int, fraction: float = DEFECT_WALL_FRACTION, group: int = MIN_CALL_PIXELS
) -> float:
    """The largest relative 1-sigma of a pixel's wall at which noise alone keeps a frame of
    ``n_pixels`` such pixels under ``MAX_NOISE_CALLS_PER_FRAME`` calls (the inverse of
    ``noise_calls_per_frame``: ``n p (4 p)^(group - 1)`` at the budget gives p, the Gaussian
    tail gives the sigma at which ``fraction`` is that far below the wall)."""
    p = (MAX_NOISE_CALLS_PER_FRAME / (n_pixels * 4.0 ** (group - 1))) ** (1.0 / group)
    return float((1.0 - fraction) / (math.sqrt(2.0) * erfcinv(2.0 * p)))


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class VirtualInspection:
    """What the virtual inspection measured and how it compares with the truth.

    face_thickness_m (F,) mapped wall (NaN unmeasured or unresolved); face_defect (F,) bool
    called defects (module docstring); face_defect_map (F,) bool the analysis' defect map on
    the mesh; mesh_map the merge details (chosen view, its emissivity, overlaps); table2 the
    five locations; defect the score against the true defect (None without one);
    mapping_uncertainty per face how far its value may come from and the thickness spread
    that causes (``planning.mapping``); face_defect is face_delamination (F,) bool, the
    delamination map (``service.virtual.twin.delamination``), whose depth per face is
    face_defect_depth_m (F,) m (NaN elsewhere; the resolved wall where the wall rule calls
    the face too); face_wall_call (F,) bool the wall rule's
    calls, kept beside it (it calls sound walls on the quick demo's frame: module docstring).
    """

    mesh_map: MeshMap
    face_thickness_m: np.ndarray
    face_defect: np.ndarray
    face_defect_map: np.ndarray
    table2: tuple[Table2Row, ...]
    defect: DefectScore | None
    captures: int
    wall_time_s: dict[str, float]
    mapping_uncertainty: FaceMappingUncertainty
    face_wall_call: np.ndarray | None = None
    face_delamination: np.ndarray | None = None
    face_defect_depth_m: np.ndarray | None = None

    def inspection_map(self, part: Part) -> InspectionMap:
        """What the verdict judges (``service.virtual.verdict``): the mapped wall, the faces
        seen, the defect calls and their depth on ``part``'s mesh."""
        return inspection_map(
            part,
            self.face_thickness_m,
            self.mesh_map.face_view,
            self.face_defect,
            self.face_defect_depth_m,
        )


@dataclass(frozen=True, eq=False)
class _View:
    """One analysed pose: its wall (h, w) m (NaN unresolved), wall call, the analysis' defect
    map, and the delamination map: 1 found, 0 judged sound, NaN not judged (h, w), and the
    depth of each found pixel's region (h, w) m (NaN elsewhere or unresolved)."""

    capture: TwinCapture
    wall_m: np.ndarray
    call: np.ndarray
    defects: np.ndarray
    delamination: np.ndarray
    delamination_depth_m: np.ndarray

    def camera_view(self, values: np.ndarray) -> CameraView:
        cap = self.capture
        # the rays the twin cast (through its lens), so the mapping finds the same faces
        return CameraView(
            cap.intrinsics, cap.world_from_camera, values, cap.emissivity, cap.pixel_rays
        )


def _analysed(
    thermogram: Thermogram, options: AnalysisOptionsModel
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The analysis' resolved wall (h, w) m (NaN where unresolved), its 1-sigma (h, w) m (NaN
    where the method states none) and defect map (h, w) bool; the one call into the
    processing. A pixel the analysis flags defect keeps its number: there it is the depth of
    the defect layer, which the wall rule calls."""
    result = analyse(thermogram, options)
    tm = result.thickness
    resolved = tm.flags != UNRESOLVED
    wall = np.where(resolved, np.asarray(tm.thickness_m, dtype=np.float64), np.nan)
    std = np.full(wall.shape, np.nan) if tm.std_m is None else np.asarray(tm.std_m, dtype=float)
    return wall, std, np.asarray(result.defects.defects, dtype=bool)


def too_noisy(std_m: np.ndarray, nominal_m: np.ndarray) -> np.ndarray:
    """(h, w) bool: pixels whose wall 1-sigma ``std_m`` (h, w) m, relative to the CAD's wall
    ``nominal_m`` (h, w) m, exceeds ``max_call_sigma`` of the frame (NaN: not known, kept)."""
    with np.errstate(invalid="ignore"):
        return np.asarray(std_m / nominal_m > max_call_sigma(std_m.size))


def wall_calls(wall_m: np.ndarray, nominal_m: np.ndarray, emissivity: np.ndarray) -> np.ndarray:
    """Per-pixel defect calls (h, w) bool of one view by the rule of the module docstring.

    ``wall_m`` (h, w) m is the resolved wall (NaN elsewhere), ``nominal_m`` (h, w) m the CAD's
    wall of the face under each pixel (NaN off the part), ``emissivity`` (h, w) the view's.
    """
    seen = np.isfinite(wall_m) & np.isfinite(nominal_m) & (emissivity >= MIN_CALL_EMISSIVITY)
    thin = seen & (wall_m < DEFECT_WALL_FRACTION * np.where(seen, nominal_m, 0.0))
    labels, n = ndimage.label(thin, structure=np.ones((3, 3)))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    sizes[0] = 0
    return np.asarray(sizes[labels] >= MIN_CALL_PIXELS)


def _patch_poses(twin: DigitalTwin, poses: Sequence[np.ndarray]) -> list[set[int]]:
    """Per 3-D patch, the poses it is solved for: the one of highest emissivity (the mapping
    keeps its record); for a delamination's patch the ``DEFECT_PATCH_VIEWS`` best that see it
    (the mapping picks per face, so an edge face may come from another view than the best)."""
    if not poses:
        return []
    score = np.array([twin.patch_emissivity(p) for p in poses])  # (poses, patches)
    keep = [DEFECT_PATCH_VIEWS if j in twin.defect_patches else 1 for j in range(score.shape[1])]
    order = np.argsort(-score, axis=0, kind="stable")
    return [{int(i) for i in order[: keep[j], j] if score[i, j] > 0} for j in range(score.shape[1])]


def _record(
    part: Part,
    twin: DigitalTwin,
    poses: Sequence[np.ndarray],
    options: AnalysisOptionsModel,
    report: Progress,
    wall_time_s: dict[str, float],
) -> list[_View]:
    """Capture and analyse every pose; the wall calls in each image."""
    # each 3-D patch is solved for the pose whose record of it the mapping will keep (highest
    # emissivity); the other poses record it with the 1-D model (they only verify there). A
    # delamination's patch is solved for its best few poses; the others leave its faces
    # unresolved (a 1-D record of a delamination would be the inverse crime), and each 3-D
    # solve costs a minute at full fidelity, so not for every pose that glimpses it.
    solved = _patch_poses(twin, poses)
    hidden = [j for j in twin.defect_patches if j < len(solved)]
    nominal = np.asarray(part.face_thickness_m, dtype=np.float64)
    mesh: trimesh.Trimesh = twin.mesh
    views = []
    for k, pose in enumerate(poses):
        report("inspect", k / max(1, len(poses)), f"pose {k + 1} of {len(poses)}")
        t = time.perf_counter()
        cap = twin.capture(pose, k, patches=[j for j, ks in enumerate(solved) if k in ks])
        wall_time_s["capture"] += time.perf_counter() - t
        t = time.perf_counter()
        wall, std, defects = _analysed(cap.thermogram, options)
        wall_time_s["analysis"] += time.perf_counter() - t
        # the CAD's face under each pixel by ray casting, as the mapping finds it
        view = CameraView(cap.intrinsics, cap.world_from_camera, wall, None, cap.pixel_rays)
        faces = pixel_faces(mesh, view)
        nominal_px = np.where(faces >= 0, nominal[np.maximum(faces, 0)], np.nan)
        wall = np.where(too_noisy(std, nominal_px), np.nan, wall)
        recorded_1d = np.zeros(faces.shape, dtype=bool)
        for j in hidden:
            if k not in solved[j]:
                recorded_1d |= np.isin(faces, twin.patch_faces(j))
        wall = np.where(recorded_1d, np.nan, wall)
        call = wall_calls(wall, nominal_px, np.asarray(cap.emissivity, dtype=np.float64))
        t = time.perf_counter()
        found = view_delaminations(cap.thermogram, nominal_px, options, exclude=recorded_1d)
        wall_time_s["delamination"] = wall_time_s.get("delamination", 0.0) + (
            time.perf_counter() - t
        )
        depth_px = np.full(faces.shape, np.nan)
        for i, region in enumerate(found.regions):
            if region.depth_m is not None:
                depth_px[found.labels == i + 1] = region.depth_m
        delam = np.where(found.judged, found.defects.astype(float), np.nan)
        views.append(_View(cap, wall, call, defects, delam, depth_px))
    return views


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
    wall_time_s = {"capture": 0.0, "analysis": 0.0}
    views = _record(part, twin, poses, options, report, wall_time_s)
    t = time.perf_counter()
    mapped = map_to_mesh(twin.mesh, [v.camera_view(v.wall_m) for v in views])
    calls = _mapped_calls(twin.mesh, views)
    wall_time_s["mapping"] = time.perf_counter() - t
    report("inspect", 1.0, f"{int((mapped.face_view >= 0).sum())} faces measured")
    thickness = mapped.face_values
    called = calls["delamination"]
    # where the 1-D model describes the defect (its wall resolved and called below the
    # fraction: a gap that stops the heat, a wall of its depth) that wall is the depth; where
    # it refuses it (a partly transparent gap, lateral flow round its rim), the map's fit
    depth = np.where(called & calls["wall"], thickness, calls["depth_m"])
    depth = np.where(called, depth, np.nan)
    score = None
    if truth is not None:
        score = score_defect(
            part,
            np.asarray(truth, dtype=bool),
            called,
            depth_true_m or 0.0,
            thickness,
            face_depth_m=depth,
        )
    return VirtualInspection(
        mesh_map=mapped,
        face_thickness_m=thickness,
        face_defect=called,
        face_defect_map=calls["analysis"],
        table2=table2_rows(part, thickness),
        defect=score,
        captures=len(views),
        wall_time_s=wall_time_s,
        mapping_uncertainty=mapping_uncertainty(
            twin.mesh,
            np.asarray(poses),
            mapped.face_view,
            thickness,
            pose_sigma or pose_uncertainty(None),
        ),
        face_wall_call=calls["wall"],
        face_delamination=calls["delamination"],
        face_defect_depth_m=depth,
    )


def _mapped_calls(mesh: trimesh.Trimesh, views: Sequence[_View]) -> dict[str, np.ndarray]:
    """Per face (F,), each from the view the face is taken from (highest emissivity among the
    views that judged it): "wall" the wall calls (where the wall was resolved: NaN pixels do
    not vote), "delamination" the delamination map's regions (where it judged the pixel),
    "analysis" the analysis' own defect map, "depth_m" the depth of the delamination region
    (NaN elsewhere)."""

    def mapped(values: list[np.ndarray]) -> np.ndarray:
        merged = map_to_mesh(mesh, [v.camera_view(x) for v, x in zip(views, values, strict=True)])
        return np.asarray(merged.face_values)

    wall = [np.where(np.isfinite(v.wall_m), v.call.astype(float), np.nan) for v in views]
    return {
        "wall": np.nan_to_num(mapped(wall)) > 0.5,
        "delamination": np.nan_to_num(mapped([v.delamination for v in views])) > 0.5,
        "analysis": np.nan_to_num(mapped([v.defects.astype(float) for v in views])) > 0.5,
        "depth_m": mapped([v.delamination_depth_m for v in views]),
    }
