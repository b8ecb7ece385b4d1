"""RSI streaming safety on the in-process simulator: tracking, pauses, stops, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.kinds.execute import RsiOptionsModel
from api_schemas.motion import DwellModel
from planning.robot import load_robot
from planning.timing import Trajectory, time_parameterise
from service.errors import RobotAdapterError
from service.robot.execution import ExecutionEvent, ExecutionStopped, Triggers
from service.robot.plan_io import SampledTrajectory, triggers_for
from service.robot.rsi_xml import format_rob, parse_sen
from service.robot.sim import SimAdapter, SimScenario
from service.robot.streamer import RsiStreamer

ROBOT = load_robot("kr16_2")
LIM = ROBOT.limits
HOME = np.asarray(ROBOT.home)
DWELL = DwellModel(cold_frames_s=0.1, pulse_s=0.2, cooling_s=0.3, settle_s=0.05)


def _plan() -> tuple[Trajectory, Triggers]:
    """home -> viewpoint 4 (via a bend) -> viewpoint 9 -> home, with dwells."""
    v4 = HOME + np.array([0.5, 0.3, -0.2, 0.4, 0.2, 1.0])
    v9 = HOME + np.array([-0.3, 0.1, 0.1, -0.5, -0.3, -0.8])
    legs = [np.array([HOME, HOME + np.array([0.25, 0.3, 0, 0, 0, 0.5]), v4]), np.array([v4, v9]),
            np.array([v9, HOME])]  # fmt: skip
    traj = time_parameterise(legs, LIM, dwell=DWELL)
    return traj, triggers_for(traj, [4, 9], DWELL)


TRAJ, TRIG = _plan()


def _run(
    cycle_ms: int = 12, scenario: SimScenario | None = None, **kw: object
) -> tuple[SimAdapter, object]:
    adapter = SimAdapter(LIM, RsiOptionsModel(cycle_ms=cycle_ms, **kw), scenario)  # type: ignore[arg-type]
    return adapter, adapter.execute(TRAJ, TRIG)


def _steps_ok(q: np.ndarray, cycle_ms: int) -> bool:
    step = np.abs(np.diff(q, axis=0)).max(axis=0)
    return bool(np.all(step <= LIM.velocity * cycle_ms / 1000 * (1 + 1e-9)))


@pytest.mark.parametrize("cycle_ms", [4, 12])
@pytest.mark.parametrize("mode", ["absolute", "relative"])
def test_round_trip_tracks_the_plan(cycle_ms: int, mode: str) -> None:
    adapter, report = _run(cycle_ms, mode=mode)
    assert report.completed and report.stop_reason == "completed"  # type: ignore[attr-defined]
    ctrl = adapter.controller
    assert ctrl is not None and ctrl.finished and ctrl.late == 0 and ctrl.limited == 0
    log = ctrl.log_array()
    q = log[:, 1:7]
    # camera and lamp outputs high exactly over the planned windows
    t = (log[:, 7] - log[0, 7]) / 1000
    for col, key in ((11, "capture"), (10, "lamp")):
        on = t[log[:, col] == 1]
        spans = [(w.capture_start_s, w.capture_stop_s) if key == "capture" else
                 (w.lamp_on_s, w.lamp_off_s) for w in TRIG.windows]  # fmt: skip
        assert len(on) == sum(round((b - a) / (cycle_ms / 1000)) for a, b in spans)
        assert all(any(a - 1e-9 <= x < b + cycle_ms / 1000 for a, b in spans) for x in on)
    assert set(report.viewpoint_errors_rad) == {4, 9}  # type: ignore[attr-defined]
    assert max(report.viewpoint_errors_rad.values()) < np.radians(0.01)  # type: ignore[attr-defined]
    assert _steps_ok(q, cycle_ms)
    # the plan's own samples, cycle by cycle, are what the robot executed
    planned, _, _, _ = TRAJ.evaluate(np.arange(len(q)) * cycle_ms / 1000)
    np.testing.assert_allclose(q, planned, atol=1e-7)
    # final hold: at least 0.5 s standing still at the end
    hold = int(np.ceil(0.5 / (cycle_ms / 1000)))
    assert np.ptp(q[-hold:], axis=0).max() == 0.0
    np.testing.assert_allclose(q[-1], HOME, atol=1e-7)


def test_every_answer_echoes_its_ipoc_and_absolute_ak() -> None:
    s = RsiStreamer(TRAJ, TRIG, LIM, RsiOptionsModel(cycle_ms=4))
    q0 = TRAJ.evaluate(np.zeros(1))[0][0]
    q = q0.copy()
    for k in range(400):
        ipoc = 1000 + 4 * k
        sen = parse_sen(s.on_packet(format_rob(ipoc, q, q, 0), k * 0.004) or b"")
        assert sen.ipoc == ipoc
        q = q0 + sen.ak_rad  # absolute: AK relative to the first AIPos
    planned = TRAJ.evaluate(np.array([399 * 0.004]))[0][0]
    np.testing.assert_allclose(q, planned, atol=1e-7)


def _cmd_without_pauses(report: object) -> np.ndarray:
    a = report.log.array()  # type: ignore[attr-defined]
    rows = a[(a[:, 7] == 0) & (a[:, 5] == 0)]
    return rows[:, 8:14]


@pytest.mark.parametrize(
    "scenario",
    [SimScenario(drop=((5, 60), (1, 130))), SimScenario(late=((3, 80),)),
     SimScenario(late=((1, 20), (1, 21), (1, 22)), drop=((2, 150),))],
    ids=["dropped", "late", "both"],
)  # fmt: skip
def test_missing_and_late_packets_pause_the_clock_without_a_jump(scenario: SimScenario) -> None:
    _, nominal = _run(12)
    adapter, report = _run(12, scenario)
    assert report.completed  # type: ignore[attr-defined]
    faults = sum(n for n, _ in scenario.drop + scenario.late)
    assert report.paused_cycles >= faults  # type: ignore[attr-defined]
    assert report.capped_steps == 0  # type: ignore[attr-defined]
    ctrl = adapter.controller
    assert ctrl is not None and ctrl.late == faults
    assert _steps_ok(ctrl.log_array()[:, 1:7], 12)
    # pause and resume: the commands on the cycles the clock ran are exactly the nominal ones
    # (nothing skipped to catch up with wall time); the paused ones only repeat a command
    resumed = _cmd_without_pauses(report)
    full = _cmd_without_pauses(nominal)
    n = min(len(resumed), len(full))
    np.testing.assert_array_equal(resumed[:n], full[:n])
    assert max(report.viewpoint_errors_rad.values()) < np.radians(0.01)  # type: ignore[attr-defined]


def test_growing_delay_and_late_arrival_pause() -> None:
    s = RsiStreamer(TRAJ, TRIG, LIM, RsiOptionsModel(cycle_ms=12))
    q = TRAJ.evaluate(np.zeros(1))[0][0]
    times = [0, 0.012, 0.024, 0.036, 0.048, 0.09, 0.102, 0.114]  # 0.09: arrives 3.5 cycles late
    delays = [0, 0, 0, 1, 1, 1, 1, 1]  # the controller counted a late answer at cycle 3
    for k, (t, d) in enumerate(zip(times, delays, strict=True)):
        s.on_packet(format_rob(100 + 12 * k, q, q, d), t)
    paused = s.log.array()[:, 5]
    np.testing.assert_array_equal(paused, [1, 0, 0, 1, 0, 1, 0, 0])


def test_malformed_packets_stop_with_a_zero_velocity_hold() -> None:
    with pytest.raises(ExecutionStopped, match="3 malformed packets in a row") as info:
        _run(12, SimScenario(malformed=((3, 70),)))
    report = info.value.report
    assert report is not None and not report.completed
    a = report.log.array()
    assert a[:, 7].sum() == 3
    after = a[(a[:, 0] > a[a[:, 7] == 1][-1, 0]) & (a[:, 7] == 0)]
    assert len(after) >= int(0.5 / 0.012)  # held >= 0.5 s
    assert np.ptp(after[:, 8:14], axis=0).max() == 0.0  # zero velocity: the command stays


def test_isolated_malformed_packets_are_survived() -> None:
    _, report = _run(12, SimScenario(malformed=((2, 70), (1, 200))))
    assert report.completed and report.malformed_packets == 3  # type: ignore[attr-defined]


def test_stale_stream_stops() -> None:
    with pytest.raises(ExecutionStopped, match="stale stream"):
        _run(12, SimScenario(stale_after=100))


def test_controller_late_limit_ends_the_stream() -> None:
    with pytest.raises(ExecutionStopped, match="stale stream"):
        _run(12, SimScenario(late=((20, 50),), max_late=10))


def test_cancel_ramps_down_on_the_path_then_holds() -> None:
    events: list[ExecutionEvent] = []
    seen = {"vp": False}

    def progress(e: ExecutionEvent) -> None:
        events.append(e)
        seen["vp"] |= e.kind == "segment_started" and e.index == 1

    adapter = SimAdapter(LIM, RsiOptionsModel(cycle_ms=12))
    report = adapter.execute(TRAJ, TRIG, progress, cancel=lambda: seen["vp"])
    assert not report.completed and report.stop_reason == "cancelled"
    assert [e.kind for e in events][-1] == "stopped"
    ctrl = adapter.controller
    assert ctrl is not None
    q = ctrl.log_array()[:, 1:7]
    assert _steps_ok(q, 12)
    speed = np.abs(np.diff(q, axis=0)).max(axis=1)
    stop = next(i for i, e in enumerate(events) if e.kind == "stopped")
    assert stop >= 0
    assert np.all(speed[-int(0.5 / 0.012) :] == 0.0)  # held still at the end
    assert q[-1].tolist() != HOME.tolist()  # stopped on the way, not at the end


def test_out_of_limit_trajectories_are_refused_before_anything_is_sent() -> None:
    far = np.array(LIM.upper) + 0.05
    far[1:] = HOME[1:]
    out = time_parameterise([np.array([HOME, HOME])], LIM)
    fast = SampledTrajectory(
        np.array([0.0, 0.1]), np.array([HOME, HOME + np.array([0.5, 0, 0, 0, 0, 0])])
    )
    t = np.linspace(0, 1, 101)
    jerky = SampledTrajectory(
        t, HOME + np.outer(np.where(t > 0.5, t - 0.5, 0), [2.0, 0, 0, 0, 0, 0])
    )
    for traj, why in ((fast, "velocity limit"), (jerky, "accelerates")):
        adapter = SimAdapter(LIM, RsiOptionsModel(cycle_ms=4))
        with pytest.raises(RobotAdapterError, match=why):
            adapter.execute(traj, Triggers())
        assert adapter.controller is None  # no packet ever answered
    beyond = SampledTrajectory(np.array([0.0, 10.0]), np.array([HOME, HOME]) * 0 + far)
    with pytest.raises(RobotAdapterError, match="A1 reaches"):
        SimAdapter(LIM).execute(beyond, Triggers())
    assert out.duration_s >= 0


def test_start_offset_gets_an_approach_or_is_refused() -> None:
    start = TRAJ.evaluate(np.zeros(1))[0][0] + np.radians([1.5, -1.0, 0, 0, 0.5, 0])
    adapter, report = _run(12, SimScenario(start_q=tuple(start)))
    assert report.completed  # type: ignore[attr-defined]
    q = adapter.controller.log_array()[:, 1:7]  # type: ignore[union-attr]
    np.testing.assert_allclose(q[0], start, atol=1e-7)
    assert _steps_ok(q, 12)
    assert max(report.viewpoint_errors_rad.values()) < np.radians(0.01)  # type: ignore[attr-defined]
    with pytest.raises(RobotAdapterError, match="max_approach_deg"):
        _run(12, SimScenario(start_q=tuple(start + np.radians(3.0))))


def test_events_arrive_in_plan_order() -> None:
    events: list[ExecutionEvent] = []
    SimAdapter(LIM, RsiOptionsModel(cycle_ms=12)).execute(TRAJ, TRIG, events.append)
    vp = [(e.kind, e.index) for e in events if e.kind != "segment_started"]
    expect = [(k, v) for v in (4, 9) for k in ("viewpoint_reached", "capture_started", "lamp_on",
              "lamp_off", "capture_stopped")]  # fmt: skip
    assert vp == expect
    seg = [e.index for e in events if e.kind == "segment_started"]
    assert seg == list(range(len(TRAJ.segments)))
    cap = [e for e in events if e.kind == "capture_started"]
    for e, w in zip(cap, TRIG.windows, strict=True):
        assert abs(e.plan_time_s - w.capture_start_s) <= 0.012
        assert np.max(np.abs(np.array(e.q_rad) - w.q_rad)) < np.radians(0.01)
