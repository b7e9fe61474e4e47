"""The frame pipeline: for each distinct time, render → read back → encode, the encoding on
threads while the next frame renders (OIIO and fpng release the GIL while they compress);
frames of a static scene are written once and copied."""

from __future__ import annotations

import shutil
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from renderer import encode
from schemas.output import ANIMATIONS, FRAME_FORMATS
from schemas.scene import Scene

if TYPE_CHECKING:
    from renderer.env import Env
    from renderer.gl.draw import JobGL

Progress = Callable[[int, int], None]
Encoded = tuple[int, list[str], int, float, "np.ndarray | None"]


class RenderCancelledError(Exception):
    """Raised by the pipeline when its ``cancelled`` check turns true between frames."""


@dataclass
class Timings:
    ms: dict[str, float] = field(default_factory=dict)

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, (time.perf_counter() - start) * 1e3)

    def add(self, name: str, ms: float) -> None:
        self.ms[name] = self.ms.get(name, 0.0) + ms


MASK = "mask.png"
"""The QA mask file (``ReportOptions.mask``)."""


def animation_name(fmt: str) -> str:
    return f"frames.{fmt}"


def frame_name(i: int, fmt: str) -> str:
    return f"frame_{i:04d}.{fmt}"


@dataclass
class Frames:
    """What the pipeline wrote: file names, non-finite pixels replaced, and the frames kept
    (by index, on the ``stride`` subgrid, float64) for the accuracy check."""

    files: list[str] = field(default_factory=list)
    nonfinite: int = 0
    done: int = 0  # frames encoded
    kept: dict[int, np.ndarray] = field(default_factory=dict)
    stills: dict[int, np.ndarray] = field(default_factory=dict)  # 8-bit, for an animation


@dataclass
class FramePipeline:
    job: JobGL
    scene: Scene
    out_dir: Path
    timings: Timings
    threads: int
    png_compression: int = 6
    progress: Progress | None = None
    cancelled: Callable[[], bool] | None = None
    keep: set[int] = field(default_factory=set)
    stride: int = 1
    env_at: Callable[[int], Env] | None = None  # each frame's matrices (a turntable's)

    def run(self, times: list[float], total: int) -> Frames:
        """Render ``times`` (the distinct ones) as frames 0…; then copy frame 0 up to
        ``total`` frames when the scene is static (fewer times than frames)."""
        result = Frames()
        with ThreadPoolExecutor(self.threads, thread_name_prefix="encode") as pool:
            pending: deque[Future[Encoded]] = deque()
            try:
                for k, t in enumerate(times):
                    self._check(f"cancelled before frame {k}")
                    if self.env_at is not None:
                        self.job.use_env(self.env_at(k))
                    frame = self._render(t)
                    if k in self.keep:
                        stride = self.stride
                        result.kept[k] = np.array(frame[::stride, ::stride], dtype=np.float64)
                    pending.append(pool.submit(self._encode, k, frame))
                    self._collect(pending, result, total, block=len(pending) > 2 * self.threads)
                self._collect(pending, result, total, block=True)
            finally:
                for f in pending:
                    f.cancel()
        if len(times) < total:
            self._copy_static(result, total)
        self._animate(result, total)
        return result

    def _animate(self, result: Frames, total: int) -> None:
        """The animated files (webp, gif): every frame, in order, as the PNG frames' pixels."""
        wanted = [f for f in self.scene.output.formats if f in ANIMATIONS]
        if not wanted:
            return
        with self.timings.phase("encode"):
            stills = [result.stills[k] for k in range(total)]
            for fmt in wanted:
                encode.write_animation(
                    self.out_dir / animation_name(fmt), stills, self.scene.fps(), fmt
                )
                result.files.append(animation_name(fmt))

    def _check(self, message: str) -> None:
        if self.cancelled is not None and self.cancelled():
            raise RenderCancelledError(message)

    def _render(self, t: float) -> np.ndarray:
        with self.timings.phase("render"):
            self.job.draw(t)
            self.job.finish()
        with self.timings.phase("readback"):
            return self.job.read()

    def _collect(
        self,
        pending: deque[Future[Encoded]],
        result: Frames,
        total: int,
        *,
        block: bool,
    ) -> None:
        while pending and (block or pending[0].done()):
            self._check(f"cancelled after {result.done} frames")
            k, written, bad, ms, still = pending.popleft().result()
            result.files.extend(written)
            if still is not None:
                result.stills[k] = still
            result.nonfinite += bad
            result.done += 1
            self.timings.add("encode", ms)
            if self.progress:
                self.progress(result.done, total)

    def _copy_static(self, result: Frames, total: int) -> None:
        with self.timings.phase("encode"):
            for k in range(1, total):
                if 0 in result.stills:
                    result.stills[k] = result.stills[0]
                for fmt in self.per_frame_formats():
                    dst = frame_name(k, fmt)
                    shutil.copyfile(self.out_dir / frame_name(0, fmt), self.out_dir / dst)
                    result.files.append(dst)
        if self.progress:
            self.progress(total, total)

    def per_frame_formats(self) -> list[str]:
        return [f for f in self.scene.output.formats if f in FRAME_FORMATS]

    def _encode(self, k: int, frame: np.ndarray) -> Encoded:
        """Sanitize and write one frame: (k, files, non-finite pixels replaced, ms spent, its
        8-bit pixels when an animation is asked for)."""
        start = time.perf_counter()
        frame, bad = encode.sanitize(frame)
        out = self.scene.output
        names = []
        for fmt in self.per_frame_formats():
            path = self.out_dir / frame_name(k, fmt)
            encode.write_image(path, frame, fmt, out, self.png_compression)
            names.append(path.name)
        still = None
        if any(f in ANIMATIONS for f in out.formats):
            still = encode.deassociate_like_oiio(encode.to_png8_pixels(frame))
        return k, names, bad, (time.perf_counter() - start) * 1e3, still
