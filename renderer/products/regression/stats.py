"""Render regression statistics: Mitsuba's per-pixel z-test with a Sidak threshold, and the colour space it uses.

The bottom of :mod:`renderer.products.regression`: NumPy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["POOLED_BLOCK", "POOLED_CLIP", "POOLED_MAX_SKEW", "PooledResult", "RGB_TO_XYZ", "ZTestResult", "pooled_test",
           "rgb_to_xyz", "z_test"]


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


#: The pooled test's clipping of squared z values (:func:`pooled_test`, scatter component).
POOLED_CLIP = 3.0
#: The pooled test's block size in pixels (local component).
POOLED_BLOCK = 4
#: Blocks (and the global sum) whose estimated skewness exceeds this are left out of the normal-quantile tests:
#: the Cornish-Fisher correction is not trusted beyond it (their evidence still counts in the scatter part).
POOLED_MAX_SKEW = 1.0


@dataclass(frozen=True)
class PooledResult:
    """Outcome of :func:`pooled_test`: ``passed`` when none of its three parts rejects at its share of alpha.

    ``global_z`` / ``global_q``: the largest absolute standardized sum over the channels and the (skew-corrected)
    threshold it was held against; ``local_worst`` / ``local_q``: the same for the worst block (``local_rejected``
    blocks rejected, of ``local_tested`` tested); ``scatter_t`` / ``scatter_q``: the self-normalized clipped
    chi-square and its one-sided threshold. ``z`` is the per-pixel ``|z|`` (max over channels), for heat maps.
    """

    passed: bool
    alpha: float
    global_z: float
    global_q: float
    global_rejected: bool
    local_worst: float
    local_q: float
    local_rejected: int
    local_tested: int
    local_mask: np.ndarray
    scatter_t: float
    scatter_q: float
    scatter_rejected: bool
    z: np.ndarray
    skew_known: bool

    def parts(self) -> str:
        return (f"global {self.global_z:.2f} (limit {self.global_q:.2f}), local {self.local_rejected} of "
                f"{self.local_tested} {POOLED_BLOCK}x{POOLED_BLOCK}-pixel blocks rejected (worst {self.local_worst:.2f}"
                f" of its limit), scatter t {self.scatter_t:.2f} (limit {self.scatter_q:.2f})")


def _norm_isf(p: float) -> float:
    """z with 1 - Phi(z) = p (one-sided), by bisection on erfc."""
    lo, hi = -40.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if 0.5 * math.erfc(mid / math.sqrt(2)) > p:
            lo = mid
        else:
            hi = mid
    return hi


def _cf_limits(z: float, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits of a standardized sum of skewness ``gamma`` at normal ``+-z``: the Cornish-Fisher
    quantiles ``+-z + gamma (z^2 - 1) / 6``, but only ever widened. The skewed tail gets the longer limit; the
    other keeps the normal one, which is conservative there (the short tail of a skewed sum is lighter than the
    normal's), so an over-estimated skewness cannot tighten a limit. (Moving the short tail's limit inwards
    gave 11 % false alarms on the Cornell box's oblique view at 16 spp, from blocks of skewness 0.4-0.9.)"""
    shift = gamma / 6.0 * (z * z - 1.0)
    return np.minimum(-z + shift, -z), np.maximum(z + shift, z)


