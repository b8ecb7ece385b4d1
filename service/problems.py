"""RFC 9457 problem documents for every error the API returns (validation and routing too)."""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from pydantic import JsonValue, ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import Response

from api_schemas.errors import ContractError, ThermoplanError
from planning.errors import (
    CellError,
    CoverageError,
    MotionError,
    PartError,
    PlanningError,
    RobotError,
    SequencingError,
    TimingError,
)
from service.errors import JobCancelled, JobInputError, RobotAdapterError
from thermal.errors import AnalysisError, SimulationError, ThermalError, ThermogramError

__all__ = [
    "PROBLEM_MEDIA_TYPE",
    "PROBLEM_TYPES",
    "ApiError",
    "ProblemType",
    "install_problem_handlers",
    "problem_bytes",
    "problem_for",
    "problem_response",
    "validation_detail",
]

PROBLEM_MEDIA_TYPE = "application/problem+json"
PROBLEM_BASE = "https://thermoplan.dev/problems/"
log = logging.getLogger("thermoplan.api")


@dataclass(frozen=True)
class ProblemType:
    """An RFC 9457 problem type: ``type`` URI slug, ``title`` and HTTP ``status``."""

    slug: str
    title: str
    status: int


# The one map from error classes to problems (jobs that fail and requests that are refused).
# The most specific class in an exception's MRO wins; anything unlisted is a 500.
PROBLEM_TYPES: dict[type[BaseException], ProblemType] = {
    JobCancelled: ProblemType("cancelled", "Cancelled", 409),
    JobInputError: ProblemType("job-input", "Job input rejected", 422),
    RobotAdapterError: ProblemType("robot-stopped", "Robot execution refused or stopped", 503),
    PartError: ProblemType("invalid-part", "Part mesh rejected", 422),
    CellError: ProblemType("invalid-cell", "Cell cannot be built", 422),
    RobotError: ProblemType("robot-model", "Robot model or kinematics failed", 422),
    CoverageError: ProblemType("coverage-failed", "View planning failed", 422),
    SequencingError: ProblemType("sequencing-failed", "Sequencing failed", 422),
    MotionError: ProblemType("motion-failed", "Motion planning failed", 422),
    TimingError: ProblemType("timing-failed", "Time parameterisation failed", 422),
    PlanningError: ProblemType("planning-failed", "Planning failed", 422),
    ThermogramError: ProblemType("invalid-thermogram", "Thermogram rejected", 422),
    SimulationError: ProblemType("simulation-failed", "Simulation failed", 422),
    AnalysisError: ProblemType("analysis-failed", "Analysis failed", 422),
    ThermalError: ProblemType("thermal-failed", "Thermal computation failed", 422),
    ValidationError: ProblemType("validation", "Validation failed", 422),
    ThermoplanError: ProblemType("rejected", "Request could not be processed", 422),
}
_CRASH = ProblemType("job-crashed", "Job failed", 500)
PROBLEM_TYPES[ContractError] = _CRASH  # our own inconsistency: never the request's fault


def problem_type_of(exc: BaseException) -> ProblemType:
    """The problem type of ``exc``: its most specific class listed in ``PROBLEM_TYPES``."""
    for cls in type(exc).__mro__:
        if cls in PROBLEM_TYPES:
            return PROBLEM_TYPES[cls]
    return _CRASH


def problem_for(exc: BaseException) -> dict[str, Any]:
    """The problem document of ``exc`` (our own message; never a library's traceback)."""
    kind = problem_type_of(exc)
    detail = str(exc) if kind is not _CRASH else f"{type(exc).__name__}: {exc}"
    return {
        "type": PROBLEM_BASE + kind.slug,
        "title": kind.title,
        "status": kind.status,
        "detail": detail,
    }


