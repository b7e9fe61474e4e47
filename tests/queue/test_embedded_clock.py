"""One clock (DESIGN §28), embedded back-end: the rolling 24-hour work window is read by the
job store's clock — SQLite's — not by the clock of the process that asks. A process whose own
clock runs two days ahead still sees the work asked for a minute ago."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from service.app import build_services
from service.core.errors import ProblemError
from service.core.settings import Settings
from service.jobs import quotas


def test_the_work_window_is_read_by_sqlite_s_clock(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    services = build_services(Settings(data_dir=tmp_path, quota_work_pixels_24h=1000))
    try:
        sqlite_now = services.store.now()  # type: ignore[attr-defined]
        assert abs(sqlite_now - time.time()) < 5  # one host: SQLite reads its realtime clock
        services.store.add_work("t", 900, services.store.now() - 60)  # a minute ago
        ahead = time.time() + 2 * quotas.DAY_S
        monkeypatch.setattr(time, "time", lambda: ahead)  # this process's clock, everywhere
        assert quotas.usage(services, "t").work_pixels_24h == 900
        with pytest.raises(ProblemError) as refused:
            quotas.check_submit(services, "t", 200)
        assert refused.value.quota == "work_pixels_24h"
        quotas.check_submit(services, "t", 100)  # within the window's room
    finally:
        services.store.close()
