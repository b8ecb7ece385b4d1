"""The RSI streaming state machine: one controller packet in, one answer out (no sockets).

The plan is sampled once on the controller cycle. The IPOC step (1 or the cycle in ms) is
stated or learned from the first packets (``service.robot.ipoc``; the robot holds still while
it is learned). Every packet then says how many controller cycles passed (IPOC) and how many
of our answers the controller missed (``Delay``); the controller held its set point in each
of those, and ``service.robot.pacing`` picks the next command on the planned path so that the
controller's set-point sequence keeps within the velocity, acceleration and jerk limits: after
a hold it re-accelerates from rest along the path, jerk-limited (never a jump, never a frozen
clock mid-move; each hold costs up to about a second: 0.8 s after the 30-packet burst).
A burst shorter than the stale timeout (default: the controller's watchdog, 100 cycles) is
resumed from.

Supervision: the axes the controller reports (``AIPos``) must stay within
``max_following_error_rad`` of the set points of the last ``following_lag_cycles`` cycles,
otherwise the run stops with a ``following error`` reason (a correction mode the controller
does not use shows up within a few cycles of motion). Every stop (cancel, following error,
malformed packets, an IPOC that stops making sense) decelerates along the path within the
limits and ends in a zero-velocity hold of ``hold_s``; only a completed run answers the
finish tag (``Finished=1``): after a safety stop the controller's watchdog ends RSI with an
error on its side too. Both socket adapters (``rsi``) and the simulator (``sim``) drive this.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from api_schemas.kinds.execute import RsiOptionsModel
from planning.robot import JointLimits
from planning.timing import time_parameterise
from service.errors import RobotAdapterError
from service.robot.execution import (
    EventKind,
    ExecutionEvent,
    ExecutionLog,
    ExecutionReport,
    ExecutionStopped,
    Progress,
    TrajectoryLike,
    Triggers,
)
from service.robot.ipoc import IpocClock, IpocMismatch
from service.robot.limits_check import check_samples, cycle_grid
from service.robot.pacing import PathPacer
from service.robot.plan_sampler import PlanSampler
from service.robot.rsi_xml import (
    MalformedPacket,
    RobPacket,
    format_sen,
    outputs_text,
    parse_rob,
)

__all__ = ["WARN_GAP_CYCLES", "RsiStreamer", "stale_timeout_s"]

_WAITING, _RUNNING, _STOPPING, _HOLDING, _FINISHING, _DONE = range(6)
_FINISH_ANSWERS = 10  # answers carrying the finish tag (one may be lost) before we end
WARN_GAP_CYCLES = 5  # a gap this long (cycles without an applied answer) is reported


def stale_timeout_s(options: RsiOptionsModel) -> float:
    """The stale-stream timeout, s: stated, or the controller's watchdog (cycles x cycle)."""
    if options.stale_timeout_s is not None:
        return float(options.stale_timeout_s)
    return options.watchdog_cycles * options.cycle_ms / 1000.0


