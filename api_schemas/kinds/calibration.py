"""``calibration`` job: camera intrinsics from a planar target, hand-eye from pose pairs.

File formats of the CLI (``thermoplan calibrate ...``) are these models as JSON:
``PAIRS.json`` is :class:`HandEyePairsModel` (4 x 4 nested lists, metres), ``X.json`` is
:class:`HandEyeResultModel`, the camera calibration prints :class:`CameraIntrinsicsModel`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from api_schemas.camera import CameraModel
from api_schemas.common import Frozen
from api_schemas.kinds._base import JobRequestBase
from api_schemas.robot import ToolConfigModel
from api_schemas.rules import all_of, at_least_one_of, relation_error

__all__ = [
    "HAND_EYE_FRAMES",
    "HAND_EYE_METHODS",
    "REQUEST",
    "RESULT",
    "CalibrationJobRequest",
    "CalibrationPatternModel",
    "CalibrationResultModel",
    "CameraCalibrationOptionsModel",
    "CameraIntrinsicsModel",
    "HandEyeMethod",
    "HandEyeOptionsModel",
    "HandEyePairsModel",
    "HandEyeResultModel",
    "HandEyeSolverModel",
    "KukaFrameModel",
    "Matrix4",
    "PoseFrame",
    "TargetObservationsModel",
]

Row4 = Annotated[list[float], Field(min_length=4, max_length=4)]
Matrix4 = Annotated[
    list[Row4],
    Field(min_length=4, max_length=4, description="4 x 4 homogeneous transform, metres."),
]
HandEyeMethod = Literal["tsai", "park", "horaud", "andreff", "daniilidis"]
HAND_EYE_METHODS: tuple[HandEyeMethod, ...] = ("tsai", "park", "horaud", "andreff", "daniilidis")


class CalibrationPatternModel(Frozen):
    """A planar calibration target (heated/emissive for the IR camera)."""

    kind: Literal["checkerboard", "circles", "asymmetric_circles"] = Field(
        default="checkerboard",
        description="checkerboard: inner corners are the points; circles: a symmetric grid of "
        "circle centres; asymmetric_circles: OpenCV's asymmetric grid (rows offset by half).",
    )
    columns: int = Field(
        default=9, ge=3, le=50, description="Points per row (inner corners or circles)."
    )
    rows: int = Field(default=6, ge=3, le=50, description="Points per column.")
    spacing_m: float = Field(
        default=0.025,
        gt=0,
        le=1.0,
        description="Square size (checkerboard) or centre spacing (circles), m.",
    )


class CameraCalibrationOptionsModel(Frozen):
    """Options of the intrinsic calibration (OpenCV ``calibrateCamera``)."""

    pattern: CalibrationPatternModel = Field(default_factory=CalibrationPatternModel)
    pixel_pitch_m: float = Field(
        default=17e-6, gt=0, description="Sensor pixel pitch, m (converts focal px to m)."
    )
    fix_k3: bool = Field(
        default=True,
        description="Hold k3 at 0: with the ~30 deg field of a 12 mm lens on a 640 px sensor "
        "k3 is not observable and only trades off against k1/k2.",
    )
    min_views: int = Field(
        default=5, ge=3, le=500, description="Fewest views with a detected target to accept."
    )


class TargetObservationsModel(Frozen):
    """Detected target points per view (the job's input when images are detected elsewhere)."""

    width_px: int = Field(ge=1, description="Image width, px.")
    height_px: int = Field(ge=1, description="Image height, px.")
    image_points_px: list[list[tuple[float, float]]] = Field(
        min_length=1,
        max_length=500,
        description="Per view, the pattern's points (u, v) in px in OpenCV's detection order.",
    )


class CameraIntrinsicsModel(Frozen):
    """Calibrated intrinsics: pinhole matrix, OpenCV distortion, reprojection error."""

    width_px: int
    height_px: int
    fx_px: float = Field(description="Focal length along u, px.")
    fy_px: float = Field(description="Focal length along v, px.")
    cx_px: float = Field(description="Principal point u, px (OpenCV: pixel centres at integers).")
    cy_px: float = Field(description="Principal point v, px.")
    focal_length_m: float = Field(description="fx_px x pixel pitch, m.")
    distortion: tuple[float, float, float, float, float] = Field(
        description="OpenCV (k1, k2, p1, p2, k3)."
    )
    rms_px: float = Field(description="RMS reprojection error over all points, px.")
    per_view_rms_px: list[float] = Field(description="RMS reprojection error per used view, px.")
    used_views: list[int] = Field(description="Indices of the inputs where the target was found.")
    camera_from_target: list[Matrix4] = Field(
        description="Target pose per used view (input to hand-eye), m."
    )


PoseFrame = Literal["kuka_flange", "link6"]


class HandEyePairsModel(Frozen):
    """``PAIRS.json``: robot flange poses and the target poses seen by the camera.

    The robot poses are those the controller reports: ``$FLANGE`` (= ROS-I ``tool0``, z out
    of the flange) in the robot's base frame, as 4 x 4 matrices in metres (``pose_frame =
    "kuka_flange"``, the default); ``"link6"`` takes them in the project's flange frame (URDF
    link 6, x out of the flange: ``planning.robot`` forward kinematics) instead.
    """

    world_from_flange: list[Matrix4] = Field(
        min_length=3, description="Flange poses, one per pair (as many as camera_from_target)."
    )
    camera_from_target: list[Matrix4] = Field(
        min_length=3, description="Target poses, one per pair (as many as world_from_flange)."
    )
    pose_frame: PoseFrame = Field(
        default="kuka_flange",
        description="Frame of the world_from_flange poses: 'kuka_flange' = KUKA $FLANGE / ROS-I "
        "tool0 (link 6 rotated +90 deg about y, z out of the flange), as the controller reports "
        "them; 'link6' = the project's flange frame (URDF link 6, x out of the flange).",
    )

    @model_validator(mode="after")
    def _same_length(self) -> HandEyePairsModel:
        if len(self.world_from_flange) != len(self.camera_from_target):
            raise relation_error(
                "length_mismatch",
                f"world_from_flange ({len(self.world_from_flange)}) and camera_from_target "
                f"({len(self.camera_from_target)}) must hold the same number of poses",
            )
        return self


class HandEyeOptionsModel(Frozen):
    """Options of the hand-eye calibration."""

    methods: list[HandEyeMethod] = Field(
        default_factory=lambda: list(HAND_EYE_METHODS),
        min_length=1,
        description="OpenCV solvers to run; the one with the smallest residual is kept.",
    )
    refine: bool = Field(
        default=True,
        description="Refine the best closed form by joint least squares over the mount and "
        "the target pose (all pairs' loop errors at once); kept only if it lowers the residual.",
    )
    length_scale_m: float = Field(
        default=0.5,
        gt=0,
        description="Converts rotation residual (rad) to metres in the score: the camera's "
        "standoff, where a rotation error of 1 rad moves the mapped point by this much.",
    )


class HandEyeSolverModel(Frozen):
    """Residuals of one solver: spread of the target poses the pairs imply."""

    method: str
    rotation_rms_rad: float
    translation_rms_m: float
    score_m: float = Field(description="translation_rms_m + length_scale_m * rotation_rms_rad.")


class KukaFrameModel(Frozen):
    """A pose as the KUKA controller takes it (a KRL FRAME): in ``$FLANGE`` (= ROS-I
    ``tool0``: the project's flange frame, link 6, rotated +90 deg about y, so z points out of
    the flange), X, Y, Z in mm, A, B, C in degrees with R = Rz(A) Ry(B) Rx(C)."""

    x_mm: float
    y_mm: float
    z_mm: float
    a_deg: float
    b_deg: float
    c_deg: float


HAND_EYE_FRAMES = (
    "kuka_flange_from_camera and kuka_tool: the camera in KUKA $FLANGE (= ROS-I tool0: link 6 "
    "rotated +90 deg about y, z out of the flange), the controller's convention; "
    "flange_from_camera: the same mount in the project's flange frame (URDF link 6, x out of "
    "the flange); world_from_target: in the frame the robot poses were given in (the robot "
    "base); matrices in metres"
)


class HandEyeResultModel(Frozen):
    """``X.json``: the camera mount, the target in the world, and the residuals.

    ``kuka_flange_from_camera`` / ``kuka_tool`` give the mount in the controller's convention
    (``$FLANGE``, ready for ``$TOOL``); ``flange_from_camera`` is the same mount in the
    project's flange frame (link 6: x out of the flange), as the tool model takes it.
    """

    frames: str = Field(default=HAND_EYE_FRAMES, description="The frames of the poses below.")
    kuka_flange_from_camera: Matrix4 | None = Field(
        default=None,
        description="The camera mount in KUKA $FLANGE (= ROS-I tool0), 4 x 4, metres.",
    )
    flange_from_camera: Matrix4
    kuka_tool: KukaFrameModel | None = Field(
        default=None,
        description="flange_from_camera as KUKA's $TOOL: in $FLANGE (= ROS-I tool0, link 6 "
        "rotated +90 deg about y), mm and deg (A, B, C = Rz Ry Rx).",
    )
    world_from_target: Matrix4
    method: str = Field(description="Chosen solver (``<method>+refined`` after refinement).")
    rotation_rms_rad: float = Field(description="RMS angle of the per-pair target poses, rad.")
    translation_rms_m: float = Field(description="RMS offset of the per-pair target poses, m.")
    n_pairs: int
    solvers: list[HandEyeSolverModel] = Field(description="Every solver's residuals.")


class CalibrationJobRequest(JobRequestBase):
    """`kind = calibration`: intrinsics from target observations and/or hand-eye from pairs.

    With ``cell_id`` the result carries the cell's tool with the calibrated camera mount.
    """

    model_config = ConfigDict(json_schema_extra=all_of(at_least_one_of("observations", "pairs")))

    kind: Literal["calibration"]
    observations: TargetObservationsModel | None = None
    camera_options: CameraCalibrationOptionsModel = Field(
        default_factory=CameraCalibrationOptionsModel
    )
    pairs: HandEyePairsModel | None = None
    hand_eye_options: HandEyeOptionsModel = Field(default_factory=HandEyeOptionsModel)

    @model_validator(mode="after")
    def _something_to_do(self) -> CalibrationJobRequest:
        if self.observations is None and self.pairs is None:
            raise ValueError("give observations (intrinsics), pairs (hand-eye) or both")
        return self


class CalibrationResultModel(Frozen):
    """What the calibration found."""

    kind: Literal["calibration"] = "calibration"
    intrinsics: CameraIntrinsicsModel | None = None
    hand_eye: HandEyeResultModel | None = None
    camera: CameraModel | None = Field(
        default=None,
        description="The calibrated camera (focal length, principal point, aspect, lens "
        "distortion), ready for a cell's `camera` or a request's `options.camera`.",
    )
    tool: ToolConfigModel | None = Field(
        default=None,
        description="The tool with the calibrated camera mount (flange_from_tcp), ready for "
        "the cell resource's ``tool``.",
    )


REQUEST, RESULT = CalibrationJobRequest, CalibrationResultModel
