"""`lincam compare`, `lincam regress` and the pytest plugin: same-distribution renders pass, real changes fail."""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

import cameras
import renderer
from renderer.pipeline.imageio import read_exr, write_exr, write_png
from renderer.pipeline.render import default_camera, film_channels, scene_dict
from renderer.products.regression.compare import Image, compare, compare_files, load_image
from renderer.products.regression.references import render_moments, write_reference

pytest_plugins = ["pytester"]

W, H, SPP, REF_SPP = 40, 30, 1024, 16384


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def render(cam, seed, scene="cornell-box", spp=SPP, edit=None):
    d = scene_dict(scene, cam, spp=spp, seed=seed, rfilter={"type": "box"})
    if edit:
        edit(d)
    sc = mi.load_dict(d)
    mi.render(sc, spp=spp, seed=seed)
    return film_channels(sc.sensors()[0].film())["rgb"]


@pytest.fixture(scope="module")
def two_slit_ref():
    cam = default_camera("checker-room", "two-slit", W, H)
    mean, var = render_moments("checker-room", cam, REF_SPP, seed=99)
    return cam, Image(mean, var, "xyz")


def test_same_distribution_different_seeds_pass(two_slit_ref):
    cam, ref = two_slit_ref
    for seed in (1, 2, 3):
        res, _ = compare(Image(render(cam, seed, "checker-room")), ref, spp=SPP)
        assert res.same, res.summary()


def test_subpixel_camera_move_fails(two_slit_ref):
    cam, ref = two_slit_ref
    T = np.eye(4)
    T[0, 3] = 0.25 * np.linalg.norm(cam.ex)  # a quarter pixel
    res, _ = compare(Image(render(cam.transformed(T), 1, "checker-room")), ref, spp=SPP)
    assert not res.same and res.region is not None, res.summary()


def test_slit_tilted_by_one_degree_fails(two_slit_ref):
    cam, ref = two_slit_ref
    sc = cameras.look_at  # the default two-slit view: vertical slit 1 unit, horizontal 2.5 units behind the retina
    del sc
    base = default_camera("checker-room", "two-slit", W, H)
    s1, s2 = base.slits
    # rebuild with the horizontal slit turned by 1 degree about the viewing axis
    n = base.normal
    hor = s1 if abs(s1[:3] @ base.ex) > abs(s2[:3] @ base.ex) else s2
    ver = s2 if hor is s1 else s1

    def pd(xi):
        d, m = xi[:3], xi[3:]
        return np.cross(d, m) / (d @ d), d / np.linalg.norm(d)

    (p1, d1), (p2, d2) = pd(ver), pd(hor)
    a = math.radians(1.0)
    k = n / np.linalg.norm(n)
    d2r = d2 * math.cos(a) + np.cross(k, d2) * math.sin(a) + k * (k @ d2) * (1 - math.cos(a))
    tilted = cameras.two_slit((p1, d1), (p2, d2r), retina=(base.retina_origin, base.ex, base.ey), width=W, height=H)
    res, _ = compare(Image(render(tilted, 1, "checker-room")), ref, spp=SPP)
    assert not res.same, res.summary()


def test_changed_material_fails():
    cam = default_camera("cornell-box", "pencil", W, H)
    mean, var = render_moments("cornell-box", cam, REF_SPP, seed=5)
    ref = Image(mean, var, "xyz")

    def redder(d):
        d["red"]["reflectance"]["value"] = [0.63, 0.065, 0.05]  # Cornell red 0.57 -> 0.63

    assert compare(Image(render(cam, 2)), ref, spp=SPP)[0].same
    res, _ = compare(Image(render(cam, 2, edit=redder)), ref, spp=SPP)
    assert not res.same, res.summary()


def test_false_alarm_rate_is_small():
    """Same-distribution seeds at alpha 0.01 (Sidak over pixel values): measured 0/50 at 1024 spp."""
    cam = default_camera("cornell-box", "two-slit", W, H)
    mean, var = render_moments("cornell-box", cam, REF_SPP, seed=77)
    ref = Image(mean, var, "xyz")
    alarms = sum(not compare(Image(render(cam, 500 + s)), ref, spp=SPP)[0].same for s in range(20))
    assert alarms <= 2


