"""Standard scenes, built procedurally as Mitsuba dicts (no downloads): Cornell box, checker room, markers, street."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

import numpy as np

from .builders import checker as _checker
from .builders import diffuse as _diffuse
from .builders import rect as _rect
from .builders import rectangles_mesh as _rectangles_mesh
from .builders import transforms as _T
from .procedural import EYE_REGION, random_scene

__all__ = ["Scene", "SCENES", "get", "names", "is_standard", "random_scene"]


@dataclass(frozen=True)
class Scene:
    """A standard scene: a builder of its ``mi.load_dict`` dict (no sensor) and a default viewpoint.

    ``points`` are the known 3D centres of the markers scene (None elsewhere).
    """

    name: str
    description: str
    build: Callable[[], dict[str, Any]]
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov: float = 40.0
    points: np.ndarray | None = None
    marker_radius: float = 0.0
    view: dict[str, Any] = field(default_factory=dict)
    #: ``(low, high)`` corners of the box of eye positions that see the scene well (random viewpoints).
    eye_region: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


def cornell_box() -> dict[str, Any]:
    """Mitsuba's Cornell box (``mi.cornell_box()``) without its sensor."""
    import mitsuba as mi  # deferred: `scenes` imports without a Mitsuba variant set

    d = dict(mi.cornell_box())
    d.pop("sensor", None)
    return d


def checker_room() -> dict[str, Any]:
    """A corridor 2 x 2 units wide, from z = 2 to z = -10, checkered on every side, lit along its length."""
    T = _T()
    d: dict[str, Any] = {"type": "scene", "integrator": {"type": "path", "max_depth": 4}}
    d["floor"] = _rect(T.translate([0, -1, -4]).rotate([1, 0, 0], -90).scale([1, 6, 1]),
                       _diffuse(_checker((0.85, 0.85, 0.8), (0.1, 0.1, 0.12), (4, 24))))
    d["ceiling"] = _rect(T.translate([0, 1, -4]).rotate([1, 0, 0], 90).scale([1, 6, 1]),
                         _diffuse(_checker((0.7, 0.75, 0.85), (0.2, 0.2, 0.3), (4, 24))))
    d["left"] = _rect(T.translate([-1, 0, -4]).rotate([0, 1, 0], 90).scale([6, 1, 1]),
                      _diffuse(_checker((0.8, 0.25, 0.2), (0.95, 0.9, 0.85), (24, 4))))
    d["right"] = _rect(T.translate([1, 0, -4]).rotate([0, 1, 0], -90).scale([6, 1, 1]),
                       _diffuse(_checker((0.2, 0.4, 0.8), (0.95, 0.9, 0.85), (24, 4))))
    d["back"] = _rect(T.translate([0, 0, -10]).scale([1, 1, 1]),
                      _diffuse(_checker((0.2, 0.7, 0.3), (0.95, 0.95, 0.9), (4, 4))))
    # the three ceiling lights are one emitting mesh: with three emitting shapes the scene's emitter list
    # follows Mitsuba's shape order, which changes from load to load, and so would the image for one seed
    lights = [T.translate([0, 0.999, z]).rotate([1, 0, 0], 90).scale([0.25, 0.6, 1]) for z in (0.0, -3.5, -7.0)]
    d["lights"] = _rectangles_mesh("lights", lights, _diffuse((0.0, 0.0, 0.0)),
                                   {"type": "area", "radiance": {"type": "rgb", "value": [6.0] * 3}})
    d["ambient"] = {"type": "constant", "radiance": {"type": "rgb", "value": [0.15] * 3}}
    return d


#: The markers' centres: a 5 x 4 grid in x, y at each of three depths (z = -1, 0, 1), each layer shifted
#: so no two markers line up, jittered by up to 0.03.
MARKER_POINTS = np.array([[x + 0.2 * layer, y + 0.15 * layer, z] for layer, z in enumerate((-1.0, 0.0, 1.0))
                          for y in (-0.9, -0.3, 0.3, 0.9) for x in (-1.3, -0.7, -0.1, 0.5, 1.1)]) \
    + 0.03 * np.random.default_rng(3).uniform(-1, 1, (60, 3))
MARKER_RADIUS = 0.02


