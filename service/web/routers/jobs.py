"""``/v1/jobs``: jobs as long-running operations (AIP-151)."""

import functools
import time
import uuid
from typing import TYPE_CHECKING, Annotated

import anyio.to_thread
from fastapi import APIRouter, Body, Header, Path, Query, Request, Response
from starlette.datastructures import State

from api_schemas.jobs import JOB_ID_PATTERN, Job, JobPage, JobState
from api_schemas.kinds._base import JobRequestBase
from api_schemas.traceability import TRACE_ID_PATTERN
from api_schemas.webhooks import WebhookStatus
from service.jobs.admission import admission_errors
from service.jobs.progress import eta_seconds
from service.jobs.registry import job_kinds, job_request_union
from service.netguard import WebhookTargetError, check_target, parse_networks
from service.problems import ApiError
from service.settings import Settings
from service.store import FINAL_STATES, IdempotencyClaim, IdempotencyLost, JobRecord, call_store
from service.views import completed_event_payload, job_etag, job_model
from service.web.deps import AdminScope, IdempotencyKeyHeader, ReadScope, WriteScope
from service.web.middleware import CLAIM_STATE, fault_point
from service.web.routers.common import (
    PageSize,
    PageToken,
    decode_page_token,
    encode_page_token,
    etag_matches,
    not_found,
    problems,
    state,
)

if TYPE_CHECKING:  # mypy's alone (PEP 747); FastAPI reads only the routes' own annotations
    from pydantic import BaseModel
    from typing_extensions import TypeForm

__all__ = ["build_router", "job_view"]

JobId = Annotated[str, Path(pattern=JOB_ID_PATTERN, description="Job identifier.")]
_HDR = {"schema": {"type": "string"}}


def _eta_s(rec: JobRecord, now: float) -> float | None:
    """A kind with measured stages: the worker's ETA model counted down to ``now``
    (service.jobs.progress); else elapsed time scaled by the remaining fraction. None
    when not running or before the first report."""
    fraction = float(rec.progress.get("fraction", 0.0))
    if rec.state != "running" or rec.started_at is None or not 0.0 < fraction < 1.0:
        return None
    eta = eta_seconds(rec.progress, now)
    if eta is not None:
        return eta
    return round(max(now - rec.started_at, 0.0) * (1.0 - fraction) / fraction, 3)


def _webhook_status(rec: JobRecord) -> WebhookStatus | None:
    if not rec.webhook_url:
        return None
    d = rec.delivery
    if d is None:
        return WebhookStatus(state="waiting", delivered=False, attempts=0)
    return WebhookStatus(
        state=d.state,  # type: ignore[arg-type]
        delivered=d.state == "delivered",
        attempts=d.attempts,
        last_status=d.last_status,
        last_error=d.last_error,
    )


def job_view(rec: JobRecord) -> Job:
    """The API model of a job with its ETA and webhook delivery state."""
    return job_model(rec).model_copy(
        update={"eta_s": _eta_s(rec, time.time()), "webhook": _webhook_status(rec)}
    )


def _job_response(rec: JobRecord, status: int = 200, retry_after: int = 1) -> Response:
    headers = {"ETag": job_etag(rec), "Location": f"/v1/jobs/{rec.id}"}
    if rec.state not in FINAL_STATES:
        headers["Retry-After"] = str(retry_after)
    return Response(
        job_view(rec).model_dump_json(),
        status_code=status,
        media_type="application/json",
        headers=headers,
    )


def _check_admission(body: JobRequestBase, st: State) -> None:
    """422 naming the field for every rule a worker would enforce (service.jobs.admission)."""
    errors = admission_errors(body, st.store)
    if errors:
        raise ApiError(
            422,
            str(errors[0]["msg"]),
            slug="validation",
            title="Request validation failed",
            errors=errors,
        )


def _webhook_problem(msg: str) -> ApiError:
    return ApiError(
        422,
        msg,
        slug="validation",
        title="Request validation failed",
        errors=[{"loc": ["body", "webhook_url"], "msg": msg, "type": "unsafe_webhook_target"}],
    )


