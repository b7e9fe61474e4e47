"""The webhook sender (DESIGN §19): an asyncio task of each API process that claims the
deliveries due in the job store, makes each attempt and writes its outcome.

It runs in the API process on both back-ends. Embedded, that is the only process there is.
Distributed, the API is the part that talks to the outside world and is stateless, so any
number of them share the work through the store's leases; a Celery task would put slow
receivers on the workers that render (an attempt may take the whole timeout) and Redis'
broker cannot hold retries hours away (its redelivery is the visibility timeout, not a due
time). A request never waits for a delivery, nor does a worker: they only write rows.

One attempt: the URL checked again by the SSRF guard with a fresh resolution, the
connection made to the address that was checked (the name only in ``Host`` and TLS's SNI and
certificate check), no redirect followed, the whole attempt bounded by
``TEXGEN_WEBHOOK_TIMEOUT_S``, the answer read to 4 KiB and kept to 256 bytes."""

from __future__ import annotations

import asyncio
import functools
import logging
import random
import secrets
import socket
import time
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

import httpx

from service.core import logs, ssrf
from service.core.settings import Settings
from service.jobs.context import Services
from service.webhooks import deliveries, signing

log = logging.getLogger("texgen.webhooks")

Resolver = Callable[[str, int], Awaitable[list[str]]]
T = TypeVar("T")
POLL_S = 0.05
"""How often an idle sender looks for due deliveries."""
SWEEP_CHECK_S = 1.0
"""How often it looks for sweeps that completed."""


PER_ENDPOINT = 4
"""Attempts at once to one endpoint, per API process: a slow receiver cannot take every slot."""
DNS = ThreadPoolExecutor(8, thread_name_prefix="webhook-dns")
"""Lookups have threads of their own: a hung resolver never holds up a claim or a settle."""


async def system_resolve(host: str, port: int) -> list[str]:
    """Every address ``host`` resolves to (the system resolver, as the connection would)."""
    infos = await asyncio.get_running_loop().run_in_executor(
        DNS, functools.partial(socket.getaddrinfo, host, port, type=socket.SOCK_STREAM)
    )
    return list(dict.fromkeys(str(info[4][0]) for info in infos))


async def pin(url: str, settings: Settings, resolve: Resolver = system_resolve) -> ssrf.Pinned:
    """The address a delivery to ``url`` connects to now: its host resolved (a host that is
    an address is not) and every address checked; ``RefusedError`` otherwise."""
    allow_http = settings.webhook_allow_http
    only_allowed = settings.webhook_egress == "allowed"
    target = ssrf.parse(url, allow_http=allow_http)
    resolved: list[str] = []
    if ssrf.literal(target.host) is None and not only_allowed:
        try:
            resolved = await resolve(target.host, target.port)
        except OSError as exc:
            raise ssrf.RefusedError(f"the host does not resolve ({exc})") from None
    allow = settings.allow_networks()
    return ssrf.pin(url, resolved, allow=allow, allow_http=allow_http, only_allowed=only_allowed)


