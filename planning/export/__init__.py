"""Plan exports, one writer per format, each in its own module:

- ``krl``          KUKA KRL programs (``.src`` + ``.dat``)
- ``krl_setups``   one KRL program per setup, with the operator's instructions between them
- ``rsi_program``  the controller side of RSI: the KRL program and the RSI context
- ``trajectory``   joint-trajectory samples as CSV and JSON
- ``glb``          part meshes with per-face colours as GLB
- ``viewpoints``   the selected viewpoints as CSV

Service code only stores what these return as job artifacts. Each name's module loads on
first use (PEP 562): writing KRL needs neither trimesh nor the GLB writer.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from api_schemas.lazy import lazy_getattr

# Loaded here, not lazily: the function is named as its module, and a first import of the
# module from elsewhere would set the package's attribute to the module (never a function).
from planning.export.rsi_program import RsiProgramOptions, correction_limits_deg, rsi_program

if TYPE_CHECKING:
    from planning.export.glb import (
        EMISSIVITY_SCALE,
        NAN_GREY_SRGB,
        ColourScale,
        GlbExportError,
        face_colours_srgb,
        frustum_segments,
        part_glb,
        plan_camera_path,
        plan_glb,
        srgb_to_linear,
        thickness_scale,
        view_direction,
    )
    from planning.export.krl import KrlOptions, KrlProgram, motion_plan_krl
    from planning.export.krl_setups import SetupPlan, pose_frame_text, setups_krl
    from planning.export.trajectory import trajectory_csv, trajectory_json
    from planning.export.viewpoints import viewpoints_csv

_MODULE = {
    **dict.fromkeys(
        ("EMISSIVITY_SCALE", "NAN_GREY_SRGB", "ColourScale", "GlbExportError",
         "face_colours_srgb", "frustum_segments", "part_glb", "plan_camera_path", "plan_glb",
         "srgb_to_linear", "thickness_scale", "view_direction"), "glb"),
    **dict.fromkeys(("KrlOptions", "KrlProgram", "motion_plan_krl"), "krl"),
    **dict.fromkeys(("SetupPlan", "pose_frame_text", "setups_krl"), "krl_setups"),
    **dict.fromkeys(("trajectory_csv", "trajectory_json"), "trajectory"),
    "viewpoints_csv": "viewpoints",
}  # fmt: skip


__getattr__ = lazy_getattr(__name__, _MODULE)


__all__ = [
    "EMISSIVITY_SCALE",
    "NAN_GREY_SRGB",
    "ColourScale",
    "GlbExportError",
    "KrlOptions",
    "KrlProgram",
    "RsiProgramOptions",
    "SetupPlan",
    "correction_limits_deg",
    "face_colours_srgb",
    "frustum_segments",
    "motion_plan_krl",
    "part_glb",
    "plan_camera_path",
    "plan_glb",
    "pose_frame_text",
    "rsi_program",
    "setups_krl",
    "srgb_to_linear",
    "thickness_scale",
    "trajectory_csv",
    "trajectory_json",
    "view_direction",
    "viewpoints_csv",
]
