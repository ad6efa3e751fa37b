"""Scene building blocks shared by the standard and the random scenes: BSDF/texture dicts and meshes built in code.

The bottom of :mod:`scenes`: it imports only NumPy (and Mitsuba inside the functions, so that ``scenes`` imports
before a variant is set).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["checker", "diffuse", "rect", "rectangles_mesh", "transforms", "triangle_mesh"]


def transforms():  # noqa: ANN201 - a Mitsuba type
    """``mi.ScalarTransform4f`` of the active variant."""
    import mitsuba as mi  # deferred: `scenes` imports without a Mitsuba variant set

    return mi.ScalarTransform4f


def diffuse(rgb: tuple[float, float, float] | dict) -> dict[str, Any]:
    """A ``diffuse`` BSDF dict of an RGB reflectance (or of a texture dict)."""
    if isinstance(rgb, dict):
        return {"type": "diffuse", "reflectance": rgb}
    return {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(rgb)}}


def checker(c0: tuple, c1: tuple, scale: tuple[float, float]) -> dict[str, Any]:
    """A ``checkerboard`` texture dict of two RGB colours, its uv scaled by ``scale``."""
    return {"type": "checkerboard", "color0": {"type": "rgb", "value": list(c0)},
            "color1": {"type": "rgb", "value": list(c1)}, "to_uv": transforms().scale([scale[0], scale[1], 1.0])}


def rect(to_world: Any, bsdf: dict[str, Any]) -> dict[str, Any]:
    """A ``rectangle`` shape dict placed by ``to_world``."""
    return {"type": "rectangle", "to_world": to_world, "bsdf": bsdf}


def triangle_mesh(name: str, V: np.ndarray, F: np.ndarray, bsdf: dict[str, Any], *,
                   emitter: dict[str, Any] | None = None, uv: np.ndarray | None = None) -> Any:
    """A Mitsuba triangle mesh built in code: vertices (N, 3), faces (M, 3), optional uv (N, 2), a BSDF and
    an optional emitter (dicts, as in ``mi.load_dict``). Works in every variant."""
    import mitsuba as mi  # deferred: `scenes` imports without a Mitsuba variant set

    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf)
    if emitter is not None:
        props["emitter"] = mi.load_dict(emitter)
    mesh = mi.Mesh(name, len(V), len(F), props, has_vertex_texcoords=uv is not None)
    params = mi.traverse(mesh)
    params["vertex_positions"] = type(params["vertex_positions"])(np.asarray(V, dtype=np.float32).ravel())
    params["faces"] = type(params["faces"])(np.asarray(F, dtype=np.uint32).ravel())
    if uv is not None:
        params["vertex_texcoords"] = type(params["vertex_texcoords"])(np.asarray(uv, dtype=np.float32).ravel())
    params.update()
    return mesh


def rectangles_mesh(name: str, to_worlds: list, bsdf: dict[str, Any], emitter: dict[str, Any] | None = None) -> Any:
    """One triangle mesh made of Mitsuba ``rectangle`` shapes (the square [-1, 1]^2 at z = 0, facing +z)
    placed by ``to_worlds``: the same surfaces and normals as the rectangles, but a single shape (and a
    single emitter), so the scene's shape and emitter order cannot change between loads."""
    import mitsuba as mi  # deferred: `scenes` imports without a Mitsuba variant set

    corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
    V = np.array([list(t @ mi.ScalarPoint3f(x, y, 0.0)) for t in to_worlds for x, y in corners])
    F = np.array([[4 * i + a, 4 * i + b, 4 * i + c] for i in range(len(to_worlds)) for a, b, c in ((0, 1, 2),
                                                                                                   (0, 2, 3))])
    return triangle_mesh(name, V, F, bsdf, emitter=emitter)
