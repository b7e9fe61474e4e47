"""The SSRF guard of webhook URLs (DESIGN §19) as pure functions over a URL and the addresses
a resolver stub returns: no packet leaves this process in these tests."""

from __future__ import annotations

import asyncio
import ipaddress

import pytest

from service.core import ssrf
from service.core.settings import Settings
from service.webhooks.sender import pin

PUBLIC = "93.184.215.14"

REFUSED_LITERALS = [
    ("https://169.254.169.254/latest/meta-data", "link-local"),
    ("https://10.0.0.1/hook", "private"),
    ("https://172.16.5.4/hook", "private"),
    ("https://192.168.1.1/hook", "private"),
    ("https://100.64.0.1/hook", "CGNAT"),
    ("https://[fd00::1]/hook", "private"),
    ("https://[fe80::1]/hook", "link-local"),
    ("https://[::ffff:10.0.0.1]/hook", "private"),
    ("https://[::ffff:127.0.0.1]/hook", "loopback"),
    ("https://[::10.0.0.1]/hook", "reserved"),  # IPv4-compatible
    ("https://[64:ff9b::a9fe:a9fe]/hook", "link-local"),  # NAT64 of 169.254.169.254
    ("https://[2002:a00:1::]/hook", "private"),  # 6to4 of 10.0.0.1
    ("https://0.0.0.0/hook", "unspecified"),
    ("https://[::]/hook", "unspecified"),
    ("https://[::1]:8443/hook", "loopback"),
    ("https://127.0.0.1/hook", "loopback"),
    ("https://127.1/hook", "loopback"),
    ("https://2130706433/hook", "loopback"),
    ("https://0x7f000001/hook", "loopback"),
    ("https://0x7f.1/hook", "loopback"),
    ("https://017700000001/hook", "loopback"),  # octal
    ("https://224.0.0.1/hook", "multicast"),
    ("https://[ff02::1]/hook", "multicast"),
    ("https://198.18.0.1/hook", "not public"),  # benchmarking range
    ("https://[fec0::1]/hook", "reserved"),  # site-local
    ("https://[::ffff:0:7f00:1]/hook", "reserved"),  # IPv4-translated
    ("https://[::8.8.8.8]/hook", "reserved"),  # IPv4-compatible, even of a public address
]


@pytest.mark.parametrize("url,why", REFUSED_LITERALS)
def test_forbidden_addresses_written_in_the_url(url: str, why: str) -> None:
    with pytest.raises(ssrf.RefusedError, match=why):
        ssrf.pin(url, resolved=[PUBLIC])  # a literal host is never resolved


@pytest.mark.parametrize(
    "addresses,why",
    [
        (["10.0.0.1"], "private"),
        ([PUBLIC, "169.254.169.254"], "link-local"),  # any one refused address refuses
        (["::ffff:192.168.0.7"], "private"),
        (["fe80::1%2"], "link-local"),
        ([], "no address"),
    ],
)
def test_a_name_whose_resolver_returns_a_refused_address(addresses: list[str], why: str) -> None:
    with pytest.raises(ssrf.RefusedError, match=why):
        ssrf.pin("https://hooks.example.com/x", resolved=addresses)


def test_public_addresses_pass_and_the_first_is_pinned() -> None:
    pinned = ssrf.pin("https://Hooks.Example.com:8443/in?x=1", ["2606:2800:220:1::", PUBLIC])
    assert pinned.address == ipaddress.ip_address("2606:2800:220:1::")
    assert pinned.url == "https://[2606:2800:220:1::]:8443/in?x=1"
    assert pinned.target.host == "hooks.example.com"
    assert pinned.target.host_header == "hooks.example.com:8443"
    assert ssrf.pin(f"https://{PUBLIC}/", []).url == f"https://{PUBLIC}:443/"


