"""Who may talk to the OPC UA server, and with which certificate.

- Anonymous sessions are refused: the only identity token is a user name, ``apikey``, with a
  thermoplan API key as its password (``thermoplan keys create``). A key with read scope may
  browse, read and request job responses; the job order commands need write scope.
- Messages are signed (Basic256Sha256 Sign) or signed and encrypted (SignAndEncrypt) with the
  server certificate the operator provides, or one generated on first start in the data folder.
- Client certificates: with a trusted-certificates folder, only the DER certificates in it are
  accepted (by SHA-256 fingerprint); without one, any well-formed client certificate is.

The request's user is handed to the method callbacks through a context variable set by the
permission check asyncua runs on every request, in the task that then runs the method.
"""

from __future__ import annotations

import contextvars
import socket
from dataclasses import dataclass, field
from pathlib import Path

from asyncua import ua
from asyncua.common.utils import Buffer
from asyncua.crypto.cert_gen import setup_self_signed_certificate
from asyncua.crypto.permission_rules import PermissionRuleset, User, UserRole
from asyncua.server.internal_server import InternalServer
from asyncua.server.user_managers import UserManager
from cryptography import x509
from cryptography.hazmat.primitives import hashes
from cryptography.x509.oid import ExtendedKeyUsageOID

from service.store import JobStore
from service.web.auth import verify_key

__all__ = [
    "USER_NAME",
    "ApiKeyRuleset",
    "ApiKeyUser",
    "ApiKeyUserManager",
    "TrustedCertificates",
    "current_user",
    "has_scope",
    "server_certificate",
]

USER_NAME = "apikey"
_RANK = {"read": 0, "write": 1, "admin": 2}

current_user: contextvars.ContextVar[User | None] = contextvars.ContextVar(
    "thermoplan_opcua_user", default=None
)


@dataclass
class ApiKeyUser(User):
    """A session opened with an API key: its id and scopes."""

    scopes: frozenset[str] = field(default_factory=frozenset)


def has_scope(user: User | None, scope: str) -> bool:
    """The user holds ``scope`` (read < write < admin)."""
    if not isinstance(user, ApiKeyUser):
        return False
    return any(_RANK.get(s, -1) >= _RANK[scope] for s in user.scopes)


class ApiKeyUserManager(UserManager):
    """User ``apikey``, password an API key of the store; anything else is refused."""

    def __init__(self, store: JobStore) -> None:
        self.store = store

    def get_user(self, iserver: InternalServer, username: str | None = None,
                 password: str | None = None, certificate: bytes | None = None) -> User | None:  # fmt: skip
        if username != USER_NAME or not password:
            return None
        rec = verify_key(self.store, password)
        if rec is None:
            return None
        return ApiKeyUser(role=UserRole.User, name=rec.id, scopes=frozenset(rec.scopes))


class ApiKeyRuleset(PermissionRuleset):
    """Every request needs an API-key session with read scope; no address-space edits."""

    _EDITS = frozenset(
        ua.NodeId(ua.Int32(i))
        for i in (
            ua.ObjectIds.AddNodesRequest_Encoding_DefaultBinary,
            ua.ObjectIds.DeleteNodesRequest_Encoding_DefaultBinary,
            ua.ObjectIds.AddReferencesRequest_Encoding_DefaultBinary,
            ua.ObjectIds.DeleteReferencesRequest_Encoding_DefaultBinary,
            ua.ObjectIds.WriteRequest_Encoding_DefaultBinary,
        )
    )

    def check_validity(self, user: User, action_type_id: ua.NodeId, body: Buffer) -> bool:
        current_user.set(user)
        return has_scope(user, "read") and action_type_id not in self._EDITS


class TrustedCertificates:
    """Certificate validator: the client's certificate must be one of the folder's."""

    def __init__(self, folder: Path) -> None:
        self.fingerprints = {
            x509.load_der_x509_certificate(p.read_bytes()).fingerprint(hashes.SHA256())
            for p in sorted(folder.iterdir())
            if p.suffix.lower() == ".der"
        }

    async def __call__(self, cert: x509.Certificate, app: ua.ApplicationDescription) -> None:
        if cert.fingerprint(hashes.SHA256()) not in self.fingerprints:
            raise ua.uaerrors.BadCertificateUntrusted


async def server_certificate(folder: Path, app_uri: str) -> tuple[Path, Path]:
    """(certificate DER, private key PEM) in ``folder``, generated when absent or expired."""
    folder.mkdir(parents=True, exist_ok=True)
    cert, key = folder / "server_cert.der", folder / "server_key.pem"
    await setup_self_signed_certificate(
        key,
        cert,
        app_uri,
        socket.gethostname(),
        [ExtendedKeyUsageOID.CLIENT_AUTH, ExtendedKeyUsageOID.SERVER_AUTH],
        {"countryName": "DE", "organizationName": "thermoplan", "commonName": "thermoplan opcua"},
    )
    return cert, key
