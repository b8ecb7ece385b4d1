"""One SQL implementation of ``JobStore`` shared by SQLite and PostgreSQL: the job table.

Dialects differ only in connections, DDL types and row locking (``SqliteJobStore``,
``PostgresJobStore``); the auxiliary tables live in ``service.store.sql_base``.
"""

from __future__ import annotations

import dataclasses
import json
import time
import uuid
from typing import Any, Literal

from service.errors import StoreError
from service.store.base import (
    FINAL_STATES,
    ArtifactRecord,
    IdempotencyClaim,
    IdempotencyLost,
    JobRecord,
)
from service.store.dbapi import Cursor, Row
from service.store.sql_base import SqlBase

__all__ = ["SqlJobStore"]

_JOB_COLS = (
    "seq, id, kind, state, request, result, error, progress, attempt, lease_owner, "
    "lease_expires_at, cancel_requested, version, created_at, updated_at, started_at, "
    "finished_at, webhook_url"
)
_EMPTY_PROGRESS = json.dumps({"stage": "", "fraction": 0.0, "message": ""})


def _job(row: Row, artifacts: tuple[str, ...] = ()) -> JobRecord:
    return JobRecord(
        seq=int(row[0]),
        id=row[1],
        kind=row[2],
        state=row[3],
        request=json.loads(row[4]),
        result=json.loads(row[5]) if row[5] is not None else None,
        error=json.loads(row[6]) if row[6] is not None else None,
        progress=json.loads(row[7]),
        attempt=int(row[8]),
        lease_owner=row[9],
        lease_expires_at=row[10],
        cancel_requested=bool(row[11]),
        version=int(row[12]),
        created_at=row[13],
        updated_at=row[14],
        started_at=row[15],
        finished_at=row[16],
        webhook_url=row[17],
        artifacts=artifacts,
    )