@pytest.mark.parametrize(
    "url,why",
    [
        ("http://hooks.example.com/x", "must be https"),
        ("ftp://hooks.example.com/x", "must be https"),
        ("https://user:pw@hooks.example.com/x", "user or password"),
        ("https://user@hooks.example.com/x", "user or password"),
        ("https://hooks.example.com@10.0.0.1/x", "user or password"),
        ("https:///x", "no host"),
        ("https://hooks.example.com:99999/x", "port"),
        ("https://hooks.example.com:0/x", "port"),
        ("https://hooks.example.com/a b", "without spaces"),
        ("https://hooks.example.com\\@10.0.0.1/", "backslashes"),
        ("https://hooks.example.com/\x7f", "printable ASCII"),
        ("https://bücher.example/x", "punycode"),
        ("https://[::1/x", "does not parse"),
        ("https://999.1.1.1.1/x", "not an address"),
    ],
)
def test_malformed_or_unsafe_urls(url: str, why: str) -> None:
    with pytest.raises(ssrf.RefusedError, match=why):
        ssrf.pin(url, [PUBLIC])


def test_http_only_when_allowed() -> None:
    assert ssrf.pin("http://hooks.example.com/x", [PUBLIC], allow_http=True).target.port == 80


def test_allowed_ranges_let_private_receivers_in() -> None:
    allow = ssrf.networks("127.0.0.0/8, ::1/128,10.1.0.0/16")
    assert ssrf.pin("https://127.0.0.1:9/x", [], allow=allow).address.is_loopback
    assert ssrf.pin("https://[::1]:9/x", [], allow=allow).address.is_loopback
    assert str(ssrf.pin("https://[::ffff:127.0.0.2]/x", [], allow=allow).address) == (
        "::ffff:7f00:2"
    )
    with pytest.raises(ssrf.RefusedError, match="private"):
        ssrf.pin("https://10.2.0.1/x", [], allow=allow)  # not in an allowed range
    with pytest.raises(ValueError, match="not a CIDR"):
        ssrf.networks("10.0.0.0/33")


def test_rebinding_resolver_cannot_move_the_connection() -> None:
    """The guard checks one resolution and the delivery connects to that address: a resolver
    that answers a public address first and a private one next is asked once per attempt."""
    answers = [[PUBLIC], ["10.0.0.1"]]
    asked: list[str] = []

    async def rebinding(host: str, port: int) -> list[str]:
        asked.append(host)
        return answers[len(asked) - 1]

    pinned = asyncio.run(pin("https://rebind.example.com/x", Settings(), rebinding))
    assert asked == ["rebind.example.com"]
    assert str(pinned.address) == PUBLIC and pinned.url.startswith(f"https://{PUBLIC}:443/")
    with pytest.raises(ssrf.RefusedError, match="private"):  # the next attempt checks again
        asyncio.run(pin("https://rebind.example.com/x", Settings(), rebinding))


def test_a_name_that_does_not_resolve() -> None:
    async def nxdomain(host: str, port: int) -> list[str]:
        raise OSError("Name or service not known")

    with pytest.raises(ssrf.RefusedError, match="does not resolve"):
        asyncio.run(pin("https://nothing.invalid/x", Settings(), nxdomain))


def test_allowed_egress_takes_addresses_in_its_ranges_only() -> None:
    """``TEXGEN_WEBHOOK_EGRESS=allowed`` (the tests' servers): no name is resolved, and a
    public address is refused too."""
    allow = ssrf.networks("127.0.0.0/8")
    kw = {"allow": allow, "allow_http": True, "only_allowed": True}
    assert ssrf.pin("http://127.0.0.1:5/x", [], **kw).address.is_loopback  # type: ignore[arg-type]
    with pytest.raises(ssrf.RefusedError, match="names are not resolved"):
        ssrf.pin("http://hooks.example.com/x", [PUBLIC], **kw)  # type: ignore[arg-type]
    with pytest.raises(ssrf.RefusedError, match="not in the ranges"):
        ssrf.pin(f"http://{PUBLIC}/x", [], **kw)  # type: ignore[arg-type]
    settings = Settings(webhook_egress="allowed", webhook_allow_cidrs="127.0.0.0/8")

    async def never(host: str, port: int) -> list[str]:
        raise AssertionError("resolved a name")

    with pytest.raises(ssrf.RefusedError, match="names are not resolved"):
        asyncio.run(pin("https://hooks.example.com/x", settings, never))
