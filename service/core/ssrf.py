"""The SSRF guard of webhook URLs (DESIGN §19), as pure functions over a URL and the addresses
its host resolved to: which callback a tenant may register, and which address a delivery
connects to.

A URL passes when its scheme is ``https`` (``http`` too with ``allow_http``), it names no user
or password, and *every* address its host resolves to is public: not loopback, private
(RFC 1918, fc00::/7), link-local (169.254/16 — cloud metadata — and fe80::/10), CGNAT
(100.64/10), multicast, unspecified, reserved or otherwise not global — nor an IPv6 form that
carries one of those (IPv4-mapped ``::ffff:a.b.c.d``, IPv4-compatible ``::a.b.c.d``, NAT64
``64:ff9b::/96``, 6to4, Teredo). A host written as a number in any form ``inet_aton`` reads
(``127.1``, ``2130706433``, ``0x7f.0.0.1``) is that address, not a name. Ranges in
``allow`` (``TEXGEN_WEBHOOK_ALLOW_CIDRS``) pass whatever they are. The delivery then connects
to the address that was checked (``Pinned.address``), so a resolver that answers differently
a second time cannot move it."""

from __future__ import annotations

import ipaddress
import re
import socket
from collections.abc import Sequence
from dataclasses import dataclass
from urllib.parse import urlsplit

IPAddress = ipaddress.IPv4Address | ipaddress.IPv6Address
IPNetwork = ipaddress.IPv4Network | ipaddress.IPv6Network

NAMED = {  # the ranges DESIGN §19 names, with the reason a refusal gives
    "loopback": ("127.0.0.0/8", "::1/128"),
    "private": ("10.0.0.0/8", "172.16.0.0/12", "192.168.0.0/16", "fc00::/7"),
    "link-local": ("169.254.0.0/16", "fe80::/10"),
    "shared (CGNAT)": ("100.64.0.0/10",),
    "multicast": ("224.0.0.0/4", "ff00::/8"),
    "unspecified": ("0.0.0.0/8", "::/128"),
    # deprecated or translating IPv6 forms: site-local, IPv4-translated, IPv4-compatible
    "reserved": ("fec0::/10", "::ffff:0:0:0/96", "::/96"),
}
RANGES = [(ipaddress.ip_network(net), reason) for reason, nets in NAMED.items() for net in nets]
NAT64 = ipaddress.ip_network("64:ff9b::/96")
NUMERIC_HOST = re.compile(r"^(0x[0-9a-f]*|[0-9]+)(\.(0x[0-9a-f]*|[0-9]+))*$")


class RefusedError(ValueError):
    """The URL may not be called; the message says why (it is the 422's detail)."""


@dataclass(frozen=True)
class Target:
    """A callback URL, taken apart."""

    scheme: str
    host: str
    port: int
    path: str
    """path and query, as the request line sends them"""

    @property
    def host_header(self) -> str:
        default = {"https": 443, "http": 80}[self.scheme]
        host = f"[{self.host}]" if ":" in self.host else self.host
        return host if self.port == default else f"{host}:{self.port}"


@dataclass(frozen=True)
class Pinned:
    """Where one attempt connects: the checked address, with the name for Host and TLS."""

    target: Target
    address: IPAddress

    @property
    def url(self) -> str:
        """The URL with the address in place of the name (the connection goes there)."""
        host = f"[{self.address}]" if self.address.version == 6 else str(self.address)
        return f"{self.target.scheme}://{host}:{self.target.port}{self.target.path}"


def parse(url: str, *, allow_http: bool = False) -> Target:
    """The URL's parts, or ``RefusedError``: a scheme other than https (http with
    ``allow_http``), a user or password, no host, a bad port, anything but printable ASCII
    (an international name in its punycode form, ``xn--…``; other characters
    percent-encoded), backslashes."""
    if any(not 0x21 <= ord(c) <= 0x7E for c in url):
        raise RefusedError(
            "the URL must be printable ASCII without spaces (a name as punycode, xn--…;"
            " other characters percent-encoded)"
        )
    if "\\" in url:
        raise RefusedError("the URL has backslashes")
    try:
        parts = urlsplit(url)
        hostname = parts.hostname
    except ValueError as exc:  # "Invalid IPv6 URL" and the like
        raise RefusedError(f"the URL does not parse: {exc}") from None
    scheme = parts.scheme.lower()
    if scheme != "https" and not (scheme == "http" and allow_http):
        raise RefusedError("the URL must be https" + (" or http" if allow_http else ""))
    if "@" in parts.netloc or parts.username is not None or parts.password is not None:
        raise RefusedError("the URL may not name a user or password")
    host = (hostname or "").rstrip(".")
    if not host:
        raise RefusedError("the URL has no host")
    try:
        port = parts.port if parts.port is not None else (443 if scheme == "https" else 80)
    except ValueError:
        raise RefusedError("the URL's port is not a number from 1 to 65535") from None
    if not 0 < port < 65536:
        raise RefusedError("the URL's port is not a number from 1 to 65535")
    path = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
    return Target(scheme, host.lower(), port, path)