async def _check_webhook(url: str | None, settings: Settings) -> None:
    """422 naming ``webhook_url`` unless the target resolves to allowed addresses only."""
    if not url:
        return
    allow = parse_networks(settings.webhook_allow_networks)
    try:  # in a thread: a DNS lookup must not stall the event loop
        await anyio.to_thread.run_sync(
            functools.partial(check_target, url, allow, unresolved_ok=True)
        )
    except WebhookTargetError as exc:
        raise _webhook_problem(str(exc)) from None


def _submit(req: JobRequestBase, st: State, claim: tuple[str, str] | None, retry: int) -> Response:
    """Create the job (with its key's recorded answer, when the request carries a key)."""
    _check_admission(req, st)
    data = req.model_dump(mode="json")
    answer: list[Response] = []

    def render(rec: JobRecord) -> tuple[int, dict[str, str], bytes]:
        resp = _job_response(rec, 202, retry)
        answer.append(resp)
        kept = {k: v for k, v in resp.headers.items() if k.lower() != "content-length"}
        return resp.status_code, kept, bytes(resp.body)

    idem = IdempotencyClaim(claim[0], claim[1], render) if claim else None
    try:
        rec = st.store.create_job(uuid.uuid4().hex, data["kind"], data, req.webhook_url, idem)
    except IdempotencyLost:
        raise ApiError(
            409,
            "this request's Idempotency-Key went stale and a retry took it over; retry to get "
            "that request's answer",
            slug="idempotency-in-flight",
        ) from None
    return answer[0] if answer else _job_response(rec, 202, retry)


def build_router() -> APIRouter:
    """The ``/v1/jobs`` routes; the request body is the union of the registered kinds."""
    router = APIRouter(prefix="/v1/jobs", tags=["jobs"])
    _add_create(router, job_request_union())
    _add_list(router, "|".join(job_kinds()))
    _add_get(router)
    _add_cancel(router)
    _add_delete(router)
    return router


def _add_create(router: APIRouter, request_union: "TypeForm[BaseModel]") -> None:
    @router.post(
        "",
        operation_id="createJob",
        status_code=202,
        response_model=Job,
        summary="Submit a job",
        description=(
            "Beyond the request schema, these rules are checked here, each refused with 422 "
            "naming the field (`errors[].loc`), so a queued job never fails for its inputs' "
            "form: every number is finite (no `NaN` / `Infinity`); `timing`: each leg of "
            "`legs_rad` is >= 2 waypoints of 6 joint values inside the KR 16-2's joint limits "
            "and starts where the previous leg ends; a stored `part.part_id` (not invalid), "
            "`cell_id`, `thermogram_id`, `measured_thermogram_id`; a succeeded coverage or "
            "inspection job for `coverage_job_id`, motion or inspection job for "
            "`motion_job_id`, calibration job that calibrated a camera for "
            "`calibration_job_id`; `femu`: no file path in `spec.measured`."
        ),
        responses={
            202: {
                "description": "Accepted; poll the Location.",
                "headers": {"Location": _HDR, "Retry-After": _HDR, "ETag": _HDR},
            },
            **problems(409, 413),
        },
    )
    async def create_job(
        request: Request,
        body: Annotated[request_union, Body()],  # type: ignore[valid-type]
        _key: IdempotencyKeyHeader,
        _p: WriteScope,
    ) -> Response:
        st = state(request)
        req: JobRequestBase = body
        await _check_webhook(req.webhook_url, st.settings)
        claim = getattr(request.state, CLAIM_STATE, None)
        resp = await call_store(st.store, _submit, req, st, claim, st.settings.retry_after_s)
        fault_point(st.settings, "after-job-commit")
        st.metrics_jobs_submitted.inc()
        return resp