def markers() -> dict[str, Any]:
    """Small emissive spheres at :data:`MARKER_POINTS` (radius :data:`MARKER_RADIUS`) on black."""
    d: dict[str, Any] = {"type": "scene", "integrator": {"type": "path", "max_depth": 2}}
    black = _diffuse((0.0, 0.0, 0.0))
    for i, p in enumerate(MARKER_POINTS):
        d[f"marker{i:02d}"] = {"type": "sphere", "center": p.tolist(), "radius": MARKER_RADIUS, "bsdf": black,
                               "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [4.0, 4.0, 4.0]}}}
    return d


def street() -> dict[str, Any]:
    """A 40-unit street facade along x at z = -4 with windows and doors, a pavement, sky and sun."""
    T = _T()
    d: dict[str, Any] = {"type": "scene", "integrator": {"type": "path", "max_depth": 3}}
    d["facade"] = _rect(T.translate([0, 2, -4]).scale([20, 3, 1]),
                        _diffuse(_checker((0.75, 0.55, 0.4), (0.7, 0.5, 0.37), (80, 24))))
    d["ground"] = _rect(T.translate([0, -1, 0]).rotate([1, 0, 0], -90).scale([20, 6, 1]),
                        _diffuse(_checker((0.45, 0.45, 0.45), (0.38, 0.38, 0.4), (40, 12))))
    rng = np.random.default_rng(7)
    palette = [(0.15, 0.25, 0.45), (0.1, 0.35, 0.3), (0.45, 0.15, 0.15), (0.35, 0.3, 0.1)]
    k = 0
    for b, x0 in enumerate(np.arange(-19.0, 19.5, 2.5)):
        col = palette[b % len(palette)]
        shade = (0.55 + 0.35 * rng.random(), 0.5 + 0.3 * rng.random(), 0.45 + 0.3 * rng.random())
        d[f"house{b:02d}"] = _rect(T.translate([x0 + 1.25, 2, -3.99]).scale([1.2, 3, 1]), _diffuse(shade))
        for fl, y in enumerate((0.9, 2.4, 3.9)):
            for wx in (x0 + 0.7, x0 + 1.8):
                if fl == 0 and wx == x0 + 0.7:
                    d[f"door{k:03d}"] = _rect(T.translate([wx, -0.2, -3.98]).scale([0.3, 0.8, 1]), _diffuse(col))
                else:
                    d[f"win{k:03d}"] = _rect(T.translate([wx, y, -3.98]).scale([0.28, 0.4, 1]),
                                             _diffuse((0.08, 0.1, 0.14)))
                k += 1
    d["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": [0.55, 0.65, 0.85]}}
    d["sun"] = {"type": "directional", "direction": [-0.4, -0.8, -0.45],
                "irradiance": {"type": "rgb", "value": [2.5, 2.3, 2.0]}}
    return d


SCENES: dict[str, Scene] = {
    "cornell-box": Scene("cornell-box", "Mitsuba's Cornell box", cornell_box, (0, 0, 3.9), (0, 0, 0), fov=39.3077,
                         eye_region=((-0.4, -0.4, 3.0), (0.4, 0.4, 4.5))),
    "checker-room": Scene("checker-room", "checkered corridor: straight lines show multiperspective bending",
                          checker_room, (0, 0, 1.9), (0, 0, -4), fov=60, view={"extent": 1.9},
                          eye_region=((-0.5, -0.5, -1.0), (0.5, 0.5, 1.9))),
    "markers": Scene("markers", "emissive markers at known 3D points", markers, (0, 0, 5.0), (0, 0, 0), fov=40,
                     points=MARKER_POINTS, marker_radius=MARKER_RADIUS, view={"extent": 3.4},
                     eye_region=((-0.7, -0.7, 4.0), (0.7, 0.7, 6.0))),
    "street": Scene("street", "a long street facade for panoramas", street, (0, 1.2, 5.0), (0, 1.2, -4), fov=50,
                    view={"extent": 8.0}, eye_region=((-12.0, 0.2, 3.0), (12.0, 2.5, 7.0))),
    "random": Scene("random", "random textured primitives and meshes; `random:SEED` for another scene",
                    random_scene, (0, 0, 3.0), (0, 0, -4), fov=55, view={"extent": 4.0},
                    eye_region=(tuple(EYE_REGION[0]), tuple(EYE_REGION[1]))),
}


def names() -> list[str]:
    """The standard scene names."""
    return list(SCENES)


def get(name: str) -> Scene:
    """The standard scene ``name`` (``random:SEED`` for the random scene of that seed); raises KeyError
    listing the valid names."""
    if isinstance(name, str) and name.startswith("random:"):
        try:
            seed = int(name.split(":", 1)[1])
            if not 0 <= seed < 2**63:
                raise ValueError(seed)
        except ValueError:
            raise KeyError(f"unknown scene {name!r}: expected `random:SEED` with an integer seed in "
                           "[0, 2^63)") from None
        return replace(SCENES["random"], name=name, build=partial(random_scene, seed))
    try:
        return SCENES[name]
    except (KeyError, TypeError):
        raise KeyError(f"unknown scene {name!r}; standard scenes: {', '.join(SCENES)} (and random:SEED)") from None


def is_standard(name: str) -> bool:
    """True for a standard scene name, including ``random:SEED``."""
    try:
        get(name)
    except KeyError:
        return False
    return True
