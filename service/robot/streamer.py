"""The RSI streaming state machine: one controller packet in, one answer out (no sockets).

The plan is sampled once on the controller cycle; its clock ``k`` (in cycles) advances by one
per packet that arrives on time. A packet after a missing IPOC, one arriving late by wall
time, or a grown ``Delay`` count pauses the clock for that cycle: the command never jumps to
where the plan would be by wall time. Every step is capped by the velocity limit and clamped
to the position limits (last guards; a checked plan never needs them). On cancel the clock
slows to a halt along the planned path over ``stop_ramp_s``; every stop (cancel, repeated
malformed packets, stale stream) ends in a zero-velocity hold of ``hold_s``. Both socket
adapters (``rsi``) and the in-process simulator (``sim``) drive this same object.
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
from service.robot.limits_check import check_samples, cycle_grid
from service.robot.rsi_xml import MalformedPacket, RobPacket, format_sen, parse_rob

__all__ = ["RsiStreamer"]

_WAITING, _RUNNING, _STOPPING, _HOLDING, _DONE = range(5)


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
        self._plan_grid = cycle_grid(trajectory, self.dt)
        check_samples(self._plan_grid, limits, self.dt, options.limit_tolerance)
        self._triggers = triggers
        self._progress = progress or (lambda event: None)
        self._cancel = cancel or (lambda: False)
        self._cap = np.asarray(limits.velocity) * self.dt * (1.0 + 1e-9)
        self._hold_cycles = math.ceil(options.hold_s / self.dt - 1e-9)
        self.state = _WAITING
        self.stop_reason = ""
        self.log = ExecutionLog()
        self.events: list[ExecutionEvent] = []
        self.paused_cycles = self.malformed = self.capped = 0
        self._malformed_run = 0
        self._t0 = 0.0
        self._stop_wall: float | None = None
        self._vp_err: dict[int, float] = {}
        self._open_vp = -1

    # -- set-up on the first packet ----------------------------------------------------------
    def _start(self, pkt: RobPacket, t_recv: float) -> None:
        q_ctrl = pkt.aipos_rad
        if not self.limits.contains(q_ctrl, tol=1e-9):
            raise RobotAdapterError(
                f"the controller reports {np.round(np.degrees(q_ctrl), 3).tolist()} deg, "
                "outside the joint limits; nothing was streamed"
            )
        grid, shift = self._plan_grid, 0
        gap = float(np.max(np.abs(q_ctrl - grid[0])))
        if gap > 1e-6:
            if math.degrees(gap) > self.options.max_approach_deg:
                raise RobotAdapterError(
                    f"the controller starts {math.degrees(gap):.3f} deg (max axis) from the "
                    f"plan's first point; allowed up to max_approach_deg = "
                    f"{self.options.max_approach_deg} deg: move the robot to the plan's start"
                )
            # (planning.timing.LimitsLike declares settable fields; JointLimits is frozen)
            move = time_parameterise(np.array([q_ctrl, grid[0]]), self.limits)  # type: ignore[arg-type]
            approach = cycle_grid(move, self.dt)
            shift = len(approach) - 1
            grid = np.vstack([approach[:-1], grid])
        self._grid, self._shift = grid, shift
        self._last = len(grid) - 1
        self._build_schedule()
        self._t0 = t_recv
        self._q0 = q_ctrl.copy()
        self._cmd = q_ctrl.copy()
        self._sent = q_ctrl.copy()
        self._ipoc, self._delay, self._recv = pkt.ipoc, pkt.delay, t_recv
        self._k = 0.0
        self._rate = 1.0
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
            a, c0, l0, l1, c1 = (
                index(t)
                for t in (
                    w.arrive_s,
                    w.capture_start_s,
                    w.lamp_on_s,
                    w.lamp_off_s,
                    w.capture_stop_s,
                )
            )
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
        missing = 0
        if first:
            self._start(pkt, t_recv)
            paused = True  # the first answer holds still: the clock starts with the second
        else:
            missing = max(0, (pkt.ipoc - self._ipoc) // self.options.cycle_ms - 1)
            paused = (
                pkt.ipoc - self._ipoc != self.options.cycle_ms
                or t_recv - self._recv > self.options.late_factor * self.dt
                or pkt.delay > self._delay
            )
        self._ipoc, self._delay, self._recv = pkt.ipoc, pkt.delay, t_recv
        if self.state == _RUNNING and self._cancel():
            self._stop("cancelled", t_recv, ramp=True)
        if not first and self.state in (_RUNNING, _STOPPING):
            # cycles the plan clock stood still: this one and those whose packets never came
            self.paused_cycles += missing + paused
        self._advance(paused, t_recv)
        self._step()
        k = int(self._k)
        self._fire(k, pkt, t_recv)
        if self._camera[k] and self._open_vp >= 0:
            off = float(np.max(np.abs(pkt.aipos_rad - self._windows[self._open_vp])))
            self._vp_err[self._open_vp] = max(self._vp_err.get(self._open_vp, 0.0), off)
        if self.options.mode == "absolute":
            ak = self._cmd - self._q0
        else:  # the step still owed after the 1e-6 deg rounding of the earlier answers
            ak = np.radians(np.round(np.degrees(self._cmd - self._sent), 6))
            self._sent = self._sent + ak
        out = self.options.outputs
        outputs: dict[str, dict[str, str]] = {}
        if out.enabled:
            live = self._stop_wall is None  # after a stop lamp and camera are off
            outputs[out.tag] = {out.lamp: "1" if live and self._lamp[k] else "0",
                                out.camera: "1" if live and self._camera[k] else "0"}  # fmt: skip
        if self.state == _DONE:
            outputs[""] = {self.options.finish_tag: "1"}
        self.log.rows.append(
            (t_recv - self._t0, -1.0, float(pkt.ipoc), float(pkt.delay),
             (self._k - self._shift) * self.dt, float(paused), float(self._capped_now), 0.0,
             *self._cmd.tolist(), *pkt.aipos_rad.tolist())
        )  # fmt: skip
        return format_sen(pkt.ipoc, ak, self.options.sen_type, outputs)

    def mark_sent(self, t_send: float) -> None:
        """Record when the last answer left (same clock as ``t_recv``)."""
        if self.log.rows:
            row = self.log.rows[-1]
            self.log.rows[-1] = (row[0], t_send - self._t0, *row[2:])

    def on_silence(self, t_now: float) -> None:
        """No packet for ``stale_timeout_s``: a stale stream (or the end of a stopped one)."""
        if self.state in (_RUNNING, _STOPPING):
            self._stop(f"stale stream: no packet for {self.options.stale_timeout_s} s", t_now)
        if self.state != _WAITING:
            self.state = _DONE

    def _on_malformed(self, reason: str, t_recv: float) -> None:
        self.malformed += 1
        self._malformed_run += 1
        t = t_recv - self._t0 if self.state != _WAITING else 0.0
        self.log.rows.append((t, -1.0, -1.0, -1.0, -1.0, 0.0, 0.0, 1.0, *([math.nan] * 12)))
        if self._malformed_run >= self.options.max_malformed and self.state != _DONE:
            self._stop(f"{self._malformed_run} malformed packets in a row (last: {reason})", t_recv)
            if self.state == _WAITING:
                self.state = _DONE
        if self._stop_wall is not None and t_recv - self._stop_wall >= self.options.hold_s:
            self.state = _DONE

    def _stop(self, reason: str, t: float, ramp: bool = False) -> None:
        self.stop_reason = reason
        self._stop_wall = t
        if self.state in (_RUNNING, _STOPPING):
            self.state = _STOPPING if ramp else _HOLDING
            self._hold = 0
        q = tuple(self.log.rows[-1][14:20]) if self.log.rows else (math.nan,) * 6
        if self._open_vp >= 0:  # a capture in progress is cut short (and no new one starts)
            self._emit("capture_stopped", self._open_vp, t, q, "interrupted")
            self._open_vp = -1
        self._emit("stopped", -1, t, q, reason)

    def _advance(self, paused: bool, t: float) -> None:
        if self.state == _RUNNING and not paused:
            self._k = min(self._k + 1.0, float(self._last))
            if self._k >= self._last:
                self.state, self._hold = _HOLDING, 0
                self.stop_reason = self.stop_reason or "completed"
        elif self.state == _STOPPING and not paused:
            self._rate = max(0.0, self._rate - self.dt / self.options.stop_ramp_s)
            self._k = min(self._k + self._rate, float(self._last))
            if self._rate == 0.0 or self._k >= self._last:
                self.state, self._hold = _HOLDING, 0
        elif self.state == _HOLDING:
            self._hold += 1
            if self._hold >= self._hold_cycles:
                self.state = _DONE

    def _target(self) -> np.ndarray:
        k = self._k
        i = int(k)
        if i >= self._last or k == i:
            return self._grid[min(i, self._last)]
        f = k - i
        return (1.0 - f) * self._grid[i] + f * self._grid[i + 1]

    def _step(self) -> np.ndarray:
        """Move the command towards the target by at most the velocity cap; the step, rad."""
        if self.state in (_HOLDING, _DONE) and self.stop_reason != "completed":
            raw = np.zeros_like(self._cmd)  # a stop holds where the command is
        else:
            raw = self._target() - self._cmd
        step = np.clip(raw, -self._cap, self._cap)
        self._capped_now = bool(np.any(np.abs(raw - step) > 1e-12))
        self.capped += self._capped_now
        new = np.clip(self._cmd + step, self.limits.lower, self.limits.upper)
        step = new - self._cmd
        self._cmd = new
        return step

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
        plan_t = (self._k - self._shift) * self.dt if self.state != _WAITING else 0.0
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
        )

    def finish(self) -> ExecutionReport:
        """The final report; raise ``ExecutionStopped`` (report attached) for a safety stop."""
        report = self.report()
        if report.stop_reason not in ("completed", "cancelled"):
            raise ExecutionStopped(f"execution stopped: {report.stop_reason}", report)
        return report
