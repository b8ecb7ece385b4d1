"""Robot, tool and cell descriptions (KUKA KR 16-2 with the thermography end effector)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from api_schemas.common import Frozen, Pose
from api_schemas.rules import relation_error

__all__ = [
    "BoxModel",
    "CellSpecModel",
    "JointLimitsModel",
    "PartRegistrationModel",
    "RobotDescriptionModel",
    "ToolBoxModel",
    "ToolCalibrationModel",
    "ToolConfigModel",
    "ToolPayloadModel",
]

Vec3 = tuple[float, float, float]
_Finite = Annotated[float, Field(allow_inf_nan=False)]
FiniteVec3 = tuple[_Finite, _Finite, _Finite]
_Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
PositiveVec3 = tuple[_Positive, _Positive, _Positive]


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


class ToolPayloadModel(Frozen):
    """Mass properties of the whole end effector, in the project's flange frame (link 6: x out
    of the flange). The defaults are the collision boxes taken as uniform solids of stated
    masses: adapter plate 0.6 kg (aluminium, 0.12 x 0.12 x 0.015 m), camera 0.9 kg
    (FLIR A6xx-class body with lens), bracket 0.5 kg, lamp 1.3 kg (1 kW halogen tube with its
    reflector housing); weigh the real tool and state it here. KRL gets it as ``$LOAD`` in
    KUKA's ``$FLANGE`` convention (``planning.export.krl_frames``)."""

    mass_kg: float = Field(default=3.3, gt=0.0, le=16.0, description="Total mass, kg "
                           "(the KR 16-2's rated payload is 16 kg).")  # fmt: skip
    centre_of_mass_m: FiniteVec3 = Field(
        default=(0.0717344, 0.0, 0.0643894), description="Centre of mass in the flange frame, m."
    )
    inertia_kg_m2: tuple[_Finite, _Finite, _Finite, _Finite, _Finite, _Finite] = Field(
        default=(0.0196751, 0.0205639, 0.0118638, 0.0, -0.0021483, 0.0),
        description="Inertia about the centre of mass, flange axes: Ixx, Iyy, Izz, Ixy, Ixz, "
        "Iyz (the tensor's entries, products of inertia with their sign), kg m^2.",
    )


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
    payload: ToolPayloadModel = Field(
        default_factory=ToolPayloadModel, description="Mass, centre of mass and inertia."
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
    centre_m: FiniteVec3 = Field(description="Box centre (x, y, z), m, world frame.")
    size_m: PositiveVec3 = Field(description="Full box size (x, y, z), m; each > 0.")


class CellSpecModel(Frozen):
    """Layout of the inspection cell; every length in m, world = robot base frame (z up).

    The planner uses this model as it is (``planning.cell``). Defaults are sized for the demo
    bicycle frame (~0.86 m long, 0.59 m tall): the frame stands upright in the world x-z plane
    on a post clamping the bottom bracket, its bottom bracket 1.1 m in front of the A1 axis and
    0.6 m above the floor, head tube towards the robot (``part_yaw_rad = pi``). That puts the
    frame centre near shoulder height and within 0.65-1.5 m of A1, so a camera 0.3-0.5 m off
    the tubes reaches both sides of the frame plane (A1 about +-30 deg) and the top; the low
    rear end is the far end. A sampling study (camera on the surface normal at 0.3/0.4/0.5 m,
    +-20 deg tilt, 6 rolls) found a valid IK branch for ~79 % of surface samples here (96 % of
    side-facing, 88 % of up-facing points; surfaces facing away from the robot or down are left
    to oblique views); placements at x 0.9-1.1 m, z 0.45-0.6 m ranged 64-79 %.
    """

    floor_z_m: float = Field(
        default=0.0,
        ge=-1.0,
        le=1.0,
        description="Floor top surface height, m (the robot stands on it).",
    )
    # Low table: top at 0.30 m, small enough not to hide the frame's underside.
    table: BoxModel = Field(
        default=BoxModel(name="table", centre_m=(1.1, 0.0, 0.15), size_m=(0.6, 0.6, 0.3)),
        description="Table under the part.",
    )
    # 50 mm square post from the table top to the support point at z = 0.575 m; the frame's
    # bottom-bracket shell (radius 25 mm) rests on it, centre at 0.6 m.
    fixture: BoxModel = Field(
        default=BoxModel(name="fixture", centre_m=(1.1, 0.0, 0.4375), size_m=(0.05, 0.05, 0.275)),
        description="Fixture post; the part rests on its top face.",
    )
    # The KR C4 cabinet behind-left of the robot and the fence behind it: the arm must never
    # swing through either (they also keep plans away from the operator side).
    keep_out: tuple[BoxModel, ...] = Field(
        default=(
            BoxModel(
                name="controller_cabinet", centre_m=(-0.95, -0.9, 0.9), size_m=(0.6, 0.8, 1.8)
            ),
            BoxModel(name="rear_fence", centre_m=(-1.6, 0.0, 1.0), size_m=(0.05, 4.0, 2.0)),
        ),
        description="Boxes the robot must keep out of (cabinet, fence, ...); every box name "
        "(table, fixture, keep_out) distinct.",
    )
    # 10 mm covers the tool model's tolerance and the tracking error at planning speeds
    # without closing narrow passages.
    clearance_m: float = Field(
        default=0.01, ge=0.0, le=0.2, description="Minimum robot-to-anything distance, m."
    )
    part_yaw_rad: float = Field(
        default=3.141592653589793,
        allow_inf_nan=False,
        description="Rotation of the part about world z for the default placement, rad.",
    )
    part_pose: Pose | None = Field(
        default=None,
        description="world_from_part; when absent the part rests on the fixture (default placement).",
    )

    @model_validator(mode="after")
    def _unique_box_names(self) -> CellSpecModel:
        names = [b.name for b in (self.table, self.fixture, *self.keep_out)]
        if len(set(names)) != len(names):
            raise relation_error(
                "duplicate_name",
                f"box names (table, fixture, keep_out) must be unique, got {names}",
            )
        return self
