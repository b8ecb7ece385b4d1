"""The demo's robot execution: the plan streamed over KUKA RSI to the controller simulator,
a separate ``thermoplan rsi-sim`` process on loopback UDP at 12 ms; the camera poses of the
inspection are the ones the robot actually stood at when the camera recorded."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from api_schemas.kinds.execute import RsiOptionsModel
from planning.pipeline import InspectionPlan
from service.errors import RobotAdapterError
from service.robot.execution import ExecutionEvent, ExecutionReport
from service.robot.plan_io import load_plan
from service.robot.rsi import RsiAdapter

__all__ = ["Executed", "execute_on_simulator"]


@dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class Executed:
    """What the execution gave: the camera poses at each capture start (visiting order), the
    viewpoints they belong to, the report's figures and the simulator's log file."""

    poses: tuple[np.ndarray, ...]
    viewpoints: tuple[int, ...]
    summary: dict[str, float | int | bool | str]
    log: Path


def execute_on_simulator(
    plan: InspectionPlan, out_dir: Path, dwell_scale: float, timeout_s: float = 900.0
) -> Executed:
    """Stream ``plan`` to ``thermoplan rsi-sim`` (12 ms); dwells scaled by ``dwell_scale``.

    Raises
    ------
    RobotAdapterError
        The simulator or the stream failed (the reason is in the message).
    """
    robot = plan.cell.robot
    plan_json = out_dir / "motion_plan.json"
    plan_json.write_text(plan.motion.to_schema().model_dump_json())
    trajectory, triggers = load_plan(plan_json, robot.limits, None, dwell_scale)
    ready = threading.Event()
    port: list[int] = []
    result: list[ExecutionReport | RobotAdapterError] = []
    captures: list[ExecutionEvent] = []

    def bound(addr: tuple[str, int]) -> None:
        port.append(addr[1])
        ready.set()

    def on_event(event: object) -> None:
        if isinstance(event, ExecutionEvent) and event.kind == "capture_started":
            captures.append(event)

    adapter = RsiAdapter(
        robot.limits,
        RsiOptionsModel(cycle_ms=12, stale_timeout_s=5.0),  # type: ignore[call-arg]
        ("127.0.0.1", 0),
        bound,
    )

    def serve() -> None:
        try:
            result.append(adapter.execute(trajectory, triggers, on_event))
        except RobotAdapterError as err:
            result.append(err)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    if not ready.wait(10):
        raise RobotAdapterError("the RSI server did not bind a loopback port within 10 s")
    log = out_dir / "rsi_sim_log.csv"
    cmd = [sys.executable, "-m", "service.cli", "rsi-sim", "--target", f"127.0.0.1:{port[0]}",
           "--cycle-ms", "12", "--log", str(log), "--max-late", "1000000",
           "--max-seconds", str(timeout_s)]  # fmt: skip
    sim = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s + 30)
    thread.join(30)
    report = result[0] if result else None
    if isinstance(report, RobotAdapterError):
        raise RobotAdapterError(f"execution stopped: {report}")
    if sim.returncode != 0 or not isinstance(report, ExecutionReport) or not report.completed:
        raise RobotAdapterError(
            f"the RSI simulator ended with {sim.returncode}: {sim.stderr[-300:]}"
        )
    lat = report.log.latencies_s() * 1e3
    errs = list(report.viewpoint_errors_rad.values())
    sim_summary = json.loads(sim.stdout.strip().splitlines()[-1])
    summary: dict[str, float | int | bool | str] = {
        "adapter": "rsi over loopback UDP to the rsi-sim process",
        "cycle_ms": 12,
        "dwell_scale": dwell_scale,
        "packets": len(report.log.rows),
        "late_answers": int(sim_summary.get("late", 0)),
        "latency_p99_ms": float(np.percentile(lat, 99)) if lat.size else 0.0,
        "max_viewpoint_error_deg": float(np.degrees(max(errs))) if errs else 0.0,
        "completed": bool(report.completed),
    }
    poses = tuple(robot.tcp(np.asarray(e.q_rad, dtype=np.float64)) for e in captures)
    return Executed(poses, tuple(e.index for e in captures), summary, log)
