"""The suite's reports: JUnit XML (junitparser) and a static HTML page (no CDN: the images
are copied beside it, the style and script are inline)."""

from __future__ import annotations

import html
import shutil
from pathlib import Path

from service.rendertests.suite import Outcome


def write_junit(path: Path, suite: str, outcomes: list[Outcome]) -> None:
    """One testsuite named after the suite's directory, one testcase per case and frame
    (classname the case, name ``frame_NNNN``): a fail is a ``failure`` with the figures, a
    warn a pass with a ``system-out`` note."""
    from junitparser import Failure, JUnitXml, TestCase, TestSuite

    ts = TestSuite(suite)
    for o in outcomes:
        tc = TestCase(o.name, classname=o.case, time=round(o.seconds, 3))
        if o.verdict == "fail":
            tc.result = [Failure(message=o.message, type_="render-test")]
        elif o.verdict == "warn":
            tc.system_out = f"warn: {o.message}"
        elif o.written:
            tc.system_out = f"reference written: {o.message}"
        ts.add_testcase(tc)
    xml = JUnitXml()
    xml.add_testsuite(ts)
    path.parent.mkdir(parents=True, exist_ok=True)
    xml.write(str(path))


def _preview(src: Path | None, dst: Path) -> str | None:
    """A PNG the browser shows: a PNG as it is, an EXR clipped to [0, 1] with an sRGB curve."""
    if src is None or not src.is_file():
        return None
    dst.parent.mkdir(parents=True, exist_ok=True)
    if src.suffix == ".png":
        shutil.copyfile(src, dst)
    else:
        import numpy as np

        from renderer.compare import read_pixels, write_diff

        px = np.clip(read_pixels(src)[..., :3], 0, 1)
        srgb = np.where(px <= 0.0031308, px * 12.92, 1.055 * px ** (1 / 2.4) - 0.055)
        write_diff(dst, (srgb * 255 + 0.5).astype(np.uint8))
    return dst.name


STYLE = """
body { font: 14px system-ui, sans-serif; margin: 1.5em; background: #111; color: #ddd; }
h1 { font-size: 1.3em; } h2 { font-size: 1.05em; margin: 1.2em 0 .3em; }
.frame { border-left: 4px solid #3a3; padding: .3em .8em; margin: .6em 0; }
.frame.warn { border-color: #da3; } .frame.fail { border-color: #d33; }
.images { display: flex; gap: 12px; }
figure { margin: 0; } figcaption { font-size: 12px; color: #999; }
img { image-rendering: pixelated; width: 192px; background: #444; display: block; }
.swap { position: relative; } .swap img.ref { position: absolute; top: 0; left: 0;
  opacity: 0; } .swap:hover img.ref { opacity: 1; }
body.failures-only .frame.pass, body.failures-only .frame.warn { display: none; }
.figures { font-family: ui-monospace, monospace; font-size: 12px; }
"""

SCRIPT = """
document.getElementById('only-failures').addEventListener('change', function (e) {
  document.body.classList.toggle('failures-only', e.target.checked);
});
"""


def _frame_html(o: Outcome, images: Path) -> str:
    base = f"{o.case}/{o.name}"
    ref = _preview(o.reference, images / f"{base}.reference.png")
    new = _preview(o.new, images / f"{base}.new.png")
    diff = _preview(o.diff, images / f"{base}.diff.png")

    def img(name: str | None, what: str, cls: str = "") -> str:
        if name is None:
            return f'<div class="missing">no {what}</div>'
        src = html.escape(f"{o.case}/{name}")
        return f'<img class="{cls}" src="{src}" alt="{what} {html.escape(base)}">'

    swap = img(new, "new") + (img(ref, "reference", "ref") if ref else "")
    return (
        f'<div class="frame {o.verdict}" data-case="{html.escape(o.case)}"'
        f' data-verdict="{o.verdict}"><h3>{html.escape(o.name)} — {o.verdict}</h3>'
        f'<div class="images"><figure>{img(ref, "reference")}<figcaption>reference</figcaption>'
        f'</figure><figure class="swap">{swap}<figcaption>new (hover: reference)</figcaption>'
        f"</figure><figure>{img(diff, 'diff')}<figcaption>diff</figcaption></figure></div>"
        f'<p class="figures">{html.escape(o.message)}</p></div>'
    )


def write_html(folder: Path, suite: str, outcomes: list[Outcome]) -> Path:
    """``folder/index.html`` and the images it shows, per case: reference, new and diff side
    by side (hover the new frame to see the reference), a filter for failures, the figures."""
    folder.mkdir(parents=True, exist_ok=True)
    cases: dict[str, list[Outcome]] = {}
    for o in outcomes:
        cases.setdefault(o.case, []).append(o)
    failed = sum(o.verdict == "fail" for o in outcomes)
    body = [
        f"<h1>texgen test {html.escape(suite)}: {len(outcomes) - failed} of {len(outcomes)}"
        " frames pass</h1>",
        '<label><input type="checkbox" id="only-failures"> failures only</label>',
    ]
    for name, frames in cases.items():
        body.append(f'<section class="case" id="{html.escape(name)}"><h2>{html.escape(name)}</h2>')
        body += [_frame_html(o, folder) for o in frames]
        body.append("</section>")
    page = (
        '<!doctype html><html lang="en"><head><meta charset="utf-8">'
        f"<title>texgen test {html.escape(suite)}</title><style>{STYLE}</style></head>"
        f"<body>{''.join(body)}<script>{SCRIPT}</script></body></html>"
    )
    index = folder / "index.html"
    index.write_text(page)
    return index
