"""Same seed, another image: Mitsuba's shape order, and so its emitter order, changes between loads.

Run: ``.venv/bin/python benchmarks/shape_order_repro.py`` (Mitsuba alone; no lincam code).

A corridor lit by three rectangle area lights (the layout of lincam's checker room before its lights became
one mesh), seen by Mitsuba's own ``perspective`` sensor, is loaded and rendered with the same seed several
times. The script prints each load's order of emitting shapes and the largest pixel difference to the
first render; then does the same with the three lights merged into one emitting mesh. Measured here
(Mitsuba 3.9, Dr.Jit 1.5, llvm_ad_rgb, 64x48, 64 spp, 5 loads): three rectangles, max |diff| 0.46-0.81 of
the image mean whenever the lights' order differed from the first load's (0 when it was the same); one
mesh: <= 7.1e-6 of the mean (float accumulation order).

Cause: ``Scene::Scene`` walks its properties in the order the loader produced them, which varies between
loads (with ``parallel=False`` too); each emitting shape appends its emitter as it is met, so the emitter
list, which light sampling indexes with the random numbers, is permuted.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")
T = mi.ScalarTransform4f


def light_transforms() -> list:
    return [T().translate([0, 0.999, z]).rotate([1, 0, 0], 90).scale([0.25, 0.6, 1]) for z in (0.0, -3.5, -7.0)]


def emitter() -> dict:
    return {"type": "area", "radiance": {"type": "rgb", "value": [6.0] * 3}}


def merged_lights() -> mi.Mesh:
    V = np.array([list(t @ mi.ScalarPoint3f(x, y, 0)) for t in light_transforms()
                  for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))], dtype=np.float32)
    F = np.array([[4 * i, 4 * i + 1, 4 * i + 2] for i in range(3)] + [[4 * i, 4 * i + 2, 4 * i + 3] for i in range(3)],
                 dtype=np.uint32)
    props = mi.Properties()
    props["bsdf"] = mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0] * 3}})
    props["emitter"] = mi.load_dict(emitter())
    mesh = mi.Mesh("lights", len(V), len(F), props)
    p = mi.traverse(mesh)
    p["vertex_positions"] = dr.ravel(mi.Point3f(V[:, 0], V[:, 1], V[:, 2]))
    p["faces"] = dr.ravel(mi.Vector3u(F[:, 0], F[:, 1], F[:, 2]))
    p.update()
    return mesh


def checker(c0: list, c1: list) -> dict:
    return {"type": "diffuse", "reflectance": {"type": "checkerboard", "color0": {"type": "rgb", "value": c0},
                                               "color1": {"type": "rgb", "value": c1},
                                               "to_uv": T().scale([8, 8, 1])}}


def corridor(merged: bool) -> dict:
    """A checkered corridor 2 x 2 wide from z = 2 to z = -10, three ceiling lights and a constant sky."""
    walls = {"floor": T().translate([0, -1, -4]).rotate([1, 0, 0], -90).scale([1, 6, 1]),
             "ceiling": T().translate([0, 1, -4]).rotate([1, 0, 0], 90).scale([1, 6, 1]),
             "left": T().translate([-1, 0, -4]).rotate([0, 1, 0], 90).scale([6, 1, 1]),
             "right": T().translate([1, 0, -4]).rotate([0, 1, 0], -90).scale([6, 1, 1]),
             "back": T().translate([0, 0, -10])}
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": 4},
         "sensor": {"type": "perspective", "fov": 60, "to_world": T().look_at([0, 0, 1.9], [0, 0, -4], [0, 1, 0]),
                    "film": {"type": "hdrfilm", "width": 64, "height": 48},
                    "sampler": {"type": "independent", "sample_count": 64}},
         "ambient": {"type": "constant", "radiance": {"type": "rgb", "value": [0.15] * 3}}}
    for i, (name, t) in enumerate(walls.items()):
        d[name] = {"type": "rectangle", "to_world": t, "bsdf": checker([0.8, 0.3 + 0.1 * i, 0.2], [0.9, 0.9, 0.85])}
    if merged:
        d["lights"] = merged_lights()
    else:
        for i, t in enumerate(light_transforms()):
            d[f"light{i}"] = {"type": "rectangle", "to_world": t, "emitter": emitter(),
                              "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0] * 3}}}
    return d


def main() -> None:
    for merged in (False, True):
        first = None
        print("one emitting mesh" if merged else "three rectangle lights")
        for i in range(5):
            scene = mi.load_dict(corridor(merged))
            img = np.array(mi.render(scene, seed=0))
            order = [s.id() for s in scene.shapes() if s.is_emitter()]
            first = img if first is None else first
            rel = np.abs(img - first).max() / first.mean()
            print(f"  load {i}: max |diff| / mean = {rel:.1e}   emitting shapes in order {order}")
            del scene


if __name__ == "__main__":
    main()
