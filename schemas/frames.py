"""Which times a scene is rendered at (DESIGN §4)."""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Discriminator, Field, FiniteFloat, Tag, model_validator

from schemas.base import Positive, Strict, by_keys, fail


class TimesFrames(Strict):
    times: list[FiniteFloat] = Field(min_length=1)


class CountFrames(Strict):
    count: int = Field(ge=1)
    fps: Positive = 24.0
    start: FiniteFloat = 0.0

    @model_validator(mode="after")
    def _finite_times(self) -> CountFrames:
        last = self.start + (self.count - 1) / self.fps
        if not math.isfinite(last):
            raise fail(
                f"frame {self.count - 1}'s time, start + {self.count - 1} / fps, would be"
                " beyond float range",
                "fps",
            )
        return self


Frames = Annotated[
    Annotated[TimesFrames, Tag("~times")] | Annotated[CountFrames, Tag("~count")],
    Discriminator(
        by_keys({"times": "~times", "count": "~count"}, "frames_kind"),
        custom_error_type="frames_kind",
        custom_error_message="must have 'times' or 'count'",
    ),
]
