"""The `random` scene: many textured primitives and meshes built afresh from a seed (FlyingThings3D-like)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .builders import rectangles_mesh, triangle_mesh

__all__ = ["random_scene", "random_texture", "torus_mesh", "REGION"]

#: Where the objects are: x, y in [-2.5, 2.5], z in [-7, -1]; a textured backdrop at z = -8 and a floor at
#: y = -3 close the view. The valid eye region is in front of it (see :data:`EYE_REGION`).
REGION = (np.array([-2.5, -2.5, -7.0]), np.array([2.5, 2.5, -1.0]))
#: Eye positions that see the objects from outside their box (x, y in [-1, 1], z in [2, 4]).
EYE_REGION = (np.array([-1.0, -1.0, 2.0]), np.array([1.0, 1.0, 4.0]))


def random_texture(rng: np.random.Generator, size: int = 64) -> np.ndarray:
    """A random procedural RGB texture (size, size, 3) in [0.02, 0.95]: stripes, checks, blobs or rings.

    Textures give stereo matchers something to match, so every pattern has contrast at several scales.
    """
    u, v = np.meshgrid(np.linspace(0, 1, size, endpoint=False), np.linspace(0, 1, size, endpoint=False))
    c0, c1 = rng.uniform(0.02, 0.95, 3), rng.uniform(0.02, 0.95, 3)
    kind = rng.integers(4)
    f = rng.integers(3, 12)
    if kind == 0:  # stripes at a random angle
        a = rng.uniform(0, np.pi)
        t = 0.5 + 0.5 * np.sin(2 * np.pi * f * (np.cos(a) * u + np.sin(a) * v))
    elif kind == 1:  # checks
        t = ((np.floor(u * f) + np.floor(v * f)) % 2).astype(float)
    elif kind == 2:  # blobs: a sum of random Gaussians
        t = np.zeros_like(u)
        for _ in range(12):
            cx, cy, r = rng.uniform(0, 1), rng.uniform(0, 1), rng.uniform(0.03, 0.15)
            t += np.exp(-((u - cx) ** 2 + (v - cy) ** 2) / (2 * r * r))
        t = np.clip(t, 0, 1)
    else:  # rings
        cx, cy = rng.uniform(0.2, 0.8, 2)
        t = 0.5 + 0.5 * np.cos(2 * np.pi * f * np.hypot(u - cx, v - cy))
    noise = rng.uniform(-0.05, 0.05, u.shape)
    t = np.clip(t + noise, 0, 1)[:, :, None]
    return np.clip(c0 * (1 - t) + c1 * t, 0.02, 0.95).astype(np.float32)


def torus_mesh(R: float, r: float, n: int = 32, m: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A torus about the z axis: vertices (n m, 3), faces (2 n m, 3) and uv (n m, 2), outward normals."""
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    a, b = 2 * np.pi * i / n, 2 * np.pi * j / m
    V = np.stack([(R + r * np.cos(b)) * np.cos(a), (R + r * np.cos(b)) * np.sin(a), r * np.sin(b)], axis=-1)
    idx = (i * m + j)
    i1, j1 = (i + 1) % n, (j + 1) % m
    q = np.stack([idx, i1 * m + j, i1 * m + j1, i * m + j1], axis=-1).reshape(-1, 4)
    F = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    uv = np.stack([i / n, j / m], axis=-1).reshape(-1, 2)
    return V.reshape(-1, 3), F, uv


def _material(rng: np.random.Generator) -> dict[str, Any]:
    import mitsuba as mi  # deferred: `scenes` imports without a Mitsuba variant set

    tex = {"type": "bitmap", "data": mi.TensorXf(random_texture(rng)), "raw": True, "filter_type": "bilinear",
           "to_uv": mi.ScalarTransform4f().scale([float(rng.uniform(1, 3)), float(rng.uniform(1, 3)), 1])}
    pick = rng.random()
    if pick < 0.7:
        return {"type": "diffuse", "reflectance": tex}
    if pick < 0.9:
        return {"type": "plastic", "diffuse_reflectance": tex, "int_ior": float(rng.uniform(1.3, 1.7))}
    return {"type": "roughconductor", "material": "Al", "alpha": float(rng.uniform(0.1, 0.4))}


def _rotation(rng: np.random.Generator) -> Any:
    import mitsuba as mi  # deferred: `scenes` imports without a Mitsuba variant set

    axis = rng.normal(size=3)
    return mi.ScalarTransform4f().rotate((axis / np.linalg.norm(axis)).tolist(), float(rng.uniform(0, 360)))


