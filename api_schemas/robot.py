"""Robot, tool and cell descriptions (KUKA KR 16-2 with the thermography end effector)."""

from __future__ import annotations

from pydantic import Field

from api_schemas.common import Frozen, Pose

__all__ = [
    "BoxModel",
    "CellSpecModel",
    "JointLimitsModel",
    "PartRegistrationModel",
    "RobotDescriptionModel",
    "ToolBoxModel",
    "ToolCalibrationModel",
    "ToolConfigModel",
]

Vec3 = tuple[float, float, float]


class JointLimitsModel(Frozen):
    """Per-joint limits, one entry per joint (A1..A6), SI units."""

    lower_rad: list[float] = Field(description="Lower position limits, rad.")
    upper_rad: list[float] = Field(description="Upper position limits, rad.")
    velocity_rad_s: list[float] = Field(description="Velocity limits, rad/s.")
    acceleration_rad_s2: list[float] = Field(
        description="Acceleration limits used for planning, rad/s^2 (2 x velocity: 0.5 s to speed)."
    )
    jerk_rad_s3: list[float] = Field(
        description="Jerk limits used for planning, rad/s^3 (10 x acceleration: 0.1 s ramps)."
    )


class ToolBoxModel(Frozen):
    """A collision box of the tool."""

    name: str = Field(min_length=1, max_length=100)
    flange_from_box: Pose = Field(description="Box centre pose in the flange frame.")
    size_m: Vec3 = Field(description="Full box size (x, y, z), m.")


class ToolCalibrationModel(Frozen):
    """Where a calibrated ``flange_from_tcp`` came from, and how well it fits (hand-eye)."""

    method: str = Field(description="Hand-eye solver that produced the mount, e.g. 'park'.")
    n_pairs: int = Field(ge=0, description="Robot/target pose pairs used.")
    rotation_rms_rad: float = Field(ge=0, description="RMS rotation residual, rad.")
    translation_rms_m: float = Field(ge=0, description="RMS translation residual, m.")
    intrinsics_rms_px: float | None = Field(
        default=None, ge=0, description="Reprojection RMS of the camera's intrinsics, px."
    )
    job_id: str | None = Field(default=None, description="The calibration job, if any.")


class PartRegistrationModel(Frozen):
    """How a cell's ``layout.part_pose`` was measured (a depth-scan registration)."""

    fitness: float = Field(ge=0, le=1, description="Fraction of scan points on the part.")
    rmse_m: float = Field(ge=0, description="RMS point-to-surface distance of the inliers, m.")
    n_scan_points: int = Field(ge=0)
    job_id: str | None = Field(default=None, description="The registration job, if any.")


class ToolConfigModel(Frozen):
    """The thermography end effector (IR camera + halogen lamp bracket)."""

    flange_from_tcp: Pose = Field(
        description="Camera optical frame (z = view axis, x right, y down) in the flange frame."
    )
    flange_from_lamp: Pose = Field(
        description="Lamp frame (z = emission axis) in the flange frame."
    )
    boxes: list[ToolBoxModel] = Field(description="Collision boxes of camera, lamp and bracket.")
    calibration: ToolCalibrationModel | None = Field(
        default=None,
        description="Set when flange_from_tcp was calibrated (hand-eye); absent = as designed.",
    )


class RobotDescriptionModel(Frozen):
    """A robot model as loaded by the planner."""

    name: str = Field(description="Robot model name, e.g. 'kr16_2'.")
    joint_names: list[str] = Field(description="Joint names in order (A1..A6).")
    limits: JointLimitsModel
    home_rad: list[float] = Field(description="Home configuration, rad.")
    tool: ToolConfigModel


class BoxModel(Frozen):
    """An axis-aligned box in the world (robot base) frame."""

    name: str = Field(min_length=1, max_length=100)
    centre_m: Vec3 = Field(description="Box centre (x, y, z), m, world frame.")
    size_m: Vec3 = Field(description="Full box size (x, y, z), m; each > 0.")


class CellSpecModel(Frozen):
    """Layout of the inspection cell; every length in m, world = robot base frame (z up)."""

    floor_z_m: float = Field(default=0.0, ge=-1.0, le=1.0, description="Floor height, m.")
    table: BoxModel = Field(
        default=BoxModel(name="table", centre_m=(1.1, 0.0, 0.15), size_m=(0.6, 0.6, 0.3)),
        description="Table under the part.",
    )
    fixture: BoxModel = Field(
        default=BoxModel(name="fixture", centre_m=(1.1, 0.0, 0.4375), size_m=(0.05, 0.05, 0.275)),
        description="Fixture post; the part rests on its top face.",
    )
    keep_out: list[BoxModel] = Field(
        default_factory=lambda: [
            BoxModel(
                name="controller_cabinet", centre_m=(-0.95, -0.9, 0.9), size_m=(0.6, 0.8, 1.8)
            ),
            BoxModel(name="rear_fence", centre_m=(-1.6, 0.0, 1.0), size_m=(0.05, 4.0, 2.0)),
        ],
        description="Boxes the robot must keep out of (cabinet, fence, ...).",
    )
    clearance_m: float = Field(
        default=0.01, ge=0.0, le=0.2, description="Minimum robot-to-anything distance, m."
    )
    part_yaw_rad: float = Field(
        default=3.141592653589793,
        description="Rotation of the part about world z for the default placement, rad.",
    )
    part_pose: Pose | None = Field(
        default=None,
        description="world_from_part; when absent the part rests on the fixture (default placement).",
    )
