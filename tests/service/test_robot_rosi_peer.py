"""The streamer against an independent controller stand-in that follows the ROS-Industrial
conventions (``kuka_rsi_simulator`` and ``kuka_rsi_hw_interface`` of ros-industrial/
kuka_experimental): IPOC +1 per cycle from 0, absolute corrections added to the start
position (``ASPos`` = that start, as the simulator sends it), ``Delay`` = late answers so far,
its own XML (ElementTree, ``str(float)`` degrees) and HOLDON on a cycle without an answer.
Faults injected: lost packets, bursts, late answers, a correction mode it does not use.
Nothing from ``service.robot`` is used to build or read its packets."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from api_schemas.kinds.execute import RsiOptionsModel
from api_schemas.motion import DwellModel
from planning.robot import load_robot
from planning.timing import Trajectory, time_parameterise
from service.robot.execution import ExecutionStopped, Triggers
from service.robot.plan_io import triggers_for
from service.robot.streamer import RsiStreamer

ROBOT = load_robot("kr16_2")
LIM = ROBOT.limits
HOME = np.asarray(ROBOT.home)
DWELL = DwellModel(cold_frames_s=0.05, pulse_s=0.1, cooling_s=0.15, settle_s=0.05)


def _plan() -> tuple[Trajectory, Triggers]:
    """home -> two viewpoints (one leg through a via point) -> home: fast moves on all axes."""
    v1 = HOME + np.array([0.6, 0.3, -0.25, 0.9, 0.4, 2.0])
    v2 = HOME + np.array([-0.5, 0.15, 0.2, -0.8, -0.35, -1.5])
    legs = [np.array([HOME, HOME + np.array([0.3, 0.35, 0, 0.4, 0, 1.0]), v1]),
            np.array([v1, v2]), np.array([v2, HOME])]  # fmt: skip
    traj = time_parameterise(legs, LIM, dwell=DWELL)
    return traj, triggers_for(traj, [0, 1], DWELL)


TRAJ, TRIG = _plan()
START = TRAJ.evaluate(np.zeros(1))[0][0]
END = TRAJ.evaluate(np.array([TRAJ.duration_s]))[0][0]


class RosiPeer:
    """A controller the ROS-I way (see the module docstring); ``sp`` its set point, deg."""

    def __init__(self, start_rad: np.ndarray, mode: str = "absolute", step: int = 1,
                 watchdog: int = 100) -> None:  # fmt: skip
        self.initial = np.degrees(start_rad)
        self.sp = self.initial.copy()
        self.mode, self.step, self.watchdog = mode, step, watchdog
        self.ipoc, self.delay, self.late_run = 0, 0, 0
        self.finished = self.stopped = False
        self.sps = [self.sp.copy()]  # set point after every cycle, deg
        self.applied = [True]  # did that cycle's set point come from an answer
        self.answers: list[bytes] = []

    def packet(self) -> bytes:
        root = ET.Element("Rob", {"TYPE": "KUKA"})
        zeros = dict.fromkeys("XYZABC", "0.0")
        ET.SubElement(root, "RIst", zeros)
        ET.SubElement(root, "RSol", zeros)
        ET.SubElement(root, "AIPos", {f"A{i + 1}": str(v) for i, v in enumerate(self.sp)})
        ET.SubElement(root, "ASPos", {f"A{i + 1}": str(v) for i, v in enumerate(self.initial)})
        ET.SubElement(root, "Delay", {"D": str(self.delay)})
        ET.SubElement(root, "IPOC").text = str(self.ipoc)
        return ET.tostring(root)

    def cycle(self, answer: bytes | None) -> None:
        """End the cycle with ``answer`` (None: none in time: hold, count it late)."""
        ok = False
        if answer is not None:
            self.answers.append(answer)
            root = ET.fromstring(answer)
            ok = int(root.findtext("IPOC", "-1")) == self.ipoc
        if ok:
            ak = np.array([float(root.find("AK").get(f"A{i + 1}")) for i in range(6)])  # type: ignore[union-attr]
            self.sp = (self.initial if self.mode == "absolute" else self.sp) + ak
            self.finished = root.findtext("Finished", "0") == "1"
            self.late_run = 0
        else:
            self.delay += 1
            self.late_run += 1
            self.stopped = self.late_run >= self.watchdog
        self.sps.append(self.sp.copy())
        self.applied.append(ok)
        self.ipoc += self.step


def drive(streamer: RsiStreamer, peer: RosiPeer, dt: float, drop: set[int] = frozenset(),
          late: set[int] = frozenset(), max_cycles: int = 400_000) -> None:  # fmt: skip
    """Run the session on a virtual clock until the streamer or the peer ends it."""
    n = 0
    while not (streamer.done or peer.finished or peer.stopped) and n < max_cycles:
        data = peer.packet()
        if n in drop:
            peer.cycle(None)
        else:
            reply = streamer.on_packet(data, n * dt)
            peer.cycle(None if reply is None or n in late else reply)
        n += 1
    if not streamer.done:
        streamer.on_silence(n * dt + streamer.stale_timeout_s)


def limits_on_the_controller(peer: RosiPeer, dt: float) -> tuple[float, float]:
    """(largest step / (v_max dt), largest second difference / (a_max dt^2)) of the set
    points, the latter over the cycles whose set point came from an answer."""
    q = np.radians(np.array(peer.sps))
    ok = np.array(peer.applied)
    step = (np.abs(np.diff(q, axis=0)) / (LIM.velocity * dt)).max()
    d2 = np.abs(np.diff(q, n=2, axis=0))[ok[2:]] / (LIM.acceleration * dt * dt)
    return float(step), float(d2.max())


def jerk_on_the_controller(peer: RosiPeer, dt: float) -> float:
    """Largest third difference of the set points / (jerk limit x dt^3), over the cycles
    whose set point and the one before came from answers. A held cycle is the controller's
    own velocity step (HOLDON: nothing sent can undo it); the two differences that straddle
    it are left out, every later one counts: the restart must begin as from rest."""
    q = np.radians(np.array(peer.sps))
    ok = np.array(peer.applied)
    d3 = np.abs(np.diff(q, n=3, axis=0))[ok[3:] & ok[2:-1]] / (LIM.jerk * dt**3)
    return float(d3.max())


def _streamer(cycle_ms: int, **kw: object) -> RsiStreamer:
    return RsiStreamer(TRAJ, TRIG, LIM, RsiOptionsModel(cycle_ms=cycle_ms, **kw))  # type: ignore[arg-type]


@pytest.mark.parametrize("cycle_ms", [12, 4])
def test_the_ros_i_peer_runs_the_plan_to_completion(cycle_ms: int) -> None:
    dt = cycle_ms / 1000
    streamer, peer = _streamer(cycle_ms), RosiPeer(START)
    drive(streamer, peer, dt)
    report = streamer.finish()
    assert report.completed and peer.finished and not peer.stopped
    assert report.ipoc_step == 1  # learned from its packets
    assert peer.delay == 0  # every packet answered in its cycle, with its own IPOC
    assert all(f"<IPOC>{k}</IPOC>".encode() in a for k, a in enumerate(peer.answers))
    assert np.abs(peer.sp - np.degrees(END)).max() < 1e-5  # final joint error, deg
    step, d2 = limits_on_the_controller(peer, dt)
    assert step <= 1 + 1e-9 and d2 <= 1.05
    assert jerk_on_the_controller(peer, dt) <= 1.05
    assert set(report.viewpoint_errors_rad) == {0, 1}
    assert max(report.viewpoint_errors_rad.values()) < np.radians(1e-4)
    assert sum(a.count(b"<Finished>1</Finished>") for a in peer.answers) >= 1
    assert not any(b"<Finished>1" in a for a in peer.answers[:-1] if b'O2="1"' in a)


@pytest.mark.parametrize("cycle_ms", [12, 4])
@pytest.mark.parametrize("fault", ["loss 1 %", "loss 10 %", "burst 30", "late 10 %"])
def test_faults_degrade_smoothly_and_complete(cycle_ms: int, fault: str) -> None:
    dt = cycle_ms / 1000
    rng = np.random.default_rng(23)
    nominal = round(TRAJ.duration_s / dt)
    if fault == "burst 30":
        hit = set(range(nominal // 3, nominal // 3 + 30))  # mid-move (first leg)
    else:  # over the first leg's fast motion (each restart is slow: keeps the test short)
        share = 0.01 if "1 %" in fault else 0.10
        span = np.arange(nominal // 8, nominal // 2)
        hit = {int(k) for k in span[rng.random(len(span)) < share]}
        hit |= {int(k) for k in rng.choice(span, 3, replace=False)}
    drop, late = (hit, set()) if fault.startswith(("loss", "burst")) else (set(), hit)
    streamer, peer = _streamer(cycle_ms), RosiPeer(START)
    drive(streamer, peer, dt, drop=drop, late=late)
    report = streamer.finish()
    assert report.completed and peer.finished and not peer.stopped
    assert 0 < report.paused_cycles <= peer.delay  # (not counted: the final hold)
    assert report.capped_steps == 0
    step, d2 = limits_on_the_controller(peer, dt)
    assert step <= 1 + 1e-9, fault
    assert d2 <= 1.05, fault
    assert jerk_on_the_controller(peer, dt) <= 1.05, fault
    assert np.abs(peer.sp - np.degrees(END)).max() < 1e-5
    assert max(report.viewpoint_errors_rad.values()) < np.radians(1e-4)
    if fault == "burst 30":
        warn = [e for e in report.events if e.kind == "warning"]
        assert len(warn) == 1 and "held its set point for 30 cycles" in warn[0].detail


def test_a_burst_beyond_the_watchdog_stops_on_both_sides() -> None:
    streamer, peer = _streamer(12), RosiPeer(START)
    nominal = round(TRAJ.duration_s / 0.012)
    drive(streamer, peer, 0.012, drop=set(range(nominal // 3, nominal // 3 + 150)))
    assert peer.stopped and not peer.finished
    with pytest.raises(ExecutionStopped, match=r"stale stream: no packet for 1\.2 s"):
        streamer.finish()


@pytest.mark.parametrize(("ours", "theirs"), [("relative", "absolute"), ("absolute", "relative")])
def test_a_correction_mode_mismatch_stops_within_a_second(ours: str, theirs: str) -> None:
    dt = 0.012
    streamer, peer = _streamer(12, mode=ours), RosiPeer(START, mode=theirs)
    drive(streamer, peer, dt)
    with pytest.raises(ExecutionStopped, match="following error") as info:
        streamer.finish()
    report = info.value.report
    assert report is not None and not report.completed
    cmd = report.log.array()[:, 8:14]
    moving = np.flatnonzero(np.abs(cmd - cmd[0]).max(axis=1) > 1e-9)
    t_move = report.log.array()[moving[0], 0]
    stop = next(e for e in report.events if e.kind == "stopped")
    assert stop.wall_time_s - t_move < 1.0
    assert not any(b"<Finished>1" in a for a in peer.answers)  # a stop never says Finished
    step, _ = limits_on_the_controller(peer, dt)
    if theirs == "absolute":  # (a relative controller integrates absolute AKs: no bound)
        assert step <= 1 + 1e-9


def test_an_unusable_ipoc_step_stops_before_any_motion_with_the_reason() -> None:
    streamer, peer = _streamer(12), RosiPeer(START, step=5)
    drive(streamer, peer, 0.012)
    with pytest.raises(ExecutionStopped, match=r"neither 1 .* nor the cycle 12 ms.*--ipoc-step"):
        streamer.finish()
    assert np.abs(np.array(peer.sps) - peer.initial).max() == 0.0
    assert not any(b"<Finished>1" in a for a in peer.answers)


def test_a_stated_step_the_controller_does_not_use_is_named() -> None:
    streamer, peer = _streamer(12, ipoc_step=12), RosiPeer(START, step=1)
    drive(streamer, peer, 0.012)
    with pytest.raises(ExecutionStopped, match=r"IPOC advanced by 1 .*--ipoc-step"):
        streamer.finish()
    step, d2 = limits_on_the_controller(peer, 0.012)
    assert step <= 1 + 1e-9 and d2 <= 1.05


def test_a_kr_c4_step_is_learned_as_the_cycle() -> None:
    streamer, peer = _streamer(4), RosiPeer(START, step=4)
    drive(streamer, peer, 0.004)
    assert streamer.finish().ipoc_step == 4 and peer.finished
