"""The pooled z-test (`renderer.products.regression.stats.pooled_test`) on synthetic Monte Carlo estimates whose
distribution is known exactly: its false-alarm rate with heavy tails, its power, its parts by hand."""

import math

import numpy as np

from renderer.products.regression.compare import Image, compare
from renderer.products.regression.stats import pooled_test

H, W = 24, 32


def two_point(rng, n, p, v, shape, trials):
    """Means of ``n`` samples that are ``v`` with probability ``p`` and 0 otherwise: a pixel lit only by
    rare paths to a light (the heavy tail the old default failed on)."""
    return rng.binomial(n, p, size=(trials, *shape)) * (v / n)


def test_heavy_tailed_null_false_alarm_rate_at_most_alpha():
    """Per-pixel samples 0 or 50 (p = 1 % .. 5 %) at 16 spp: the per-pixel Sidak test (fwer) rejects most
    same-distribution images; the pooled test, given the exact mean, variance and third moment, rejects at most
    alpha of them (binomial: 400 trials at alpha 0.01 give <= 10 alarms with probability 0.997)."""
    rng = np.random.default_rng(11)
    p = rng.uniform(0.01, 0.05, (H, W, 1)) * np.ones((1, 1, 3))
    v = 50.0
    mean, var = p * v, p * (1 - p) * v * v
    m3 = v ** 3 * p * (1 - p) * (1 - 2 * p)
    imgs = two_point(rng, 16, p, v, (H, W, 3), 400)
    ref = Image(mean, var, "rgb", m3=m3)
    pooled = sum(not compare(Image(x), ref, spp=16)[0].same for x in imgs)
    fwer = sum(not compare(Image(x), ref, spp=16, criterion="fwer")[0].same for x in imgs[:50])
    assert pooled <= 10, pooled
    assert fwer >= 25, fwer  # the old default: most of them


def test_gaussian_null_and_power():
    """Normal pixel noise: about alpha false alarms; a 2 % brighter image (z shift 0.02 * 8 per pixel at
    n=64, relative noise 1 per sample) is found every time, a 0.5 px-like local change too."""
    rng = np.random.default_rng(5)
    mean = rng.uniform(0.5, 2.0, (H, W, 3))
    var = mean ** 2
    n = 64
    noise = rng.standard_normal((300, H, W, 3)) * np.sqrt(var / n)
    alarms = sum(not pooled_test(mean + e, mean, var, n).passed for e in noise)
    assert alarms <= 8, alarms  # 300 x 0.01 = 3 expected; P(X >= 9) < 0.005
    hits = sum(not pooled_test(1.02 * mean + e, mean, var, n).passed for e in noise[:20])
    assert hits == 20
    local = mean.copy()
    local[4:10, 4:10] *= 1.5  # a changed object of 36 pixels (5 % of the image)
    assert all(not pooled_test(local + e, mean, var, n).passed for e in noise[:10])


def test_parts_by_hand():
    """The global statistic and the scatter statistic recomputed here from their definitions."""
    rng = np.random.default_rng(3)
    mean = rng.uniform(1, 2, (8, 8, 3))
    var = rng.uniform(0.5, 1, (8, 8, 3))
    img = mean + rng.standard_normal(mean.shape) * np.sqrt(var / 32)
    r = pooled_test(img, mean, var, 32, ref_spp=128, block=4)
    s2 = var * (1 / 32 + 1 / 128)
    zg = (img - mean).sum(axis=(0, 1)) / np.sqrt(s2.sum(axis=(0, 1)))
    assert math.isclose(r.global_z, float(np.abs(zg).max()), rel_tol=1e-12)
    z2 = np.minimum((img - mean) ** 2 / s2, 9.0).mean(axis=2) - 1.0
    assert math.isclose(r.scatter_t, float(z2.sum() / np.sqrt((z2 ** 2).sum())), rel_tol=1e-12)
    assert r.local_tested == 4 and r.passed
    # the global limit: two-sided alpha/3 over three channels
    assert math.isclose(math.erfc(r.global_q / math.sqrt(2)), 0.01 / 9, rel_tol=1e-9)