class RsiStreamer:
    """Answers controller packets so that the robot follows ``trajectory``.

    Parameters
    ----------
    trajectory : TrajectoryLike
        Checked against ``limits`` here (``RobotAdapterError`` before anything is sent).
    triggers : Triggers
    limits : JointLimits
    options : RsiOptionsModel
    progress : callable(ExecutionEvent) or None
    cancel : callable() -> bool, or None
    adapter : str
        Name recorded in the report.
    """

    def __init__(
        self,
        trajectory: TrajectoryLike,
        triggers: Triggers,
        limits: JointLimits,
        options: RsiOptionsModel,
        progress: Progress | None = None,
        cancel: Callable[[], bool] | None = None,
        adapter: str = "rsi",
    ) -> None:
        self.options, self.limits, self.adapter = options, limits, adapter
        self.dt = options.cycle_ms / 1000.0
        self.stale_timeout_s = stale_timeout_s(options)
        self._trajectory = trajectory
        self._plan_grid = cycle_grid(trajectory, self.dt)
        check_samples(self._plan_grid, limits, self.dt, options.limit_tolerance)
        self._triggers = triggers
        self._progress = progress or (lambda event: None)
        self._cancel = cancel or (lambda: False)
        self._hold_cycles = math.ceil(options.hold_s / self.dt - 1e-9)
        self._bound = options.max_following_error_rad
        self.clock = IpocClock(options.cycle_ms, options.ipoc_step)
        self.state = _WAITING
        self.stop_reason = ""
        self.log = ExecutionLog()
        self.events: list[ExecutionEvent] = []
        self.paused_cycles = self.malformed = self.capped = 0
        self.max_following_error_rad = 0.0
        self._malformed_run = 0
        self._t0 = 0.0
        self._stop_wall: float | None = None
        self._vp_err: dict[int, float] = {}
        self._open_vp = -1
        self._extra: dict[tuple[bool, bool, bool], str] = {}

    # -- set-up on the first packet ----------------------------------------------------------
    def _start(self, pkt: RobPacket, t_recv: float) -> None:
        q_ctrl = pkt.aipos_rad
        if not self.limits.contains(q_ctrl, tol=1e-9):
            raise RobotAdapterError(
                f"the controller reports {np.round(np.degrees(q_ctrl), 3).tolist()} deg, "
                "outside the joint limits; nothing was streamed"
            )
        grid, shift, move = self._plan_grid, 0, None
        gap = float(np.max(np.abs(q_ctrl - grid[0])))
        if gap > 1e-6:
            if gap > self.options.max_approach_rad:
                raise RobotAdapterError(
                    f"the controller starts {math.degrees(gap):.3f} deg (max axis) from the "
                    f"plan's first point; allowed up to max_approach_rad = "
                    f"{self.options.max_approach_rad:.4g} rad: move the robot to the plan's start"
                )
            # (planning.timing.LimitsLike declares settable fields; JointLimits is frozen)
            move = time_parameterise(np.array([q_ctrl, grid[0]]), self.limits)  # type: ignore[arg-type]
            approach = cycle_grid(move, self.dt)
            shift = len(approach) - 1
            grid = np.vstack([approach[:-1], grid])
        else:
            grid = grid.copy()
            grid[0] = q_ctrl  # (within 1e-6 rad) corrections are taken from where it stands
        self._grid, self._shift = grid, shift
        self._last = len(grid) - 1
        self._build_schedule()
        sampler = PlanSampler(self._trajectory, self.dt, move, shift)
        self._pacer = PathPacer(grid, self.limits, self.dt, self.options.limit_tolerance, sampler)
        self._recent = np.tile(q_ctrl, (self.options.following_lag_cycles, 1))
        self._recent_i = 0
        self._t0 = t_recv
        self._q0 = q_ctrl.copy()
        self._rel = self._rel_pending = q_ctrl.copy()  # relative mode: the controller's sum
        self._delay = pkt.delay
        self._wanted = 1.0
        self._hold = 0
        self.state = _RUNNING

    def _build_schedule(self) -> None:
        """Per-cycle lamp/camera outputs and the events keyed by grid index."""
        m, dt, s = len(self._grid), self.dt, self._shift
        self._lamp = np.zeros(m, dtype=bool)
        self._camera = np.zeros(m, dtype=bool)
        events: list[tuple[int, int, EventKind, int]] = []
        order = 0

        def index(t: float) -> int:
            return min(m - 1, s + math.ceil(t / dt - 1e-9))

        for i, t in enumerate(self._triggers.segment_starts_s):
            events.append((index(t), order, "segment_started", i))
            order += 1
        for w in self._triggers.windows:
            a, c0, l0, l1, c1 = (index(t) for t in (w.arrive_s, w.capture_start_s, w.lamp_on_s,
                                                     w.lamp_off_s, w.capture_stop_s))  # fmt: skip
            self._camera[c0:c1] = True
            self._lamp[l0:l1] = True
            for k, kind in ((a, "viewpoint_reached"), (c0, "capture_started"), (l0, "lamp_on"),
                            (l1, "lamp_off"), (c1, "capture_stopped")):  # fmt: skip
                events.append((k, order, kind, w.viewpoint))  # type: ignore[arg-type]
                order += 1
        events.sort()
        self._schedule = events
        self._next_event = 0
        self._windows = {w.viewpoint: np.asarray(w.q_rad) for w in self._triggers.windows}

    # -- per packet -----------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.state == _DONE

    @property
    def finishing(self) -> bool:
        """The finish tag has been sent: the controller ends the session (silence is the end)."""
        return self.state == _FINISHING

    def on_packet(self, data: bytes, t_recv: float) -> bytes | None:
        """The answer to one packet (None: not answered, e.g. malformed).

        ``t_recv`` is the arrival time on any monotonic clock, s.
        """
        try:
            pkt = parse_rob(data)
        except MalformedPacket as err:
            self._on_malformed(str(err), t_recv)
            return None
        self._malformed_run = 0
        first = self.state == _WAITING
        if first:
            self._start(pkt, t_recv)
        try:
            cycles = self.clock.observe(pkt.ipoc)
        except IpocMismatch as err:
            cycles = 1
            if self.state in (_RUNNING, _STOPPING):
                self._stop(str(err), t_recv, ramp=True)
        held = self._book(pkt, cycles, t_recv)
        self._supervise(pkt, t_recv)
        if self.state == _RUNNING and self._cancel():
            self._stop("cancelled", t_recv, ramp=True)
        if first:
            self._pacer.hold()  # the first answer holds still: motion starts with the second
        elif cycles is None or cycles > 0:  # a new cycle: a new command
            self._command()
        s = self._pacer.s
        k = int(s)
        self._fire(k, pkt, t_recv)
        if self._camera[k] and self._open_vp >= 0:
            off = float(np.max(np.abs(pkt.aipos_rad - self._windows[self._open_vp])))
            self._vp_err[self._open_vp] = max(self._vp_err.get(self._open_vp, 0.0), off)
        cmd = self._pacer.cmd
        self.log.rows.append(
            (t_recv - self._t0, -1.0, float(pkt.ipoc), float(pkt.delay), (s - self._shift) * self.dt,
             float(held), float(self._pacer.capped), 0.0, *cmd.tolist(), *pkt.aipos_rad.tolist())
        )  # fmt: skip
        return format_sen(pkt.ipoc, self._ak(cmd), self.options.sen_type, self._outputs(k))

    def _book(self, pkt: RobPacket, cycles: int | None, t: float) -> int:
        """Update what the controller did since the last packet; cycles it held its set point."""
        lost_answers = max(0, pkt.delay - self._delay)
        self._delay = max(self._delay, pkt.delay)
        if cycles is None:  # first packet, or the IPOC step is being learned: standing still
            self._pacer.book(True, 0)
            return 0
        if cycles < 0 or (cycles == 0 and lost_answers == 0):
            return 0  # a straggler or a repeat: answered again, nothing changed
        missed = max(0, cycles - 1)
        lost = lost_answers > missed  # our last answer did not count either
        self._pacer.book(not lost, missed)
        if not lost:
            self._rel = self._rel_pending
        self._recent[self._recent_i] = self._pacer.S_last
        self._recent_i = (self._recent_i + 1) % len(self._recent)
        held = missed + int(lost)
        if self.state in (_RUNNING, _STOPPING):
            self.paused_cycles += held
        if held >= WARN_GAP_CYCLES and self.state == _RUNNING:
            self._emit("warning", -1, t, tuple(pkt.aipos_rad.tolist()),
                       f"stream interrupted: the controller held its set point for {held} "
                       f"cycles (IPOC now {pkt.ipoc}, Delay {pkt.delay}); resuming from rest "
                       "along the path")  # fmt: skip
        return held

    def _supervise(self, pkt: RobPacket, t: float) -> None:
        """Following error: AIPos against the recent set points."""
        q = pkt.aipos_rad
        err = float(np.abs(q - self._recent).max(axis=1).min())
        self.max_following_error_rad = max(self.max_following_error_rad, float(err))
        if err > self._bound and self.state in (_RUNNING, _STOPPING) and self._stop_wall is None:
            dev = np.abs(q - self._pacer.S_last)
            j = int(np.argmax(dev))
            self._stop(
                f"following error: the controller reports A{j + 1} {math.degrees(dev[j]):.3f} "
                f"deg from the set point, beyond max_following_error_rad = "
                f"{self.options.max_following_error_rad:.4g} rad over the last "
                f"{self.options.following_lag_cycles} cycles; does the controller use "
                f"{self.options.mode} corrections (RSI_ON #{self.options.mode.upper()})?",
                t,
                ramp=True,
            )

    def _command(self) -> None:
        pacer = self._pacer
        if not self.clock.learned:  # standing still until the IPOC step is known
            pacer.hold()
            if self.state == _STOPPING:
                self.state, self._hold = _HOLDING, 0
            if self.state == _HOLDING:
                self._hold += 1
                self.state = _DONE if self._hold >= self._hold_cycles else _HOLDING
            return
        if self.state == _RUNNING:
            pacer.next(1.0)
            if pacer.s >= self._last:
                self.state, self._hold = _HOLDING, 0
                self.stop_reason = self.stop_reason or "completed"
        elif self.state == _STOPPING:
            self._wanted = max(
                0.0, min(self._wanted, pacer.speed) - self.dt / self.options.stop_ramp_s
            )
            pacer.next(self._wanted)
            if pacer.s <= pacer.s_last and pacer.speed <= 0.0:
                self.state, self._hold = _HOLDING, 0
        elif self.state in (_HOLDING, _FINISHING):  # at the end, or stopped (standing)
            completed = self.stop_reason == "completed"
            pacer.next(1.0 if completed else 0.0)
            self._hold += 1
            if self._hold >= self._hold_cycles + (_FINISH_ANSWERS - 1 if completed else 0):
                self.state = _DONE
            elif completed and self._hold >= self._hold_cycles:
                self.state = _FINISHING
        self.capped += pacer.capped

    def _ak(self, cmd: np.ndarray) -> np.ndarray:
        if self.options.mode == "absolute":
            return cmd - self._q0
        # relative: the step still owed after the 1e-6 deg rounding of the applied answers
        ak = np.radians(np.round(np.degrees(cmd - self._rel), 6))
        self._rel_pending = self._rel + ak
        return ak

    def _outputs(self, k: int) -> str:
        """The answer's extra tags as text, each layout formatted once (the hot loop)."""
        live = self._stop_wall is None  # after a stop lamp and camera are off
        key = (live and bool(self._lamp[k]), live and bool(self._camera[k]),
               self.state in (_FINISHING, _DONE) and self.stop_reason == "completed")  # fmt: skip
        text = self._extra.get(key)
        if text is None:
            out = self.options.outputs
            outputs: dict[str, dict[str, str]] = {}
            if out.enabled:
                outputs[out.tag] = {out.lamp: "1" if key[0] else "0",
                                    out.camera: "1" if key[1] else "0"}  # fmt: skip
            if key[2]:
                outputs[""] = {self.options.finish_tag: "1"}  # never after a stop
            text = self._extra[key] = outputs_text(outputs)
        return text

    def mark_sent(self, t_send: float) -> None:
        """Record when the last answer left (same clock as ``t_recv``)."""
        if self.log.rows:
            row = self.log.rows[-1]
            self.log.rows[-1] = (row[0], t_send - self._t0, *row[2:])

    def on_silence(self, t_now: float) -> None:
        """No packet for ``stale_timeout_s``: a stale stream (or the end of a stopped one)."""
        if self.state in (_RUNNING, _STOPPING):
            self._stop(f"stale stream: no packet for {self.stale_timeout_s:g} s", t_now)
        if self.state != _WAITING:
            self.state = _DONE

    def _on_malformed(self, reason: str, t_recv: float) -> None:
        self.malformed += 1
        self._malformed_run += 1
        t = t_recv - self._t0 if self.state != _WAITING else 0.0
        self.log.rows.append((t, -1.0, -1.0, -1.0, -1.0, 0.0, 0.0, 1.0, *([math.nan] * 12)))
        if self._malformed_run >= self.options.max_malformed and self.state != _DONE:
            self._stop(f"{self._malformed_run} malformed packets in a row (last: {reason})",
                       t_recv, ramp=True)  # fmt: skip
            if self.state == _WAITING:
                self.state = _DONE
        if self._stop_wall is not None and t_recv - self._stop_wall >= self.options.hold_s:
            self.state = _DONE

    def _stop(self, reason: str, t: float, ramp: bool = False) -> None:
        self.stop_reason = reason
        self._stop_wall = t
        if self.state in (_RUNNING, _STOPPING):
            self.state = _STOPPING if ramp else _HOLDING
            self._wanted = self._pacer.speed
            self._hold = 0
        q = tuple(self.log.rows[-1][14:20]) if self.log.rows else (math.nan,) * 6
        if self._open_vp >= 0:  # a capture in progress is cut short (and no new one starts)
            self._emit("capture_stopped", self._open_vp, t, q, "interrupted")
            self._open_vp = -1
        self._emit("stopped", -1, t, q, reason)

    # -- events ---------------------------------------------------------------------------
    def _fire(self, k: int, pkt: RobPacket, t: float) -> None:
        sched = self._schedule
        if self._stop_wall is not None:
            return
        while self._next_event < len(sched) and sched[self._next_event][0] <= k:
            _, _, kind, index = sched[self._next_event]
            self._next_event += 1
            if kind == "capture_started":
                self._open_vp = index
            elif kind == "capture_stopped":
                self._open_vp = -1
            self._emit(kind, index, t, tuple(pkt.aipos_rad.tolist()))

    def _emit(
        self, kind: EventKind, index: int, t: float, q: tuple[float, ...], detail: str = ""
    ) -> None:
        plan_t = (self._pacer.s - self._shift) * self.dt if self.state != _WAITING else 0.0
        event = ExecutionEvent(kind, index, plan_t, t - self._t0, q, detail)
        self.events.append(event)
        self._progress(event)

    def report(self) -> ExecutionReport:
        """The report so far."""
        return ExecutionReport(
            adapter=self.adapter,
            completed=self.stop_reason == "completed" and self.state == _DONE,
            stop_reason=self.stop_reason or "not started",
            cycle_s=self.dt,
            events=tuple(self.events),
            log=self.log,
            paused_cycles=int(self.paused_cycles),
            malformed_packets=int(self.malformed),
            capped_steps=int(self.capped),
            viewpoint_errors_rad=dict(self._vp_err),
            ipoc_step=int(self.clock.step or 0),
            max_following_error_rad=self.max_following_error_rad,
        )

    def finish(self) -> ExecutionReport:
        """The final report; raise ``ExecutionStopped`` (report attached) for a safety stop."""
        report = self.report()
        if report.stop_reason not in ("completed", "cancelled"):
            raise ExecutionStopped(f"execution stopped: {report.stop_reason}", report)
        return report
