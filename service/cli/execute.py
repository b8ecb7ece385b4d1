"""``thermoplan execute PLAN``: stream a motion plan to the robot (KUKA RSI) or the simulator.

PLAN is a motion-plan JSON (``thermoplan motion --out``) or a trajectory CSV
(``t_s,q1_rad..q6_rad[,qd...]``). With ``--adapter rsi`` it binds ``--bind`` and waits for the
controller's first packet, streams from the position the controller reports, holds the final
position for ``hold_s`` (>= 0.5 s) and exits 0; ``--adapter sim`` runs the in-process
simulator instead. ``--legs``/``--dwell-scale`` run part of a plan or shorten its dwells
(tests). A refusal or a safety stop exits 1 with a one-line reason; bad flags exit 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer

from service.cli.rsi_sim import _fail

__all__ = ["parse_legs", "register"]


def parse_legs(text: str | None) -> tuple[int, int] | None:
    """``first:stop`` -> (first, stop), or None."""
    if text is None:
        return None
    a, sep, b = text.partition(":")
    if not sep or not a.isdigit() or not b.isdigit():
        _fail(f"--legs {text!r}: expected first:stop, e.g. 0:2 (legs 0 and 1)")
    return int(a), int(b)


def _summary(report: object) -> dict[str, object]:
    from service.robot.execution import ExecutionReport

    assert isinstance(report, ExecutionReport)
    lat = report.log.latencies_s() * 1e3
    lat = lat if lat.size else np.zeros(1)
    errs = list(report.viewpoint_errors_rad.values())
    return {
        "adapter": report.adapter,
        "completed": report.completed,
        "stop_reason": report.stop_reason,
        "packets": len(report.log.rows),
        "paused_cycles": report.paused_cycles,
        "capped_steps": report.capped_steps,
        "viewpoints": len(report.viewpoint_errors_rad),
        "max_viewpoint_error_deg": float(np.degrees(max(errs))) if errs else 0.0,
        "latency_p50_ms": round(float(np.percentile(lat, 50)), 4),
        "latency_p99_ms": round(float(np.percentile(lat, 99)), 4),
        "latency_max_ms": round(float(lat.max()), 4),
    }


def register(app: typer.Typer) -> None:
    @app.command("execute")
    def execute(
        plan: Path = typer.Argument(..., help="Motion-plan JSON or trajectory CSV."),
        adapter: str = typer.Option("rsi", "--adapter", help="rsi (UDP server) or sim."),
        bind: str = typer.Option("0.0.0.0:49152", "--bind", help="HOST:PORT to serve RSI on."),
        cycle_ms: int = typer.Option(12, "--cycle-ms", help="RSI cycle, ms: 4 or 12."),
        log: Path | None = typer.Option(None, "--log", help="Write the per-packet log CSV."),
        legs: str | None = typer.Option(None, "--legs", help="first:stop — run only these legs."),
        dwell_scale: float = typer.Option(1.0, "--dwell-scale", help="Shorten dwells (0, 1]."),
        mode: str = typer.Option("absolute", "--mode", help="absolute or relative corrections."),
        quiet: bool = typer.Option(False, "--quiet", help="No progress bar."),
    ) -> None:
        """Stream a plan over KUKA RSI (or to the simulator) and report how it went."""
        from api_schemas.kinds.execute import RsiOptionsModel
        from planning.robot import load_robot
        from service.errors import RobotAdapterError
        from service.robot.adapters import make_adapter
        from service.robot.execution import ExecutionStopped
        from service.robot.plan_io import load_plan

        if adapter not in ("rsi", "sim"):
            _fail(f"--adapter {adapter!r}: allowed rsi or sim")
        if cycle_ms not in (4, 12):
            _fail(f"--cycle-ms {cycle_ms}: allowed 4 or 12")
        if mode not in ("absolute", "relative"):
            _fail(f"--mode {mode!r}: allowed absolute or relative")
        robot = load_robot("kr16_2")
        options = RsiOptionsModel(cycle_ms=cycle_ms, mode=mode)  # type: ignore[arg-type]
        try:
            trajectory, triggers = load_plan(plan, robot.limits, parse_legs(legs), dwell_scale)
            robot_adapter = make_adapter(adapter, robot.limits, options, bind)
        except RobotAdapterError as err:
            _fail(str(err))
        report = None
        reason = ""
        with _ProgressBar(len(triggers.windows), quiet) as bar:
            try:
                report = robot_adapter.execute(trajectory, triggers, bar.on_event)
            except ExecutionStopped as err:
                report, reason = err.report, str(err)
            except RobotAdapterError as err:
                reason = str(err)
        if log is not None and report is not None:
            log.parent.mkdir(parents=True, exist_ok=True)
            log.write_text(report.log.to_csv())
        if report is not None:
            typer.echo(json.dumps(_summary(report)))
        if report is None or not report.completed:
            typer.echo(f"error: {reason or (report.stop_reason if report else '?')}", err=True)
            raise typer.Exit(1)


class _ProgressBar:
    """A rich progress bar over the viewpoints (updated from the execution events)."""

    def __init__(self, total: int, quiet: bool) -> None:
        from rich.progress import Progress

        self._progress = None if quiet else Progress(transient=True)
        self._total = max(total, 1)

    def __enter__(self) -> _ProgressBar:
        if self._progress is not None:
            self._progress.start()
            self._task = self._progress.add_task("executing", total=self._total)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.stop()

    def on_event(self, event: object) -> None:
        from service.robot.execution import ExecutionEvent

        if self._progress is None or not isinstance(event, ExecutionEvent):
            return
        if event.kind == "capture_stopped":
            self._progress.advance(self._task)
        elif event.kind == "viewpoint_reached":
            self._progress.update(self._task, description=f"viewpoint {event.index}")
