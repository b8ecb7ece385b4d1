"""``thermoplan krl PLAN --out DIR``: the KUKA side of a plan, as files for the controller.

Writes the plan's KRL program (``NAME.src`` / ``.dat``: PTP moves with the dwell sequence,
``planning.export.krl``) and the RSI session it can be streamed with instead
(``NAME_RSI.src`` with RSI_CREATE / RSI_ON / RSI_MOVECORR / RSI_OFF, the context
``NAME_RSI.rsi.xml`` with AXISCORR limits covering the plan and the watchdog, and the Ethernet
configuration ``NAME_RSI_ethernet.xml``: ``planning.export.rsi_program``). The plan is
rebuilt in its own cell (``--part`` / ``--part-pose`` as given to ``thermoplan motion``); a
plan that cell does not reproduce is refused (exit 1). Files are written byte for byte (CRLF).
``$TOOL`` is the camera's optical centre in KUKA's ``$FLANGE`` convention (link 6 rotated
+90 deg about y). Prints a JSON summary (files, the AXISCORR limits in degrees).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from service.cli.rsi_sim import _fail

if TYPE_CHECKING:  # the command loads these on use (start-up)
    from api_schemas.motion import MotionPlanModel
    from planning.export import KrlOptions, RsiProgramOptions

__all__ = ["register"]


# one alias per parameter (typer reads the help from the Annotated metadata)
_Plan = Annotated[Path, typer.Argument(help="Motion-plan JSON (thermoplan motion --out).")]
_Out = Annotated[Path, typer.Option("--out", help="Directory the files are written to.")]
_Name = Annotated[str, typer.Option("--name", help="Program name (A-Z, 0-9, _).")]
_Part = Annotated[str, typer.Option("--part", help="The plan's part (cell).")]
_Units = Annotated[str, typer.Option("--units", help="Units of a mesh --part: m or mm.")]
_PartPose = Annotated[str | None, typer.Option("--part-pose", help="As for motion.")]
_ServerIp = Annotated[
    str, typer.Option("--server-ip", help="IP of the PC running thermoplan execute.")
]
_Port = Annotated[int, typer.Option("--port", help="Its RSI port.")]
_Mode = Annotated[str, typer.Option("--mode", help="absolute or relative corrections.")]
_SenType = Annotated[str, typer.Option("--sen-type", help="<Sen Type=...>.")]
_WatchdogCycles = Annotated[
    int, typer.Option("--watchdog-cycles", help="Late answers in a row that stop RSI.")
]
_Approximate = Annotated[
    bool,
    typer.Option("--approximate", help="C_PTP on via points passed at speed (default: exact)."),
]


def register(app: typer.Typer) -> None:
    @app.command("krl")
    def krl(
        plan: _Plan,
        out: _Out,
        name: _Name = "THERMOPLAN",
        part: _Part = "demo:bicycle-frame",
        units: _Units = "m",
        part_pose: _PartPose = None,
        server_ip: _ServerIp = "192.168.1.1",
        port: _Port = 49152,
        mode: _Mode = "absolute",
        sen_type: _SenType = "ImFree",
        watchdog_cycles: _WatchdogCycles = 100,
        approximate: _Approximate = False,
    ) -> None:
        """Write the KRL program and the RSI program/context of a motion plan."""
        from api_schemas.motion import MotionPlanModel
        from planning.errors import PlanningError
        from planning.export import KrlOptions, RsiProgramOptions

        try:
            text = plan.read_text()
            if '"motion_setups"' in text:
                _setups_krl(text, out, name, part, units, approximate)
                return
            model = MotionPlanModel.model_validate_json(text)
        except (OSError, ValueError) as err:
            _fail(f"PLAN {plan}: not a motion-plan JSON ({str(err).splitlines()[0]})")
        try:
            krl_opts = KrlOptions(name=name, approximate=approximate)
            rsi_opts = RsiProgramOptions(
                name=name, server_ip=server_ip, port=port, sen_type=sen_type, mode=mode,
                watchdog_cycles=watchdog_cycles,
            )  # fmt: skip
        except PlanningError as err:
            _fail(str(err))
        typer.echo(json.dumps(_plan_krl(model, part, units, part_pose, krl_opts, rsi_opts, out)))


def _plan_krl(
    model: MotionPlanModel, part: str, units: str, part_pose: str | None,
    krl_opts: KrlOptions, rsi_opts: RsiProgramOptions, out: Path,
) -> dict[str, Any]:  # fmt: skip
    """One plan rebuilt in its own cell: its KRL and RSI files written to ``out``; the
    summary (files, AXISCORR limits in degrees)."""
    from planning.cell import build_cell
    from planning.errors import PlanningError
    from planning.export import correction_limits_deg, motion_plan_krl, rsi_program
    from planning.motion import MotionPlan
    from planning.robot import load_robot
    from service.cli.inputs import load_part_arg, read_pose
    from service.robot.limits_check import cycle_grid

    cell = build_cell(load_robot("kr16_2"), load_part_arg(part, units))
    if part_pose is not None:
        cell = cell.with_part_pose(read_pose(part_pose, "--part-pose"))
    try:
        motion = MotionPlan.from_schema(model, cell)
    except PlanningError as err:
        _fail(f"{err} (pass the same --part/--part-pose as for thermoplan motion)", 1)
    tcp = cell.robot.tool.flange_from_tcp
    files = motion_plan_krl(motion, cell.robot.limits, krl_opts, tcp, cell.robot.tool.payload).files
    samples = cycle_grid(motion.trajectory, 0.004)
    files |= rsi_program(samples, rsi_opts)
    out.mkdir(parents=True, exist_ok=True)
    for file_name, text in files.items():
        (out / file_name).write_bytes(text.encode())
    lo, hi = correction_limits_deg(samples, rsi_opts.margin_deg)
    summary = {"files": sorted(files), "axiscorr_lower_deg": lo.tolist(),
               "axiscorr_upper_deg": hi.tolist()}  # fmt: skip
    return summary


def _setups_krl(text: str, out: Path, name: str, part: str, units: str, approx: bool) -> None:
    """A several-setup plan (``SetupsMotionPlanModel``): the KRL programs with the operator's
    stops between setups (``planning.export.krl_setups``); no RSI files (one trajectory each)."""
    from api_schemas.motion import SetupsMotionPlanModel
    from planning.cell import build_cell
    from planning.errors import PlanningError
    from planning.export import KrlOptions, SetupPlan, setups_krl
    from planning.motion import MotionPlan
    from planning.robot import load_robot, pose_from_schema
    from service.cli.inputs import load_part_arg

    model = SetupsMotionPlanModel.model_validate_json(text)
    cell = build_cell(load_robot("kr16_2"), load_part_arg(part, units))
    try:
        setups = []
        for st in model.setups:
            pose = pose_from_schema(st.part_pose)
            plan = MotionPlan.from_schema(st.plan, cell.with_part_pose(pose))
            setups.append(SetupPlan(st.instruction, pose, plan))
        opts = KrlOptions(name=name, approximate=approx)
        files = setups_krl(setups, cell.robot.limits, opts, cell.robot.tool.flange_from_tcp).files
    except PlanningError as err:
        _fail(f"{err} (pass the same --part as for thermoplan motion)", 1)
    out.mkdir(parents=True, exist_ok=True)
    for file_name, body in files.items():
        (out / file_name).write_bytes(body.encode())
    typer.echo(json.dumps({"files": sorted(files), "setups": len(setups)}))
