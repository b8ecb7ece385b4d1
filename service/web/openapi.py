"""The OpenAPI document: every error as ``application/problem+json``, the webhook documented."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

from fastapi import APIRouter, FastAPI
from fastapi.dependencies.models import Dependant
from fastapi.openapi.utils import get_openapi
from fastapi.routing import APIRoute
from pydantic import JsonValue

from api_schemas.common import Problem
from service.problems import PROBLEM_MEDIA_TYPE

__all__ = ["WEBHOOK_URL_PATTERN", "build_openapi", "install_openapi", "required_scopes"]

_PROBLEM_REF = {"$ref": "#/components/schemas/Problem"}
_RATE_LIMITED = {
    "description": "Rate limit of the API key exceeded (THERMOPLAN_RATE_LIMIT_PER_S, "
    "_BURST), or the server already serves THERMOPLAN_MAX_IN_FLIGHT requests; retry after "
    "`Retry-After` seconds.",
    "headers": {"Retry-After": {"schema": {"type": "integer", "minimum": 1}}},
    "content": {PROBLEM_MEDIA_TYPE: {"schema": _PROBLEM_REF}},
}


# What the server takes as a webhook URL, exactly (service.netguard parses it): http(s), a
# host without user:password@, an optional port 0..65535, no whitespace. Whether the host
# resolves to an allowed address is decided at submit and delivery, not by the schema.
WEBHOOK_URL_PATTERN = (
    r"^https?://[A-Za-z0-9._~%!$&'()*+,;=-]+"
    r"(:(6553[0-5]|655[0-2][0-9]|65[0-4][0-9]{2}|6[0-4][0-9]{3}|[1-5][0-9]{4}|[0-9]{1,4}))?"
    r"([/?#][!-~]*)?$"
)


def _declare_accepted(schemas: dict[str, Any], max_upload_bytes: int) -> None:
    """Make component schemas say what the server accepts (schemathesis' positive data).

    Webhook URLs get their exact pattern; multipart form fields lose the ``null`` branch
    (a form cannot send null: the field is simply left out); upload files get their size.
    """
    for name, schema in schemas.items():
        props = schema.get("properties", {})
        hook = props.get("webhook_url")
        if hook is not None:
            for branch in hook.get("anyOf", [hook]):
                if branch.get("type") == "string":
                    branch["pattern"] = WEBHOOK_URL_PATTERN
        if not name.startswith("Body_upload"):
            continue
        for field, prop in props.items():
            branches = [b for b in prop.get("anyOf", []) if b.get("type") != "null"]
            if "anyOf" in prop and len(branches) == 1:
                merged = {k: v for k, v in prop.items() if k not in ("anyOf", "default")}
                props[field] = {**branches[0], **merged}
            if field == "file":
                props[field]["maxLength"] = max_upload_bytes


def _walk(node: JsonValue) -> Iterator[dict[str, Any]]:
    """Every JSON object in ``node``, ``node`` first (depth first)."""
    if isinstance(node, dict):
        yield node
        for v in node.values():
            yield from _walk(v)
    elif isinstance(node, list):
        for v in node:
            yield from _walk(v)


def _require_discriminators(spec: dict[str, Any]) -> None:
    """A discriminated union needs its tag even where the member model has a default for
    it (pydantic cannot pick a member without it): mark the tag required in every member."""
    schemas = spec.get("components", {}).get("schemas", {})
    for node in list(_walk(spec)):
        disc = node.get("discriminator")
        if not isinstance(disc, dict) or "propertyName" not in disc:
            continue
        tag = disc["propertyName"]
        for ref in disc.get("mapping", {}).values():
            member = schemas.get(ref.rsplit("/", 1)[-1])
            if member is not None and tag in member.get("properties", {}):
                required = member.setdefault("required", [])
                if tag not in required:
                    required.append(tag)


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
    settings = getattr(app.state, "settings", None)
    _declare_accepted(schemas, settings.max_upload_bytes if settings else 64 << 20)
    _require_discriminators(spec)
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
