"""The FastAPI application factory."""

from __future__ import annotations

import logging
import threading
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager

from fastapi import Depends, FastAPI
from prometheus_client import Counter

from api_schemas.jobs import JobCompletedEvent
from service.jobs.worker import sweep_leases
from service.problems import install_problem_handlers
from service.settings import Settings
from service.store import JobStore, open_store, redact_url
from service.store.blobs import BlobStore
from service.web.auth import KeyCache
from service.web.docs import install_docs
from service.web.middleware import BodyAndIdempotencyMiddleware
from service.web.observability import Metrics, ObservabilityMiddleware
from service.web.openapi import install_openapi, required_scopes
from service.web.querycheck import reject_unknown_query
from service.web.ratelimit import RateLimitMiddleware
from service.web.routers import artifacts, cells, jobs, parts, system, thermograms
from service.web.viewer import router as viewer_router

__all__ = ["create_app"]

log = logging.getLogger("thermoplan.api")

DESCRIPTION = """Plans robotic active-thermography inspections and analyses thermograms.

Jobs are long-running operations (Google AIP-151): `POST /v1/jobs` answers 202 with a
`Location`; poll `GET /v1/jobs/{id}` (honour `Retry-After`, use `If-None-Match`) or pass a
`webhook_url` to receive a signed `job.completed` event (Standard Webhooks; the target must
resolve to a public address or an allow-listed network). Every POST takes an
`Idempotency-Key`. Every error is `application/problem+json` (RFC 9457). Authenticate with
`Authorization: Bearer <api key>` (scopes read < write < admin; each operation states the
scope it needs as `x-required-scope`). Each key may make `THERMOPLAN_RATE_LIMIT_PER_S`
requests/s (bursts of `THERMOPLAN_RATE_LIMIT_BURST`); beyond that, and when the server is
full, the answer is 429 with `Retry-After`. A request without a working key is answered 401
before its body is read; an address that keeps failing authentication gets 429. Under
overload, reads of existing jobs and the viewer are still served. `/healthz` is liveness,
`/readyz` readiness (the store answers and is migrated).
"""

TAGS = [
    {"name": "jobs", "description": "Submit, poll, list, cancel and delete jobs."},
    {"name": "artifacts", "description": "Result files of finished jobs."},
    {"name": "parts", "description": "Part meshes (STL/OBJ/PLY), content-addressed."},
    {"name": "cells", "description": "Robot cells."},
    {"name": "thermograms", "description": "Recorded thermal sequences for analysis."},
    {"name": "system", "description": "Health and metrics."},
]


def _lifespan(
    store: JobStore, settings: Settings, own_store: bool
) -> Callable[[FastAPI], AbstractAsyncContextManager[None]]:
    """Start the lease sweeper with the app, stop it (and close an own store) at shutdown."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # The API sweeps expired leases too: a dead worker's job shows `queued` again within
        # seconds even while every live worker is busy (or none is running).
        stop = threading.Event()
        sweeper = threading.Thread(
            target=sweep_leases, args=(store, settings, stop), name="lease-sweeper", daemon=True
        )
        sweeper.start()
        log.info(
            "api started",
            extra={"data_dir": str(settings.data_dir), "store": redact_url(store.url)},
        )
        yield
        stop.set()
        sweeper.join(timeout=5)
        if own_store:
            store.close()

    return lifespan


def _declare_webhooks(app: FastAPI) -> None:
    """The ``job.completed`` callback in the OpenAPI document (``webhooks``)."""

    @app.webhooks.post("job.completed", operation_id="jobCompleted", tags=["jobs"])
    def job_completed(body: JobCompletedEvent) -> None:
        """Sent to the job's `webhook_url` when it ends (succeeded, failed or cancelled).

        Signed per Standard Webhooks: verify `webhook-signature` (v1 HMAC-SHA256 over
        `{webhook-id}.{webhook-timestamp}.{body}`) with the server's secret; deduplicate on
        `webhook-id`. Failed deliveries are retried with exponential backoff.
        """


def create_app(settings: Settings | None = None, store: JobStore | None = None) -> FastAPI:
    """Build the app; the store is opened from ``settings`` unless one is given."""
    settings = settings or Settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    own_store = store is None
    store = store or open_store(settings.resolved_database_url())

    lifespan = _lifespan(store, settings, own_store)
    app = FastAPI(
        title="thermoplan",
        version="0.1.0",
        description=DESCRIPTION,
        openapi_tags=TAGS,
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
        dependencies=[Depends(reject_unknown_query)],
    )
    metrics = Metrics(store.count_jobs_by_state)
    app.state.settings = settings
    app.state.store = store
    app.state.blobs = BlobStore(settings.data_dir)
    app.state.metrics = metrics
    app.state.key_cache = KeyCache(settings.key_cache_s)
    app.state.metrics_jobs_submitted = Counter(
        "thermoplan_jobs_submitted", "Jobs accepted by POST /v1/jobs", registry=metrics.registry
    )
    install_problem_handlers(app)
    routers = (
        jobs.build_router(),
        artifacts.router,
        parts.router,
        cells.router,
        thermograms.router,
        system.router,
        viewer_router,
    )
    for router in routers:
        app.include_router(router)

    _declare_webhooks(app)
    install_docs(app)
    app.add_middleware(BodyAndIdempotencyMiddleware, get_state=lambda: app.state)
    app.add_middleware(RateLimitMiddleware, get_state=lambda: app.state)
    app.add_middleware(ObservabilityMiddleware, metrics=metrics)
    install_openapi(app, required_scopes(routers))
    return app
