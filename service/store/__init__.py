"""Durable state: the ``JobStore`` protocol and its SQLite and PostgreSQL implementations."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from service.errors import StoreError
from service.store.base import (
    FINAL_STATES,
    ArtifactRecord,
    DeliveryRecord,
    IdempotencyClaim,
    IdempotencyLost,
    IdempotencyOutcome,
    JobRecord,
    JobStore,
    KeyRecord,
    ResourceRecord,
)
from service.store.keys import SCOPE_RANK, SCOPES, create_api_key, verify_key
from service.store.location import database_url, default_data_dir, store_location

__all__ = [
    "FINAL_STATES",
    "SCOPES",
    "SCOPE_RANK",
    "ArtifactRecord",
    "DeliveryRecord",
    "IdempotencyClaim",
    "IdempotencyLost",
    "IdempotencyOutcome",
    "JobRecord",
    "JobStore",
    "KeyRecord",
    "ResourceRecord",
    "call_store",
    "create_api_key",
    "database_url",
    "default_data_dir",
    "open_store",
    "redact_url",
    "store_location",
    "verify_key",
]


T = TypeVar("T")


async def call_store(store: object, fn: Callable[..., T], *args: object) -> T:
    """Run a store call from async code: SQLite reads inline, anything else in a thread.

    SQLite reads take tens of microseconds (a local file; WAL readers never wait), less than
    a thread hop. A write may wait for the database lock held by a worker process (SQLite's
    busy handler sleeps in steps of up to 100 ms), and PostgreSQL calls wait on the network:
    inline, either would stall every request of the process behind it.
    """
    if getattr(fn, "__name__", "") in getattr(store, "inline_reads", ()):
        return fn(*args)
    import anyio.to_thread  # here: the CLI's store commands never need it (~30 ms to import)

    return await anyio.to_thread.run_sync(fn, *args)


def redact_url(url: str) -> str:
    """``url`` with its password replaced by ``***`` (for start-up lines and logs)."""
    head, sep, tail = url.rpartition("@")
    if not sep:
        return url
    scheme, _, cred = head.partition("://")
    return f"{scheme}://{cred.split(':', 1)[0]}:***@{tail}"


def open_store(url: str, *, migrate: bool = True) -> JobStore:
    """The store for ``url`` (``sqlite:///path`` or ``postgresql://...``), schema migrated."""
    store: JobStore
    if url.startswith("sqlite:///"):
        from service.store.sqlite import SqliteJobStore

        store = SqliteJobStore(url)
    elif url.startswith(("postgresql://", "postgres://")):
        from service.store.postgres import PostgresJobStore

        store = PostgresJobStore(url)
    else:
        raise StoreError(
            f"database_url {url!r} is not supported: use sqlite:///path or postgresql://..."
        )
    if migrate:
        store.migrate()
    return store
