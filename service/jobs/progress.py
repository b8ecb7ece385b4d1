"""Job progress from measured stage weights, and the ETA it supports.

A kind with a ``StageTable`` reports ``(stage, fraction)`` where ``fraction`` is the stage's
*own* fraction (0..1; a stage that only reports its end says 1.0 once). The table lists the
stages in the order a run reports them, each with the seconds it took on a measured run
(``service.jobs.stage_tables``) and, where a stage's own fraction does not advance evenly
in time, knots mapping it to the fraction of the stage's time. The job's fraction is the
measured time done over the measured total: on a run like the measured one it advances at
an even rate, on a slower machine at an even, slower rate.

The ETA scales what remains of the table by the run's own speed (wall seconds so far over
the measured seconds done so far) and counts the whole of it down from the last report. The
store shows a report only once the worker's heartbeat writes it (every ``lag_s``, which the
job's context measures), so what a reader sees is the job as it was up to ``lag_s`` ago: a
report older than the piece running at it (the rest of the current stage, or the next stage
when the current one reported its end) plus ``lag_s`` is the first proof that the piece
overran. From then on the piece is taken to be as far from its end as it had overrun
``lag_s`` ago, so the estimate does not sit at 0 while a silent stage still runs, and it
grows on from where the countdown left it (near the end, with less than ``lag_s`` after the
running piece, it can show 0 for up to two write intervals). (Counting only the piece down and taking every
later second for an overrun, as before, made the ETA grow while a job was on time and its
newer reports only waited for the heartbeat: a quick job's last second missed 2x.)
"""

from __future__ import annotations

import bisect
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["StageEntry", "StageTable", "StageTracker", "eta_seconds"]

# the fields of the stored progress (beside stage, fraction, message) that eta_seconds reads;
# LAG_FIELD is optional (0 without it: no write lag is allowed for)
ETA_FIELDS = ("reported_at", "piece_s", "rest_s")
LAG_FIELD = "lag_s"


@dataclass(frozen=True)
class StageEntry:
    """One stage of a run: its name as reported, its measured seconds, and the knots
    ``((own fraction, time fraction), ...)`` of the measured run (empty: linear)."""

    name: str
    seconds: float
    knots: tuple[tuple[float, float], ...] = ()

    def time_fraction(self, own: float) -> float:
        """The fraction of this stage's time that has passed when it reports ``own``."""
        own = min(max(own, 0.0), 1.0)
        xs = [0.0, *(k[0] for k in self.knots), 1.0]
        ys = [0.0, *(k[1] for k in self.knots), 1.0]
        i = min(max(bisect.bisect_right(xs, own) - 1, 0), len(xs) - 2)
        span = xs[i + 1] - xs[i]
        return ys[i] if span <= 0 else ys[i] + (ys[i + 1] - ys[i]) * (own - xs[i]) / span


@dataclass(frozen=True)
class StageTable:
    """A kind's stages in the order they report, measured on the run ``measured`` names."""

    kind: str
    measured: str
    entries: tuple[StageEntry, ...]

    @property
    def total_s(self) -> float:
        return sum(e.seconds for e in self.entries)

    def before_s(self, index: int) -> float:
        """Measured seconds of the entries before ``index``."""
        return sum(e.seconds for e in self.entries[:index])


@dataclass
class StageTracker:
    """Turns a kind's stage reports into the job's fraction and the ETA fields."""

    table: StageTable
    started_at: float  # unix time this attempt started
    clock: Callable[[], float] = time.time
    cursor: int = -1  # the entry being run
    own: float = 0.0  # its own fraction as last reported

    def _find(self, stage: str, own: float) -> int | None:
        """The entry of this report: the current one, or the next one of that name (a
        stage restarting at a lower fraction is its next occurrence, e.g. a refill round)."""
        entries = self.table.entries
        if self.cursor >= 0 and entries[self.cursor].name == stage and own >= self.own - 1e-9:
            return self.cursor
        for j in range(self.cursor + 1, len(entries)):
            if entries[j].name == stage:
                return j
        return None

    def update(self, stage: str, own: float) -> tuple[float, dict[str, float]] | None:
        """Record a report: the job's fraction and the ETA fields, or None for a stage
        the table does not list (the job's fraction then stays where it is)."""
        j = self._find(stage, own)
        if j is None:
            return None
        self.cursor, self.own = j, min(max(own, 0.0), 1.0)
        t = self.table
        entry = t.entries[j]
        g = entry.time_fraction(self.own)
        done_ref = t.before_s(j) + entry.seconds * g
        now = self.clock()
        wall = max(now - self.started_at, 0.0)
        speed = wall / done_ref if done_ref > 0 and wall > 0 else 1.0
        if g < 1.0 or j + 1 == len(t.entries):
            piece_ref = entry.seconds * (1.0 - g)
        else:  # this stage reported its end: the next one runs now, silently at first
            piece_ref = t.entries[j + 1].seconds
        rest_ref = max(t.total_s - done_ref - piece_ref, 0.0)
        fraction = done_ref / t.total_s if t.total_s > 0 else 0.0
        return fraction, {
            "reported_at": now,
            "piece_s": speed * piece_ref,
            "rest_s": speed * rest_ref,
        }


def eta_seconds(progress: dict[str, Any], now: float) -> float | None:
    """Seconds to the end of a running job from its stored progress (``StageTracker``'s
    fields and the writer's ``lag_s``), or None when the progress carries none."""
    try:
        at, piece, rest = (float(progress[k]) for k in ETA_FIELDS)
        lag = max(float(progress.get(LAG_FIELD, 0.0)), 0.0)
    except (KeyError, TypeError, ValueError):
        return None
    since = max(now - at, 0.0)
    if since <= piece + lag:  # on time as far as the store can tell: all of it counts down
        return round(max(piece + rest - since, 0.0), 3)
    # overrun by at least (since - lag - piece) as of lag ago, counted down since then
    return round(max(rest + since - piece - 2.0 * lag, 0.0), 3)
