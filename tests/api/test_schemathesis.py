"""Schemathesis against the live OpenAPI document: no 5xx, every response as documented.

A separate server with tight limits (256² output, 8 frames, small meshes and textures), so
generated scenes that are valid stay cheap to render; the documented examples are sent too.
The cases are counted: at least 500 must have been sent, some of them accepted scenes.
"""

from __future__ import annotations

import collections
import os
from collections.abc import Iterator
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode, checks

from tests.api.conftest import TIGHT
from tests.api.server import Server

pytestmark = pytest.mark.gl

EXAMPLES_PER_OPERATION = 50
SENT: list[str] = []


@schemathesis.check
def no_server_error(ctx: Any, response: Any, case: Any) -> bool | None:
    """No 5xx, except what the contract names: 503 with Retry-After (no worker ready, or
    draining) and 504 carrying the job id (POST /v1/render waited ``wait_s`` and the job goes
    on)."""
    code = response.status_code
    if code < 500:
        return None
    if code == 503 and "retry-after" in {k.lower() for k in response.headers}:
        return None
    if code == 504 and case.path == "/v1/render" and response.json().get("job_id"):
        return None
    raise AssertionError(f"server error {code}: {response.text[:500]}")


CHECKS = [
    no_server_error,
    checks.status_code_conformance,
    checks.content_type_conformance,
    checks.response_schema_conformance,
    checks.response_headers_conformance,
]


@pytest.fixture(scope="module")
def fuzz_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    srv = Server(tmp_path_factory.mktemp("fuzz"), **TIGHT).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def api_schema(fuzz_server: Server) -> Any:
    return schemathesis.openapi.from_url(f"{fuzz_server.url}/openapi.json")


def operation_labels() -> list[str]:
    from service.app import create_app

    doc = create_app().openapi()
    return [f"{m.upper()} {p}" for p, ops in doc["paths"].items() for m in ops]


@pytest.mark.parametrize("label", operation_labels())
def test_api_conforms(api_schema: Any, label: str) -> None:
    """Schema-valid and schema-invalid requests (schemathesis' positive and negative modes)."""
    op = next(r.ok() for r in api_schema.get_all_operations() if r.ok().label == label)
    strategy = st.one_of(
        op.as_strategy(GenerationMode.POSITIVE),
        op.as_strategy(GenerationMode.NEGATIVE),
        *op.get_strategies_from_examples(),  # the documented example scenes: real renders
    )

    @given(case=strategy)
    @settings(
        max_examples=EXAMPLES_PER_OPERATION,
        deadline=None,
        suppress_health_check=list(HealthCheck),
        derandomize=os.environ.get("TEXGEN_FUZZ_RANDOM") is None,
        database=None,
    )
    def run(case: Any) -> None:
        response = case.call_and_validate(checks=CHECKS, timeout=60)
        SENT.append(f"{label} {response.status_code}")

    run()


def test_at_least_500_cases_were_sent() -> None:
    if not SENT:
        pytest.skip("the schemathesis cases did not run (deselected)")
    seen = collections.Counter(SENT)
    assert len(SENT) >= 500, f"only {len(SENT)} cases: {seen.most_common()}"
    for op, ok in (
        ("POST /v1/jobs", "202"),
        ("POST /v1/render", "200"),
        ("POST /v1/texcoords", "200"),
    ):
        assert seen[f"{op} {ok}"] > 0, f"no accepted {op} case: {seen.most_common()}"
