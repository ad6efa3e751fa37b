"""Same seed, same image: every standard scene renders reproducibly, in one process and across processes.

The film accumulates samples with atomic float additions from several threads, so renders agree to float
accumulation order, not bit for bit: the bound is max |diff| <= 1e-5 of the image mean (measured: <= 4.8e-6
over 8 loads of each scene and kind, 48x36, 8 spp). Before the checker room's lights were one mesh, its
renders differed by up to 2.6x the mean (Mitsuba's shape order, hence emitter order, changes between loads).
"""

import json
import subprocess
import sys

import mitsuba as mi
import numpy as np
import pytest

import renderer
import scenes
from renderer.pipeline.render import default_camera, load_scene

SIZE, SPP, SEED = (48, 36), 8, 3
BOUND = 1e-5  # of the image mean


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def _render(scene, kind):
    sc = load_scene(scene, default_camera(scene, kind, *SIZE), spp=SPP)
    img = np.array(mi.render(sc, spp=SPP, seed=SEED))
    del sc  # released before the next load
    return img


def _rel(a, b):
    return float(np.abs(a - b).max() / np.abs(a).mean())


@pytest.mark.parametrize("scene", scenes.names())
@pytest.mark.parametrize("kind", ["pinhole", "two-slit"])
def test_three_loads_with_one_seed_give_one_image(scene, kind):
    a, b, c = (_render(scene, kind) for _ in range(3))
    assert a.mean() > 0
    assert _rel(a, b) <= BOUND and _rel(a, c) <= BOUND, (_rel(a, b), _rel(a, c))


def test_another_process_renders_the_same_images(tmp_path):
    code = f"""
import json, sys, numpy as np, mitsuba as mi, renderer, scenes
from renderer.pipeline.render import default_camera, load_scene
renderer.set_variant("llvm_ad_rgb")
for s in scenes.names():
    sc = load_scene(s, default_camera(s, "two-slit", {SIZE[0]}, {SIZE[1]}), spp={SPP})
    np.save(sys.argv[1] + "/" + s + ".npy", np.array(mi.render(sc, spp={SPP}, seed={SEED})))
    del sc
"""
    subprocess.run([sys.executable, "-c", code, str(tmp_path)], check=True, timeout=300)
    errs = {s: _rel(_render(s, "two-slit"), np.load(tmp_path / f"{s}.npy")) for s in scenes.names()}
    assert all(e <= BOUND for e in errs.values()), json.dumps(errs)


def test_checker_room_lights_are_one_emitting_shape():
    """The structural reason the checker room is reproducible (see docs/stereo-format.md)."""
    sc = load_scene("checker-room", default_camera("checker-room", "pinhole", 8, 6), spp=1)
    assert sum(s.is_emitter() for s in sc.shapes()) == 1
