"""The worker: claims jobs from the store under a lease, runs them, finishes them once.

A sweeper thread puts jobs whose lease expired (their worker died) back in the queue every
``sweep_interval_s``, so another worker takes them within ``lease_s + sweep_interval_s``.
A heartbeat thread renews the lease (and writes the latest progress) every
``min(lease_s / 3, 0.5)`` s; it flags the job when a cancel is requested or the lease is
lost, and the job stops at its next progress report. Results and artifacts are written
before ``finish`` commits the final state, and ``finish`` only succeeds for the current
lease owner and attempt (the fencing token), so a job never completes twice.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import threading
import traceback
import uuid
from pathlib import Path
from typing import Any

from pydantic import JsonValue

from api_schemas.jobs import Job, JobState
from service.errors import JobCancelled
from service.jobs.context import JobContext
from service.jobs.registry import job_kinds
from service.jobs.trace import with_trace
from service.jobs.webhooks import WebhookSender
from service.problems import problem_for, problem_type_of
from service.settings import Settings
from service.store import JobRecord, JobStore
from service.views import completed_event_payload, job_model, split_trace

__all__ = ["Worker", "default_worker_id", "sweep_leases"]

log = logging.getLogger("thermoplan.worker")


def default_worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:6]}"


def sweep_leases(store: JobStore, settings: Settings, stop: threading.Event) -> None:
    """Requeue jobs of dead workers every ``sweep_interval_s`` until ``stop`` is set."""
    try:
        while not stop.wait(settings.sweep_interval_s):
            try:
                n = store.requeue_expired(settings.max_attempts)
                if n:
                    log.warning("requeued jobs whose lease expired", extra={"jobs": n})
            except Exception:  # a restarting database must not end the sweeper
                log.exception("lease sweep failed; retrying")
    finally:
        store.release_connection()


class Worker:
    """Pulls jobs from ``store`` until ``stop`` is set; one job at a time."""

    def __init__(self, store: JobStore, settings: Settings, worker_id: str | None = None) -> None:
        self.store = store
        self.settings = settings
        self.worker_id = worker_id or default_worker_id()
        self.stop = threading.Event()
        self.webhooks = WebhookSender(store, settings)

    def run_forever(self, *, deliver_webhooks: bool = True) -> None:
        sender = None
        if deliver_webhooks:
            sender = threading.Thread(
                target=self.webhooks.loop, args=(self.stop,), name="webhooks", daemon=True
            )
            sender.start()
        sweeper = threading.Thread(
            target=sweep_leases,
            args=(self.store, self.settings, self.stop),
            name="lease-sweeper",
            daemon=True,
        )
        sweeper.start()
        log.info(
            "worker started",
            extra={"worker_id": self.worker_id, "data_dir": str(self.settings.data_dir)},
        )
        while not self.stop.is_set():
            self.touch_alive()
            try:
                if not self.run_once():
                    self.stop.wait(self.settings.poll_interval_s)
            except Exception:
                log.exception("worker pass failed; retrying")
                self.stop.wait(1.0)
        if sender is not None:
            sender.join(timeout=5)
        sweeper.join(timeout=5)

    def touch_alive(self) -> None:
        """Mark this worker alive for its health check (``Settings.worker_alive_file``)."""
        if self.settings.worker_alive_file:
            try:
                Path(self.settings.worker_alive_file).touch()
            except OSError:
                log.warning("cannot touch the alive file", exc_info=True)

    def run_once(self) -> bool:
        """Claim and run one job; False when none was waiting."""
        rec = self.store.claim(self.worker_id, self.settings.lease_s, self.settings.max_attempts)
        if rec is None:
            return False
        self._execute(rec)
        return True

    def _heartbeat(self, ctx: JobContext, done: threading.Event) -> None:
        interval = min(self.settings.lease_s / 3.0, 0.5)
        try:
            while not done.wait(interval):
                self.touch_alive()
                status = self.store.heartbeat(
                    ctx.job_id,
                    self.worker_id,
                    ctx.attempt,
                    self.settings.lease_s,
                    ctx.take_progress(),
                )
                if status == "cancel":
                    ctx.cancel_event.set()
                elif status == "lost":
                    ctx.lost_event.set()
                    return
        finally:
            # This thread lives for one job: its connection must not outlive it.
            self.store.release_connection()

    def _execute(self, rec: JobRecord) -> None:
        ctx = JobContext(rec.id, rec.attempt, self.worker_id, self.store, self.settings)
        done = threading.Event()
        beat = threading.Thread(
            target=self._heartbeat, args=(ctx, done), name=f"heartbeat-{rec.id[:8]}", daemon=True
        )
        beat.start()
        log.info("job claimed", extra={"job_id": rec.id, "kind": rec.kind, "attempt": rec.attempt})
        state, result, error = "succeeded", None, None
        try:
            kind = job_kinds()[rec.kind]
            request = kind.request_model.model_validate(rec.request)
            table = kind.stages(request) if kind.stages is not None else None
            if table is not None:
                ctx.use_stages(table)
            result = with_trace(request, kind.run(request, ctx).model_dump(mode="json"), ctx)
            # the artifact is the kind's result, as the job resource shows it (its trace apart)
            artifact = split_trace(rec.kind, result)[0]
            ctx.add_artifact("result.json", "application/json", _json_bytes(artifact))
        except JobCancelled as exc:
            state, error = "cancelled", problem_for(exc)
        except Exception as exc:
            if problem_type_of(exc).status >= 500:
                log.error("job crashed", extra={"job_id": rec.id, "tb": traceback.format_exc()})
            state, error = "failed", problem_for(exc)
        finally:
            done.set()
            beat.join()
            ctx.close()
        self._finish(rec, ctx, state, result, error)

    def _finish(
        self,
        rec: JobRecord,
        ctx: JobContext,
        state: str,
        result: dict[str, Any] | None,
        error: dict[str, Any] | None,
    ) -> None:
        artifacts = tuple(ctx.artifacts) if state == "succeeded" else ()
        payload = None
        if rec.webhook_url:
            # validated again, so the event carries the kind's typed result
            shown, trace = split_trace(rec.kind, result)
            final = Job.model_validate(
                {
                    **job_model(rec).model_dump(),
                    "state": JobState(state),
                    "done": True,
                    "result": shown,
                    "trace": trace,
                    "error": error,
                    "artifacts": [a.name for a in artifacts],
                }
            )
            payload = completed_event_payload(final)
        ok = self.store.finish(
            rec.id,
            self.worker_id,
            rec.attempt,
            state,
            result=result,
            error=error,
            artifacts=artifacts,
            event_payload=payload,
        )
        if not ok or state != "succeeded":
            # Lost the lease (another attempt owns the job) or nothing to keep.
            ctx.blobs.remove_attempt(rec.id, rec.attempt)
        log.info(
            "job finished" if ok else "job result discarded: lease lost",
            extra={"job_id": rec.id, "state": state, "attempt": rec.attempt},
        )


def _json_bytes(obj: JsonValue) -> bytes:
    return json.dumps(obj, indent=1).encode()
