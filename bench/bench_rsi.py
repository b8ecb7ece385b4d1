"""KUKA RSI streaming over loopback: reply latency, late answers, tracking error.

Two processes, as in a cell: ``thermoplan execute PLAN --adapter rsi`` (our UDP server) and
``thermoplan rsi-sim`` (the controller, sending every 4 or 12 ms in real time and counting
answers that miss the cycle). Each stream runs ``THERMOPLAN_BENCH_RSI_S`` seconds (default
60) through a plan that visits viewpoints with dwells. Reference measured in the same run:
a bare UDP echo server answering the same simulator (no XML parsing, no plan), run just before and just after each stream, so the
ratio shows what the streamer itself adds to the loopback round trip and to the late answers
under the machine's load at that time; the cycle is the budget.
"""

from __future__ import annotations

import itertools
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from api_schemas.motion import DwellModel, LegModel, MotionOptionsModel, MotionPlanModel
from planning.robot import load_robot

__all__ = ["run"]

SECONDS = float(os.environ.get("THERMOPLAN_BENCH_RSI_S", "60"))
ECHO_SECONDS = min(10.0, SECONDS)
_ECHO = r"""
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0))
print(s.getsockname()[1], flush=True)
while True:
    d, a = s.recvfrom(4096)
    i = d.find(b"<IPOC>")
    s.sendto(b'<Sen Type="ImFree"><AK A1="0" A2="0" A3="0" A4="0" A5="0" A6="0"/>'
             + d[i:d.find(b"</IPOC>") + 7] + b"</Sen>", a)
"""


