"""Helpers shared by the routers: error docs, page tokens, ETags, the Idempotency-Key header."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any

from fastapi import Header, Query, Request
from starlette.convertors import Convertor, register_url_convertor

from service.problems import ApiError

if TYPE_CHECKING:
    from service.web.deps import AppState

__all__ = [
    "PAGE_TOKEN_PATTERN",
    "IdempotencyKey",
    "PageSize",
    "PageToken",
    "decode_page_token",
    "encode_page_token",
    "etag_matches",
    "not_found",
    "problems",
    "resource_page",
    "state",
]


class IdConvertor(Convertor[str]):
    """Path segment of an id: no ':' so ``/v1/jobs/{id}:cancel`` never matches ``/{id}``."""

    regex = "[A-Za-z0-9_-]+"

    def convert(self, value: str) -> str:
        return value

    def to_string(self, value: str) -> str:
        return value


register_url_convertor("id", IdConvertor())

_DESCRIPTIONS = {
    400: "Bad request: an unparseable body or an invalid page token.",
    401: "Missing, malformed or unknown API key.",
    403: "The API key lacks the scope this operation needs.",
    404: "No such resource.",
    409: "Conflict with the resource's state, or the Idempotency-Key is in flight.",
    413: "Body larger than the limit: THERMOPLAN_MAX_BODY_BYTES (default 1 MiB) for JSON, "
    "THERMOPLAN_MAX_UPLOAD_BYTES (default 64 MiB) for part and thermogram uploads.",
    422: "Validation failed (field-level `errors`), or Idempotency-Key reused with another body.",
    500: "Internal error.",
}


def problems(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entries for error codes (rewritten to application/problem+json)."""
    base = (400, 401, 403, 422, 500)
    return {c: {"description": _DESCRIPTIONS[c]} for c in sorted({*base, *codes})}


def state(request: Request) -> AppState:
    return request.app.state  # set by create_app; Starlette types it as anything


def not_found(what: str, ident: str) -> ApiError:
    return ApiError(404, f"no {what} with id {ident!r}", slug="not-found")


def etag_matches(if_none_match: str | None, etag: str) -> bool:
    if not if_none_match:
        return False
    tags = [t.strip() for t in if_none_match.split(",")]
    bare = etag.removeprefix("W/")
    return "*" in tags or any(t.removeprefix("W/") == bare for t in tags)


# A page token is the position (seq) to continue before: keyset paging, so any token the
# pattern admits is a valid position (one from other filters simply continues there under
# the filters given), and the schema can say exactly what the server accepts.
PAGE_TOKEN_PATTERN = r"^([1-9][0-9]{0,17})?$"

# The paging parameters of every listing (jobs, parts, cells, thermograms), declared once.
PageSize = Annotated[int, Query(ge=1, le=1000)]
PageToken = Annotated[
    str | None,
    Query(
        max_length=18,
        pattern=PAGE_TOKEN_PATTERN,
        description="next_page_token of the previous page.",
    ),
]


def encode_page_token(seq: int, filters: dict[str, Any] | None = None) -> str:
    return str(int(seq))


def decode_page_token(token: str | None, filters: dict[str, Any] | None = None) -> int | None:
    """The seq to continue before (None: the first page); 400 if the token is garbled."""
    if not token:
        return None
    if not token.isdigit() or len(token) > 18:
        raise ApiError(400, "page_token is not a token this server issued", slug="bad-page-token")
    return int(token)


def resource_page(
    request: Request, kind: str, page_size: int, page_token: str | None
) -> tuple[list[dict[str, Any]], str]:
    """One page of stored resources of ``kind``, newest first: (bodies, next_page_token)."""
    before = decode_page_token(page_token, {})
    rows = state(request).store.list_resources(kind, before_seq=before, limit=page_size + 1)
    token = encode_page_token(rows[page_size - 1].seq, {}) if len(rows) > page_size else ""
    return [r.body for r in rows[:page_size]], token


def IdempotencyKey(
    idempotency_key: str | None = Header(
        default=None,
        alias="Idempotency-Key",
        max_length=255,
        description="Retries with the same key and body replay the first response (keys are "
        "kept 24 h, per API key); the same key with another body is a 422, while the first "
        "request is still running a 409.",
    ),
) -> str | None:
    return idempotency_key