class SqlJobStore(SqlBase):
    """The job table: submission, leases, heartbeats, fenced completion, cancel."""

    # -- jobs --------------------------------------------------------------------------------
    def create_job(
        self,
        job_id: str,
        kind: str,
        request: dict[str, Any],
        webhook_url: str | None,
        idempotency: IdempotencyClaim | None = None,
    ) -> JobRecord:
        now = time.time()
        with self._tx() as cur:
            row = self._x(
                cur,
                f"INSERT INTO jobs (id, kind, state, request, progress, created_at, updated_at,"
                f" webhook_url) VALUES (?, ?, 'queued', ?, ?, ?, ?, ?) RETURNING {_JOB_COLS}",
                (job_id, kind, json.dumps(request), _EMPTY_PROGRESS, now, now, webhook_url),
            ).fetchone()
            assert row is not None  # INSERT ... RETURNING yields the inserted row
            rec = _job(row)
            if idempotency is not None:
                # Same transaction: the job exists if and only if its key records the answer.
                status, headers, body = idempotency.render(rec)
                if not self._idempotency_record(
                    cur, idempotency.scope_key, idempotency.owner, status, headers, body
                ):
                    raise IdempotencyLost("the Idempotency-Key went stale and a retry took it over")
        return rec

    def get_job(self, job_id: str) -> JobRecord | None:
        with self._tx(write=False) as cur:
            row = self._x(cur, f"SELECT {_JOB_COLS} FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                return None
            names = self._x(
                cur, "SELECT name FROM artifacts WHERE job_id = ? ORDER BY name", (job_id,)
            ).fetchall()
        rec = _job(row, tuple(n[0] for n in names))
        if rec.webhook_url:
            rec = dataclasses.replace(rec, delivery=self.latest_deliveries([job_id]).get(job_id))
        return rec

    # A text field of the request JSON (traceability filters); PostgreSQL overrides it.
    _request_field = "json_extract(request, '$.{}')"

    def list_jobs(
        self,
        *,
        state: str | None,
        kind: str | None,
        before_seq: int | None,
        limit: int,
        serial_number: str | None = None,
        order_id: str | None = None,
    ) -> list[JobRecord]:
        where: list[str] = ["1 = 1"]
        params: list[object] = []
        for col, val in (("state", state), ("kind", kind)):
            if val is not None:
                where.append(f"{col} = ?")
                params.append(val)
        for key, val in (("serial_number", serial_number), ("order_id", order_id)):
            if val is not None:  # key is one of these two names, never user input
                where.append(f"{self._request_field.format(key)} = ?")
                params.append(val)
        if before_seq is not None:
            where.append("seq < ?")
            params.append(before_seq)
        rows = self._read(
            f"SELECT {_JOB_COLS} FROM jobs WHERE {' AND '.join(where)} ORDER BY seq DESC LIMIT ?",
            [*params, limit],
        )
        jobs = [_job(r) for r in rows]
        sent = self.latest_deliveries([j.id for j in jobs if j.webhook_url])
        return [
            dataclasses.replace(j, delivery=sent.get(j.id)) if j.id in sent else j for j in jobs
        ]

    def count_jobs_by_state(self) -> dict[str, int]:
        rows = self._read("SELECT state, COUNT(*) FROM jobs GROUP BY state")
        return {r[0]: int(r[1]) for r in rows}

    def _finalise_expired(self, cur: Cursor, now: float, max_attempts: int) -> None:
        """Leases that ran out on a job that must not run again: cancel or fail it for good."""
        rows = self._x(
            cur,
            f"SELECT id, cancel_requested, attempt, lease_owner FROM jobs WHERE state = 'running'"
            f" AND lease_expires_at < ? AND (cancel_requested = 1 OR attempt >= ?) {self._lock_clause}",
            (now, max_attempts),
        ).fetchall()
        for job_id, cancel, attempt, owner in rows:
            state = "cancelled" if cancel else "failed"
            error = None
            if not cancel:
                error = json.dumps(
                    {
                        "type": "https://thermoplan.dev/problems/worker-lost",
                        "title": "Worker lost",
                        "status": 500,
                        "detail": f"the job's worker stopped {attempt} times (max_attempts="
                        f"{max_attempts}); it is not retried again",
                    }
                )
            self._x(
                cur,
                "UPDATE jobs SET state = ?, error = ?, finished_at = ?, updated_at = ?,"
                " version = version + 1, lease_owner = NULL WHERE id = ?",
                (state, error, now, now, job_id),
            )
            self._x(
                cur,
                "INSERT INTO job_events (job_id, event, attempt, worker_id, at) VALUES (?,?,?,?,?)",
                (job_id, state, attempt, owner or "", now),
            )

    def requeue_expired(self, max_attempts: int) -> int:
        """The lease sweeper: expired leases back to ``queued`` (or final); how many moved."""
        now = time.time()
        if not self._read(
            "SELECT 1 FROM jobs WHERE state = 'running' AND lease_expires_at < ? LIMIT 1", (now,)
        ):
            return 0
        with self._tx() as cur:
            self._finalise_expired(cur, now, max_attempts)
            rows = self._x(
                cur,
                f"SELECT id, attempt, lease_owner FROM jobs WHERE state = 'running'"
                f" AND lease_expires_at < ? {self._lock_clause}",
                (now,),
            ).fetchall()
            for job_id, attempt, owner in rows:
                # The attempt stays: the next claim raises it, which fences the dead owner out.
                self._x(
                    cur,
                    "UPDATE jobs SET state = 'queued', lease_owner = NULL, lease_expires_at = NULL,"
                    " updated_at = ?, version = version + 1 WHERE id = ?",
                    (now, job_id),
                )
                self._x(
                    cur,
                    "INSERT INTO job_events (job_id, event, attempt, worker_id, at)"
                    " VALUES (?, 'requeued', ?, ?, ?)",
                    (job_id, attempt, owner or "", now),
                )
        return len(rows)

    def claim(self, worker_id: str, lease_s: float, max_attempts: int) -> JobRecord | None:
        now = time.time()
        # Idle workers poll often: look first without the write lock, which SQLite holds
        # database-wide, so empty polls never queue behind (or in front of) submissions.
        if not self._read(
            "SELECT 1 FROM jobs WHERE state = 'queued' OR (state = 'running'"
            " AND lease_expires_at < ?) LIMIT 1",
            (now,),
        ):
            return None
        with self._tx() as cur:
            self._finalise_expired(cur, now, max_attempts)
            row = self._x(
                cur,
                f"UPDATE jobs SET state = 'running', lease_owner = ?, lease_expires_at = ?,"
                f" attempt = attempt + 1, started_at = ?, updated_at = ?, version = version + 1"
                f" WHERE id = (SELECT id FROM jobs WHERE state = 'queued' OR (state = 'running'"
                f" AND lease_expires_at < ?) ORDER BY seq LIMIT 1 {self._lock_clause})"
                f" RETURNING {_JOB_COLS}",
                (worker_id, now + lease_s, now, now, now),
            ).fetchone()
            if row is not None:
                self._x(
                    cur,
                    "INSERT INTO job_events (job_id, event, attempt, worker_id, at)"
                    " VALUES (?, 'claimed', ?, ?, ?)",
                    (row[1], row[8], worker_id, now),
                )
        return _job(row) if row is not None else None

    def heartbeat(
        self,
        job_id: str,
        worker_id: str,
        attempt: int,
        lease_s: float,
        progress: dict[str, Any] | None,
    ) -> Literal["ok", "cancel", "lost"]:
        now = time.time()
        text = json.dumps(progress) if progress is not None else None
        with self._tx() as cur:
            row = self._x(
                cur,
                # A bare lease renewal is invisible to clients: the version (ETag) and
                # updated_at change only with new progress.
                "UPDATE jobs SET lease_expires_at = ?,"
                " updated_at = CASE WHEN CAST(? AS TEXT) IS NULL THEN updated_at ELSE ? END,"
                " version = version + CASE WHEN CAST(? AS TEXT) IS NULL THEN 0 ELSE 1 END,"
                " progress = COALESCE(?, progress) WHERE id = ? AND state = 'running'"
                " AND lease_owner = ? AND attempt = ? RETURNING cancel_requested",
                (
                    now + lease_s,
                    text,
                    now,
                    text,
                    text,
                    job_id,
                    worker_id,
                    attempt,
                ),
            ).fetchone()
        if row is None:
            return "lost"
        return "cancel" if row[0] else "ok"

    def finish(
        self,
        job_id: str,
        worker_id: str,
        attempt: int,
        state: str,
        *,
        result: dict[str, Any] | None = None,
        error: dict[str, Any] | None = None,
        artifacts: tuple[ArtifactRecord, ...] = (),
        event_payload: str | None = None,
    ) -> bool:
        if state not in FINAL_STATES:
            raise StoreError(f"state must be one of {sorted(FINAL_STATES)}, got {state!r}")
        now = time.time()
        # A succeeded job is stored at 1.0 whatever its last report was; a failed or cancelled
        # one keeps the fraction it reached, which the job resource puts into its message
        # while showing 1.0 (service.views._progress).
        done = (
            json.dumps({"stage": "done", "fraction": 1.0, "message": "succeeded"})
            if state == "succeeded"
            else None
        )
        with self._tx() as cur:
            row = self._x(
                cur,
                "UPDATE jobs SET state = ?, result = ?, error = ?, finished_at = ?, updated_at = ?,"
                " version = version + 1, lease_owner = NULL, cancel_requested = 0,"
                " progress = COALESCE(?, progress)"
                " WHERE id = ? AND state = 'running' AND lease_owner = ? AND attempt = ?"
                " RETURNING webhook_url",
                (
                    state,
                    json.dumps(result) if result is not None else None,
                    json.dumps(error) if error is not None else None,
                    now,
                    now,
                    done,
                    job_id,
                    worker_id,
                    attempt,
                ),
            ).fetchone()
            if row is None:
                return False
            for a in artifacts:
                self._x(
                    cur,
                    "INSERT INTO artifacts (job_id, name, media_type, size_bytes, sha256, path)"
                    " VALUES (?, ?, ?, ?, ?, ?)",
                    (job_id, a.name, a.media_type, a.size_bytes, a.sha256, a.path),
                )
            self._x(
                cur,
                "INSERT INTO job_events (job_id, event, attempt, worker_id, at) VALUES (?,?,?,?,?)",
                (job_id, state, attempt, worker_id, now),
            )
            if row[0] and event_payload is not None:
                self._add_delivery(cur, job_id, row[0], event_payload, now)
        return True

    def _add_delivery(self, cur: Cursor, job_id: str, url: str, payload: str, now: float) -> None:
        self._x(
            cur,
            "INSERT INTO webhook_deliveries (id, job_id, url, payload, next_at, state, created_at)"
            " VALUES (?, ?, ?, ?, ?, 'pending', ?)",
            ("msg_" + uuid.uuid4().hex, job_id, url, payload, now, now),
        )

    def request_cancel(self, job_id: str, event_payload: str | None = None) -> JobRecord | None:
        now = time.time()
        with self._tx() as cur:
            row = self._x(
                cur,
                f"SELECT state, webhook_url FROM jobs WHERE id = ? {self._lock_clause}",
                (job_id,),
            ).fetchone()
            if row is None:
                return None
            if row[0] == "queued":
                self._x(
                    cur,
                    "UPDATE jobs SET state = 'cancelled', finished_at = ?, updated_at = ?,"
                    " version = version + 1 WHERE id = ?",
                    (now, now, job_id),
                )
                self._x(
                    cur,
                    "INSERT INTO job_events (job_id, event, attempt, worker_id, at)"
                    " VALUES (?, 'cancelled', 0, '', ?)",
                    (job_id, now),
                )
                if row[1] and event_payload is not None:
                    self._add_delivery(cur, job_id, row[1], event_payload, now)
            elif row[0] == "running":
                self._x(
                    cur,
                    "UPDATE jobs SET cancel_requested = 1, updated_at = ?, version = version + 1"
                    " WHERE id = ?",
                    (now, job_id),
                )
        return self.get_job(job_id)

    def delete_job(self, job_id: str) -> bool:
        with self._tx() as cur:
            n = self._x(cur, "DELETE FROM jobs WHERE id = ?", (job_id,)).rowcount
            self._x(cur, "DELETE FROM artifacts WHERE job_id = ?", (job_id,))
        return bool(n)

    def job_events(self, job_id: str) -> list[tuple[str, int, str]]:
        rows = self._read(
            "SELECT event, attempt, worker_id FROM job_events WHERE job_id = ? ORDER BY at",
            (job_id,),
        )
        return [(r[0], int(r[1]), r[2]) for r in rows]

    def artifacts(self, job_id: str) -> list[ArtifactRecord]:
        rows = self._read(
            "SELECT name, media_type, size_bytes, sha256, path FROM artifacts WHERE job_id = ?"
            " ORDER BY name",
            (job_id,),
        )
        return [ArtifactRecord(r[0], r[1], int(r[2]), r[3], r[4]) for r in rows]
