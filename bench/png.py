"""PNG writers on 1024² RGBA8 frames (DESIGN §17): OIIO's libpng at zlib levels 1 and 6, and
fpng (the level-1 path of renderer.encode), on a rendered-looking frame (smooth shading with
texture detail), a noisy one and one with partial alpha; every file decoded back (Pillow) and
compared with what OIIO at zlib 6 stores (it de-associates partial alpha; so does the fpng path).

    .venv/bin/python bench/png.py [--runs 9]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from renderer import encode


def frames(side: int = 1024) -> dict[str, np.ndarray]:
    y, x = np.mgrid[0:side, 0:side] / side
    checker = ((np.floor(x * 16) + np.floor(y * 16)) % 2) * 0.6 + 0.2
    shade = np.clip(1.2 - np.hypot(x - 0.5, y - 0.5) * 2, 0, 1)
    smooth = np.stack([checker * shade, shade * x, shade * y, (shade > 0) * 1.0], -1)
    rng = np.random.default_rng(0)
    noisy = np.clip(smooth + rng.normal(0, 0.02, smooth.shape), 0, 1)
    noisy[..., 3] = smooth[..., 3]  # alpha 0 or 1: the fpng path
    edges = smooth.copy()
    edges[..., 3] = np.clip(shade * 4, 0, 1)  # partial alpha: de-associated first
    return {
        "rendered": smooth.astype(np.float32),
        "noisy": noisy.astype(np.float32),
        "partial alpha": edges.astype(np.float32),
    }


def main() -> None:
    from PIL import Image

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=9)
    args = ap.parse_args()
    print("| frame | writer | ms (quantised pixels → file) | bytes | same pixels as OIIO zlib 6 |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        ref = Path(tmp) / "ref.png"
        for name, frame in frames().items():
            pixels = encode.to_png8_pixels(frame)
            encode.write_png_oiio(ref, pixels.copy(), 6)
            with Image.open(ref) as im:
                want = np.asarray(im)
            writers = {
                "write_png level 1 (fpng)": lambda p, f=frame: encode.write_png(
                    p, f, bits=8, compression=1
                ),
                "OIIO zlib 1": lambda p, x=pixels: encode.write_png_oiio(p, x.copy(), 1),
                "OIIO zlib 6": lambda p, x=pixels: encode.write_png_oiio(p, x.copy(), 6),
            }
            for label, write in writers.items():
                path = Path(tmp) / "f.png"
                times = []
                for _ in range(args.runs):
                    t0 = time.perf_counter()
                    write(path)
                    times.append((time.perf_counter() - t0) * 1e3)
                if label.startswith("write_png"):  # it quantises too: take that part out
                    spent = []
                    for _ in range(args.runs):
                        t0 = time.perf_counter()
                        encode.to_png8_pixels(frame)
                        spent.append((time.perf_counter() - t0) * 1e3)
                    times = [t - statistics.median(spent) for t in times]
                with Image.open(path) as im:
                    same = bool(np.array_equal(np.asarray(im), want))
                print(
                    f"| {name} | {label} | {statistics.median(times):.1f} |"
                    f" {path.stat().st_size} | {same} |"
                )


if __name__ == "__main__":
    main()
