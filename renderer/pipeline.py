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
from schemas.scene import Scene

if TYPE_CHECKING:
    from renderer.gl.draw import JobGL

Progress = Callable[[int, int], None]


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

    def run(self, times: list[float], total: int) -> Frames:
        """Render ``times`` (the distinct ones) as frames 0…; then copy frame 0 up to
        ``total`` frames when the scene is static (fewer times than frames)."""
        result = Frames()
        with ThreadPoolExecutor(self.threads, thread_name_prefix="encode") as pool:
            pending: deque[Future[tuple[list[str], int, float]]] = deque()
            try:
                for k, t in enumerate(times):
                    self._check(f"cancelled before frame {k}")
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
        return result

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
        pending: deque[Future[tuple[list[str], int, float]]],
        result: Frames,
        total: int,
        *,
        block: bool,
    ) -> None:
        while pending and (block or pending[0].done()):
            self._check(f"cancelled after {result.done} frames")
            written, bad, ms = pending.popleft().result()
            result.files.extend(written)
            result.nonfinite += bad
            result.done += 1
            self.timings.add("encode", ms)
            if self.progress:
                self.progress(result.done, total)

    def _copy_static(self, result: Frames, total: int) -> None:
        with self.timings.phase("encode"):
            for k in range(1, total):
                for fmt in self.scene.output.formats:
                    dst = frame_name(k, fmt)
                    shutil.copyfile(self.out_dir / frame_name(0, fmt), self.out_dir / dst)
                    result.files.append(dst)
        if self.progress:
            self.progress(total, total)

    def _encode(self, k: int, frame: np.ndarray) -> tuple[list[str], int, float]:
        """Sanitize and write one frame: (files, non-finite pixels replaced, ms spent)."""
        start = time.perf_counter()
        frame, bad = encode.sanitize(frame)
        out = self.scene.output
        names = []
        for fmt in out.formats:
            path = self.out_dir / frame_name(k, fmt)
            if fmt == "png":
                encode.write_png(path, frame, bits=out.png_bits, compression=self.png_compression)
            else:
                encode.write_exr(path, frame, pixel_type=out.exr_type)
            names.append(path.name)
        return names, bad, (time.perf_counter() - start) * 1e3
