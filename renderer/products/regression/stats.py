"""Render regression statistics: Mitsuba's per-pixel z-test with a Sidak threshold, and the colour space it uses.

The bottom of :mod:`renderer.products.regression`: NumPy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RGB_TO_XYZ", "ZTestResult", "rgb_to_xyz", "z_test"]


@dataclass(frozen=True)
class ZTestResult:
    """Outcome of :func:`z_test`: ``passed`` when the share of unrejected pixel values is high enough."""

    passed: bool
    fraction_ok: float
    required: float
    alpha_sidak: float
    worst_z: float
    n: int

    def __str__(self) -> str:
        return (f"{'PASS' if self.passed else 'FAIL'}: {self.fraction_ok:.5f} of {self.n} values within the "
                f"Sidak threshold (alpha {self.alpha_sidak:.2e}; need {self.required}), worst z {self.worst_z:.2f}")


def z_test(image: np.ndarray, ref_mean: np.ndarray, ref_var: np.ndarray, spp: int, alpha: float = 0.01,
           required: float = 0.9975) -> ZTestResult:
    """Per-pixel z-test of an ``spp``-sample render against a reference mean and per-sample variance.

    As Mitsuba's render suite (``src/render/tests/test_renders.py``):
    ``z = |image - mean| sqrt(spp / max(var, 1e-4))``, ``p = 2 (1 - Phi(z))``, Sidak-corrected
    ``alpha_s = 1 - (1 - alpha)^(1 / pixels)``, pass when ``count(p > alpha_s) / channels >= 0.9975 pixels``.

    Parameters
    ----------
    image, ref_mean, ref_var : (H, W, C) array_like
    spp : int
        Samples per pixel of ``image``.
    """
    img = np.asarray(image, dtype=np.float64)
    mu = np.asarray(ref_mean, dtype=np.float64)
    var = np.asarray(ref_var, dtype=np.float64)
    if img.shape != mu.shape or mu.shape != var.shape:
        raise ValueError(f"z_test: shapes differ: image {img.shape}, mean {mu.shape}, variance {var.shape}")
    z = np.abs(img - mu) * np.sqrt(spp / np.maximum(var, 1e-4))
    p = np.vectorize(lambda x: math.erfc(x / math.sqrt(2.0)))(z)  # 2 (1 - Phi(z))
    pixels = img.shape[0] * img.shape[1]
    alpha_s = 1.0 - (1.0 - alpha) ** (1.0 / pixels)
    channels = img.shape[2] if img.ndim == 3 else 1
    ok = np.count_nonzero(p > alpha_s) / channels
    frac = ok / pixels
    return ZTestResult(frac >= required, float(frac), required, float(alpha_s), float(z.max()), int(z.size))


#: Linear sRGB -> CIE XYZ (the matrix of Mitsuba's ``srgb_to_xyz``); the moment integrator works in XYZ.
RGB_TO_XYZ = np.array([[0.412453, 0.357580, 0.180423], [0.212671, 0.715160, 0.072169],
                       [0.019334, 0.119193, 0.950227]])


def rgb_to_xyz(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) linear sRGB -> XYZ."""
    return np.asarray(rgb, dtype=np.float64) @ RGB_TO_XYZ.T
