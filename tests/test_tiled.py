"""Tiled renders: crop windows with the pixel-seeded sampler stitch into the untiled image."""

import numpy as np
import pytest

import renderer
from renderer.imageio import read_exr
from renderer.render import default_camera
from renderer.tiled import render_full_pixel_seeded, render_tiled, tiles


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def test_tiles_cover_the_image():
    t = tiles(100, 70, 32)
    assert len(t) == 4 * 3 and t[-1] == (96, 64, 4, 6)
    area = sum(w * h for _, _, w, h in t)
    assert area == 100 * 70


@pytest.mark.parametrize("scene, kind", [("cornell-box", "two-slit"), ("street", "pencil"), ("markers", "oblique")])
def test_tiled_equals_untiled(scene, kind, tmp_path):
    cam = default_camera(scene, kind, 96, 64)
    full = render_full_pixel_seeded(scene, cam, spp=8, seed=5)
    out = tmp_path / "t.exr"
    t = render_tiled(scene, cam, out, tile=40, spp=8, seed=5, keep=True, stream=open("/dev/null", "w"))
    assert np.abs(full - t).max() <= 1e-5  # measured <= 2e-6 (float rounding of differently fused kernels)
    ch, meta = read_exr(out)
    np.testing.assert_array_equal(np.stack([ch[c] for c in "RGB"], axis=2), t)
    assert "camera" in meta and "tile" in meta["settings"]
    # a different seed gives a different picture (the test can fail)
    other = render_full_pixel_seeded(scene, cam, spp=8, seed=6)
    assert np.abs(full - other).max() > 1e-3


def test_cli_tile_option(tmp_path):
    from renderer.cli import main
    out = tmp_path / "big.exr"
    assert main(["render", "street", "--camera", "pushbroom", "--width", "80", "--height", "40", "--spp", "2",
                 "--tile", "32", "--out", str(out)]) == 0
    assert out.exists()
    assert main(["render", "street", "--camera", "pushbroom", "--width", "80", "--height", "40", "--tile", "32",
                 "--out", str(tmp_path / "x.png")]) == 2
