"""Tiled renders: crop windows with the pixel-seeded sampler stitch into the untiled image."""

import json

import numpy as np
import pytest

import renderer
from renderer.pipeline.imageio import read_exr
from renderer.pipeline.render import default_camera
from renderer.pipeline.tiles import render_full_pixel_seeded, render_tiled, tiles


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


def _rgb(path):
    ch, meta = read_exr(path)
    return np.stack([ch[c] for c in "RGB"], axis=2), json.loads(meta["settings"])


@pytest.mark.parametrize("kind", ["two-slit", "pinhole"])
def test_cli_tile_is_the_untiled_render_of_the_same_flags(kind, tmp_path):
    """`render --tile` = `render` with the same flags (lincam's default box filter and independent sampler),
    a PNG preview beside it, the same filter and sampler in both headers."""
    from renderer.cli import main

    flags = ["render", "cornell-box", "--camera", kind, "--width", "72", "--height", "40", "--spp", "8",
             "--seed", "5", "--quiet"]
    assert main(flags + ["--out", str(tmp_path / "u.exr")]) == 0
    assert main(flags + ["--tile", "32", "--out", str(tmp_path / "t.exr")]) == 0
    (u, su), (t, stt) = _rgb(tmp_path / "u.exr"), _rgb(tmp_path / "t.exr")
    assert np.abs(u - t).max() <= 1e-5 and np.abs(u).max() > 0.1
    assert (tmp_path / "t.png").exists() and (tmp_path / "u.png").exists()
    for st in (su, stt):
        assert st["film"]["rfilter"]["type"] == "box" and st["sampler"]["type"] == "independent", st
    assert su["spp"] == stt["spp"] == 8 and su["seed"] == stt["seed"] == 5
    # the tiled header says what was rendered as the untiled one does: the integrator and the film's size
    assert stt["integrator"] == su["integrator"] == {"type": "path", "max_depth": 8}, (stt, su)
    assert (stt["film"]["width"], stt["film"]["height"]) == (su["film"]["width"], su["film"]["height"]) == (72, 40)
    # an untiled render of another seed differs (the comparison can fail)
    assert main(flags[:-3] + ["--seed", "6", "--quiet", "--out", str(tmp_path / "v.exr")]) == 0
    assert np.abs(_rgb(tmp_path / "v.exr")[0] - t).max() > 1e-3


@pytest.mark.parametrize("extra, why", [(["--filter", "gaussian"], "cannot tile with the gaussian filter"),
                                        (["--sampler", "stratified"], "cannot tile with the stratified sampler")])
def test_cli_tile_refuses_what_it_cannot_tile(extra, why, tmp_path, capsys):
    from renderer.cli import main

    out = tmp_path / "t.exr"
    assert main(["render", "cornell-box", "--camera", "pinhole", "--width", "16", "--height", "12", "--tile", "8",
                 "--out", str(out)] + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lincam: error: --tile:") and why in err[0], err
    assert not out.exists()


def test_cli_unknown_filter_or_sampler_is_one_line(capsys):
    from renderer.cli import main

    for flag in ("--filter", "--sampler"):
        with pytest.raises(SystemExit) as e:
            main(["render", "cornell-box", "--camera", "pinhole", flag, "nope", "--out", "x.exr"])
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and len(err) == 1 and f"{flag}: invalid choice: 'nope'" in err[0], err


def test_cli_tile_with_aovs_is_the_untiled_render(tmp_path):
    """AOVs tile too: every channel of the tiled EXR equals the untiled render's."""
    from renderer.cli import main
    from renderer.pipeline.imageio import read_exr

    flags = ["render", "street", "--camera", "pencil", "--width", "50", "--height", "30", "--spp", "4", "--seed", "2",
             "--aov", "depth,position,normal", "--quiet"]
    assert main(flags + ["--out", str(tmp_path / "u.exr")]) == 0
    assert main(flags + ["--tile", "16", "--out", str(tmp_path / "t.exr")]) == 0
    u, t = read_exr(tmp_path / "u.exr")[0], read_exr(tmp_path / "t.exr")[0]
    assert sorted(u) == sorted(t) and {"depth.Z", "position.X", "normal.Z", "R"} <= set(u), sorted(t)
    for c in u:
        scale = max(1.0, float(np.abs(u[c]).max()))
        assert np.abs(u[c] - t[c]).max() <= 1e-5 * scale, c
    assert np.abs(u["depth.Z"]).max() > 0
