"""View-planning (coverage) models: the options of ``plan_coverage`` and its result."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.camera import CameraModel
from api_schemas.common import Frozen, Pose
from api_schemas.provenance import ProvenanceModel
from api_schemas.robot import CellSpecModel
from api_schemas.rules import all_of

__all__ = [
    "CandidateOptionsModel",
    "CoverageOptionsModel",
    "CoverageResultModel",
    "CoverageStatsModel",
    "EmissivityModelSpec",
    "PartSourceModel",
    "PlacementOptionsModel",
    "SetupModel",
    "ViewpointModel",
    "VisibilityOptionsModel",
]


# kind 'table' takes non-empty angles_rad and values (the validator's rule, for the schema).
_TABLE_NEEDS_DATA = {
    "if": {"required": ["kind"], "properties": {"kind": {"const": "table"}}},
    "then": {
        "required": ["angles_rad", "values"],
        "properties": {
            "angles_rad": {"type": "array", "minItems": 1},
            "values": {"type": "array", "minItems": 1},
        },
    },
}
# A tilt away from the normal: [0, pi/2) rad.
Tilt = Annotated[float, Field(ge=0.0, lt=math.pi / 2)]


class EmissivityModelSpec(Frozen):
    """Directional emissivity: the paper's cosine fit, a Fresnel dielectric, or a table."""

    model_config = ConfigDict(json_schema_extra=all_of(_TABLE_NEEDS_DATA))

    kind: Literal["cosine_fit", "fresnel", "table"] = Field(
        default="cosine_fit",
        description="'cosine_fit': normal*max(cos(pi*theta^p1/p2),0); 'fresnel': smooth "
        "dielectric of refractive_index; 'table': linear interpolation of angles_rad/values.",
    )
    normal: float = Field(default=0.85, gt=0, le=1, description="Normal emissivity (cosine_fit).")
    p1: float = Field(default=1.6, gt=0, description="Exponent of the cosine fit.")
    p2: float = Field(default=3.5028758, gt=0, description="Scale of the cosine fit (1.115*pi).")
    refractive_index: float = Field(default=2.264, gt=1, description="Refractive index (fresnel).")
    angles_rad: list[float] | None = Field(
        default=None, description="Table incidence angles, rad, from 0, increasing (table)."
    )
    values: list[float] | None = Field(default=None, description="Table emissivities in [0, 1].")

    @model_validator(mode="after")
    def _table_needs_data(self) -> EmissivityModelSpec:
        if self.kind == "table" and (not self.angles_rad or not self.values):
            raise ValueError("kind 'table' needs both angles_rad and values")
        return self


class CandidateOptionsModel(Frozen):
    """How many candidate views to generate and which variants (``generate_candidates``)."""

    # 400 surface samples put one sample per ~8 cm^2 of the 0.32 m^2 demo frame, well below
    # the ~0.15 m^2 a single view covers, so the useful views are well represented.
    n_samples: int = Field(
        default=400, ge=1, le=20000, description="Surface samples the candidates aim at."
    )
    # Head-on, 20 and 40 deg: for seeing round tubes and into corners, and for reaching views
    # the head-on pose cannot (on the demo frame the mean-emissivity ceiling rises 0.817 -> 0.821).
    tilts_rad: tuple[Tilt, ...] = Field(
        default=(0.0, math.radians(20.0), math.radians(40.0)),
        min_length=1,
        description="Tilts of the view axis away from the surface normal, rad, each in [0, pi/2).",
    )
    # The quadrants of the tangent plane.
    n_tilt_azimuths: int = Field(default=4, ge=1, description="Azimuths per non-zero tilt.")
    # The image footprint is not square and the wrist reaches some rolls only; 0 and 90 deg
    # cover both frustum orientations.
    rolls_rad: tuple[float, ...] = Field(
        default=(0.0, math.pi / 2), min_length=1, description="Rolls about the view axis, rad."
    )
    standoff_scale: float = Field(
        default=1.0, gt=0, description="Candidate standoff as a fraction of the ideal standoff."
    )
    # The second round ("refill"): candidates aimed only at the faces that no reachable
    # first-round candidate sees (hidden behind other tubes at the ideal standoff, or reached by
    # no wrist pose there); from nearer or farther (still inside the camera's 0.30-0.80 m depth
    # band) and at steeper tilts, a view often fits between the tubes or suits the arm better.
    # 400 (as many as the first round) raise the demo frame's reachable ceiling 91.6 -> 94.7 %
    # for ~3 s of reachability and visibility (36 k poses, mostly dropped without IK).
    refill_samples: int = Field(
        default=400,
        ge=0,
        le=20000,
        description="Surface samples of the second round, on faces the first round leaves "
        "unseen (0: no second round).",
    )
    # 0.31-0.65 m at the 0.5 m ideal standoff: inside the 0.30-0.80 m depth band; the near ones
    # bring the far end of the part into the arm's reach, the far ones see past other tubes.
    refill_standoff_scales: tuple[Annotated[float, Field(gt=0.0)], ...] = Field(
        default=(0.62, 0.8, 1.0, 1.3),
        min_length=1,
        description="Standoffs of the second round as fractions of the ideal standoff, each > 0.",
    )
    # up to 45 deg: steeper than the first round (faces turned away from the robot are seen
    # obliquely) yet inside the 50 deg incidence limit of the visibility test.
    refill_tilts_rad: tuple[Tilt, ...] = Field(
        default=(0.0, math.radians(25.0), math.radians(45.0)),
        min_length=1,
        description="Tilts of the second round, rad, each in [0, pi/2) (its azimuths: "
        "n_tilt_azimuths; its rolls: rolls_rad).",
    )


