"""Typed dependencies of the routes: declare ``_p: ReadScope`` instead of repeating
``Depends(require("read"))`` with an untyped parameter (the FastAPI full-stack template's
``deps.py`` pattern)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Protocol

from fastapi import Depends

from service.web.auth import Principal, require
from service.web.routers.common import IdempotencyKey

if TYPE_CHECKING:
    from prometheus_client import Counter

    from service.settings import Settings
    from service.store import JobStore
    from service.store.blobs import BlobStore
    from service.web.auth import KeyCache
    from service.web.observability import Metrics

__all__ = ["AdminScope", "AppState", "IdempotencyKeyHeader", "ReadScope", "WriteScope"]


class AppState(Protocol):
    """What ``create_app`` puts on ``app.state``; routes read it through
    ``routers.common.state(request)`` (Starlette types ``app.state`` as anything)."""

    settings: Settings
    store: JobStore
    blobs: BlobStore
    metrics: Metrics
    key_cache: KeyCache
    metrics_jobs_submitted: Counter


ReadScope = Annotated[Principal, Depends(require("read"))]
WriteScope = Annotated[Principal, Depends(require("write"))]
AdminScope = Annotated[Principal, Depends(require("admin"))]
# The ``Idempotency-Key`` request header (the middleware replays; the route only declares it).
IdempotencyKeyHeader = Annotated[str | None, Depends(IdempotencyKey)]
