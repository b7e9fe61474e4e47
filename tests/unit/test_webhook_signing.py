"""Signatures, rotation, bodies and retry delays of webhooks (DESIGN §19), checked against
the Standard Webhooks spec's published test vector and the ``standardwebhooks`` package."""

from __future__ import annotations

import base64
import json
import random
import time

import pytest
from standardwebhooks.webhooks import Webhook as Verifier
from standardwebhooks.webhooks import WebhookVerificationError

from schemas.webhooks import SECRET_PATTERN, WebhookCreate
from service.webhooks import deliveries, endpoints, signing

# the spec's test vector (standard-webhooks/standard-webhooks, spec/standard-deliveries.md)
VECTOR_SECRET = "whsec_MfKQ9r8GKYqrTwjUPD8ILPZIo2LaLaSw"
VECTOR_ID = "msg_p5jXN8AQM9LWM0D4loKWxJek"
VECTOR_TS = 1614265330
VECTOR_BODY = b'{"test": 2432232314}'
VECTOR_SIG = "v1,g0hM9SsE+OTPJTGt/tmIKtSyZlE3uFJELVlNIOLJ1OE="


def test_signature_matches_the_spec_vector() -> None:
    assert signing.signature([VECTOR_SECRET], VECTOR_ID, VECTOR_TS, VECTOR_BODY) == VECTOR_SIG


def endpoint(now: float) -> dict[str, object]:
    row, _ = endpoints.new_endpoint(
        "t", WebhookCreate(url="https://h.example.com/x", events=["job.succeeded"]), now
    )
    return row


def delivery(row: dict[str, object], now: float) -> dict[str, object]:
    text = deliveries.body("job.succeeded", {"id": "j", "links": {"self": "/v1/jobs/j"}}, now)
    return deliveries.fan_out([row], "job.succeeded", "/v1/jobs/j", text, now)[0]


def test_headers_verify_with_the_package_and_a_changed_byte_does_not() -> None:
    now = time.time()
    row = endpoint(now)
    secret = row["secrets"][0][0]  # type: ignore[index]
    d = delivery(row, now)
    head = signing.headers(row, d, int(now))
    assert head["webhook-id"] == d["id"] and head["content-type"] == "application/json"
    body = d["body"].encode()  # type: ignore[attr-defined]
    assert Verifier(secret).verify(body, head)["type"] == "job.succeeded"
    with pytest.raises(WebhookVerificationError):
        Verifier(secret).verify(body.replace(b'"j"', b'"k"'), head)
    with pytest.raises(WebhookVerificationError):
        Verifier(endpoints.new_secret()).verify(body, head)


def test_secrets_are_32_random_bytes() -> None:
    import re

    s = endpoints.new_secret()
    assert re.fullmatch(SECRET_PATTERN, s)
    assert len(base64.b64decode(s.removeprefix("whsec_"))) == 32
    assert s != endpoints.new_secret()


def test_rotation_signs_with_both_secrets_for_24_hours() -> None:
    now = time.time()
    row = endpoint(now)
    old = row["secrets"][0][0]  # type: ignore[index]
    new = endpoints.new_secret()
    row2 = endpoints.rotated(row, now, new)
    d = delivery(row2, now)
    body = d["body"].encode()  # type: ignore[attr-defined]
    head = signing.headers(row2, d, int(now))
    assert len(head["webhook-signature"].split(" ")) == 2
    assert Verifier(old).verify(body, head) and Verifier(new).verify(body, head)
    later = int(now + endpoints.ROTATION_S + 1)  # the old secret has stopped signing
    head = signing.headers(row2, d, later)
    assert len(head["webhook-signature"].split(" ")) == 1
    signed = signing.signature([new], d["id"], later, body)  # type: ignore[arg-type]
    assert head["webhook-signature"] == signed
    row3 = endpoints.rotated(row2, now + 60, endpoints.new_secret())  # keeps the oldest's end
    assert [exp for _, exp in row3["secrets"]] == [None, now + 60 + endpoints.ROTATION_S,
                                                   now + endpoints.ROTATION_S]  # fmt: skip


def test_a_big_job_body_stays_under_20_kb_with_its_links() -> None:
    links = {"self": "/v1/jobs/j", "frames": [f"/v1/jobs/j/frames/{n}.png" for n in range(2000)]}
    text = deliveries.body("job.succeeded", {"id": "j", "links": links}, time.time())
    assert len(text) < deliveries.BODY_MAX
    doc = json.loads(text)
    assert doc["data"]["links"] == {"self": "/v1/jobs/j", "frames": []}
    assert doc["type"] == "job.succeeded" and doc["timestamp"].endswith("+00:00")


def test_retry_delays_with_jitter_then_failed() -> None:
    rng = random.Random(7)
    delays = [5.0, 300.0]
    got = [deliveries.next_delay(1, delays, rng) for _ in range(200)]
    assert all(4.0 <= g <= 6.0 for g in got if g is not None) and len(set(got)) > 100
    assert 240.0 <= (deliveries.next_delay(2, delays, rng) or 0) <= 360.0
    assert deliveries.next_delay(3, delays, rng) is None


def test_progress_at_most_every_two_seconds() -> None:
    assert deliveries.job_event("progress", None, 100.0) == "job.progress"
    assert deliveries.job_event("progress", 99.0, 100.0) is None
    assert deliveries.job_event("progress", 97.9, 100.0) == "job.progress"
    assert deliveries.job_event("succeeded", 99.9, 100.0) == "job.succeeded"
    assert deliveries.job_event("queued", None, 100.0) is None


def test_a_body_too_big_even_without_links_keeps_id_status_and_link() -> None:
    cells = [{"index": k, "label": "x" * 400, "job": {"id": f"j{k}", "status": "succeeded"}}
             for k in range(64)]  # fmt: skip
    data = {"id": "s", "status": "succeeded", "cells": cells, "links": {"self": "/v1/sweeps/s"}}
    doc = json.loads(deliveries.body("sweep.completed", data, time.time()))
    assert doc["data"] == {"id": "s", "status": "succeeded", "links": {"self": "/v1/sweeps/s"}}
