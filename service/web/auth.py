"""API keys: hashed at rest (HMAC-SHA256 with a per-key salt), scopes read < write < admin."""

from __future__ import annotations

import threading
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from service.problems import ApiError

if TYPE_CHECKING:
    from service.web.deps import AppState

from service.store import SCOPE_RANK, SCOPES, call_store, create_api_key, verify_key

__all__ = [
    "SCOPES",
    "KeyCache",
    "Principal",
    "authenticate",
    "create_api_key",
    "metrics_guard",
    "require",
    "verify_key",
]

_bearer = HTTPBearer(auto_error=False, description="API key: `Authorization: Bearer tpk_...`")


@dataclass(frozen=True)
class Principal:
    key_id: str | None  # None: anonymous (only when allow_anonymous)
    scopes: frozenset[str]

    def allows(self, scope: str) -> bool:
        return any(SCOPE_RANK[s] >= SCOPE_RANK[scope] for s in self.scopes)


class KeyCache:
    """Validated keys for a few seconds: saves a store read and an HMAC on every request."""

    def __init__(self, ttl_s: float) -> None:
        self.ttl_s = ttl_s
        self._items: dict[str, tuple[float, Principal]] = {}
        self._lock = threading.Lock()

    def get(self, token: str) -> Principal | None:
        with self._lock:
            hit = self._items.get(token)
        if hit and hit[0] > time.monotonic():
            return hit[1]
        return None

    def put(self, token: str, principal: Principal) -> None:
        if self.ttl_s <= 0:
            return
        with self._lock:
            if len(self._items) > 10_000:
                self._items.clear()
            self._items[token] = (time.monotonic() + self.ttl_s, principal)


def _unauthorised(detail: str) -> ApiError:
    return ApiError(401, detail, slug="unauthorized", headers={"WWW-Authenticate": "Bearer"})


def authenticate(state: AppState, authorization: str | None) -> Principal | None:
    """The principal an ``Authorization`` header (or its absence) stands for; None: refused."""
    if not authorization:
        return Principal(None, frozenset(SCOPES)) if state.settings.allow_anonymous else None
    scheme, _, token = authorization.partition(" ")
    if scheme.lower() != "bearer" or not token.strip():
        return None
    token = token.strip()
    principal: Principal | None = state.key_cache.get(token)
    if principal is None:
        rec = verify_key(state.store, token)
        if rec is None:
            return None
        principal = Principal(rec.id, frozenset(rec.scopes))
        state.key_cache.put(token, principal)
    return principal


def require(scope: str) -> Callable[..., Awaitable[Principal]]:
    """A dependency admitting requests whose key (or anonymous access) grants ``scope``."""

    # async: FastAPI would run a plain def in the thread pool, a hop per request; a cache hit
    # is a dict lookup, and a miss one indexed read (inline for SQLite, see call_store).
    async def dependency(
        request: Request, creds: HTTPAuthorizationCredentials | None = Depends(_bearer)
    ) -> Principal:
        state = request.app.state
        if creds is None:
            if request.headers.get("authorization"):
                raise _unauthorised("the Authorization header must be `Bearer <api key>`")
            if state.settings.allow_anonymous:
                return Principal(None, frozenset(SCOPES))
            raise _unauthorised(
                "an API key is required (Authorization: Bearer tpk_...); create one with "
                "`thermoplan keys create`"
            )
        header = f"Bearer {creds.credentials}"
        principal = state.key_cache.get(creds.credentials)
        if principal is None:
            principal = await call_store(state.store, authenticate, state, header)
        if principal is None:
            raise _unauthorised("the API key is unknown, revoked or malformed")
        if not principal.allows(scope):
            raise ApiError(
                403,
                f"this operation needs scope {scope!r}; the key has {sorted(principal.scopes)}",
                slug="forbidden",
            )
        return principal

    # Read by service.web.openapi: every operation states the scope it needs.
    dependency.required_scope = scope  # type: ignore[attr-defined]
    return dependency


async def metrics_guard(request: Request) -> None:
    """``/metrics`` needs ``Settings.metrics_scope`` (default read); "" leaves it open."""
    scope = request.app.state.settings.metrics_scope
    if scope:
        await require(scope)(request, await _bearer(request))


metrics_guard.required_scope = "read"  # type: ignore[attr-defined]