def test_compare_files_cli_exit_codes(tmp_path):
    cam = default_camera("cornell-box", "oblique", W, H)
    mean, var = render_moments("cornell-box", cam, 4096, seed=3)
    write_reference(tmp_path / "ref.exr", mean, var, {"spp": "4096"})
    img = render(cam, 1)
    write_exr(tmp_path / "test.exr", {"rgb": img}, {"settings": json.dumps({"spp": SPP})})
    lincam = [sys.executable, "-m", "renderer.cli"]
    r = subprocess.run(lincam + ["compare", str(tmp_path / "test.exr"), str(tmp_path / "ref.exr")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "test.compare.png").exists() and json.loads((tmp_path / "test.compare.json").read_text())["same"]
    write_exr(tmp_path / "dark.exr", {"rgb": img * 0.9}, {"settings": json.dumps({"spp": SPP})})
    r = subprocess.run(lincam + ["compare", str(tmp_path / "dark.exr"), str(tmp_path / "ref.exr")],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "DIFFERENT" in r.stdout
    write_exr(tmp_path / "small.exr", {"rgb": img[:10]})
    r = subprocess.run(lincam + ["compare", str(tmp_path / "small.exr"), str(tmp_path / "ref.exr")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "differ in size" in r.stderr
    write_exr(tmp_path / "depth.exr", {"depth": img[:, :, 0]})
    r = subprocess.run(lincam + ["compare", str(tmp_path / "depth.exr"), str(tmp_path / "ref.exr")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "missing channels" in r.stderr


def test_psnr_comparison_without_variance(tmp_path):
    cam = default_camera("street", "pushbroom", W, H)
    a = render(cam, 1, "street", spp=1024)
    b = render(cam, 2, "street", spp=1024)
    write_png(tmp_path / "a.png", a)
    write_png(tmp_path / "b.png", b)
    res, diff, _ = compare_files(tmp_path / "a.png", tmp_path / "b.png")
    assert res.same and res.method == "psnr-8bit" and diff.exists(), res.summary()
    assert "8-bit input: no z-test" in res.summary()
    write_png(tmp_path / "c.png", np.roll(a, 3, axis=1))
    res, _, _ = compare_files(tmp_path / "c.png", tmp_path / "b.png")
    assert not res.same and res.region is not None
    assert load_image(tmp_path / "a.png").rgb.shape == (H, W, 3)
    # the same float image behind both PNGs: only rounding differs, so the rule gives an infinite PSNR
    rng = np.random.default_rng(4)
    x = rng.uniform(0, 1, (H, W, 3))
    write_png(tmp_path / "x.png", x)
    write_exr(tmp_path / "x.exr", {"rgb": x})
    res, _, _ = compare_files(tmp_path / "x.png", tmp_path / "x.exr", out=tmp_path / "xx")
    assert res.method == "psnr-8bit" and res.same and res.psnr == float("inf"), res.summary()


def test_quantization_rule_by_hand():
    """The 8-bit rule on code values computed here: MSE of the codes minus 1/6, peak 255."""
    rng = np.random.default_rng(9)
    c1 = rng.integers(0, 256, (12, 16, 3)).astype(np.uint8)
    c2 = np.clip(c1.astype(int) + rng.integers(-3, 4, c1.shape), 0, 255).astype(np.uint8)
    mse = np.mean((c1.astype(float) - c2) ** 2) - 1 / 6
    lin = np.zeros(c1.shape)
    res, score = compare(Image(lin, codes=c1), Image(lin, codes=c2))
    assert res.method == "psnr-8bit" and math.isclose(res.psnr, 10 * math.log10(255 ** 2 / mse), rel_tol=1e-12)
    assert res.same == (res.psnr >= 30.0) and score.max() == np.abs(c1.astype(int) - c2).max()
    res, _ = compare(Image(lin, codes=c1), Image(lin, codes=c2), psnr_min=80.0)
    assert not res.same


def test_compare_refuses_other_settings(tmp_path, capsys):
    """Headers of another camera, filter, spp or variant: exit 2 in one line saying what differs, unless
    --ignore-settings; other sizes exit 2 even then; a plain render against the project's reference: SAME."""
    from renderer.cli import main

    refs = Path(__file__).parent / "references"
    flags = ["--width", "40", "--height", "30", "--spp", "1024", "--quiet", "--seed", "3"]
    assert main(["render", "cornell-box", "--camera", "pinhole", *flags, "--out", str(tmp_path / "p.exr")]) == 0
    assert main(["render", "cornell-box", "--camera", "two-slit", *flags, "--out", str(tmp_path / "t.exr")]) == 0
    assert main(["render", "cornell-box", "--camera", "pinhole", "--filter", "gaussian", *flags,
                 "--out", str(tmp_path / "g.exr")]) == 0
    capsys.readouterr()
    # lincam's defaults (box, independent) match the references: the first run is now SAME
    assert main(["compare", str(tmp_path / "p.exr"), str(refs / "cornell-box-pinhole.exr"),
                 "--out", str(tmp_path / "r1")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("SAME (pooled z-test, alpha 0.01)"), out  # the default criterion
    assert main(["compare", str(tmp_path / "p.exr"), str(refs / "cornell-box-pinhole.exr"), "--criterion", "fwer",
                 "--out", str(tmp_path / "r1f")]) in (0, 1)
    out = capsys.readouterr().out
    m = re.search(r"(\d+) of 1200 pixels rejected \((\d+) of 3600 channel values\)", out)
    assert m and int(m.group(1)) <= int(m.group(2)), out

    def refused(args, *expect):
        assert main(["compare", *map(str, args)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("lincam: error:"), err
        for e in expect:
            assert e in err[0], err[0]
        return err[0]

    refused([tmp_path / "t.exr", refs / "cornell-box-pinhole.exr"], "camera (test two-slit, reference pinhole)",
            "--ignore-settings")
    refused([tmp_path / "g.exr", refs / "cornell-box-pinhole.exr"], "filter (test gaussian, reference box)")
    assert main(["render", "cornell-box", "--camera", "pinhole", *flags[:4], "--spp", "64", "--quiet",
                 "--out", str(tmp_path / "p64.exr")]) == 0
    capsys.readouterr()
    refused([tmp_path / "p64.exr", tmp_path / "p.exr"], "spp (test 64, reference 1024)")
    ch, meta = read_exr(tmp_path / "p.exr")
    st = json.loads(meta["settings"])
    write_exr(tmp_path / "v.exr", {"rgb": np.stack([ch[c] for c in "RGB"], axis=2)},
              {"camera": meta["camera"], "settings": json.dumps(dict(st, variant="cuda_ad_rgb"))})
    refused([tmp_path / "v.exr", tmp_path / "p.exr"], "variant (test cuda_ad_rgb, reference llvm_ad_rgb)")
    # another integrator between two renders (a review found direct vs path at 47 dB called SAME): refused
    assert main(["render", "cornell-box", "--camera", "pinhole", *flags, "--integrator", "direct",
                 "--out", str(tmp_path / "d.exr")]) == 0
    capsys.readouterr()
    refused([tmp_path / "d.exr", tmp_path / "p.exr"], 'integrator (test {"type": "direct"}, reference',
            '"type": "path"')
    # against a reference (its own moment integrator wraps the scene's) the integrator is not compared
    assert main(["compare", str(tmp_path / "d.exr"), str(refs / "cornell-box-pinhole.exr"),
                 "--out", str(tmp_path / "r3")]) == 1
    assert "DIFFERENT" in capsys.readouterr().out
    # --ignore-settings compares anyway: the two-slit picture is DIFFERENT (exit 1), not refused
    assert main(["compare", str(tmp_path / "t.exr"), str(refs / "cornell-box-pinhole.exr"), "--ignore-settings",
                 "--out", str(tmp_path / "r2")]) == 1
    assert "DIFFERENT" in capsys.readouterr().out
    # other sizes: exit 2 even with --ignore-settings
    assert main(["render", "cornell-box", "--camera", "pinhole", "--width", "20", "--height", "15", "--quiet",
                 "--out", str(tmp_path / "s.exr")]) == 0
    capsys.readouterr()
    refused([tmp_path / "s.exr", refs / "cornell-box-pinhole.exr", "--ignore-settings"],
            "images differ in size: test 20x15, reference 40x30")


def test_regress_suite(tmp_path, capsys):
    cam = default_camera("cornell-box", "two-slit", W, H)
    cameras.save_camera(cam, tmp_path / "cam.json")
    (tmp_path / "suite.toml").write_text(f"""
[defaults]
spp = 256
ref_spp = 4096
width = {W}
height = {H}
[[case]]
name = "box-two-slit"
scene = "cornell-box"
camera = "cam.json"
reference = "refs/box.exr"
[[case]]
name = "street-pencil"
scene = "street"
camera = "pencil"
reference = "refs/street.exr"
""")
    from renderer.cli import main
    assert main(["regress", str(tmp_path / "suite.toml")]) == 2  # references missing
    assert "run with --update" in capsys.readouterr().out
    assert main(["regress", str(tmp_path / "suite.toml"), "--update"]) == 0
    out = capsys.readouterr().out
    assert f"created {tmp_path / 'refs' / 'box.exr'}" in out and "updated" not in out, out
    assert (tmp_path / "refs" / "box.exr").exists()
    assert "m3.R" in read_exr(tmp_path / "refs" / "box.exr")[0]  # the third moment the pooled test uses
    assert main(["regress", str(tmp_path / "suite.toml")]) == 0
    out = capsys.readouterr().out
    assert "box-two-slit" in out and "DIFFERENT" not in out
    assert (tmp_path / "regress-report" / "index.html").exists()
    assert (tmp_path / "regress-report" / "box-two-slit.png").exists()
    # move the camera by two pixels: the suite now reports a difference
    T = np.eye(4)
    T[0, 3] = 2 * np.linalg.norm(cam.ex)
    cameras.save_camera(cam.transformed(T), tmp_path / "cam.json")
    assert main(["regress", str(tmp_path / "suite.toml")]) == 1
    out = capsys.readouterr().out
    assert "DIFFERENT" in out and "[1/2  50%, ETA" in out and "[2/2 100%] street-pencil: same" in out, out
    assert "settings differ: camera (test two-slit, reference two-slit, another pose or retina)" in out, out
    # the HTML report: a summary, column headers, links to both EXRs (which exist), the colour bar
    rep = tmp_path / "regress-report"
    page = (rep / "index.html").read_text()
    assert "2 case(s): 1 same, 1 different, 0 unusable" in page
    assert "<th>case</th><th>result</th><th>test | reference | |z|</th><th>files</th>" in page
    links = re.findall(r"href='([^']+)'", page)
    assert "box-two-slit.exr" in links and "../refs/box.exr" in links and "colorbar.png" in page
    assert all((rep / h).is_file() for h in links), links
    assert read_exr(rep / "box-two-slit.exr")[0]["R"].shape == (H, W)
    bar = load_image(rep / "colorbar.png").codes
    assert tuple(bar[0, 0]) == (0, 0, 0) and tuple(bar[0, -1]) == (255, 255, 255)
    # each case's picture is the fixture's: enlarged to >= 480 px, the colour bar and its numbers under the map
    pic = load_image(rep / "box-two-slit.png").codes
    assert pic.shape[1] >= 480 and pic.shape[0] > H * (pic.shape[1] // (3 * W)), pic.shape
    # a case taken out of the suite takes its files out of the report folder (the index lists only the current)
    suite = (tmp_path / "suite.toml").read_text()
    assert (rep / "street-pencil.png").exists() and (rep / "street-pencil.exr").exists()
    (tmp_path / "suite.toml").write_text(suite[:suite.index('[[case]]\nname = "street-pencil"')])
    assert main(["regress", str(tmp_path / "suite.toml")]) in (0, 1)
    capsys.readouterr()
    assert not (rep / "street-pencil.png").exists() and not (rep / "street-pencil.exr").exists()
    assert (rep / "box-two-slit.png").exists()
    (tmp_path / "suite.toml").write_text(suite)
    # the headers are compared as compare and the fixture do: a reference of another camera is no pass, whatever
    # its pixels say (a review found a pencil reference accepted for a two-slit test)
    cameras.save_camera(cam, tmp_path / "cam.json")
    (tmp_path / "refs" / "box.exr").write_bytes((tmp_path / "refs" / "street.exr").read_bytes())
    assert main(["regress", str(tmp_path / "suite.toml")]) == 1  # street's reference: another scene and camera
    out = capsys.readouterr().out
    assert re.search(r"box-two-slit\s+DIFFERENT\s+settings differ: camera \(test two-slit, reference pencil\)",
                     out), out


def test_comparison_picture_draws_the_colour_bar_and_its_numbers():
    from renderer.products.regression.compare import comparison_picture

    h, w = 12, 16
    img = np.full((h, w, 3), 0.5)
    pic, k = comparison_picture(img, img, np.linspace(0.0, 8.0, h * w).reshape(h, w), vmax=6.0)
    assert k == 10 and pic.shape[1] == 3 * w * k  # 480 / (3 * 16) = 10: enlarged to the minimum width
    bar_h = max(8, h * k // 10)
    bar = pic[h * k + 2:h * k + 2 + bar_h, 2 * w * k:]
    assert tuple(bar[0, 0]) == (0, 0, 0) and tuple(bar[0, -1]) == (255, 255, 255)  # 0 ... vmax
    labels = pic[h * k + 2 + bar_h:]
    assert (labels[:, 2 * w * k:] == 230).any()  # the numbers under the bar
    assert not (labels[:, :w * k] == 230).any()  # nothing under the test image


def test_pytest_plugin(pytester, monkeypatch):
    """References next to the test file (from any working directory), created under --lincam-update-refs and
    reported as skipped, a missing one failing with how to create it, report files named on failure."""
    sub = pytester.mkdir("sub")
    test = sub / "test_img.py"
    body = """
def test_box(lincam_image_regression):
    lincam_image_regression("cornell-box", "KIND", spp=256, ref_spp=1024, width=24, height=18)


def test_outside(lincam_image_regression):
    lincam_image_regression("cornell-box", "oblique", "../elsewhere.exr", spp=256, width=24, height=18)
"""
    test.write_text(body.replace("KIND", "oblique"))
    ref = sub / "test_img" / "test_box.exr"
    args = ("-p", "no:cacheprovider", "-rs", str(test))
    r = pytester.runpytest_subprocess(*args)
    r.assert_outcomes(failed=2)
    out = r.stdout.str()
    assert f"missing reference {ref}" in out and "--lincam-update-refs" in out
    assert "'../elsewhere.exr' lies outside the test's folder" in out
    assert "Traceback" not in out and "def check(" not in out  # one clear line each, no plugin source
    r = pytester.runpytest_subprocess(*args, "--lincam-update-refs")
    r.assert_outcomes(skipped=1, failed=1)
    assert f"created {ref}; rerun without --lincam-update-refs" in r.stdout.str()
    assert ref.exists() and not (pytester.path / "elsewhere.exr").exists()
    monkeypatch.chdir(sub)  # the reference is found from the test's own folder too
    r = pytester.runpytest_subprocess("-p", "no:cacheprovider", "test_img.py", "-k", "box")
    r.assert_outcomes(passed=1)
    test.write_text(body.replace("KIND", "pinhole"))
    r = pytester.runpytest_subprocess("-p", "no:cacheprovider", "test_img.py", "-k", "box")
    r.assert_outcomes(failed=1)
    out = r.stdout.str()
    assert "DIFFERENT" in out and "test_box.png (test | reference | |z|;" in out and "test_box.json" in out
    assert "camera (test pinhole, reference oblique)" in out  # the headers are compared first


def test_reference_path_rules(tmp_path):
    from renderer.products.regression.pytest_plugin import reference_path

    t = tmp_path / "tests" / "test_mod.py"
    assert reference_path(t, "test_a[pinhole-1]") == tmp_path / "tests" / "test_mod" / "test_a_pinhole-1.exr"
    assert reference_path(t, "x", "refs/a.exr") == tmp_path / "tests" / "refs" / "a.exr"
    assert reference_path(t, "x", tmp_path / "tests" / "b.exr") == tmp_path / "tests" / "b.exr"
    assert reference_path(t, "x", tmp_path / "a.exr") == tmp_path / "a.exr"  # an absolute path is used as it is
    for bad in ("../a.exr", "refs/../../a.exr"):
        with pytest.raises(ValueError, match="lies outside the test's folder"):
            reference_path(t, "x", bad)
    with pytest.raises(ValueError, match="expected an .exr file"):
        reference_path(t, "x", "a.png")


def test_heatmap_is_enlarged_with_a_colour_bar(tmp_path, capsys):
    """A 40x30 comparison: the heat map enlarged 7x (>= 256 px wide) with a colour bar below, said in the output."""
    from renderer.cli import main

    rng = np.random.default_rng(2)
    a = rng.uniform(0.2, 0.8, (H, W, 3))
    write_exr(tmp_path / "a.exr", {"rgb": a})
    write_exr(tmp_path / "b.exr", {"rgb": a * 1.5})
    assert main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "b.exr")]) == 1
    out = capsys.readouterr().out
    assert "colour bar" in out and "enlarged 7x" in out, out
    pic = load_image(tmp_path / "a.compare.png").codes
    bar_h = max(8, (H * 7) // 12)
    assert pic.shape == (H * 7 + 2 + bar_h, W * 7, 3)
    bar = pic[-1]
    assert tuple(bar[0]) == (0, 0, 0) and tuple(bar[-1]) == (255, 255, 255)
    assert np.all(np.diff(bar.astype(int).sum(axis=1)) >= 0)  # black -> red -> yellow -> white
    rep = json.loads((tmp_path / "a.compare.json").read_text())
    assert rep["heatmap"]["scale"] == 7 and rep["heatmap"]["quantity"] == "|difference| (linear)"
