"""Outbound-request guard for webhooks (SSRF): only public addresses, unless allow-listed.

A webhook URL names a host the *server* connects to, so a client could aim it at the
server's own loopback services, the cloud metadata address (169.254.169.254) or machines on
the plant network. Every address a target resolves to must be globally routable, or lie in
one of the networks the operator allow-lists (``Settings.webhook_allow_networks``).

Host spellings are normalised the way the C resolver reads them (``2130706433``,
``0x7f.1``, ``0177.0.0.1``, ``127.1``, ``[::1]``, ``[::ffff:127.0.0.1]``), and names are
resolved (``localhost``, or a DNS name pointing at 10.0.0.5). The check is repeated at
delivery, and the connection then goes to the checked address itself (the Host header and
the TLS server name keep the original name), so a DNS answer changed after the check
(rebinding) cannot redirect the request.
"""

from __future__ import annotations

import ipaddress
import socket
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from urllib.parse import urlsplit

from service.errors import ServiceError

__all__ = [
    "IpAddress",
    "IpNetwork",
    "ResolvedTarget",
    "WebhookTargetError",
    "blocked_reason",
    "check_target",
    "parse_ip_host",
    "parse_networks",
]

IpAddress = ipaddress.IPv4Address | ipaddress.IPv6Address
IpNetwork = ipaddress.IPv4Network | ipaddress.IPv6Network
Resolver = Callable[[str, int], Sequence[str]]


class WebhookTargetError(ServiceError):
    """A webhook URL is malformed or points at an address the server must not call."""


@dataclass(frozen=True)
class ResolvedTarget:
    """A checked target: connect to ``address``; send ``host`` as Host header and TLS name."""

    scheme: str
    host: str
    port: int
    address: IpAddress
    target: str  # path and query, e.g. "/hook?x=1"

    @property
    def pinned_url(self) -> str:
        """The URL with the host replaced by the checked address."""
        ip = f"[{self.address}]" if self.address.version == 6 else str(self.address)
        return f"{self.scheme}://{ip}:{self.port}{self.target}"

    @property
    def host_header(self) -> str:
        default = 443 if self.scheme == "https" else 80
        host = f"[{self.host}]" if ":" in self.host else self.host
        return host if self.port == default else f"{host}:{self.port}"


def _ipv4_number(part: str) -> int | None:
    """One dotted part as inet_aton reads it: decimal, 0x hex or 0-prefixed octal."""
    try:
        if part[:2].lower() == "0x":
            return int(part[2:] or "0", 16)
        if len(part) > 1 and part.startswith("0"):
            return int(part[1:], 8)
        return int(part, 10) if part.isdigit() else None
    except ValueError:
        return None


def _parse_ipv4_loose(host: str) -> ipaddress.IPv4Address | None:
    """IPv4 in any inet_aton form (1 to 4 parts; the last fills the remaining bytes)."""
    parts = host.rstrip(".").split(".") if host else []
    if not 1 <= len(parts) <= 4:
        return None
    numbers = [_ipv4_number(p) for p in parts]
    if any(n is None for n in numbers):
        return None
    *head, last = [int(n) for n in numbers if n is not None]
    if any(n > 255 for n in head) or last >= 256 ** (4 - len(head)):
        return None
    value = last
    for i, n in enumerate(head):
        value += n << (8 * (3 - i))
    return ipaddress.IPv4Address(value)


def parse_ip_host(host: str) -> IpAddress | None:
    """The address a URL host spells, or None when it is a name to resolve."""
    h = host.strip()
    if h.startswith("[") and h.endswith("]"):
        h = h[1:-1]
    if ":" in h:
        try:
            return ipaddress.IPv6Address(h.split("%", 1)[0])
        except ValueError:
            return None
    return _parse_ipv4_loose(h)


