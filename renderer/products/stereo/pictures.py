"""Pictures of a stereo pair: both views side by side, a few pixels of view 0 and their epipolar curves in view 1
(``epipolar.png``)."""

from __future__ import annotations

import numpy as np

from cameras import LinearCamera
from cameras.epipolar import epipolar_conic, fundamental_matrix

from ...pipeline.imageio import to_srgb8

__all__ = ["epipolar_picture"]


def _conic_pixels(C: np.ndarray, width: int, height: int, f: int, thickness: int) -> np.ndarray:
    """Boolean (height f, width f) mask of the conic ``u^T C u = 0``: the pixels of a grid enlarged ``f``
    times where its sign changes, dilated to ``thickness`` pixels (vectorized; no polyline tracing)."""
    from scipy.ndimage import binary_dilation  # heavy: SciPy loads only to draw epipolar curves

    xs = (np.arange(width * f) + 0.5) / f
    ys = (np.arange(height * f) + 0.5) / f
    X, Y = np.meshgrid(xs, ys)
    q = C[0, 0] * X * X + 2 * C[0, 1] * X * Y + 2 * C[0, 2] * X + C[1, 1] * Y * Y + 2 * C[1, 2] * Y + C[2, 2]
    s = q > 0
    m = np.zeros_like(s)
    m[:, :-1] |= s[:, :-1] != s[:, 1:]
    m[:-1, :] |= s[:-1, :] != s[1:, :]
    return binary_dilation(m, iterations=thickness // 2) if thickness > 1 else m


def _draw_cross(img: np.ndarray, p: np.ndarray, color: tuple[int, int, int], r: int, width: int = 1) -> None:
    """A cross of arm length ``r`` and line ``width``, with a dark outline so it shows on any background."""
    H, W = img.shape[:2]
    x, y = int(p[0]), int(p[1])
    for w, c in ((width + 2, (0, 0, 0)), (width, color)):
        h = w // 2
        rr = r + (w - width) // 2
        img[max(y - h, 0):max(min(y + h + 1, H), 0), max(x - rr, 0):max(min(x + rr + 1, W), 0)] = c
        img[max(y - rr, 0):max(min(y + rr + 1, H), 0), max(x - h, 0):max(min(x + h + 1, W), 0)] = c


def epipolar_picture(im0: np.ndarray, im1: np.ndarray, cam0: LinearCamera, cam1: LinearCamera, px0: np.ndarray,
                     px1: np.ndarray | None = None, min_width: int = 480, rows: bool = False) -> np.ndarray:
    """Both images side by side (8-bit), a few pixels marked in view 0 and their epipolar curves in view 1.

    With ``rows`` the images are rectified (resampled: not the images of ``cam0``, ``cam1``), and each pixel's
    epipolar curve is its row.

    Each pixel of view 0 gets its own colour, shared by its cross, its epipolar curve in view 1 and (when
    ``px1`` is given) the cross of its true match, which lies on that curve. Images narrower than
    ``min_width`` are enlarged by an integer factor (nearest neighbour) so that markers stay legible;
    marker sizes follow the picture's size.
    """
    f = max(1, int(np.ceil(min_width / max(im0.shape[1], 1))))
    a = np.repeat(np.repeat(to_srgb8(im0), f, axis=0), f, axis=1)
    b = np.repeat(np.repeat(to_srgb8(im1), f, axis=0), f, axis=1)
    F = None if rows else fundamental_matrix(cam0, cam1)
    colors = [(255, 64, 64), (64, 255, 64), (80, 160, 255), (255, 220, 0), (255, 0, 255), (0, 255, 255)]
    r = max(4, a.shape[1] // 50)
    w = max(1, a.shape[1] // 400)
    for k, p in enumerate(px0):
        # a row y is the "conic" v - y = 0
        C = np.array([[0.0, 0, 0], [0, 0, 0.5], [0, 0.5, -float(p[1])]]) if rows else epipolar_conic(F, p)
        b[_conic_pixels(C, cam1.width, cam1.height, f, w + 2)] = (0, 0, 0)
        b[_conic_pixels(C, cam1.width, cam1.height, f, w)] = colors[k % len(colors)]
    for k, p in enumerate(px0):
        c = colors[k % len(colors)]
        _draw_cross(a, np.asarray(p) * f, c, r, w)
        if px1 is not None:
            _draw_cross(b, np.asarray(px1[k]) * f, c, r, w)
    gap = np.full((a.shape[0], 4 * f, 3), 32, dtype=np.uint8)
    return np.concatenate([a, gap, b], axis=1)
