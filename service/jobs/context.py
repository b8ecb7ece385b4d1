"""What a running job sees: progress and cancel, artifacts, part and cell loading."""

from __future__ import annotations

import hashlib
import threading
import time
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from service.errors import JobCancelled
from service.jobs.executor import make_executor
from service.jobs.progress import LAG_FIELD, StageTable, StageTracker
from service.settings import Settings
from service.store import ArtifactRecord, JobStore
from service.store.blobs import BlobStore

__all__ = ["RUNNING_MAX_FRACTION", "JobContext"]

# While a job runs its fraction stays below this: 1.0 means finished (the store writes it
# when the job succeeds), never "the last stage said 100 %" while results are still written.
RUNNING_MAX_FRACTION = 0.99


@dataclass
class JobContext:
    """Passed to ``JobKind.run``; progress() is cheap (the heartbeat thread writes it)."""

    job_id: str
    attempt: int
    worker_id: str
    store: JobStore
    settings: Settings
    cancel_event: threading.Event = field(default_factory=threading.Event)
    lost_event: threading.Event = field(default_factory=threading.Event)
    latest_progress: dict[str, Any] | None = None
    reached_fraction: float = 0.0  # the highest fraction reported: readers never see it drop
    artifacts: list[ArtifactRecord] = field(default_factory=list)
    tracker: StageTracker | None = None  # the kind's measured stages (use_stages)
    # the writer's cadence: the longest gap between take_progress calls (the heartbeat's
    # period, longer when it is starved), the most a newer report waits to be seen
    _taken_at: float = field(default_factory=time.time)
    _take_gap: float = 0.0
    _executor: Executor | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def blobs(self) -> BlobStore:
        """The service's files (parts, thermograms, artifacts)."""
        return BlobStore(self.settings.data_dir)

    @property
    def artifact_dir(self) -> Path:
        """This attempt's artifact folder, relative to the data folder."""
        return self.blobs.artifact_dir(self.job_id, self.attempt)

    def use_stages(self, table: StageTable) -> None:
        """From now on ``progress`` takes each stage's own fraction and weighs it by
        ``table`` (service.jobs.progress); the stored progress then carries an ETA."""
        self.tracker = StageTracker(table, started_at=time.time())

    def progress(self, stage: str, fraction: float, message: str = "") -> None:
        """Record progress; raise ``JobCancelled`` if a cancel was requested or the lease lost.

        ``fraction`` is of the whole job, or with a stage table (``use_stages``) of the
        stage. The job's fraction is made monotone (a stage restarting at 0 does not move
        the job backwards) and held below ``RUNNING_MAX_FRACTION`` until the end.
        """
        f = float(fraction)
        f = f if f == f else 0.0  # NaN counts as 0
        eta: dict[str, float] = {}
        with self._lock:
            if self.tracker is not None:
                weighed = self.tracker.update(str(stage), f)
                # a stage the table does not list keeps the fraction where it is
                f, eta = weighed if weighed is not None else (self.reached_fraction, {})
            f = min(max(f, 0.0), RUNNING_MAX_FRACTION)
            self.reached_fraction = max(self.reached_fraction, f)
            self.latest_progress = {
                "stage": str(stage)[:200],
                "fraction": self.reached_fraction,
                "message": str(message)[:1000],
                **eta,
            }
        self.check_cancelled()

    def check_cancelled(self) -> None:
        if self.cancel_event.is_set():
            raise JobCancelled("cancel requested")
        if self.lost_event.is_set():
            raise JobCancelled("lease lost to another worker")

    def take_progress(self) -> dict[str, Any] | None:
        """The progress reported since the last call (None if none), for the writer; with
        a stage table it carries the writer's measured cadence (``progress.LAG_FIELD``)."""
        now = time.time()
        with self._lock:
            self._take_gap = max(self._take_gap, now - self._taken_at)
            self._taken_at = now
            p, self.latest_progress = self.latest_progress, None
        if p is not None and "reported_at" in p:
            p[LAG_FIELD] = round(self._take_gap, 3)
        return p

    def add_artifact(self, name: str, media_type: str, data: bytes) -> None:
        """Write a result file; it becomes visible only when the job's final state commits."""
        rel = self.blobs.write_artifact(self.job_id, self.attempt, name, data)
        self.artifacts.append(
            ArtifactRecord(name, media_type, len(data), hashlib.sha256(data).hexdigest(), str(rel))
        )

    @property
    def executor(self) -> Executor:
        """Process pool (or Dask) for inner parallel work such as FE runs."""
        if self._executor is None:
            self._executor = make_executor(self.settings)
        return self._executor

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None