class VisibilityOptionsModel(Frozen):
    """Tolerances and limits of the visibility test (``compute_visibility``)."""

    # Beyond 50 deg the paper's fit is below 0.64 (25 % under the normal value) and the pixel
    # footprint is stretched > 1.55x, so a defect's phase contrast is unreliable. On the demo
    # frame this limit also makes the paper's pair of targets (85 % seen, mean 0.82) attainable:
    # faces seen only at grazing angles no longer count (at 75 deg the mean tops out at 0.813).
    max_incidence_rad: float = Field(
        default=math.radians(50.0),
        gt=0,
        le=math.pi / 2,
        description="Largest incidence angle counted as seen, rad.",
    )
    min_relative_irradiance: float = Field(
        default=0.0,
        ge=0,
        description="Lamp irradiance a seen point needs relative to the spot centre "
        "(0 = no lamp test; e.g. 0.3 keeps the lamp's useful footprint).",
    )
    # The occlusion segment stops this far before the point, so the target triangle itself
    # (and float32 rounding at ~1e-7 of the scene size) never counts as an occluder.
    occlusion_rel_tol: float = Field(
        default=1e-4, ge=0, description="Occlusion segment shortening, relative."
    )
    occlusion_abs_tol_m: float = Field(
        default=2e-4, ge=0, description="Occlusion segment shortening, m."
    )
    # Large batches amortise the Python call; memory stays < ~100 MB.
    chunk_size: int = Field(
        default=64, ge=1, description="Poses per embree call on the NumPy reference path."
    )
    keep_rays: bool = Field(
        default=False,
        description="Keep the cast rays on the result (benchmarks replay them; ~60 B per ray).",
    )
    use_compiled: bool = Field(
        default=True,
        description="Fused numba kernel for the per-point tests (the NumPy path is the reference).",
    )
    # Measured on the demo frame (4.1 M rays), raw embree time / in-pipeline ray time: 0.97 at
    # 32 k rays per call, 0.98 at 128 k, 1.00 at 512 k and 2 M; 512 k costs ~23 MB of buffers.
    ray_buffer: int = Field(
        default=1 << 19, ge=1, description="Rays per embree call on the compiled path."
    )


