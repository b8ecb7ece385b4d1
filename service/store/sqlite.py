"""SQLite ``JobStore``: one file in WAL mode, zero set-up; readers never block the writer."""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import ClassVar

from service.errors import StoreError
from service.store.dbapi import Connection, Cursor
from service.store.sql import SqlJobStore

__all__ = ["SqliteJobStore"]


class SqliteJobStore(SqlJobStore):
    """``sqlite:///absolute/path.sqlite3`` (one connection per thread)."""

    _ddl_types: ClassVar[dict[str, str]] = {
        "SEQ": "INTEGER PRIMARY KEY AUTOINCREMENT",
        "REAL": "REAL",
        "BLOB": "BLOB",
    }
    _begin_write = "BEGIN IMMEDIATE"
    # Pure reads, cheap enough to run on the event loop (see service.store.call_store);
    # ``authenticate`` reads one key row.
    inline_reads: ClassVar[frozenset[str]] = frozenset(
        {"get_job", "get_resource", "get_key", "list_jobs", "authenticate", "artifacts"}
    )
    _begin_read = "BEGIN"

    def __init__(self, url: str) -> None:
        super().__init__(url)
        path = url.removeprefix("sqlite:///")
        if not path or path == url:
            raise StoreError(f"database_url must look like sqlite:///path, got {url!r}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # SQLite has one writer at a time; threads of this process queue on a mutex instead
        # of SQLite's busy handler, which sleeps in steps of up to 100 ms.
        self._write_lock = threading.Lock()

    @contextmanager
    def _tx(self, write: bool = True) -> Iterator[Cursor]:
        if not write:
            with super()._tx(False) as cur:
                yield cur
            return
        with self._write_lock, super()._tx(True) as cur:
            yield cur

    def _columns(self, cur: Cursor, table: str) -> set[str]:
        return {str(r[1]) for r in self._x(cur, f"PRAGMA table_info({table})").fetchall()}

    def _connect(self) -> Connection:
        # isolation_level=None: we issue BEGIN ourselves; check_same_thread off because one
        # connection serves one thread, but is closed from the owner's close().
        conn = sqlite3.connect(
            self.path, timeout=30.0, isolation_level=None, check_same_thread=False
        )
        conn.execute("PRAGMA journal_mode=WAL")
        # NORMAL is durable across process crashes in WAL mode (only an OS crash can lose the
        # last commits), which is the failure the leases are for.
        conn.execute("PRAGMA synchronous=NORMAL")
        conn.execute("PRAGMA busy_timeout=30000")
        return conn