def _plan(seconds: float) -> tuple[MotionPlanModel, list[np.ndarray]]:
    """home -> 4 viewpoints -> home, dwells sized so the stream lasts about ``seconds``."""
    home = np.asarray(load_robot("kr16_2").home)
    d = np.array([[0.5, 0.3, -0.2, 0.4, 0.3, 1.0], [-0.4, 0.2, 0.1, -0.6, -0.3, -1.2],
                  [0.3, -0.1, 0.3, 0.8, 0.2, 2.0], [-0.2, 0.35, -0.3, -0.3, 0.4, -0.5]])  # fmt: skip
    vps = [home + x for x in d]
    stops = [home, *vps, home]
    legs = [
        LegModel(index=i, from_viewpoint=i - 1 if i else -1, to_viewpoint=i if i < 4 else -1,
                 method="straight_line", waypoints_rad=[list(map(float, a)), list(map(float, b))],
                 length_rad=0.0, planning_time_s=0.0, validity_checks=0, duration_s=0.0,
                 segment_durations_s=[0.0], pass_through=[])
        for i, (a, b) in enumerate(itertools.pairwise(stops))
    ]  # fmt: skip
    per_vp = max(1.0, (seconds - 8.0) / 4)  # ~8 s of motion at full speed
    dwell = DwellModel(cold_frames_s=0.1 * per_vp, pulse_s=0.2 * per_vp, cooling_s=0.7 * per_vp)
    model = MotionPlanModel(
        cycle_time_s=0, motion_time_s=0, dwell_time_s=0, dwell=dwell, n_viewpoints=4,
        order=[0, 1, 2, 3], branch_index=[0] * 4, home_rad=list(map(float, home)),
        viewpoint_q_rad=[list(map(float, v)) for v in vps], legs=legs, segment_durations_s=[],
        segment_kinds=[], failures=[], sequence_cost_s=0.0, speed_override=1.0,
        sample_periods_s=[0.004, 0.012], stats={}, options=MotionOptionsModel(dwell=dwell),
    )  # fmt: skip
    return model, vps


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _sim(port: int, cycle_ms: int, log: Path, max_duration_s: float) -> dict[str, object]:
    out = subprocess.run(
        [sys.executable, "-m", "service.cli", "rsi-sim", "--target", f"127.0.0.1:{port}",
         "--cycle-ms", str(cycle_ms), "--log", str(log), "--max-late", "1000000",
         "--max-seconds", str(max_duration_s)],
        capture_output=True, text=True, timeout=max_duration_s + 120,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def _stream(cycle_ms: int, plan: Path, tmp: Path, vps: list[np.ndarray]) -> dict[str, float]:
    port = _free_port()
    exec_log = tmp / f"exec{cycle_ms}.csv"
    server = subprocess.Popen(
        [sys.executable, "-m", "service.cli", "execute", str(plan), "--adapter", "rsi",
         "--bind", f"127.0.0.1:{port}", "--cycle-ms", str(cycle_ms), "--log", str(exec_log),
         "--quiet", "--no-cell"],  # (a synthetic plan, not planned in a cell)
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    time.sleep(3.0)  # the server imports and binds
    sim = _sim(port, cycle_ms, tmp / f"sim{cycle_ms}.csv", SECONDS + 60)
    _, err = server.communicate(timeout=60)
    a = np.loadtxt(exec_log, delimiter=",", skiprows=1)
    lat = (a[:, 1] - a[:, 0]) * 1e3
    s = np.loadtxt(tmp / f"sim{cycle_ms}.csv", delimiter=",", skiprows=1)
    q, camera = s[:, 1:7], s[:, 11] == 1
    err_vp = np.min([np.max(np.abs(q[camera] - v), axis=1) for v in vps], axis=0)
    return {
        "ok": float(server.returncode == 0 and bool(sim["finished"])),
        "cycles": float(sim["cycles"]),  # type: ignore[arg-type]
        "late": float(sim["late"]),  # type: ignore[arg-type]
        "p50": float(np.percentile(lat, 50)),
        "p99": float(np.percentile(lat, 99)),
        "max": float(lat.max()),
        "rtt_p50": float(sim["rtt_p50_ms"]),  # type: ignore[arg-type]
        "rtt_p99": float(sim["rtt_p99_ms"]),  # type: ignore[arg-type]
        "track_deg": float(np.degrees(err_vp.max())),
        "paused": float(a[:, 5].sum()),
        "stderr": float(len(err.strip()) > 0 and server.returncode != 0),
    }


def _echo(cycle_ms: int, tmp: Path) -> dict[str, object]:
    echo = subprocess.Popen([sys.executable, "-c", _ECHO], stdout=subprocess.PIPE, text=True)
    try:
        port = int(echo.stdout.readline())  # type: ignore[union-attr]
        return _sim(port, cycle_ms, tmp / f"echo{cycle_ms}.csv", ECHO_SECONDS)
    finally:
        echo.kill()
        echo.wait()


def run() -> str:
    model, vps = _plan(SECONDS)
    lines = [
        "## KUKA RSI streaming over loopback (thermoplan execute <-> thermoplan rsi-sim)",
        "",
        f"{SECONDS:.0f} s streams per cycle through a 4-viewpoint plan (two processes). Latency "
        "= our answer time minus packet arrival (server log); RTT and late answers as the "
        "simulated controller sees them. Reference: a bare UDP echo answering the same "
        f"simulator ({ECHO_SECONDS:.0f} s).",
        "",
        "| cycle | packets | late (target) | late, echo before + after (same run) | late / echo "
        "| latency p50 / p99 / max | p99 / cycle | RTT p50 / p99 | RTT p99 / echo p99 "
        "| viewpoint tracking error (target 0.01 deg) | paused cycles | load avg (1 min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        plan = tmp / "plan.json"
        plan.write_text(model.model_dump_json())
        for cycle in (12, 4):
            lines.append(_row(cycle, plan, tmp, vps))
    return "\n".join(lines) + "\n"


def _row(cycle: int, plan: Path, tmp: Path, vps: list[np.ndarray]) -> str:
    """One cycle's row: the echo just before and just after the stream (the machine's load
    changes; bracketing keeps the reference in the same minutes)."""
    load0 = os.getloadavg()[0]
    before = _echo(cycle, tmp)
    r = _stream(cycle, plan, tmp, vps)
    after = _echo(cycle, tmp)
    load1 = os.getloadavg()[0]
    e_late = float(before["late"]) + float(after["late"])  # type: ignore[arg-type]
    e_cycles = max(float(before["cycles"]) + float(after["cycles"]), 1.0)  # type: ignore[arg-type]
    e_pct = 100 * e_late / e_cycles
    e_p99 = max(float(before["rtt_p99_ms"]), float(after["rtt_p99_ms"]), 1e-6)  # type: ignore[arg-type]
    target = "0" if cycle == 12 else "<= echo"
    late_pct = 100 * r["late"] / max(r["cycles"], 1)
    ratio = f"{late_pct / e_pct:.2f}" if e_pct > 0 else ("1.00" if late_pct == 0 else "inf")
    return (
        f"| {cycle} ms | {r['cycles']:.0f}{'' if r['ok'] else ' (did not finish)'} | "
        f"{r['late']:.0f} = {late_pct:.3f} % ({target}) | "
        f"{e_late:.0f} of {e_cycles:.0f} = {e_pct:.3f} % | {ratio} | "
        f"{r['p50']:.3f} / {r['p99']:.3f} / {r['max']:.2f} ms | {r['p99'] / cycle:.3f} | "
        f"{r['rtt_p50']:.3f} / {r['rtt_p99']:.3f} ms | {r['rtt_p99'] / e_p99:.2f} "
        f"(echo {e_p99:.3f} ms) | "
        f"{r['track_deg']:.2e} deg = {r['track_deg'] / 0.01:.3f} x target | "
        f"{r['paused']:.0f} | {load0:.1f} -> {load1:.1f} |"
    )
