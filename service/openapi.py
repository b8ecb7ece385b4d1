"""The OpenAPI document: every error as ``application/problem+json``, the webhook documented."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fastapi import APIRouter, FastAPI
from fastapi.dependencies.models import Dependant
from fastapi.openapi.utils import get_openapi
from fastapi.routing import APIRoute

from api_schemas.common import Problem
from service.problems import PROBLEM_MEDIA_TYPE

__all__ = ["build_openapi", "install_openapi", "required_scopes"]

_PROBLEM_REF = {"$ref": "#/components/schemas/Problem"}
_RATE_LIMITED = {
    "description": "Rate limit of the API key exceeded (THERMOPLAN_RATE_LIMIT_PER_S, "
    "_BURST), or the server already serves THERMOPLAN_MAX_IN_FLIGHT requests; retry after "
    "`Retry-After` seconds.",
    "headers": {"Retry-After": {"schema": {"type": "integer", "minimum": 1}}},
    "content": {PROBLEM_MEDIA_TYPE: {"schema": _PROBLEM_REF}},
}


def _scope_of(dependant: Dependant) -> str | None:
    for dep in dependant.dependencies:
        scope = getattr(dep.call, "required_scope", None) or _scope_of(dep)
        if scope:
            return str(scope)
    return None


def required_scopes(routers: Sequence[APIRouter]) -> dict[str, str]:
    """operationId -> the scope its ``require(...)`` dependency demands."""
    out: dict[str, str] = {}
    for router in routers:
        for route in router.routes:
            if isinstance(route, APIRoute) and route.operation_id:
                if scope := _scope_of(route.dependant):
                    out[route.operation_id] = scope
    return out


def build_openapi(app: FastAPI, scopes: dict[str, str] | None = None) -> dict[str, Any]:
    spec = get_openapi(
        title=app.title,
        version=app.version,
        description=app.description,
        routes=app.routes,
        webhooks=app.webhooks.routes,
        tags=app.openapi_tags,
    )
    schemas = spec.setdefault("components", {}).setdefault("schemas", {})
    schemas["Problem"] = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    for name in ("HTTPValidationError", "ValidationError"):
        schemas.pop(name, None)
    for path_item in spec.get("paths", {}).values():
        for op in path_item.values():
            scope = (scopes or {}).get(op.get("operationId", ""))
            if scope is None:
                continue
            op["x-required-scope"] = scope
            note = f"Scope: `{scope}` (a key with `{scope}` or a higher scope)."
            op["description"] = f"{op['description']}\n\n{note}" if op.get("description") else note
            op.setdefault("responses", {})["429"] = _RATE_LIMITED
    for path_item in [*spec.get("paths", {}).values(), *spec.get("webhooks", {}).values()]:
        for op in path_item.values():
            for code, resp in op.get("responses", {}).items():
                if code.isdigit() and int(code) >= 400:
                    resp["content"] = {PROBLEM_MEDIA_TYPE: {"schema": _PROBLEM_REF}}
                    if int(code) == 422:
                        resp["description"] = (
                            "Validation failed (field-level `errors`), or Idempotency-Key "
                            "reused with another body."
                        )
    return spec


def install_openapi(app: FastAPI, scopes: dict[str, str] | None = None) -> None:
    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = build_openapi(app, scopes)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
