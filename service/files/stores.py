"""A process's two stores, results and assets (DESIGN §20), made once from its settings and
checked together: what a worker asks before it says it is ready."""

from __future__ import annotations

from dataclasses import dataclass

from service.core.settings import Settings
from service.files.assets import AssetStore
from service.files.results import ResultStore


@dataclass(frozen=True)
class Stores:
    results: ResultStore
    assets: AssetStore

    @classmethod
    def of(cls, settings: Settings) -> Stores:
        endpoint = settings.s3_endpoint_url
        return cls(
            ResultStore(settings.results_location, endpoint),
            AssetStore(settings.assets_location, endpoint),
        )

    def check(self) -> str | None:
        """None when both can be written and read; else what is wrong with which."""
        for what, store in (("result store", self.results), ("asset store", self.assets)):
            wrong = store.check()
            if wrong is not None:
                return f"{what} {store.url}: {wrong}"
        return None