def _embedded_ipv4(addr: IpAddress) -> ipaddress.IPv4Address | None:
    """The IPv4 address inside an IPv4-mapped, -compatible, 6to4 or NAT64 IPv6 address."""
    if addr.version != 6:
        return None
    assert isinstance(addr, ipaddress.IPv6Address)
    if addr.ipv4_mapped is not None:
        return addr.ipv4_mapped
    if addr.sixtofour is not None:
        return addr.sixtofour
    packed = int(addr)
    if packed >> 32 == 0 and packed > 1:  # ::a.b.c.d (deprecated IPv4-compatible)
        return ipaddress.IPv4Address(packed & 0xFFFFFFFF)
    if addr in ipaddress.IPv6Network("64:ff9b::/96"):
        return ipaddress.IPv4Address(packed & 0xFFFFFFFF)
    return None


def blocked_reason(addr: IpAddress) -> str | None:
    """Why ``addr`` is not a public unicast address (None when it is)."""
    inner = _embedded_ipv4(addr)
    if inner is not None:
        why = blocked_reason(inner)
        return f"{why} (embedded in {addr})" if why else None
    for flag in ("loopback", "link_local", "multicast", "unspecified", "reserved", "private"):
        if getattr(addr, f"is_{flag}"):
            return flag.replace("_", "-")
    if not addr.is_global:  # e.g. 100.64.0.0/10 (carrier-grade NAT), documentation ranges
        return "not globally routable"
    return None


def parse_networks(items: Iterable[str]) -> tuple[IpNetwork, ...]:
    """CIDR strings ("10.20.0.0/16", "127.0.0.1", "::1/128") as networks."""
    return tuple(ipaddress.ip_network(s.strip(), strict=False) for s in items if s.strip())


def _system_resolver(host: str, port: int) -> list[str]:
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    return [str(info[4][0]) for info in infos]


def check_target(
    url: str,
    allow: Sequence[IpNetwork] = (),
    *,
    resolver: Resolver = _system_resolver,
    unresolved_ok: bool = False,
) -> ResolvedTarget | None:
    """Parse ``url``, resolve its host and check every address; raise WebhookTargetError.

    All addresses a name resolves to must pass (a name with one public and one private
    address is refused: the connection could go to either). With ``unresolved_ok`` (at
    submit: the API host may not see the plant's DNS the workers see) a name that does
    not resolve returns None instead of raising; the delivery checks it again.
    """
    if any(c.isspace() or ord(c) < 32 for c in url):
        raise WebhookTargetError("webhook_url must not contain whitespace or control characters")
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as exc:
        raise WebhookTargetError(f"webhook_url {url!r} is not a valid URL: {exc}") from None
    scheme = parts.scheme.lower()
    if scheme not in ("http", "https"):
        raise WebhookTargetError(f"webhook_url must use http or https, got {scheme!r}")
    if parts.username is not None or parts.password is not None:
        raise WebhookTargetError("webhook_url must not contain user:password@ credentials")
    host = parts.hostname or ""
    host = host.rstrip(".") or host  # "example.com." is example.com
    if not host:
        raise WebhookTargetError(f"webhook_url {url!r} has no host")
    port = port or (443 if scheme == "https" else 80)
    literal = parse_ip_host(host)
    if literal is not None:
        candidates = [literal]
    else:
        try:
            found = resolver(host, port)
        except (OSError, UnicodeError):
            if unresolved_ok:
                return None
            raise WebhookTargetError(
                f"webhook_url host {host!r} does not resolve to an address"
            ) from None
        candidates = [ipaddress.ip_address(a.split("%", 1)[0]) for a in found]
        if not candidates:
            raise WebhookTargetError(f"webhook_url host {host!r} resolves to no address")
    for addr in candidates:
        why = blocked_reason(addr)
        if why and not any(addr in net for net in allow if net.version == addr.version):
            shown = host if literal is None else f"{host!r} = {addr}"
            raise WebhookTargetError(
                f"webhook_url host {shown} resolves to {addr}, a {why} address; webhooks go "
                "only to public addresses unless THERMOPLAN_WEBHOOK_ALLOW_NETWORKS lists the "
                "network"
            )
    target = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
    return ResolvedTarget(scheme, host, port, candidates[0], target)