class CoverageOptionsModel(Frozen):
    """Everything ``plan_coverage`` can be told; each default with its reason."""

    # null, not a default camera: a request stored and re-read must still tell "not set" (use
    # the cell's camera) from "set to the paper's camera".
    camera: CameraModel | None = Field(
        default=None,
        description="The thermal camera (a calibration job's `result.camera` for a calibrated "
        "lens); null = the stored cell's `camera`, else the paper's 640x512 px, 12 mm pinhole.",
    )
    # The paper's fit of the paint (see planning.emissivity.cosine for the reading).
    emissivity: EmissivityModelSpec = Field(
        default_factory=EmissivityModelSpec, description="Directional emissivity model."
    )
    candidates: CandidateOptionsModel = Field(
        default_factory=CandidateOptionsModel, description="Candidate poses."
    )
    visibility: VisibilityOptionsModel = Field(
        default_factory=VisibilityOptionsModel, description="Visibility test."
    )
    # Issue 15's target (the paper saw 85 %); with the refill round the demo frame's reachable
    # candidates reach 94.7 %, so 92 % at mean emissivity 0.82 is attainable.
    target_coverage: float = Field(
        default=0.92, gt=0, le=1, description="Area fraction to cover (paper: 0.85)."
    )
    target_mean_emissivity: float = Field(
        default=0.82,
        ge=0,
        le=1,
        description="Area-weighted mean emissivity to reach (paper: 0.82).",
    )
    # A view adding < 0.03 % of the area-weighted emission is not worth a stop; on the demo
    # frame (75 deg incidence limit) this lifted the greedy mean emissivity from 0.805 to 0.812.
    min_gain_fraction: float = Field(
        default=3e-4,
        ge=0,
        description="Greedy stops when a view adds less than this fraction of the area-weighted emission.",
    )
    # Paper scale: with a 0.44 x 0.36 m field of view the frame needs a few dozen views.
    max_viewpoints: int = Field(default=80, ge=1, description="Greedy stops at this many views.")
    improve: bool = Field(
        default=True, description="Run the thresholded set-cover improvement after the greedy."
    )
    # A view covers a face when it reaches 95 % of the best emissivity any candidate gives it.
    quality_rel: float = Field(
        default=0.95,
        gt=0,
        le=1,
        description="A view covers a face if it reaches this fraction of the face's best emissivity (capped by the quality level).",
    )
    # Patches of ~3 cm (and one normal bin) make the cover LP small enough for HiGHS to bound
    # in about a second; a patch counts as covered when half of its area is.
    patch_size_m: float = Field(
        default=0.03, gt=0, description="Face-patch size of the set-cover proxy, m."
    )
    patch_min_fraction: float = Field(
        default=0.5, gt=0, le=1, description="Covered area fraction that covers a patch."
    )
    # The merged cover problems of the demo frame have ~2-4 k columns; HiGHS solves or bounds
    # them within the time limit. Larger ones go to greedy + local search.
    exact_max_sets: int = Field(
        default=6000, ge=1, description="Largest merged problem solved exactly (columns)."
    )
    exact_max_nnz: int = Field(
        default=4_000_000, ge=1, description="Largest merged problem solved exactly (non-zeros)."
    )
    # Two views replaced by one candidate while both targets hold: on the demo frame the
    # first ~500 pairs (least contribution first) took the selection from 36 to 34 views
    # (each view is a whole thermography dwell); ~50 ms a pair on 2 shared cores.
    swap_max_pairs: int = Field(
        default=800,
        ge=0,
        description="Pairs of selected views tried for a two-for-one swap (0: no swaps).",
    )
    # Per MILP; keeps the whole stage under a minute.
    time_limit_s: float = Field(
        default=15.0, gt=0, description="Time limit of the MILP / local search, s."
    )
    # The fixture post hides the bottom-bracket faces it touches.
    cell_occluders: bool = Field(
        default=True, description="The cell's table, fixture and keep-outs block lines of sight."
    )
    seed: int = Field(default=0, description="Seed of every random choice.")


class ViewpointModel(Frozen):
    """One selected camera pose."""

    pose: Pose = Field(description="world_from_camera (optical frame: z forward, x right, y down).")
    q: list[float] = Field(description="Chosen joint configuration (rad), 6 values.")
    q_branches: list[list[float]] = Field(description="All valid IK branches (rad).")
    target_point: tuple[float, float, float] = Field(description="Aimed surface point (m, world).")
    seen_face_count: int = Field(ge=0, description="Number of faces this view sees.")
    mean_emissivity: float = Field(
        description="Area-weighted mean emissivity of the faces it sees."
    )
    seen_faces: list[int] | None = Field(
        default=None, description="Indices of the faces it sees; omitted when large."
    )
    face_emissivity: list[float] | None = Field(
        default=None, description="Emissivity of each seen face from this pose; with seen_faces."
    )


class CoverageStatsModel(Frozen):
    """Counters and timings of the stage."""

    n_faces: int = Field(description="Faces of the part (visibility points).")
    n_candidates_generated: int = Field(description="Candidate poses generated.")
    n_candidates_reachable: int = Field(
        description="Candidates kept after line of sight, IK and collision."
    )
    dropped: dict[str, int] = Field(description="Dropped candidates per reason.")
    n_rays: int = Field(description="Occlusion rays cast.")
    achievable_coverage: float = Field(
        description="Area fraction seen by all reachable candidates together."
    )
    greedy_viewpoints: int = Field(
        description="Views of the paper's emission-map greedy at the same targets."
    )
    greedy_stop_reason: str = Field(description="Why the greedy stopped.")
    greedy_area_coverage: float = Field(description="Area coverage of the greedy selection.")
    greedy_mean_emissivity: float = Field(description="Mean emissivity of the greedy selection.")
    setcover_greedy_viewpoints: int = Field(
        description="Plain greedy set cover on the thresholded matrix."
    )
    solver: str = Field(description="Solver of the final selection.")
    solver_status: str = Field(description="Status reported by the solver.")
    target_coverage_effective: float = Field(
        description="Coverage both selections were held to (the target, or what the greedy reached)."
    )
    target_mean_emissivity_effective: float = Field(
        description="Mean emissivity both selections were held to."
    )
    greedy_full_viewpoints: int = Field(
        description="Views of the greedy run to its stopping criterion."
    )
    proxy_lower_bound: float = Field(
        description="LP bound of the thresholded set cover (the proxy problem HiGHS solves)."
    )
    ceiling_mean_emissivity: float = Field(
        description="Mean emissivity if every reachable candidate were used (upper bound)."
    )
    wall_time_s: dict[str, float] = Field(description="Wall time per stage (s).")