def literal(host: str) -> IPAddress | None:
    """The address a host names by itself (dotted, IPv6, or a number ``inet_aton`` reads:
    ``127.1``, ``2130706433``, ``0x7f.1``), or None: a name to resolve."""
    try:
        return ipaddress.ip_address(host.strip("[]"))
    except ValueError:
        pass
    if NUMERIC_HOST.match(host):
        try:
            return ipaddress.IPv4Address(socket.inet_aton(host))
        except OSError:
            raise RefusedError(f"{host!r} is not an address") from None
    return None


def embedded(ip: ipaddress.IPv6Address) -> ipaddress.IPv4Address | None:
    """The IPv4 address an IPv6 one carries (mapped, compatible, NAT64, 6to4, Teredo)."""
    if ip.ipv4_mapped is not None:
        return ip.ipv4_mapped
    if ip in NAT64 or int(ip) >> 32 == 0:  # NAT64 and the deprecated ::a.b.c.d form
        return ipaddress.IPv4Address(int(ip) & 0xFFFFFFFF)
    if ip.sixtofour is not None:
        return ip.sixtofour
    if ip.teredo is not None:
        return ip.teredo[1]
    return None


def forbidden(ip: IPAddress) -> str | None:
    """Why a delivery may not connect to ``ip`` (None: it may)."""
    for net, reason in RANGES:
        if ip.version == net.version and ip in net:
            return reason
    if isinstance(ip, ipaddress.IPv6Address):
        inner = embedded(ip)
        if inner is not None:
            why = forbidden(inner)
            if why is not None:
                return f"{why} (in an IPv6 form)"
    if not ip.is_global:
        return "not public"
    return None


def allowed(ip: IPAddress, allow: Sequence[IPNetwork]) -> bool:
    """Whether an operator's range (``TEXGEN_WEBHOOK_ALLOW_CIDRS``) takes ``ip`` (or the
    IPv4 address it carries)."""
    inner = embedded(ip) if isinstance(ip, ipaddress.IPv6Address) else None
    return any((a.version == net.version and a in net) for net in allow for a in (ip, inner) if a)


def check(addresses: Sequence[IPAddress], allow: Sequence[IPNetwork] = ()) -> None:
    """``RefusedError`` unless every address is public or in an allowed range."""
    if not addresses:
        raise RefusedError("the host resolves to no address")
    for ip in addresses:
        why = forbidden(ip)
        if why is not None and not allowed(ip, allow):
            raise RefusedError(f"the host resolves to an address that is {why}")


def pin(
    url: str,
    resolved: Sequence[str],
    *,
    allow: Sequence[IPNetwork] = (),
    allow_http: bool = False,
    only_allowed: bool = False,
) -> Pinned:
    """The address a delivery to ``url`` connects to, given what its host resolved to (for a
    host that is an address, ``resolved`` is not consulted); ``RefusedError`` when any
    address is refused. ``only_allowed``: nothing but ``allow``'s ranges, and the host must
    be an address (no name is resolved)."""
    target = parse(url, allow_http=allow_http)
    own = literal(target.host)
    if only_allowed:
        if own is None:
            raise RefusedError("the host must be an address: names are not resolved here")
        if not allowed(own, allow):
            raise RefusedError(f"{own} is not in the ranges receivers may be in")
    addresses = [own] if own is not None else [ipaddress.ip_address(a) for a in resolved]
    check(addresses, allow)
    return Pinned(target, addresses[0])


def networks(spec: str) -> list[IPNetwork]:
    """``TEXGEN_WEBHOOK_ALLOW_CIDRS``: comma-separated ranges (``ValueError`` names a bad
    one)."""
    out: list[IPNetwork] = []
    for part in filter(None, (p.strip() for p in spec.split(","))):
        try:
            out.append(ipaddress.ip_network(part, strict=False))
        except ValueError:
            raise ValueError(f"{part!r} is not a CIDR range") from None
    return out