class ApiError(Exception):
    """An error with an HTTP status, a problem type slug and a specific detail message."""

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        slug: str | None = None,
        title: str | None = None,
        headers: Mapping[str, str] | None = None,
        errors: list[dict[str, Any]] | None = None,
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.slug = slug
        self.title = title or HTTPStatus(status).phrase
        self.headers = dict(headers or {})
        self.errors = errors


def problem_bytes(
    status: int,
    detail: str | None,
    *,
    slug: str | None = None,
    title: str | None = None,
    instance: str | None = None,
    errors: list[dict[str, Any]] | None = None,
) -> bytes:
    body: dict[str, Any] = {
        "type": PROBLEM_BASE + slug if slug else "about:blank",
        "title": title or HTTPStatus(status).phrase,
        "status": status,
    }
    if detail is not None:
        body["detail"] = detail
    if instance is not None:
        body["instance"] = instance
    if errors is not None:
        body["errors"] = errors
    return json.dumps(body).encode()


def problem_response(
    status: int,
    detail: str | None,
    *,
    slug: str | None = None,
    title: str | None = None,
    instance: str | None = None,
    errors: list[dict[str, Any]] | None = None,
    headers: Mapping[str, str] | None = None,
) -> Response:
    return Response(
        problem_bytes(status, detail, slug=slug, title=title, instance=instance, errors=errors),
        status_code=status,
        media_type=PROBLEM_MEDIA_TYPE,
        headers=dict(headers or {}),
    )


def _jsonable_errors(errors: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for e in errors:
        item: dict[str, Any] = {
            "loc": [str(p) if not isinstance(p, int) else p for p in e.get("loc", ())],
            "msg": str(e.get("msg", "")),
            "type": str(e.get("type", "")),
        }
        ctx = e.get("ctx")
        if ctx:
            item["ctx"] = {
                k: v if isinstance(v, int | float | str) else str(v) for k, v in ctx.items()
            }
        out.append(item)
    return out


_BRANCH = re.compile(r"^[A-Z][A-Za-z0-9_]*$")  # a model class name: a union member in a loc
_KEY_ERRORS = ("missing", "extra_forbidden")


def _branch_at(loc: Sequence[str | int]) -> int | None:
    for i, part in enumerate(loc):
        if isinstance(part, str) and _BRANCH.match(part):
            return i
    return None


def _branch_score(errs: list[dict[str, Any]]) -> int:
    """Keys a branch misses or does not know: 0 when the keys present are exactly its own."""
    return sum(e["type"] in _KEY_ERRORS for e in errs)


def _resolve_unions(errors: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], list[str]]:
    """Keep, for each plain union, only the errors of the member the client meant.

    Pydantic reports a failed union member by member ("DemoPartRef.demo: Field required"
    next to the StoredPartRef error that matters). The member meant is the one whose own
    keys the input has: fewest missing plus unknown keys. With a tie (no key, or keys of
    two members) a note says which keys each member needs instead.
    """
    groups: dict[tuple[Any, ...], dict[str, list[dict[str, Any]]]] = {}
    for e in errors:
        i = _branch_at(e["loc"])
        if i is not None:
            groups.setdefault(tuple(e["loc"][:i]), {}).setdefault(e["loc"][i], []).append(e)
    keep = {id(e) for e in errors if _branch_at(e["loc"]) is None}
    notes: list[str] = []
    for prefix, branches in groups.items():
        ranked = sorted(branches.items(), key=lambda kv: _branch_score(kv[1]))
        best = ranked[0]
        tie = len(ranked) > 1 and _branch_score(ranked[1][1]) == _branch_score(best[1])
        where = ".".join(str(p) for p in prefix)
        if tie:
            needs = []
            for name, errs in ranked:
                missing = sorted({str(e["loc"][-1]) for e in errs if e["type"] == "missing"})
                needs.append(f"{name} ({', '.join(missing)})" if missing else name)
            notes.append(
                f"{where}: give the keys of exactly one of {' | '.join(needs)}; the keys "
                "present fit none of them"
            )
            keep |= {id(e) for _, errs in ranked for e in errs}
            continue
        notes.append(f"{where} read as {best[0]}, from the keys present")
        keep |= {id(e) for e in best[1]}
    return [e for e in errors if id(e) in keep], notes