def pooled_test(image: np.ndarray, ref_mean: np.ndarray, ref_var: np.ndarray, spp: int, *,
                ref_spp: int | None = None, ref_m3: np.ndarray | None = None, alpha: float = 0.01,
                block: int = POOLED_BLOCK, clip: float = POOLED_CLIP) -> PooledResult:
    """lincam's default regression test of an ``spp``-sample render against a mean / per-sample variance reference.

    Per value ``d = image - mean`` has, under the null (same renderer, same scene), mean 0 and variance
    ``s^2 = var (1/spp + 1/ref_spp)`` (the reference's own noise included; ``s^2`` floored at ``(1e-3 |mean|)^2`` so
    float rounding of constant pixels is no evidence). A single pixel of a Monte Carlo render is far from normal
    at low ``spp`` (a rare path to the light), so no verdict rests on a single pixel's normal tail. Three parts,
    each at ``alpha / 3`` (Bonferroni, so the false-alarm rate is at most ``alpha``):

    * **global**: per channel, ``Z = sum d / sqrt(sum s^2)`` over the image, two-sided; a sum over all pixels is
      near normal (central limit over pixels) and its skewness ``sum k3 / (sum s^2)^1.5`` is known from the
      reference's third moment ``ref_m3`` when it has one (Cornish-Fisher quantiles). Catches a brighter light.
    * **local**: the same on ``block x block`` pixel blocks (and channels), Bonferroni over them; blocks whose
      skewness exceeds :data:`POOLED_MAX_SKEW` are not tested this way. Catches a changed object.
    * **scatter**: per pixel ``U = mean over channels of min(z^2, clip^2)``, ``z = d / s``. Under the null
      ``E[U] <= e`` (the unfloored share of the variance, 1 unless floored) whatever the tails, and ``U`` is
      bounded, so ``t = sum (U - e) / sqrt(sum (U - e)^2)`` is at most standard normal in the limit of many
      pixels (the denominator over-estimates the null spread: conservative). One-sided. Catches moved edges.

    Pixels are independent (box filter, independent sampler), which all three parts assume.

    Parameters
    ----------
    image, ref_mean, ref_var : (H, W, C) array_like
        Test render, reference mean and per-sample variance, in the same colour space.
    spp : int
        Samples per pixel of ``image``.
    ref_spp : int, optional
        Samples per pixel of the reference (None: its noise is neglected).
    ref_m3 : (H, W, C) array_like, optional
        Per-sample third central moment (None: the sums are taken as symmetric).
    """
    img = np.asarray(image, dtype=np.float64)
    mu = np.asarray(ref_mean, dtype=np.float64)
    var = np.maximum(np.asarray(ref_var, dtype=np.float64), 0.0)
    if img.shape != mu.shape or mu.shape != var.shape or img.ndim != 3:
        raise ValueError(f"pooled_test: shapes differ: image {img.shape}, mean {mu.shape}, variance {var.shape}")
    inv_n = 1.0 / spp + (1.0 / ref_spp if ref_spp else 0.0)
    d = img - mu
    s2_true = var * inv_n
    floor = (1e-3 * np.abs(mu)) ** 2 + (1e-6 * float(np.mean(np.abs(mu))) + 1e-12) ** 2
    s2 = np.maximum(s2_true, floor)
    k3 = None
    if ref_m3 is not None:
        k3 = np.asarray(ref_m3, dtype=np.float64) * (1.0 / spp ** 2 - (1.0 / ref_spp ** 2 if ref_spp else 0.0))
    a3 = alpha / 3.0
    H, W, C = img.shape

    def sums(x: np.ndarray) -> np.ndarray:
        by = -(-H // block)
        bx = -(-W // block)
        pad = np.zeros((by * block, bx * block, C))
        pad[:H, :W] = x
        return pad.reshape(by, block, bx, block, C).sum(axis=(1, 3))

    # global
    D, S = d.sum(axis=(0, 1)), np.sqrt(s2.sum(axis=(0, 1)))
    g = (k3.sum(axis=(0, 1)) / S ** 3) if k3 is not None else np.zeros(C)
    zg = _norm_isf(a3 / (2 * C))
    lo, hi = _cf_limits(zg, g)
    Zg = D / S
    ok_g = np.abs(g) <= POOLED_MAX_SKEW
    g_rej = bool(np.any(ok_g & ((Zg < lo) | (Zg > hi))))
    # local
    Db, Sb = sums(d), np.sqrt(sums(s2))
    gb = sums(k3) / Sb ** 3 if k3 is not None else np.zeros_like(Db)
    tested = np.abs(gb) <= POOLED_MAX_SKEW
    n_tests = max(int(tested.sum()), 1)
    zl = _norm_isf(a3 / (2 * n_tests))
    lo_b, hi_b = _cf_limits(zl, gb)
    Zb = Db / Sb
    rej_b = tested & ((Zb < lo_b) | (Zb > hi_b))
    ratio_b = np.where(tested, np.where(Zb >= 0, Zb / hi_b, Zb / lo_b), 0.0)
    # scatter
    z = d / np.sqrt(s2)
    U = np.minimum(z * z, clip * clip).mean(axis=2)
    e = (s2_true / s2).mean(axis=2)
    r = (U - e).ravel()
    den = math.sqrt(float(np.sum(r * r)))
    t = float(np.sum(r)) / den if den > 0 else 0.0
    q_s = _norm_isf(a3)
    mask = rej_b.any(axis=2)
    return PooledResult(not (g_rej or rej_b.any() or t > q_s), alpha, float(np.max(np.abs(Zg))),
                        float(zg), g_rej, float(ratio_b.max()) if ratio_b.size else 0.0, float(zl),
                        int(mask.sum()), int(tested.all(axis=2).sum()), mask, t, float(q_s), bool(t > q_s),
                        np.abs(z).max(axis=2), k3 is not None)