class SetupModel(Frozen):
    """One clamping of the part: where it sits and which views are taken in it."""

    part_pose: Pose = Field(description="world_from_part of this setup (m).")
    viewpoint_indices: list[int] = Field(
        description="Indices into the result's viewpoints taken in this setup, in order."
    )
    area_coverage: float = Field(
        description="Fraction of the whole part's area these views see alone."
    )
    added_coverage: float = Field(
        description="Fraction of the part's area these views add to the earlier setups'."
    )
    lower_bound: float = Field(
        description="Valid lower bound on this setup's view count for what it was asked to "
        "cover (LP; 0 when not computed)."
    )
    instruction: str = Field(description="What the operator does before this setup's views.")


class PartSourceModel(Frozen):
    """How the part of a coverage result was loaded, so that later stages load the same."""

    path: str = Field(description="The part file as given, or 'demo:NAME'.")
    units: Literal["m", "cm", "mm", "in"] = Field(description="Declared units of a mesh file.")
    shell_thickness_m: float | None = Field(
        default=None, description="Stated wall of every face, m (open panels and skins)."
    )
    max_edge_m: float | None = Field(
        default=None, description="Triangles were split to this longest edge, m."
    )
    chordal_tolerance_m: float | None = Field(
        default=None, description="Chordal tolerance of a STEP/IGES meshing, m."
    )
    sha256: str | None = Field(default=None, description="SHA-256 of the file bytes.")


class CoverageResultModel(Frozen):
    """The selected views and the emission map they give."""

    kind: Literal["coverage"] = "coverage"

    area_coverage: float = Field(description="Seen area / total area (fraction).")
    mean_emissivity: float = Field(
        description="Area-weighted mean best emissivity over seen faces."
    )
    viewpoints: list[ViewpointModel] = Field(description="Selected views, in selection order.")
    lower_bound: float = Field(
        description="Valid lower bound on the number of views meeting the effective targets (LP)."
    )
    gap: float = Field(description="(views - lower_bound) / lower_bound.")
    face_best_emissivity: list[float] | None = Field(
        default=None, description="Per face, best emissivity (0 unseen); omitted when large."
    )
    face_best_viewpoint: list[int] | None = Field(
        default=None, description="Per face, index of the view giving it (-1 unseen)."
    )
    stats: CoverageStatsModel = Field(description="Counters and timings.")
    setups: list[SetupModel] = Field(
        default_factory=list,
        description="The clampings of the part, in order (empty: one setup at the cell's "
        "part pose). area_coverage and mean_emissivity above are of their union.",
    )
    part_source: PartSourceModel | None = Field(
        default=None, description="How the part was loaded (null: not recorded)."
    )
    cell: CellSpecModel | None = Field(
        default=None, description="The cell layout the views were planned in (null: default)."
    )
    provenance: ProvenanceModel | None = Field(
        default=None,
        description="The calibration and registration of the job's cell, with their residuals "
        "(null: the default cell, nothing calibrated).",
    )


def _cheap_coverage() -> CoverageOptionsModel:
    # A fifth of the candidates (both rounds), no set-cover improvement: placements are compared with the
    # greedy only, the chosen one is planned in full afterwards.
    return CoverageOptionsModel(
        candidates=CandidateOptionsModel(n_samples=80, refill_samples=80), improve=False
    )


class PlacementOptionsModel(Frozen):
    """Which part placements the placement search tries and how cheaply it plans each."""

    offsets_m: tuple[float, ...] = Field(
        default=(-0.15, 0.0, 0.15),
        min_length=1,
        description="Offsets of the part along world x (towards/away from A1), m.",
    )
    yaws_rad: tuple[float, ...] = Field(
        default=(0.0, math.pi / 2, math.pi, 3 * math.pi / 2),
        min_length=1,
        description="Yaws about world z tried, rad.",
    )
    flips: bool = Field(
        default=True, description="Also try the part upside down (180 deg about its x axis)."
    )
    coverage: CoverageOptionsModel = Field(
        default_factory=_cheap_coverage, description="The cheap coverage plan of each placement."
    )
    # One view costs as much as 0.4 % coverage (a view is a full thermography cycle of ~30 s).
    view_cost: float = Field(default=0.004, ge=0, description="Score lost per view.")
    # One second of estimated joint travel costs 0.2 % coverage.
    travel_cost_per_s: float = Field(
        default=0.002, ge=0, description="Score lost per second of estimated travel."
    )
