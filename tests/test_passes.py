"""Renders in sample passes: the same image as one pass of the same seed, with progress to count."""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest
from user_scenes import write_room

import renderer
from renderer.cli import main
from renderer.errors import RendererError
from renderer.pipeline.render import default_camera, render, sample_passes


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def test_the_pass_plan():
    assert sample_passes(16, 10) == [16]  # short: one pass
    assert sample_passes(256, 1024 * 768) == [16] * 16  # long: at most 16 passes
    assert sample_passes(64, 512 * 384) == [22, 22, 20]  # one pass per 2**22 samples
    assert sample_passes(10, 1, passes=4) == [3, 3, 3, 1]
    assert sample_passes(3, 1, passes=8) == [1, 1, 1]  # never more passes than samples
    for bad in (0, -2, 1.5, True):
        with pytest.raises(RendererError, match="`passes`"):
            sample_passes(8, 1, passes=bad)


@pytest.mark.parametrize("kind, rfilter, aovs", [("pinhole", None, ()), ("two-slit", {"type": "gaussian"}, ("depth",))])
def test_passes_give_the_one_pass_image(kind, rfilter, aovs):
    cam = default_camera("cornell-box", kind, 40, 30)
    one = render("cornell-box", cam, spp=24, seed=3, passes=1, rfilter=rfilter, aovs=aovs, progress=False)
    many = render("cornell-box", cam, spp=24, seed=3, passes=5, rfilter=rfilter, aovs=aovs, progress=False)
    assert many.settings["passes"] == 5 and "passes" not in one.settings
    # measured <= 4e-6 (float sums in another order); a wrong sample offset per pass would draw other samples
    np.testing.assert_allclose(many.rgb, one.rgb, rtol=1e-5, atol=1e-5)
    for name in aovs:
        np.testing.assert_allclose(many.channels[name], one.channels[name], rtol=1e-5, atol=1e-5)
    other = render("cornell-box", cam, spp=24, seed=4, passes=1, rfilter=rfilter, aovs=aovs, progress=False)
    assert np.abs(other.rgb - one.rgb).max() > 1e-3  # the comparison can fail: another seed is another image
    # recorded as what it equals (compare checks the sampler): the one-pass independent sampler of this seed
    assert many.settings["sampler"]["type"] == one.settings["sampler"]["type"] == "independent"


def test_an_xml_scene_keeps_its_samplers_seed_in_passes(tmp_path):
    scene = write_room(tmp_path / "room", spp=8, res=32)
    part = tmp_path / "room" / "parts" / "camera.xml"
    part.write_text(part.read_text().replace('<sampler type="stratified">',
                                             '<sampler type="independent"><integer name="seed" value="7"/>'))
    cam = default_camera(str(scene), "pinhole", 32, 32)
    one = render(str(scene), cam, seed=2, passes=1, progress=False)
    many = render(str(scene), cam, seed=2, passes=3, progress=False)
    assert many.settings["sampler"]["seed"] == 7 and many.settings["spp"] == 8
    np.testing.assert_allclose(many.rgb, one.rgb, rtol=1e-5, atol=1e-5)


def test_passes_reuse_the_compiled_kernels():
    """Every pass launches the one render kernel of the first pass (the sample offset is an opaque value).

    Only the render kernels are counted: those launched over the pass's wavefront (pixels x samples of the
    pass). Loading the scene launches a few small kernels too, and which of them run depends on what the
    process did before (they made this test flaky when it counted every kernel); the render kernels'
    hashes and in-memory cache hits are the same cold or warm, alone or in the suite."""
    w, h, spp = 32, 24, 16
    cam = default_camera("cornell-box", "pencil", w, h)

    def render_kernels(passes):
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        dr.kernel_history()  # clear
        try:
            render("cornell-box", cam, spp=spp, seed=0, passes=passes, progress=False)
            history = dr.kernel_history()
        finally:
            dr.set_flag(dr.JitFlag.KernelHistory, False)
        wavefront = w * h * spp // passes
        return [k for k in history if k["type"] == dr.KernelType.JIT and k["size"] == wavefront]

    one, four = render_kernels(1), render_kernels(4)
    assert len(one) == 1  # one render kernel over all 32 x 24 x 16 samples
    assert len(four) == 4 and len({k["hash"] for k in four}) == 1  # four passes, one kernel (measured: so)
    assert all(k["cache_hit"] for k in four[1:])  # compiled (or loaded) once, then reused from memory


def test_a_render_in_passes_shows_percent_and_eta_in_logs(capsys):
    cam = default_camera("cornell-box", "oblique", 24, 18)
    render("cornell-box", cam, spp=16, seed=0, passes=4, progress=True)
    err = capsys.readouterr().err
    assert "\r" not in err  # stderr is not a terminal here: plain lines, no bar
    lines = [line for line in err.splitlines() if line.startswith("samples ")]
    assert [line.split(" (")[0] for line in lines] == ["samples 4/16", "samples 8/16", "samples 12/16", "samples 16/16"]
    assert "25%" in lines[0] and "ETA" in lines[0] and "100%" in lines[-1]
    render("cornell-box", cam, spp=16, seed=0, passes=4, progress=None)  # the library default: a bar on a TTY only
    assert capsys.readouterr().err == ""


def test_render_in_passes_then_compare_says_same(tmp_path, capsys):
    a, b = tmp_path / "a.exr", tmp_path / "b.exr"
    common = ["render", "cornell-box", "--camera", "two-slit", "--width", "40", "--height", "30", "--spp", "32",
              "--quiet"]
    assert main(common + ["--out", str(a), "--passes", "4"]) == 0
    assert "4 sample passes" in capsys.readouterr().out
    assert main(common + ["--out", str(b)]) == 0
    capsys.readouterr()
    assert main(["compare", str(a), str(b)]) == 0  # same settings headers, same image
    assert capsys.readouterr().out.startswith("SAME")


@pytest.mark.parametrize("extra, why", [
    (["--sampler", "stratified"], "need the independent sampler"),
    (["--tile", "16"], "give --passes or --tile, not both"),
    (["--variant", "scalar_rgb"], "JIT RGB variant"),
])
def test_passes_it_cannot_do_are_refused_in_one_line(extra, why, tmp_path, capsys):
    rc = main(["render", "cornell-box", "--camera", "pinhole", "--width", "16", "--height", "12", "--spp", "8",
               "--passes", "4", "--out", str(tmp_path / "x.exr")] + extra)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and why in err[0], err
    assert not (tmp_path / "x.exr").exists()
    assert mi.variant() == "llvm_ad_rgb"  # refused before anything changed
