"""Render regression statistics: mean/variance references and Mitsuba's per-pixel z-test with a Sidak threshold.

``python -m renderer.regress --update`` (or ``lincam regress tests/references/suite.toml --update``)
regenerates the project's references (explicitly; nothing else ever writes them).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ZTestResult", "z_test", "rgb_to_xyz", "RGB_TO_XYZ", "render_moments", "write_reference",
           "read_reference", "PROJECT_SUITE", "main"]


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


def render_moments(scene: str, camera: object, spp: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel mean and per-sample variance (CIE XYZ) from Mitsuba's ``moment`` integrator (box filter,
    independent sampler; an XML scene keeps its integrator, nested in the moment integrator).

    Compare an RGB render with :func:`rgb_to_xyz` of it.
    """
    import mitsuba as mi

    from .render import DEFAULT_FILTER, DEFAULT_SAMPLER, film_channels, scene_dict
    from .sensors import sensor_dict
    from .xmlscene import is_xml_scene, load_xml

    if is_xml_scene(scene):  # the scene's own integrator inside the moment integrator
        sc, _ = load_xml(scene, sensor_dict(camera, spp=spp, seed=seed), spp=spp, seed=seed,
                         rfilter={"type": DEFAULT_FILTER}, sampler=DEFAULT_SAMPLER, wrap_integrator={"type": "moment"})
    else:
        d = scene_dict(scene, camera, spp=spp, seed=seed, rfilter={"type": DEFAULT_FILTER}, sampler=DEFAULT_SAMPLER)
        base = d.pop("integrator", {"type": "path"})
        d["integrator"] = {"type": "moment", "integrator": base}
        sc = mi.load_dict(d)
    mi.render(sc, spp=spp, seed=seed)
    ch = film_channels(sc.sensors()[0].film())
    m1 = ch["integrator"].astype(np.float64)  # first moment, XYZ
    m2 = ch["m2_integrator"].astype(np.float64)  # second moment, XYZ
    return m1, np.maximum(m2 - m1 * m1, 0.0)


def write_reference(path: Path, mean: np.ndarray, var: np.ndarray, meta: dict) -> None:
    """Store a reference as one EXR with ``mean.RGB`` and ``var.RGB`` channels (holding X, Y, Z)."""
    from .imageio import write_exr

    write_exr(path, {"mean": mean, "var": var}, dict(meta, space="xyz"))


def read_reference(path: Path) -> tuple[np.ndarray, np.ndarray, dict]:
    """(mean, variance, metadata) of a reference written by :func:`write_reference`."""
    from .imageio import read_exr

    ch, meta = read_exr(path)
    mean = np.stack([ch[f"mean.{c}"] for c in "RGB"], axis=2)
    var = np.stack([ch[f"var.{c}"] for c in "RGB"], axis=2)
    return mean, var, meta


#: The project's own regression suite (``lincam regress`` format).
PROJECT_SUITE = Path(__file__).resolve().parent.parent / "tests" / "references" / "suite.toml"


def main(argv: list[str] | None = None) -> int:
    """``python -m renderer.regress --update``: regenerate the project's references (explicit, never automatic)."""
    from .suite import run_suite

    ap = argparse.ArgumentParser(prog="python -m renderer.regress", description=__doc__.splitlines()[0])
    ap.add_argument("--update", action="store_true", help="regenerate the reference images")
    ap.add_argument("--suite", default=str(PROJECT_SUITE))
    args = ap.parse_args(argv)
    return run_suite(args.suite, update=args.update)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
