"""Labelled contact sheets (a grid of images with captions) written as PNG."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import OpenImageIO as oiio

from ...pipeline.imageio import to_srgb8, write_png

__all__ = ["contact_sheet", "label_image"]


def label_image(img8: np.ndarray, text: str, *, height: int = 18, size: int = 13) -> np.ndarray:
    """An 8-bit RGB image with a caption strip of ``height`` pixels underneath (OpenImageIO's text)."""
    h, w = img8.shape[:2]
    strip = oiio.ImageBuf(oiio.ImageSpec(w, height, 3, "float"))
    oiio.ImageBufAlgo.render_text(strip, 3, height - 5, text, size, "", (1.0, 1.0, 1.0))
    cap = np.clip(np.asarray(strip.get_pixels(oiio.FLOAT)).reshape(height, w, 3) * 255, 0, 255).astype(np.uint8)
    return np.concatenate([img8[:, :, :3], cap], axis=0)


def contact_sheet(path: str | os.PathLike, images: Sequence[np.ndarray], labels: Sequence[str], *, columns: int,
                  pad: int = 4, linear: bool = True) -> np.ndarray:
    """Write a grid of (H, W, 3) images (linear RGB unless ``linear=False``) with a caption under each."""
    tiles = [label_image(to_srgb8(im) if linear else np.asarray(im, dtype=np.uint8), lab)
             for im, lab in zip(images, labels)]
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
