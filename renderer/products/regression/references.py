"""Regression references: per-pixel mean and variance renders (Mitsuba's ``moment`` integrator), stored as EXR.

``lincam regress tests/references/suite.toml --update`` regenerates the project's references (explicitly;
nothing else ever writes them).
"""

from __future__ import annotations

from pathlib import Path

import mitsuba as mi
import numpy as np

from ...pipeline.imageio import read_exr, write_exr
from ...pipeline.render import DEFAULT_FILTER, DEFAULT_SAMPLER, film_channels, scene_dict
from ...pipeline.xmlscene import is_xml_scene, load_xml
from ...plugins import sensor_dict

__all__ = ["PROJECT_SUITE", "read_reference", "render_moments", "write_reference"]


def render_moments(scene: str, camera: object, spp: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel mean and per-sample variance (CIE XYZ) from Mitsuba's ``moment`` integrator (box filter,
    independent sampler; an XML scene keeps its integrator, nested in the moment integrator).

    Compare an RGB render with :func:`rgb_to_xyz` of it.
    """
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
    write_exr(path, {"mean": mean, "var": var}, dict(meta, space="xyz"))


def read_reference(path: Path) -> tuple[np.ndarray, np.ndarray, dict]:
    """(mean, variance, metadata) of a reference written by :func:`write_reference`."""
    ch, meta = read_exr(path)
    mean = np.stack([ch[f"mean.{c}"] for c in "RGB"], axis=2)
    var = np.stack([ch[f"var.{c}"] for c in "RGB"], axis=2)
    return mean, var, meta


#: The project's own regression suite (``lincam regress`` format).
PROJECT_SUITE = Path(__file__).resolve().parents[3] / "tests" / "references" / "suite.toml"