def _without_branch(loc: Sequence[str | int]) -> str:
    return ".".join(str(p) for p in loc if not (isinstance(p, str) and _BRANCH.match(p)))


def validation_detail(
    errors: list[dict[str, Any]], body: JsonValue
) -> tuple[str, list[dict[str, Any]]]:
    """The one-line detail of a 422 and the errors it keeps (union members resolved)."""
    kind = body.get("kind") if isinstance(body, dict) else None
    # The discriminated union on `kind`: pydantic puts the tag into the loc (kept there,
    # it is the contract), the detail says it once up front instead.
    tagged = isinstance(kind, str) and bool(errors) and errors[0]["loc"][:2] == ["body", kind]
    kept, notes = _resolve_unions(errors)
    if not kept:
        return "invalid request", kept
    first = kept[0]
    loc = ["body", *first["loc"][2:]] if tagged else first["loc"]
    detail = f"{_without_branch(loc)}: {first['msg']}"
    if notes and _branch_at(first["loc"]) is not None:
        note = notes[0]
        if tagged:
            note = note.replace(f"body.{kind}.", "body.", 1)
        detail = note if ": give the keys" in note else f"{detail} ({note})"
    if tagged:
        detail = f"kind={kind!r}: {detail}"
    if len(kept) > 1:
        detail += f" (and {len(kept) - 1} more)"
    return detail, kept


def _allowed_methods(request: Request) -> list[str]:
    """Methods of *every* operation on the path (Starlette lists only the first route's)."""
    app = request.app
    index = getattr(app.state, "allow_index", None)
    if index is None:
        index = []
        for template, item in app.openapi().get("paths", {}).items():
            pattern = re.sub(r"\\{[^}]+\\}", "[^/:]+", re.escape(template))
            index.append((re.compile(f"^{pattern}$"), sorted(m.upper() for m in item)))
        app.state.allow_index = index
    methods: set[str] = set()
    for regex, ms in index:
        if regex.match(request.url.path):
            methods |= set(ms)
    return sorted(methods)


def install_problem_handlers(app: FastAPI) -> None:
    """Route every exception to an ``application/problem+json`` response."""

    @app.exception_handler(ApiError)
    async def _api_error(request: Request, exc: ApiError) -> Response:
        return problem_response(
            exc.status,
            exc.detail,
            slug=exc.slug,
            title=exc.title,
            instance=request.url.path,
            errors=exc.errors,
            headers=exc.headers,
        )

    @app.exception_handler(ThermoplanError)
    async def _domain_error(request: Request, exc: ThermoplanError) -> Response:
        doc = problem_for(exc)
        return problem_response(
            doc["status"],
            doc["detail"],
            slug=doc["type"].removeprefix(PROBLEM_BASE),
            title=doc["title"],
            instance=request.url.path,
        )

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
        detail = exc.detail if isinstance(exc.detail, str) else json.dumps(exc.detail)
        if exc.status_code == 404 and detail == "Not Found":
            detail = f"no route matches {request.url.path}"
        headers = dict(exc.headers or {})
        if exc.status_code == 405:
            detail = f"{request.method} is not allowed on {request.url.path}"
            headers["Allow"] = ", ".join(_allowed_methods(request))
        return problem_response(exc.status_code, detail, instance=request.url.path, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError) -> Response:
        detail, errors = validation_detail(_jsonable_errors(exc.errors()), exc.body)
        return problem_response(
            422,
            detail,
            slug="validation",
            title="Request validation failed",
            instance=request.url.path,
            errors=errors,
        )

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> Response:
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return problem_response(
            500, "internal error; see the server log", slug="internal", instance=request.url.path
        )
