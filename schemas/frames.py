"""Which times a scene is rendered at (DESIGN §4)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Discriminator, Field, FiniteFloat, Tag

from schemas.base import Positive, Strict, by_keys


class TimesFrames(Strict):
    times: list[FiniteFloat] = Field(min_length=1)


class CountFrames(Strict):
    count: int = Field(ge=1)
    fps: Positive = 24.0
    start: FiniteFloat = 0.0


Frames = Annotated[
    Annotated[TimesFrames, Tag("~times")] | Annotated[CountFrames, Tag("~count")],
    Discriminator(
        by_keys({"times": "~times", "count": "~count"}, "frames_kind"),
        custom_error_type="frames_kind",
        custom_error_message="must have 'times' or 'count'",
    ),
]