def _add_list(router: APIRouter, kind_names: str) -> None:
    @router.get(
        "",
        operation_id="listJobs",
        response_model=JobPage,
        summary="List jobs, newest first",
        responses=problems(400),
    )
    def list_jobs(
        request: Request,
        page_size: PageSize = 50,
        page_token: PageToken = None,
        state_: Annotated[JobState | None, Query(alias="state")] = None,
        kind: Annotated[str | None, Query(pattern=f"^({kind_names})$")] = None,
        serial_number: Annotated[
            str | None,
            Query(pattern=TRACE_ID_PATTERN, description="Only jobs for this part serial number."),
        ] = None,
        order_id: Annotated[
            str | None, Query(pattern=TRACE_ID_PATTERN, description="Only jobs of this order.")
        ] = None,
        *,
        _p: ReadScope,
    ) -> JobPage:
        st = state(request)
        filters = {
            "state": state_.value if state_ else None,
            "kind": kind,
            "serial_number": serial_number,
            "order_id": order_id,
        }
        before = decode_page_token(page_token, filters)
        rows = st.store.list_jobs(
            state=filters["state"],
            kind=kind,
            before_seq=before,
            limit=page_size + 1,
            serial_number=serial_number,
            order_id=order_id,
        )
        more = len(rows) > page_size
        rows = rows[:page_size]
        token = encode_page_token(rows[-1].seq, filters) if more else ""
        return JobPage(jobs=[job_view(r) for r in rows], next_page_token=token)


def _add_get(router: APIRouter) -> None:
    @router.get(
        "/{job_id:id}",
        operation_id="getJob",
        response_model=Job,
        summary="Get a job: state, progress, result or error",
        responses={
            200: {"headers": {"ETag": _HDR, "Retry-After": _HDR}},
            304: {"description": "Not modified (If-None-Match matches the ETag)."},
            **problems(404),
        },
    )
    async def get_job(
        request: Request,
        job_id: JobId,
        if_none_match: Annotated[str | None, Header(max_length=1024)] = None,
        *,
        _p: ReadScope,
    ) -> Response:
        st = state(request)
        rec = await call_store(st.store, st.store.get_job, job_id)
        if rec is None:
            raise not_found("job", job_id)
        if etag_matches(if_none_match, job_etag(rec)):
            return Response(status_code=304, headers={"ETag": job_etag(rec)})
        return _job_response(rec, 200, st.settings.retry_after_s)


def _add_cancel(router: APIRouter) -> None:
    @router.post(
        "/{job_id:id}:cancel",
        operation_id="cancelJob",
        response_model=Job,
        summary="Cancel a job (queued: at once; running: at its next progress report)",
        responses=problems(404, 409, 413),
    )
    def cancel_job(
        request: Request,
        job_id: JobId,
        _key: IdempotencyKeyHeader,
        _p: WriteScope,
    ) -> Response:
        st = state(request)
        rec = st.store.get_job(job_id)
        if rec is None:
            raise not_found("job", job_id)
        if rec.state in FINAL_STATES:
            raise ApiError(409, f"job {job_id} is already {rec.state}", slug="job-final")
        payload = None
        if rec.webhook_url:
            final = job_model(rec).model_copy(update={"state": JobState.cancelled, "done": True})
            payload = completed_event_payload(final)
        rec = st.store.request_cancel(job_id, payload)
        if rec is None:
            raise not_found("job", job_id)
        return _job_response(rec, 200, st.settings.retry_after_s)


def _add_delete(router: APIRouter) -> None:
    @router.delete(
        "/{job_id:id}",
        operation_id="deleteJob",
        status_code=204,
        summary="Delete a finished or queued job and its artifacts",
        responses=problems(404, 409),
    )
    def delete_job(request: Request, job_id: JobId, _p: AdminScope) -> Response:
        st = state(request)
        rec = st.store.get_job(job_id)
        if rec is None:
            raise not_found("job", job_id)
        if rec.state == "running":
            raise ApiError(409, f"job {job_id} is running; cancel it first", slug="job-running")
        st.store.delete_job(job_id)
        st.blobs.remove_job(job_id)
        return Response(status_code=204)
