"""API keys for tests, made the way an operator makes them: ``texgen keys create`` with the
store options of the server under test (``--data-dir`` embedded, ``--broker`` distributed)."""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any


def create_key(store: list[str], tenant: str, *scopes: str, **extra: Any) -> dict[str, Any]:
    """The JSON object ``texgen keys create`` prints (``key`` holds the secret)."""
    cmd = [sys.executable, "-m", "service.cli", "keys", "create", *store, "--tenant", tenant]
    for scope in scopes:
        cmd += ["--scope", scope]
    for name, value in extra.items():
        cmd += [f"--{name.replace('_', '-')}", str(value)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=60)
    lines = out.stdout.splitlines()
    assert len(lines) == 1, out.stdout  # one JSON object on stdout, nothing else
    created: dict[str, Any] = json.loads(lines[0])
    return created


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


ALL = ("jobs:read", "jobs:write", "assets:write", "webhooks")
