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
from service.robot.plan_sampler import PlanSampler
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
    kw.setdefault("ipoc_step", cycle_ms)  # stated: the plan starts with the second packet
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


def _controller_side_ok(ctrl: object, cycle_ms: int) -> None:
    """Steps within v_max x cycle on every cycle; the second difference within 1.05 x a_max x
    cycle^2 on every cycle whose set point came from an applied answer (a cycle without one
    is the controller's own HOLDON)."""
    log = ctrl.log_array()  # type: ignore[attr-defined]
    q, late = log[:, 1:7], log[:, 8]
    dt = cycle_ms / 1000
    assert np.all(np.abs(np.diff(q, axis=0)) <= LIM.velocity * dt * (1 + 1e-9))
    d2 = np.abs(np.diff(q, n=2, axis=0))[late[2:] == 0]
    assert np.all(d2 <= 1.05 * LIM.acceleration * dt * dt)


@pytest.mark.parametrize(
    "scenario",
    [SimScenario(drop=((5, 60), (1, 130))), SimScenario(late=((3, 80),)),
     SimScenario(late=((1, 20), (1, 21), (1, 22)), drop=((2, 150),))],
    ids=["dropped", "late", "both"],
)  # fmt: skip
def test_missing_and_late_packets_resume_along_the_path_without_a_jump(
    scenario: SimScenario,
) -> None:
    adapter, report = _run(12, scenario)
    assert report.completed  # type: ignore[attr-defined]
    faults = sum(n for n, _ in scenario.drop + scenario.late)
    assert report.paused_cycles == faults  # type: ignore[attr-defined]
    assert report.capped_steps == 0  # type: ignore[attr-defined]
    ctrl = adapter.controller
    assert ctrl is not None and ctrl.late == faults and ctrl.limited == 0
    _controller_side_ok(ctrl, 12)
    # every command is the plan's own position at the (re-timed) plan time it was sent for
    # (within the plan sampler's third-order expansion from a quarter-cycle grid)
    a = report.log.array()  # type: ignore[attr-defined]
    np.testing.assert_allclose(a[:, 8:14], TRAJ.evaluate(a[:, 4])[0], atol=1e-7)
    assert max(report.viewpoint_errors_rad.values()) < np.radians(0.01)  # type: ignore[attr-defined]


def test_ipoc_gaps_and_delay_say_which_cycles_the_controller_held() -> None:
    s = RsiStreamer(TRAJ, TRIG, LIM, RsiOptionsModel(cycle_ms=12, ipoc_step=12))
    q = TRAJ.evaluate(np.zeros(1))[0][0]
    ipocs = [100, 112, 124, 136, 148, 184, 196, 196, 208]
    delays = [0, 0, 0, 1, 1, 3, 3, 4, 4]
    # 136: our answer to 124 came late (Delay +1, no gap); 184: two packets lost (gap of 3
    # cycles, Delay +2); the second 196: a repeat after a timeout (Delay +1)
    for k, (ipoc, d) in enumerate(zip(ipocs, delays, strict=True)):
        s.on_packet(format_rob(ipoc, q, q, d), 0.012 * k)
    held = s.log.array()[:, 5]
    np.testing.assert_array_equal(held, [0, 0, 0, 1, 0, 2, 0, 1, 0])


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
    with pytest.raises(RobotAdapterError, match="max_approach_rad"):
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


def test_the_plan_sampler_gives_the_trajectory_at_fractional_cycles() -> None:
    """Against the trajectory's own evaluation (approach move, then the plan): within the
    stated third-order bound, |jerk step| x (cycle / 8)^3 / 6 per jerk switch."""
    dt = 0.004
    start = TRAJ.evaluate(np.zeros(1))[0][0]
    move = time_parameterise(np.array([start + 0.01, start]), LIM)
    shift = int(np.ceil(move.duration_s / dt - 1e-9))
    sampler = PlanSampler(TRAJ, dt, move, shift)
    s = np.random.default_rng(5).uniform(0, shift + TRAJ.duration_s / dt, 3000)
    got = np.array([sampler.at(x) for x in s])
    t = (s - shift) * dt
    want = np.where((s < shift)[:, None], move.evaluate(s * dt)[0], TRAJ.evaluate(t)[0])
    bound = 2 * 2 * LIM.jerk * (dt / 8) ** 3 / 6  # two switches may share a cycle
    assert np.all(np.abs(got - want) <= bound + 1e-12)
    k = np.arange(shift, shift + 50)
    exact = np.array([sampler.at(float(x)) for x in k])
    np.testing.assert_array_equal(exact, TRAJ.evaluate((k - shift) * dt)[0])
