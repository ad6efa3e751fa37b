"""Labelled contact sheets (a grid of images with captions) written as PNG."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import OpenImageIO as oiio

from ...pipeline.imageio import to_srgb8, write_png

__all__ = ["contact_sheet", "label_image", "caption_lines"]


def _text_width(text: str, size: int) -> int:
    roi = oiio.ImageBufAlgo.text_size(text, size)
    return roi.width if roi.defined else len(text) * size


def caption_lines(text: str, width: int, size: int = 13) -> list[str]:
    """``text`` broken at spaces into lines that fit ``width`` pixels in OpenImageIO's font of ``size`` pixels
    (a single word wider than that stays on its own line; :func:`label_image` then uses a smaller font)."""
    lines: list[str] = []
    for word in text.split():
        if lines and _text_width(f"{lines[-1]} {word}", size) <= width:
            lines[-1] += f" {word}"
        else:
            lines.append(word)
    return lines or [""]


def label_image(img8: np.ndarray, text: str, *, height: int = 18, size: int = 13,
                lines: int | None = None) -> np.ndarray:
    """An 8-bit RGB image with a caption strip underneath (OpenImageIO's text): ``height`` pixels a line, the
    caption wrapped at spaces to the image's width (``lines``: at least this many lines, so that the tiles of one
    contact sheet line up), the font made smaller where a word alone is wider than the image."""
    h, w = img8.shape[:2]
    while size > 7 and any(_text_width(t, size) > w - 4 for t in caption_lines(text, w - 4, size)):
        size -= 1
    wrapped = caption_lines(text, w - 4, size)
    n = max(len(wrapped), lines or 1)
    strip = oiio.ImageBuf(oiio.ImageSpec(w, height * n, 3, "float"))
    for i, line in enumerate(wrapped):
        oiio.ImageBufAlgo.render_text(strip, 2, height * (i + 1) - 5, line, size, "", (1.0, 1.0, 1.0))
    cap = np.clip(np.asarray(strip.get_pixels(oiio.FLOAT)).reshape(height * n, w, 3) * 255, 0, 255).astype(np.uint8)
    return np.concatenate([img8[:, :, :3], cap], axis=0)


def contact_sheet(path: str | os.PathLike, images: Sequence[np.ndarray], labels: Sequence[str], *, columns: int,
                  pad: int = 4, linear: bool = True) -> np.ndarray:
    """Write a grid of (H, W, 3) images (linear RGB unless ``linear=False``) with a caption under each."""
    images8 = [to_srgb8(im) if linear else np.asarray(im, dtype=np.uint8) for im in images]
    lines = max(len(caption_lines(lab, im.shape[1] - 4)) for im, lab in zip(images8, labels)) if labels else 1
    tiles = [label_image(im, lab, lines=lines) for im, lab in zip(images8, labels)]
    th = max(t.shape[0] for t in tiles)
    tw = max(t.shape[1] for t in tiles)
    rows = (len(tiles) + columns - 1) // columns
    sheet = np.full((rows * (th + pad) + pad, columns * (tw + pad) + pad, 3), 24, dtype=np.uint8)
    for i, t in enumerate(tiles):
        r, c = divmod(i, columns)
        y, x = pad + r * (th + pad), pad + c * (tw + pad)
        sheet[y:y + t.shape[0], x:x + t.shape[1]] = t
    write_png(path, sheet, linear=False)
    return sheet
