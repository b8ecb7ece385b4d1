"""The ``rsi`` adapter: a UDP server answering the KUKA controller's RSI Ethernet object.

The controller is the client: it sends ``<Rob>`` every cycle to our address (KUKA's examples
use port 49152) and needs the answer before its next cycle. We wait for its first packet
(the robot's start position), then answer each packet from the ``RsiStreamer``. Every
packet's arrival and answer time is logged (``time.perf_counter``). Silence longer than
the stale timeout once streaming (default: the controller's watchdog, 100 cycles) is a
stale stream: stop; shorter bursts are resumed from (``RsiStreamer``).
"""

from __future__ import annotations

import gc
import socket
import time
from collections.abc import Callable

from api_schemas.kinds.execute import RsiOptionsModel
from planning.robot import JointLimits
from service.errors import RobotAdapterError
from service.robot.execution import ExecutionReport, Progress, TrajectoryLike, Triggers
from service.robot.streamer import RsiStreamer

__all__ = ["DEFAULT_RSI_PORT", "RsiAdapter", "parse_address"]

DEFAULT_RSI_PORT = 49152  # KUKA's RSI examples
_POLL_S = 0.05  # cancel is checked this often while waiting for the controller


def parse_address(text: str, flag: str = "--bind") -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port); ``RobotAdapterError`` naming ``flag`` otherwise."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise RobotAdapterError(f"{flag}: expected HOST:PORT (port 0-65535), got {text!r}")
    return host, int(port)


class RsiAdapter:
    """KUKA RSI over UDP (our side is the server).

    Parameters
    ----------
    limits : JointLimits
    options : RsiOptionsModel
    bind : (host, port)
        Where the controller sends to; port 0 picks a free one (see ``on_bound``).
    on_bound : callable((host, port)) or None
        Called once the socket is bound (before the first packet).
    before_reply : callable(packet count) or None
        Called before each answer is sent (tests inject a delay here).
    """

    name = "rsi"

    def __init__(
        self,
        limits: JointLimits,
        options: RsiOptionsModel | None = None,
        bind: tuple[str, int] = ("0.0.0.0", DEFAULT_RSI_PORT),
        on_bound: Callable[[tuple[str, int]], None] | None = None,
        before_reply: Callable[[int], None] | None = None,
    ) -> None:
        self.limits = limits
        self.options = options or RsiOptionsModel()
        self.bind = bind
        self.on_bound = on_bound
        self.before_reply = before_reply

    def execute(
        self,
        trajectory: TrajectoryLike,
        triggers: Triggers,
        progress: Progress | None = None,
        cancel: Callable[[], bool] | None = None,
    ) -> ExecutionReport:
        """Serve one RSI session; see ``service.robot.execution``."""
        opts = self.options
        cancelled = cancel or (lambda: False)
        streamer = RsiStreamer(trajectory, triggers, self.limits, opts, progress, cancel, "rsi")
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                sock.bind(self.bind)
            except OSError as err:
                raise RobotAdapterError(f"--bind {self.bind[0]}:{self.bind[1]}: {err}") from None
            if self.on_bound is not None:
                self.on_bound(sock.getsockname())
            gc.collect()
            gc.freeze()  # old objects out of the collector's way
            # and no full collection mid-stream: the log grows by a tracked tuple per cycle, so
            # one would walk all of them in one cycle (milliseconds at 4 ms); the young
            # generations are still collected (other threads of a service keep running)
            thresholds = gc.get_threshold()
            gc.set_threshold(thresholds[0], thresholds[1], 1 << 30)
            try:
                first = self._first_packet(sock, cancelled)
                if first is None:
                    streamer.stop_reason = "cancelled"
                    return streamer.report()
                self._serve(sock, streamer, first)
            finally:
                gc.set_threshold(*thresholds)
                gc.unfreeze()
        return streamer.finish()

    def _first_packet(
        self, sock: socket.socket, cancelled: Callable[[], bool]
    ) -> tuple[bytes, tuple[str, int], float] | None:
        sock.settimeout(_POLL_S)
        deadline = time.perf_counter() + self.options.first_packet_timeout_s
        while time.perf_counter() < deadline:
            if cancelled():
                return None
            try:
                data, addr = sock.recvfrom(65536)
            except TimeoutError:
                continue
            return data, addr, time.perf_counter()
        raise RobotAdapterError(
            f"no packet from the controller within first_packet_timeout_s = "
            f"{self.options.first_packet_timeout_s} s on {self.bind[0]}:{self.bind[1]}"
        )

    def _serve(
        self,
        sock: socket.socket,
        streamer: RsiStreamer,
        first: tuple[bytes, tuple[str, int], float],
    ) -> None:
        sock.settimeout(streamer.stale_timeout_s)
        data, addr, t = first
        n = 0
        clock = time.perf_counter
        while True:
            reply = streamer.on_packet(data, t)
            if reply is not None:
                if self.before_reply is not None:
                    self.before_reply(n)
                sock.sendto(reply, addr)
                streamer.mark_sent(clock())
            n += 1
            if streamer.done:
                return
            if streamer.finishing:  # the controller stops sending once it has read the tag
                sock.settimeout(max(0.05, 10 * streamer.dt))
            try:
                data, addr = sock.recvfrom(65536)
            except TimeoutError:
                streamer.on_silence(clock())
                return
            t = clock()
