"""Regression references: per-pixel mean and variance renders (Mitsuba's ``moment`` integrator), stored as EXR.

``lincam regress tests/references/suite.toml --update`` regenerates the project's references (explicitly;
nothing else ever writes them).
"""

from __future__ import annotations

from pathlib import Path

import mitsuba as mi
import numpy as np

from ...pipeline.imageio import read_exr, write_exr
from ...pipeline.render import DEFAULT_FILTER, DEFAULT_SAMPLER, film_channels
from ...pipeline.scene import SceneSource, resolve_scene

__all__ = ["PROJECT_SUITE", "REFERENCE_BATCHES", "read_reference", "render_moments", "render_reference",
           "write_reference"]

#: How many independent batches :func:`render_reference` renders a reference in (its third moment comes from
#: the spread of the batch means).
REFERENCE_BATCHES = 256


def _moment_scene(scene: str | SceneSource, camera: object, spp: int, seed: int) -> object:
    """The scene with lincam's film and sampler, its own integrator inside the moment integrator."""
    sc, _ = resolve_scene(scene).load(camera, spp=spp, seed=seed, rfilter={"type": DEFAULT_FILTER},
                                      sampler=DEFAULT_SAMPLER, wrap_integrator={"type": "moment"})
    return sc


def _moments_of(sc: object) -> tuple[np.ndarray, np.ndarray]:
    ch = film_channels(sc.sensors()[0].film())
    return ch["integrator"].astype(np.float64), ch["m2_integrator"].astype(np.float64)  # E[f], E[f^2] (XYZ)


def render_moments(scene: str, camera: object, spp: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel mean and per-sample variance (CIE XYZ) from Mitsuba's ``moment`` integrator (box filter,
    independent sampler; an XML scene keeps its integrator, nested in the moment integrator).

    Compare an RGB render with :func:`rgb_to_xyz` of it.
    """
    sc = _moment_scene(scene, camera, spp, seed)
    mi.render(sc, spp=spp, seed=seed)
    m1, m2 = _moments_of(sc)
    return m1, np.maximum(m2 - m1 * m1, 0.0)


def render_reference(scene: str, camera: object, spp: int, seed: int = 0,
                     batches: int = REFERENCE_BATCHES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel mean, per-sample variance and per-sample third central moment (CIE XYZ) of ``spp`` samples.

    The samples are rendered in ``k = min(batches, spp)`` independent batches of ``b = spp // k`` samples
    (seeds ``seed * 4096 + i``; the moment integrator in each, so the variance is the pooled per-sample one).
    The third moment comes from the batch means ``m_i``: the third cumulant of a mean of ``b`` samples is
    ``k3 / b^2``, so ``k3 = b^2 k/((k-1)(k-2)) sum (m_i - mean)^3`` (the unbiased k-statistic). It is what
    :func:`renderer.products.regression.stats.pooled_test` needs to correct its thresholds for skewed Monte
    Carlo noise. ``spp`` is rounded down to a multiple of ``k``.
    """
    k = int(max(1, min(batches, spp)))
    b = spp // k
    sc = _moment_scene(scene, camera, b, seed)
    shift = e1 = e2 = p1 = p2 = p3 = None
    for i in range(k):
        mi.render(sc, spp=b, seed=(seed * 4096 + i) % 2 ** 32)
        m1, m2 = _moments_of(sc)
        if shift is None:  # power sums about the first batch's mean: no cancellation in the central moments
            shift = m1.copy()
            e1, e2 = np.zeros_like(m1), np.zeros_like(m1)
            p1, p2, p3 = np.zeros_like(m1), np.zeros_like(m1), np.zeros_like(m1)
        e1 += m1
        e2 += m2
        x = m1 - shift
        p1 += x
        p2 += x * x
        p3 += x * x * x
    mean, ex2 = e1 / k, e2 / k
    var = np.maximum(ex2 - mean * mean, 0.0) * (k * b / max(k * b - 1, 1))
    if k >= 3:
        c = p1 / k  # sum (x - c)^3 = p3 - 3 c p2 + 3 c^2 p1 - k c^3
        m3 = (p3 - 3 * c * p2 + 3 * c * c * p1 - k * c ** 3) * (k / ((k - 1) * (k - 2))) * b * b
    else:
        m3 = np.zeros_like(mean)
    return mean, var, m3


def write_reference(path: Path, mean: np.ndarray, var: np.ndarray, meta: dict, m3: np.ndarray | None = None) -> None:
    """Store a reference as one EXR with ``mean.RGB`` and ``var.RGB`` channels (holding X, Y, Z), and the
    per-sample third central moment as ``m3.RGB`` when given."""
    ch = {"mean": mean, "var": var}
    if m3 is not None:
        ch["m3"] = m3
    write_exr(path, ch, dict(meta, space="xyz"))


def read_reference(path: Path) -> tuple[np.ndarray, np.ndarray, dict]:
    """(mean, variance, metadata) of a reference written by :func:`write_reference`."""
    ch, meta = read_exr(path)
    mean = np.stack([ch[f"mean.{c}"] for c in "RGB"], axis=2)
    var = np.stack([ch[f"var.{c}"] for c in "RGB"], axis=2)
    return mean, var, meta


#: The project's own regression suite (``lincam regress`` format).
PROJECT_SUITE = Path(__file__).resolve().parents[3] / "tests" / "references" / "suite.toml"
