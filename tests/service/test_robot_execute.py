"""``thermoplan execute`` against ``thermoplan rsi-sim`` over loopback UDP, and the CLI edges."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from api_schemas.kinds.execute import RsiOptionsModel
from api_schemas.motion import DwellModel, LegModel, MotionOptionsModel, MotionPlanModel
from planning.robot import load_robot
from service.cli import app
from service.errors import RobotAdapterError
from service.robot.plan_io import load_plan, plan_trajectory
from service.robot.rsi import RsiAdapter

ROBOT = load_robot("kr16_2")
LIM = ROBOT.limits
HOME = np.asarray(ROBOT.home)
V = [
    HOME + np.array([0.4, 0.25, -0.2, 0.3, 0.2, 0.8]),
    HOME + np.array([-0.3, 0.1, 0.1, -0.4, -0.3, -0.6]),
]
DWELL = DwellModel(cold_frames_s=0.2, pulse_s=0.3, cooling_s=0.4, settle_s=0.1)


def plan_model() -> MotionPlanModel:
    """home -> viewpoint 3 (with a via point) -> viewpoint 5 -> home."""
    ways = [[HOME, HOME + np.array([0.2, 0.25, 0, 0, 0, 0.4]), V[0]], [V[0], V[1]], [V[1], HOME]]
    ends = [(-1, 3), (3, 5), (5, -1)]
    legs = [
        LegModel(index=i, from_viewpoint=a, to_viewpoint=b, method="straight_line",
                 waypoints_rad=[list(map(float, q)) for q in w], length_rad=1.0,
                 planning_time_s=0.0, validity_checks=0, duration_s=1.0,
                 segment_durations_s=[1.0] * (len(w) - 1), pass_through=[False] * (len(w) - 2))
        for i, (w, (a, b)) in enumerate(zip(ways, ends, strict=True))
    ]  # fmt: skip
    return MotionPlanModel(
        cycle_time_s=0, motion_time_s=0, dwell_time_s=0, dwell=DWELL, n_viewpoints=6,
        order=[3, 5], branch_index=[0, 0], home_rad=list(map(float, HOME)),
        viewpoint_q_rad=[list(map(float, v)) for v in V], legs=legs, segment_durations_s=[],
        segment_kinds=[], failures=[], sequence_cost_s=0.0, speed_override=1.0,
        sample_periods_s=[0.004, 0.012], stats={},
        options=MotionOptionsModel(dwell=DWELL),
    )  # fmt: skip


@pytest.fixture
def plan_json(tmp_path: Path) -> Path:
    p = tmp_path / "plan.json"
    p.write_text(plan_model().model_dump_json())
    return p


def test_plan_retiming_reaches_every_viewpoint_and_scales_dwells() -> None:
    _, trig = plan_trajectory(plan_model(), LIM)
    assert [w.viewpoint for w in trig.windows] == [3, 5]
    for w, v in zip(trig.windows, V, strict=True):
        np.testing.assert_allclose(w.q_rad, v, atol=1e-12)
        assert w.capture_stop_s - w.arrive_s == pytest.approx(1.0)
        assert w.lamp_on_s - w.capture_start_s == pytest.approx(0.2)
    short, trig2 = plan_trajectory(plan_model(), LIM, legs=(0, 1), dwell_scale=0.5)
    assert [w.viewpoint for w in trig2.windows] == [3]
    assert trig2.windows[0].capture_stop_s - trig2.windows[0].arrive_s == pytest.approx(0.5)
    np.testing.assert_allclose(short.q_end, V[0], atol=1e-12)


def _serve(cycle_ms: int, plan: Path) -> tuple[threading.Thread, dict[str, object], int]:
    traj, trig = load_plan(plan, LIM, dwell_scale=0.5)
    ready = threading.Event()
    out: dict[str, object] = {}

    def bound(addr: tuple[str, int]) -> None:
        out["port"] = addr[1]
        ready.set()

    # correctness, not timing: a loaded CI machine may answer late or stall for a while
    opts = RsiOptionsModel(cycle_ms=cycle_ms, stale_timeout_s=5.0)  # type: ignore[arg-type]
    adapter = RsiAdapter(LIM, opts, ("127.0.0.1", 0), bound)

    def run() -> None:
        try:
            out["report"] = adapter.execute(traj, trig)
        except Exception as err:  # reported by the test below
            out["error"] = err

    th = threading.Thread(target=run, daemon=True)
    th.start()
    assert ready.wait(10)
    return th, out, int(out["port"])  # type: ignore[call-overload]


@pytest.mark.slow
@pytest.mark.parametrize("drop", [None, "4@60"])
def test_loopback_round_trip_with_the_simulator_process(
    plan_json: Path, tmp_path: Path, drop: str | None
) -> None:
    th, out, port = _serve(12, plan_json)
    log = tmp_path / "sim.csv"
    cmd = [sys.executable, "-m", "service.cli", "rsi-sim", "--target", f"127.0.0.1:{port}",
           "--cycle-ms", "12", "--log", str(log), "--max-late", "1000000", "--max-seconds", "100"]  # fmt: skip
    if drop:
        cmd += ["--drop", drop]
    sim = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    th.join(30)
    assert sim.returncode == 0, sim.stderr
    assert "error" not in out, out.get("error")
    report = out["report"]
    assert report.completed  # type: ignore[attr-defined]
    summary = json.loads(sim.stdout.strip().splitlines()[-1])
    assert summary["finished"]
    data = np.loadtxt(log, delimiter=",", skiprows=1)
    q, late, camera = data[:, 1:7], data[:, 8], data[:, 11]
    # every accepted answer echoed its cycle's IPOC (the simulator discards any other)
    assert int((late == 0).sum()) + int(late.sum()) == len(data)
    # per-cycle steps within the velocity limit
    assert np.all(np.abs(np.diff(q, axis=0)).max(axis=0) <= LIM.velocity * 0.012 * (1 + 1e-9))
    # at every viewpoint, while the camera records, the robot stands at the planned joints
    for v in V:
        near = np.max(np.abs(q - v), axis=1) < np.radians(0.01)
        assert np.any(near & (camera == 1))
    rec = q[camera == 1]
    err = np.minimum(*(np.max(np.abs(rec - v), axis=1) for v in V))
    assert err.max() < np.radians(0.01)
    if drop:
        assert report.paused_cycles >= 4  # type: ignore[attr-defined]
    np.testing.assert_allclose(q[-1], HOME, atol=1e-7)


@pytest.mark.slow
def test_both_commands_survive_a_30_packet_burst_at_12_ms(plan_json: Path, tmp_path: Path) -> None:
    """``execute`` against ``rsi-sim`` with IPOC +1 per cycle (learned), default stale timeout
    and watchdog: a 360 ms burst mid-plan is resumed from and both exit 0."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log = tmp_path / "exec.csv"
    server = subprocess.Popen(
        [sys.executable, "-m", "service.cli", "execute", str(plan_json), "--adapter", "rsi",
         "--bind", f"127.0.0.1:{port}", "--cycle-ms", "12", "--no-cell", "--dwell-scale",
         "0.2", "--quiet", "--log", str(log)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    sim = subprocess.run(
        [sys.executable, "-m", "service.cli", "rsi-sim", "--target", f"127.0.0.1:{port}",
         "--cycle-ms", "12", "--ipoc-step", "1", "--drop", "30@150", "--max-seconds", "100",
         "--log", str(tmp_path / "sim.csv")],
        capture_output=True, text=True, timeout=150,
    )  # fmt: skip
    out, err = server.communicate(timeout=60)
    assert sim.returncode == 0, sim.stderr
    assert server.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["completed"] and summary["ipoc_step"] == 1
    assert summary["paused_cycles"] >= 30
    assert "held its set point for 30 cycles" in err  # said on stderr as it happened
    # the controller's set points by finite differences (a held cycle, the burst's or an
    # unprovoked late answer under load, is the controller's own HOLDON: the differences
    # straddling it are left out, as in tests/service/test_robot_rosi_peer.py)
    c = np.loadtxt(tmp_path / "sim.csv", delimiter=",", skiprows=1)
    q, ok, dt = c[:, 1:7], c[:, 8] == 0, 0.012
    assert np.all(np.abs(np.diff(q, axis=0)) <= LIM.velocity * dt * (1 + 1e-9))
    d2 = np.abs(np.diff(q, n=2, axis=0))[ok[2:]]
    assert np.all(d2 <= 1.05 * LIM.acceleration * dt**2)
    d3 = np.abs(np.diff(q, n=3, axis=0))[ok[3:] & ok[2:-1]]
    assert np.all(d3 <= 1.05 * LIM.jerk * dt**3)


runner = CliRunner()


def test_execute_cli_on_the_simulator(plan_json: Path, tmp_path: Path) -> None:
    log = tmp_path / "exec.csv"
    res = runner.invoke(app, ["execute", str(plan_json), "--adapter", "sim", "--cycle-ms",
                              "4", "--log", str(log), "--dwell-scale", "0.2", "--quiet", "--no-cell"])  # fmt: skip
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["completed"] and summary["viewpoints"] == 2
    assert summary["max_viewpoint_error_deg"] < 0.01
    head = log.read_text().splitlines()[0]
    assert head.startswith("recv_s,send_s,ipoc,delay,plan_t_s")


def test_execute_cli_refuses_an_out_of_limit_csv_with_one_line(tmp_path: Path) -> None:
    csv = tmp_path / "fast.csv"
    rows = ["t_s," + ",".join(f"q{i + 1}_rad" for i in range(6))]
    for k in range(3):
        q = HOME + np.array([0.3 * k, 0, 0, 0, 0, 0])
        rows.append(",".join(str(x) for x in [0.05 * k, *q]))
    csv.write_text("\n".join(rows) + "\n")
    res = runner.invoke(app, ["execute", str(csv), "--adapter", "sim", "--quiet"])
    assert res.exit_code == 1
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "velocity limit" in lines[0] and "nothing was sent" in lines[0]


@pytest.mark.parametrize(
    ("args", "flag"),
    [(["--cycle-ms", "8"], "--cycle-ms"), (["--adapter", "ros"], "--adapter"),
     (["--legs", "1-2"], "--legs"), (["--legs", "2:9"], "--legs"),
     (["--bind", "nohost"], "--bind"), (["--ipoc-step", "5"], "--ipoc-step"),
     (["--stale-timeout-s", "0"], "--stale-timeout-s"),
     (["--max-following-error-rad", "0"], "--max-following-error-rad")],
)  # fmt: skip
def test_execute_cli_bad_flags_exit_2(plan_json: Path, args: list[str], flag: str) -> None:
    res = runner.invoke(app, ["execute", str(plan_json), "--quiet", "--no-cell", *args])
    assert res.exit_code == 2, res.output
    assert flag in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_rsi_sim_cli_bad_flags_exit_2() -> None:
    for args, flag in ((["--drop", "3"], "--drop"), (["--start-deg", "1,2"], "--start-deg"),
                       (["--target", "x"], "--target")):  # fmt: skip
        res = runner.invoke(app, ["rsi-sim", *args])
        assert res.exit_code == 2 and flag in res.stderr


def test_udp_server_rejects_garbage_and_holds(plan_json: Path) -> None:
    from service.robot.execution import ExecutionStopped
    from service.robot.rsi_xml import format_rob, parse_sen

    traj, trig = load_plan(plan_json, LIM, dwell_scale=0.5)
    ready = threading.Event()
    port: list[int] = []
    out: dict[str, object] = {}
    opts = RsiOptionsModel(cycle_ms=12, stale_timeout_s=0.3)
    adapter = RsiAdapter(LIM, opts, ("127.0.0.1", 0), lambda a: (port.append(a[1]), ready.set()))

    def run() -> None:
        try:
            out["report"] = adapter.execute(traj, trig)
        except ExecutionStopped as err:
            out["error"] = err

    th = threading.Thread(target=run, daemon=True)
    th.start()
    assert ready.wait(10)
    q = HOME.copy()
    aks = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(2.0)
        for k in range(60):
            if 20 <= k < 23:
                s.sendto(b"<Rob TYPE='KUKA'><AIPos A1='1'", ("127.0.0.1", port[0]))
                continue
            s.sendto(format_rob(5000 + 12 * k, q, q, 0), ("127.0.0.1", port[0]))
            sen = parse_sen(s.recv(4096))
            assert sen.ipoc == 5000 + 12 * k  # every answer echoes its packet's IPOC
            aks.append(sen.ak_rad)
            q = HOME + sen.ak_rad
            time.sleep(0.012)
    th.join(10)
    err = out.get("error")
    assert isinstance(err, ExecutionStopped) and "3 malformed packets" in str(err)
    held = np.array(aks[20:])
    assert np.ptp(held, axis=0).max() == 0.0  # after the stop: the same correction, no motion
    assert np.abs(np.array(aks[:20])).max() > 0  # it had been moving


def _far_cell():
    """A cell whose table, fixture and part stand 3 m away: every leg of plan_model() is free."""
    import trimesh

    from api_schemas.robot import BoxModel, CellSpecModel
    from planning.cell import build_cell
    from planning.parts import Part

    mesh = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    n = len(mesh.faces)
    part = Part("cube", mesh, np.zeros(n, np.int64), ("cube",), np.full(n, 0.003))
    spec = CellSpecModel(
        table=BoxModel(name="table", centre_m=(3.0, 0.0, 0.15), size_m=(0.3, 0.3, 0.3)),
        fixture=BoxModel(name="fixture", centre_m=(3.0, 0.0, 0.35), size_m=(0.05, 0.05, 0.1)),
        keep_out=(),
    )
    return build_cell(ROBOT, part, spec=spec)


def test_retiming_in_the_plans_cell_blends_the_via_points_and_checks_them() -> None:
    from planning.timing import time_parameterise

    cell = _far_cell()
    model = plan_model()
    paths = [np.asarray(leg.waypoints_rad) for leg in model.legs]
    timed = time_parameterise(paths, LIM, cell=cell, dwell=DWELL, options=model.options.timing)
    stored = model.model_copy(
        update={
            "segment_durations_s": [s.duration_s for s in timed.segments],
            "segment_kinds": [s.kind for s in timed.segments],
        }
    )
    blended, trig = plan_trajectory(stored, LIM, cell=cell)
    stopping, trig_stop = plan_trajectory(stored, LIM)
    # the via point of leg 0 is passed at speed in the cell, stopped at without it
    assert trig.windows[0].arrive_s < trig_stop.windows[0].arrive_s - 0.05
    moves = [s.duration_s for s in blended.segments if s.kind == "move"]
    np.testing.assert_allclose(
        moves, [s.duration_s for s in timed.segments if s.kind == "move"], atol=1e-12
    )
    assert blended.duration_s < stopping.duration_s
    # a plan whose stored moves this cell does not reproduce is refused, not silently changed
    other = stored.model_copy(
        update={"segment_durations_s": [d * 1.1 for d in stored.segment_durations_s]}
    )
    with pytest.raises(RobotAdapterError, match="another cell"):
        plan_trajectory(other, LIM, cell=cell)


@pytest.mark.slow
def test_krl_and_execute_rebuild_the_plan_in_its_own_cell(tmp_path: Path) -> None:
    """A plan timed in the default cell (the bicycle frame at its default placement): ``krl``
    writes all five controller files from it, ``execute`` streams the planned moves (blended
    via points, not exact stops); a plan that cell does not reproduce is refused by both."""
    import xml.etree.ElementTree as ET

    from planning.cell import build_cell
    from planning.parts import demo_part
    from planning.timing import time_parameterise

    cell = build_cell(ROBOT, demo_part("bicycle-frame"))
    model = plan_model()
    paths = [np.asarray(leg.waypoints_rad) for leg in model.legs]
    timed = time_parameterise(paths, LIM, cell=cell, dwell=DWELL, options=model.options.timing)
    stored = model.model_copy(update={
        "segment_durations_s": [s.duration_s for s in timed.segments],
        "segment_kinds": [s.kind for s in timed.segments],
    })  # fmt: skip
    plan = tmp_path / "plan.json"
    plan.write_text(stored.model_dump_json())
    res = runner.invoke(app, ["krl", str(plan), "--out", str(tmp_path / "krl"), "--port", "49200"])
    assert res.exit_code == 0, res.output
    names = json.loads(res.stdout.strip().splitlines()[-1])["files"]
    assert names == ["THERMOPLAN.dat", "THERMOPLAN.src", "THERMOPLAN_RSI.rsi.xml",
                     "THERMOPLAN_RSI.src", "THERMOPLAN_RSI_ethernet.xml"]  # fmt: skip
    raw = (tmp_path / "krl" / "THERMOPLAN_RSI_ethernet.xml").read_bytes()
    assert b"\r\n" in raw and ET.fromstring(raw).findtext("CONFIG/PORT") == "49200"
    assert b"$TOOL = {" in (tmp_path / "krl" / "THERMOPLAN.src").read_bytes()
    log = tmp_path / "exec.csv"
    res = runner.invoke(app, ["execute", str(plan), "--adapter", "sim", "--quiet",
                              "--dwell-scale", "0.1", "--log", str(log)])  # fmt: skip
    assert res.exit_code == 0, res.output
    moves = sum(s.duration_s for s in timed.segments if s.kind == "move")
    plan_t = np.loadtxt(log, delimiter=",", skiprows=1, usecols=4)
    dwells = 2 * 0.1 * (DWELL.cold_frames_s + DWELL.pulse_s + DWELL.cooling_s + DWELL.settle_s)
    assert plan_t.max() == pytest.approx(moves + dwells, abs=0.013)  # the planned moves
    other = tmp_path / "other.json"
    other.write_text(stored.model_copy(update={
        "segment_durations_s": [d * 1.1 for d in stored.segment_durations_s]}).model_dump_json())  # fmt: skip
    res = runner.invoke(app, ["krl", str(other), "--out", str(tmp_path / "x")])
    assert res.exit_code == 1 and "another cell" in res.stderr
    res = runner.invoke(app, ["execute", str(other), "--adapter", "sim", "--quiet"])
    assert res.exit_code == 2 and "--no-cell" in res.stderr
