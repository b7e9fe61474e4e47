"""Prometheus metrics: jobs by state, phase durations, queue depth, worker restarts."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Histogram, generate_latest
from prometheus_client.core import GaugeMetricFamily
from prometheus_client.registry import Collector

PHASES = ("queued", "load", "compile", "upload", "render", "readback", "encode", "total")
BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300)


class _Live(Collector):
    """Values read at scrape time from the store and the pool."""

    def __init__(self, read: Callable[[], dict[str, Any]]) -> None:
        self.read = read

    def collect(self) -> Iterable[GaugeMetricFamily]:
        now = self.read()
        jobs = GaugeMetricFamily("texgen_jobs", "Jobs in the store by state", labels=["state"])
        for state, n in now.get("jobs", {}).items():
            jobs.add_metric([state], n)
        yield jobs
        yield GaugeMetricFamily(
            "texgen_queue_depth", "Jobs waiting for a worker", value=now.get("queue_depth", 0)
        )
        workers = GaugeMetricFamily("texgen_workers", "Workers by state", labels=["state"])
        for state, n in now.get("workers", {}).items():
            workers.add_metric([state], n)
        yield workers
        if "webhooks_pending" in now:
            yield GaugeMetricFamily(
                "texgen_webhook_deliveries_pending",
                "Webhook deliveries waiting for an attempt or in one",
                value=now["webhooks_pending"],
            )


class Metrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.phase = Histogram(
            "texgen_job_phase_seconds",
            "Time per job phase",
            ["phase"],
            buckets=BUCKETS,
            registry=self.registry,
        )
        self.worker_restarts = Counter(
            "texgen_worker_restarts", "Worker processes replaced", registry=self.registry
        )
        self.finished = Counter(
            "texgen_jobs_finished", "Jobs finished by outcome", ["outcome"], registry=self.registry
        )
        self.cache_hits = Counter(
            "texgen_cache_hits",
            "Jobs answered from an identical succeeded job's files",
            registry=self.registry,
        )
        self.requests = Counter(
            "texgen_http_requests",
            "HTTP requests by route and status",
            ["method", "route", "status"],
            registry=self.registry,
        )

        self.webhook_deliveries = Counter(
            "texgen_webhook_deliveries",
            "Webhook delivery attempts by event and outcome (delivered, retry, failed, disabled)",
            ["event", "outcome"],
            registry=self.registry,
        )
        self.webhook_latency = Histogram(
            "texgen_webhook_delivery_latency_seconds",
            "From the event to its delivery (the receiver's 2xx), retries included",
            ["event"],
            buckets=BUCKETS,
            registry=self.registry,
        )
        self.webhook_attempt = Histogram(
            "texgen_webhook_attempt_seconds",
            "One delivery attempt, resolution to the answer",
            buckets=BUCKETS,
            registry=self.registry,
        )

    def watch(self, read: Callable[[], dict[str, Any]]) -> None:
        self.registry.register(_Live(read))

    def observe_report(self, report: dict[str, Any], queued_s: float | None = None) -> None:
        for phase, ms in report.get("timings_ms", {}).items():
            if phase in PHASES:
                self.phase.labels(phase).observe(ms / 1e3)
        if queued_s is not None:
            self.phase.labels("queued").observe(queued_s)

    def job_finished(self, outcome: str) -> None:
        self.finished.labels({"done": "succeeded"}.get(outcome, outcome)).inc()

    def exposition(self) -> bytes:
        return generate_latest(self.registry)