def random_scene(seed: int = 0, objects: int | None = None) -> dict[str, Any]:
    """A ``mi.load_dict`` dict (no sensor) of a random scene: primitives and meshes with random textures.

    ``objects`` (default: 12-24, drawn) spheres, boxes, rectangles, cylinders and tori (a triangle mesh built in
    code) of random size, pose, procedural bitmap texture and material (diffuse, plastic, rough aluminium)
    fill the box :data:`REGION`; a textured backdrop and floor close the view; light comes from a constant
    environment and one emitting mesh of two random overhead quads (a single emitting shape, so the image
    of one seed does not depend on Mitsuba's shape order). The same seed gives the same scene.

    Examples
    --------
    >>> import mitsuba as mi
    >>> _ = mi.variant() or mi.set_variant("llvm_ad_rgb")  # any variant: the builders need one
    >>> d = random_scene(3)
    >>> sorted(k for k in d if k.startswith("obj"))[:3]
    ['obj00', 'obj01', 'obj02']
    """
    import mitsuba as mi  # deferred: `scenes` imports without a Mitsuba variant set

    rng = np.random.default_rng([int(seed), 0x5CE])
    T = mi.ScalarTransform4f
    d: dict[str, Any] = {"type": "scene", "integrator": {"type": "path", "max_depth": 4}}
    d["backdrop"] = {"type": "rectangle", "to_world": T().translate([0, 0, -8]).scale([9, 7, 1]),
                     "bsdf": {"type": "diffuse", "reflectance": {
                         "type": "bitmap", "data": mi.TensorXf(random_texture(rng, 128)), "raw": True,
                         "to_uv": T().scale([4, 3, 1])}}}
    d["floor"] = {"type": "rectangle", "to_world": T().translate([0, -3, -3]).rotate([1, 0, 0], -90).scale([9, 6, 1]),
                  "bsdf": {"type": "diffuse", "reflectance": {
                      "type": "bitmap", "data": mi.TensorXf(random_texture(rng, 128)), "raw": True,
                      "to_uv": T().scale([5, 4, 1])}}}
    lo, hi = REGION
    n = int(objects if objects is not None else rng.integers(12, 25))
    for k in range(n):
        c = rng.uniform(lo, hi).tolist()
        s = float(rng.uniform(0.25, 0.7))
        bsdf = _material(rng)
        kind = rng.choice(["sphere", "cube", "rectangle", "cylinder", "torus"])
        place = T().translate(c) @ _rotation(rng)
        if kind == "sphere":
            obj = {"type": "sphere", "to_world": T().translate(c).scale(s), "bsdf": bsdf}
        elif kind == "cube":
            obj = {"type": "cube", "to_world": place @ T().scale((s * rng.uniform(0.5, 1.2, 3)).tolist()),
                   "bsdf": bsdf}
        elif kind == "rectangle":  # open surfaces are seen from both sides
            obj = {"type": "rectangle", "to_world": place @ T().scale([s * 1.5, s, 1]),
                   "bsdf": {"type": "twosided", "bsdf": bsdf}}
        elif kind == "cylinder":
            obj = {"type": "cylinder", "radius": s * 0.5, "p0": [0, 0, -s], "p1": [0, 0, s], "to_world": place,
                   "bsdf": {"type": "twosided", "bsdf": bsdf}}
        else:
            V, F, uv = torus_mesh(s, s * rng.uniform(0.2, 0.45))
            M = np.array(place.matrix, dtype=np.float64).reshape(4, 4)
            V = V @ M[:3, :3].T + M[:3, 3]
            obj = triangle_mesh(f"obj{k:02d}", V, F, bsdf, uv=uv)
        d[f"obj{k:02d}"] = obj
    quads = [T().translate([float(rng.uniform(-2, 2)), 4.0, float(rng.uniform(-6, -1))]).rotate([1, 0, 0], 90)
             .scale([float(rng.uniform(0.5, 1.2)), float(rng.uniform(0.5, 1.2)), 1]) for _ in range(2)]
    black = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0] * 3}}
    d["lights"] = rectangles_mesh("lights", quads, black,
                                   {"type": "area", "radiance": {"type": "rgb", "value": [12.0] * 3}})
    sky = [float(x) for x in rng.uniform(0.25, 0.5, 3)]
    d["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": sky}}
    return d