class Sender:
    def __init__(
        self,
        services: Services,
        resolve: Resolver | None = None,
        rng: random.Random | None = None,
    ) -> None:
        self.services = services
        self.settings = services.settings
        self.store: Any = services.store
        self.resolve = resolve or system_resolve
        self.rng = rng or random.Random()
        self.token = secrets.token_hex(8)
        self.lease_s = self.settings.webhook_timeout_s + 30.0
        self.delays = self.settings.retry_delays()
        self.inflight: set[asyncio.Task[None]] = set()
        self.per_endpoint: dict[str, int] = {}
        self.task: asyncio.Task[None] | None = None
        self.io = ThreadPoolExecutor(4, thread_name_prefix="webhook-store")
        self.client = httpx.AsyncClient(
            follow_redirects=False,
            trust_env=False,  # never through a proxy: the guard checked the address itself
            timeout=self.settings.webhook_timeout_s,
            limits=httpx.Limits(max_keepalive_connections=0),
        )

    # ------------------------------------------------------------------ the loop

    def start(self) -> None:
        self.task = asyncio.get_running_loop().create_task(self.run(), name="webhook-sender")

    async def stop(self) -> None:
        """Stop claiming; let the attempts under way finish (each is bounded by the
        timeout), then close. What is left waits in the store for the next start."""
        if self.task is not None:
            self.task.cancel()
            await asyncio.gather(self.task, return_exceptions=True)
        if self.inflight:
            await asyncio.wait(self.inflight, timeout=self.settings.webhook_timeout_s + 1)
        await self.client.aclose()
        self.io.shutdown(wait=False)

    async def call(self, fn: Callable[..., T], *args: Any) -> T:
        """A store call on the sender's own threads (never on the loop)."""
        return await asyncio.get_running_loop().run_in_executor(self.io, fn, *args)

    async def run(self) -> None:
        last_sweeps = 0.0
        while True:
            try:
                free = self.settings.webhook_concurrency - len(self.inflight)
                claimed = await self.claim(free) if free > 0 else []
                endpoints = await self.call(self.endpoints, claimed) if claimed else {}
                for row in await self.spread(claimed):
                    self.spawn(row, endpoints.get(row["webhook"]))
                if time.monotonic() - last_sweeps > SWEEP_CHECK_S:
                    last_sweeps = time.monotonic()
                    await self.call(self.sweeps)
                if len(self.inflight) >= self.settings.webhook_concurrency:
                    # full: claim again as soon as an attempt ends
                    await asyncio.wait(
                        self.inflight, timeout=POLL_S, return_when=asyncio.FIRST_COMPLETED
                    )
                elif not claimed:
                    await asyncio.sleep(POLL_S)
            except asyncio.CancelledError:
                raise
            except Exception:  # the store is away: try again in a while, never die
                log.exception("webhook sender")
                await asyncio.sleep(1.0)

    async def claim(self, limit: int) -> list[dict[str, Any]]:
        def take() -> list[dict[str, Any]]:  # leases on the store's clock (DESIGN §28)
            now = self.store.now()
            got: list[dict[str, Any]] = self.store.claim_deliveries(
                now, self.lease_s, limit, self.token
            )
            return got

        rows: list[dict[str, Any]] = await self.call(take)
        return rows

    async def spread(self, claimed: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """The claimed deliveries this process attempts now: at most ``PER_ENDPOINT`` to an
        endpoint at once; the rest go back, due in a second (their attempts unchanged)."""
        now, take, back = time.time(), [], []
        count = dict(self.per_endpoint)
        for row in claimed:
            n = count.get(row["webhook"], 0)
            if n < PER_ENDPOINT:
                count[row["webhook"]] = n + 1
                take.append(row)
            else:
                back.append({**row, "status": "pending", "next_at": now + 1.0})
        for row in back:
            await self.call(self.store.settle_delivery, row, self.token)
        return take

    def spawn(self, row: dict[str, Any], endpoint: dict[str, Any] | None) -> None:
        hook = row["webhook"]
        self.per_endpoint[hook] = self.per_endpoint.get(hook, 0) + 1

        def done(task: asyncio.Task[None]) -> None:
            self.inflight.discard(task)
            left = self.per_endpoint.get(hook, 1) - 1
            if left:
                self.per_endpoint[hook] = left
            else:
                self.per_endpoint.pop(hook, None)

        task = asyncio.create_task(self.attempt(row, endpoint))
        self.inflight.add(task)
        task.add_done_callback(done)

    # ------------------------------------------------------------------ one attempt

    def endpoints(self, claimed: list[dict[str, Any]]) -> dict[str, dict[str, Any] | None]:
        """The endpoint of each claimed delivery, read once per endpoint."""
        ids = {row["webhook"] for row in claimed}
        return {i: self.store.get_webhook(None, i) for i in ids}

    async def attempt(self, row: dict[str, Any], endpoint: dict[str, Any] | None) -> None:
        if endpoint is None:  # deleted meanwhile (its deliveries with it, or this one after)
            await self.call(self.store.drop_delivery, row["id"])
            return
        started = time.time()
        try:
            if endpoint["enabled"]:
                code, error, text = await self.post(endpoint, row, int(started))
            else:
                code, error, text = None, "the endpoint is disabled", None
        except Exception as exc:  # a bug of ours must not leave the delivery leased forever
            log.exception("webhook attempt", extra={"delivery": row["id"]})
            code, error, text = None, f"the attempt failed in Texgen ({type(exc).__name__})", None
        try:
            await self.call(self.settle, endpoint, row, code, error, text, started)
        except Exception:  # the store is away: the lease lapses and the attempt is made again
            log.exception("webhook settle", extra={"delivery": row["id"]})

    async def post(
        self, endpoint: dict[str, Any], row: dict[str, Any], timestamp: int
    ) -> tuple[int | None, str | None, str | None]:
        """(status code, error, the answer's first bytes) of one POST."""
        timeout = self.settings.webhook_timeout_s
        try:
            async with asyncio.timeout(timeout):
                pinned = await self.pin(endpoint["url"])
                head = signing.headers(endpoint, row, timestamp)
                head["host"] = pinned.target.host_header
                head["accept-encoding"] = "identity"  # the kept bytes are the answer's own
                ext = (
                    {"sni_hostname": pinned.target.host} if pinned.target.scheme == "https" else {}
                )
                request = self.client.build_request(
                    "POST", pinned.url, content=row["body"].encode(), headers=head, extensions=ext
                )
                response = await self.client.send(request, stream=True)
                try:
                    got = b""
                    async for chunk in response.aiter_raw():
                        got += chunk
                        if len(got) >= deliveries.RESPONSE_READ:
                            break
                finally:
                    await response.aclose()
        except ssrf.RefusedError as exc:
            return None, f"refused by the SSRF guard: {exc}", None
        except TimeoutError:
            return None, f"no answer within {timeout:g} s", None
        except (httpx.HTTPError, OSError) as exc:
            return None, f"{type(exc).__name__}: {exc}"[:256], None
        text = got[: deliveries.RESPONSE_KEPT].decode("utf-8", "replace")
        return response.status_code, None, text

    async def pin(self, url: str) -> ssrf.Pinned:
        return await pin(url, self.settings, self.resolve)

    def settle(
        self,
        endpoint: dict[str, Any],
        row: dict[str, Any],
        code: int | None,
        error: str | None,
        text: str | None,
        started: float,
    ) -> None:
        """Write the attempt's outcome: delivered (2xx), retried after the next delay, or
        failed (delays used up, the endpoint disabled; a 410 disables it)."""
        now = self.store.now()  # the retry's due time on the clock the claims read
        attempts = row["attempts"] + 1
        out = {**row, "attempts": attempts, "last_status_code": code, "last_response": text}
        delay = None
        if code is not None and 200 <= code < 300:
            outcome, error = "delivered", None
        elif code == 410:
            outcome, error = "disabled", "the receiver answered 410 Gone: endpoint disabled"
        elif not endpoint["enabled"]:
            outcome = "failed"
        else:
            error = error or f"the receiver answered {code}"
            delay = deliveries.next_delay(attempts, self.delays, self.rng)
            outcome = "retry" if delay is not None else "failed"
        out["last_error"] = error
        out["status"] = {"delivered": "delivered", "retry": "pending"}.get(outcome, "failed")
        out["next_at"] = now + delay if delay is not None else None
        if outcome == "delivered":
            out["delivered_at"] = now
        if not self.store.settle_delivery(out, self.token):
            return  # the lease lapsed and another sender has it now
        if outcome == "disabled":
            self.disable(endpoint["id"], "the receiver answered 410 Gone")
        metrics = self.services.metrics
        metrics.webhook_deliveries.labels(row["type"], outcome).inc()
        metrics.webhook_attempt.observe(time.time() - started)
        if outcome == "delivered":
            metrics.webhook_latency.labels(row["type"]).observe(now - row["created_at"])
        logs.log(
            log,
            logging.INFO if outcome == "delivered" else logging.WARNING,
            "webhook attempt",
            delivery=row["id"],
            webhook=endpoint["id"],
            event=row["type"],
            attempt=attempts,
            outcome=outcome,
            status_code=code,
            error=error,
        )

    def disable(self, webhook_id: str, reason: str) -> None:
        def off(row: dict[str, Any]) -> dict[str, Any]:
            return {**row, "enabled": False, "disabled_reason": reason}

        self.store.update_webhook(None, webhook_id, off)  # nothing if it was deleted

    # ------------------------------------------------------------------ sweeps

    def sweeps(self) -> None:
        """``sweep.completed`` for each open sweep whose cells are all done (once: the store
        closes a sweep for one sender only)."""
        for sweep_id, tenant in self.store.open_sweeps():
            try:
                self.sweep(sweep_id, tenant)
            except Exception:  # this one's store is away: the others go on, it is seen again
                log.exception("sweep.completed", extra={"sweep": sweep_id})

    def sweep(self, sweep_id: str, tenant: str) -> None:
        from service.core.errors import ProblemError
        from service.jobs import sweeps

        try:
            record = sweeps.load(self.services.results, sweep_id)
        except ProblemError:  # expired
            self.store.close_sweep(sweep_id, [])
            return
        resource = sweeps.resource(self.services, record)
        if resource.status not in ("succeeded", "failed", "expired"):
            return
        now = time.time()
        data = resource.model_dump(mode="json", by_alias=True)
        text = deliveries.body("sweep.completed", data, now)
        made = deliveries.fan_out(
            self.store.endpoints_of(tenant),
            "sweep.completed",
            sweeps.sweep_path(sweep_id),
            text,
            now,
        )
        self.store.close_sweep(sweep_id, made)
