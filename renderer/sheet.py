"""A sweep's contact sheet: each cell's frame 0 in a grid, labelled with the cell's values.
The label font is the one Pillow ships (``ImageFont.load_default``: nothing is downloaded)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import IO

from PIL import Image, ImageDraw, ImageFont

TILE = 256  # a frame larger than this is scaled down to fit (its aspect kept)
LABEL_H = 18
PAD = 4
BACKGROUND = (32, 32, 32, 255)
INK = (235, 235, 235, 255)
Font = ImageFont.FreeTypeFont | ImageFont.ImageFont


def tile_size(frames: list[Image.Image]) -> tuple[int, int]:
    w = max(f.width for f in frames)
    h = max(f.height for f in frames)
    scale = min(1.0, TILE / max(w, h))
    return max(1, round(w * scale)), max(1, round(h * scale))


def cell_box(index: int, columns: int, tile: tuple[int, int]) -> tuple[int, int, int, int]:
    """(left, top, right, bottom) of cell ``index``'s frame on the sheet."""
    row, col = divmod(index, columns)
    left = PAD + col * (tile[0] + PAD)
    top = PAD + row * (tile[1] + LABEL_H + PAD)
    return left, top, left + tile[0], top + tile[1]


def contact_sheet(
    frames: Sequence[Path | IO[bytes]], labels: list[str], columns: int
) -> Image.Image:
    """The frames (PNG files, RGBA) over the sheet's background, ``columns`` a row, each
    with its label below it."""
    images = []
    for frame in frames:
        with Image.open(frame) as im:
            images.append(im.convert("RGBA"))
    tile = tile_size(images)
    rows = -(-len(images) // columns)
    size = (PAD + columns * (tile[0] + PAD), PAD + rows * (tile[1] + LABEL_H + PAD))
    sheet = Image.new("RGBA", size, BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    font = ImageFont.load_default(size=12)
    for k, (img, text) in enumerate(zip(images, labels, strict=True)):
        if img.size != tile:
            img.thumbnail(tile, Image.Resampling.LANCZOS)
        left, top, right, bottom = cell_box(k, columns, tile)
        sheet.alpha_composite(img, (left, top))
        draw.text((left, bottom + 2), fit(draw, text, font, right - left), fill=INK, font=font)
    return sheet


def fit(draw: ImageDraw.ImageDraw, text: str, font: Font, width: int) -> str:
    """The label, shortened with … to the tile's width."""
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength(text + "…", font=font) > width:
        text = text[:-1]
    return text + "…"
