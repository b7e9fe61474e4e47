"""The ready scenes ``texgen example`` prints and the API documents: one JSON file each in
``renderer/examples/``, found there (no list to keep in step)."""

from __future__ import annotations

from importlib import resources


def names() -> list[str]:
    folder = resources.files("renderer").joinpath("examples")
    return sorted(
        p.name.removesuffix(".json") for p in folder.iterdir() if p.name.endswith(".json")
    )


def text(name: str) -> str:
    return resources.files("renderer").joinpath(f"examples/{name}.json").read_text()
