"""API keys as stored: scopes, the salted HMAC of the secret, creation and verification.

The web layer's authentication and the CLI's ``thermoplan keys`` both use these; they live
with the store so that the CLI creates a key without importing the web stack (FastAPI).
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import time

from service.errors import KeyScopeError
from service.store.base import JobStore, KeyRecord

__all__ = ["SCOPES", "SCOPE_RANK", "create_api_key", "verify_key"]

SCOPES = ("read", "write", "admin")
# a scope allows every scope of lower or equal rank (admin implies write and read)
SCOPE_RANK = {s: i for i, s in enumerate(SCOPES)}


def _digest(salt: str, secret: str) -> str:
    return hmac.new(bytes.fromhex(salt), secret.encode(), hashlib.sha256).hexdigest()


def create_api_key(store: JobStore, name: str, scopes: tuple[str, ...]) -> tuple[str, KeyRecord]:
    """Store a new key (hashed) and return its plaintext, shown to the user once."""
    bad = [s for s in scopes if s not in SCOPE_RANK]
    if bad or not scopes:
        raise KeyScopeError(f"scopes must be a non-empty subset of {SCOPES}, got {scopes!r}")
    key_id, secret, salt = secrets.token_hex(6), secrets.token_urlsafe(32), secrets.token_hex(16)
    rec = KeyRecord(key_id, name, salt, _digest(salt, secret), tuple(scopes), time.time(), False)
    store.put_key(rec)
    return f"tpk_{key_id}_{secret}", rec


def verify_key(store: JobStore, presented: str) -> KeyRecord | None:
    """The stored key matching ``presented``, or None (unknown, revoked or wrong secret)."""
    parts = presented.split("_", 2)
    if len(parts) != 3 or parts[0] != "tpk" or not parts[1] or not parts[2]:
        return None
    rec = store.get_key(parts[1])
    if rec is None or rec.revoked:
        return None
    if not hmac.compare_digest(rec.hash, _digest(rec.salt, parts[2])):
        return None
    return rec
