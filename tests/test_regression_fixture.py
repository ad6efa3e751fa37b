"""The pytest fixture `lincam_image_regression`: paths from the test file's folder, one-line failures for every
bad argument or unusable reference, header comparison, the obtained render kept, `--lincam-report`."""

import json
import re

import numpy as np
import pytest

import cameras
import renderer
from renderer.pipeline.imageio import write_png
from renderer.pipeline.render import default_camera
from renderer.products.regression.references import write_reference

pytest_plugins = ["pytester"]

SMALL = "spp=16, ref_spp=256, width=16, height=12"


@pytest.fixture(autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


@pytest.fixture(autouse=True)
def wide(monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")  # pytest's short summary is not cut at 80 characters


def failures(result) -> dict[str, str]:
    """test id -> its failure report in the FAILURES section, which must be exactly one line."""
    out, name, body = {}, None, []
    for line in result.stdout.lines + ["=" * 5]:
        m = re.match(r"^_{3,} (\S+) _{3,}$", line)
        if m or line.startswith("====="):
            if name is not None:
                lines = [b for b in body if b.strip()]
                assert len(lines) == 1, (name, body)
                out[name] = lines[0]
            name, body = (m.group(1), []) if m else (None, [])
        elif name is not None:
            body.append(line)
    return out


def test_paths_are_relative_to_the_test_file(pytester, monkeypatch):
    """Scene-independent camera file and reference relative to the test's folder, from another working
    directory; an absolute reference path works; a missing camera file names the path tried."""
    sub = pytester.mkdir("sub")
    (sub / "cams").mkdir()
    cameras.save_camera(default_camera("cornell-box", "oblique", 16, 12), sub / "cams" / "my.json")
    absref = pytester.path / "elsewhere" / "abs.exr"
    (sub / "test_paths.py").write_text(f"""
def test_file_camera(lincam_image_regression):
    lincam_image_regression("cornell-box", "cams/my.json", "refs/cam.exr", {SMALL})


def test_absolute(lincam_image_regression):
    lincam_image_regression("cornell-box", "pinhole", {str(absref)!r}, {SMALL})


def test_missing_camera(lincam_image_regression):
    lincam_image_regression("cornell-box", "cams/nope.json", {SMALL})


def test_missing_scene(lincam_image_regression):
    lincam_image_regression("scenes/nope.xml", "pinhole", {SMALL})
""")
    monkeypatch.chdir(pytester.path)  # the project root, as the user ran it
    args = ("-p", "no:cacheprovider", "-p", "no:randomly", "-rfs", "sub/test_paths.py")
    r = pytester.runpytest_subprocess(*args, "--lincam-update-refs")
    r.assert_outcomes(skipped=2, failed=2)
    f = failures(r)
    assert f"no such file '{sub / 'cams' / 'nope.json'}'" in f["test_missing_camera"], f
    assert f"no such file '{sub / 'scenes' / 'nope.xml'}'" in f["test_missing_scene"], f
    assert "Traceback" not in r.stdout.str()
    assert (sub / "refs" / "cam.exr").is_file() and absref.is_file()
    r = pytester.runpytest_subprocess(*args, "-k", "file_camera or absolute")
    r.assert_outcomes(passed=2)
    monkeypatch.chdir(sub / "cams")  # any working directory
    r = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-p", "no:randomly", str(sub / "test_paths.py"),
                                      "-k", "file_camera")
    r.assert_outcomes(passed=1)


BAD = {
    "spp_negative": "'cornell-box', 'pinhole', spp=-1",
    "spp_zero": "'cornell-box', 'pinhole', spp=0",
    "ref_spp_zero": "'cornell-box', 'pinhole', ref_spp=0",
    "ref_spp_huge": "'cornell-box', 'pinhole', ref_spp=2**40",
    "size_float_huge": "'cornell-box', 'pinhole', width=1e9, height=1e9",
    "size_int_huge": "'cornell-box', 'pinhole', width=10**6, height=10**6, spp=1, ref_spp=1",
    "size_memory": "'cornell-box', 'pinhole', width=60000, height=60000, spp=1, ref_spp=1",
    "alpha_two": "'cornell-box', 'pinhole', alpha=2",
    "alpha_nan": "'cornell-box', 'pinhole', alpha=float('nan')",
    "criterion": "'cornell-box', 'pinhole', criterion='bogus'",
    "scene_none": "None, 'pinhole'",
    "scene_int": "5, 'pinhole'",
    "scene_passwd": "'/etc/passwd', 'pinhole'",
    "scene_unknown": "'no-such-scene', 'pinhole'",
    "width_zero": "'cornell-box', 'pinhole', width=0",
    "spp_str": "'cornell-box', 'pinhole', spp='16'",
    "spp_float": "'cornell-box', 'pinhole', spp=2.5",
    "seed_negative": "'cornell-box', 'pinhole', seed=-1",
    "unknown_setting": "'cornell-box', 'pinhole', sp=16",
    "camera_int": "'cornell-box', 42",
    "camera_kind_typo": "'cornell-box', 'pinhol'",
    "reference_png_name": "'cornell-box', 'pinhole', 'ref.png'",
    "reference_outside": "'cornell-box', 'pinhole', '../x.exr'",
    "ref_nan": "'cornell-box', 'pinhole', 'nan.exr', " + SMALL,
    "ref_truncated": "'cornell-box', 'pinhole', 'trunc.exr', " + SMALL,
    "ref_png_content": "'cornell-box', 'pinhole', 'png.exr', " + SMALL,
    "ref_folder": "'cornell-box', 'pinhole', 'folder.exr', " + SMALL,
    "ref_plain_rgb": "'cornell-box', 'pinhole', 'rgb.exr', " + SMALL,
    "ref_other_size": "'cornell-box', 'pinhole', 'small.exr', " + SMALL,
}
EXPECT = {
    "spp_negative": "`spp`: expected an integer >= 1, got -1",
    "spp_zero": "`spp`: expected an integer >= 1, got 0",
    "ref_spp_zero": "`ref_spp`: expected an integer >= 1, got 0",
    "ref_spp_huge": "the reference 40x30 at 1099511627776 spp",
    "size_float_huge": "`width`: expected an integer >= 1, got 1000000000.0",
    "size_int_huge": "the test render 1000000x1000000 at 1 spp: 1e+12 samples",
    "size_memory": "60000x60000 needs about",
    "alpha_two": "`alpha`: expected a significance level in (0, 1), got 2",
    "alpha_nan": "`alpha`: expected a significance level in (0, 1), got nan",
    "criterion": "`criterion`: expected one of 'pooled', 'fwer', 'mitsuba', got 'bogus'",
    "scene_none": "`scene`: expected a standard scene name",
    "scene_int": "got 5",
    "scene_passwd": "'/etc/passwd' is neither a standard scene",
    "scene_unknown": "`scene`: 'no-such-scene' is neither a standard scene",
    "width_zero": "`width`: expected an integer >= 1, got 0",
    "spp_str": "`spp`: expected an integer >= 1, got '16'",
    "spp_float": "`spp`: expected an integer >= 1, got 2.5",
    "seed_negative": "`seed`: expected an integer [0, 4294967295], got -1",
    "unknown_setting": "unknown setting(s) ['sp']",
    "camera_int": "`camera`: expected a camera file, one of",
    "camera_kind_typo": "`camera`: 'pinhol' is neither a kind (pinhole,",
    "reference_png_name": "`reference`: expected an .exr file, got 'ref.png'",
    "reference_outside": "lies outside the test's folder",
    "ref_nan": "of its mean are not finite",
    "ref_truncated": "trunc.exr: cannot read",
    "ref_png_content": "is not a lincam reference",
    "ref_folder": "folder.exr is a folder",
    "ref_plain_rgb": "is not a lincam reference",
    "ref_other_size": "size differs: test 16x12, reference 8x6",
}


def test_bad_arguments_and_references_fail_in_one_line(pytester):
    """Issue 21 item 5: each bad argument or unusable reference is one failed test with one line (no
    traceback, nothing rendered or allocated first, no reference written)."""
    d = pytester.path
    rng = np.random.default_rng(0)
    mean = rng.uniform(0.1, 1, (12, 16, 3))
    nan = mean.copy()
    nan[3, 4, 1] = np.nan
    write_reference(d / "nan.exr", nan, 0.1 * mean, {"spp": "256"})
    write_reference(d / "good.exr", mean, 0.1 * mean, {"spp": "256"})
    data = (d / "good.exr").read_bytes()
    (d / "trunc.exr").write_bytes(data[: len(data) // 2])
    write_png(d / "p.png", mean)
    (d / "p.png").rename(d / "png.exr")
    (d / "folder.exr").mkdir()
    from renderer.pipeline.imageio import write_exr

    write_exr(d / "rgb.exr", {"rgb": mean})
    write_reference(d / "small.exr", mean[:6, :8], 0.1 * mean[:6, :8], {"spp": "256"})
    body = "\n".join(f"def test_{k}(lincam_image_regression):\n    lincam_image_regression({v})\n\n"
                     for k, v in BAD.items())
    (d / "test_bad.py").write_text(body)
    before = sorted(p.name for p in d.iterdir() if p.suffix == ".exr")
    r = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-p", "no:randomly", "-rf", "test_bad.py",
                                      timeout=300)
    r.assert_outcomes(failed=len(BAD))
    f = failures(r)
    assert set(f) == {f"test_{k}" for k in BAD}
    for k, want in EXPECT.items():
        assert want in f[f"test_{k}"], (k, f[f"test_{k}"])
        assert f[f"test_{k}"].startswith("lincam_image_regression: "), f[f"test_{k}"]
    out = r.stdout.str()
    assert "Traceback" not in out and "def check(" not in out and "Error:" not in out.replace("UsageError", "")
    # nothing written: no obtained file, no reference, no default reference folder
    assert sorted(p.name for p in d.iterdir() if p.suffix == ".exr") == before and not (d / "test_bad").exists()


def test_header_mismatch_obtained_render_and_report(pytester):
    """A reference of another camera: the failure names what differs, keeps `<name>.obtained.exr` beside
    the reference and writes the --lincam-report page; fixing the test passes and removes the obtained file."""
    body = "def test_box(lincam_image_regression):\n    lincam_image_regression('cornell-box', 'KIND', {})\n"
    test = pytester.path / "test_hdr.py"
    test.write_text(body.format(SMALL).replace("KIND", "oblique"))
    ref = pytester.path / "test_hdr" / "test_box.exr"
    obtained = ref.with_name("test_box.obtained.exr")
    args = ("-p", "no:cacheprovider", "-p", "no:randomly", "-rfs", str(test))
    r = pytester.runpytest_subprocess(*args, "--lincam-update-refs")
    r.assert_outcomes(skipped=1)
    assert f"created {ref}" in r.stdout.str()
    r = pytester.runpytest_subprocess(*args, "--lincam-update-refs")
    assert f"updated {ref}" in r.stdout.str()
    ref_bytes = ref.read_bytes()
    test.write_text(body.format(SMALL).replace("KIND", "pinhole"))
    rep = pytester.path / "report"
    r = pytester.runpytest_subprocess(*args, "--lincam-report", str(rep))
    r.assert_outcomes(failed=1)
    out = r.stdout.str()
    assert "settings differ from the reference's: camera (test pinhole, reference oblique)" in out, out
    assert f"obtained render kept as {obtained}" in out and obtained.is_file()
    assert "colour bar under the heat map: black 0" in out and "enlarged" in out
    assert ref.read_bytes() == ref_bytes  # the reference is never written without --lincam-update-refs
    page = (rep / "index.html").read_text()
    assert "1 comparison(s): 0 passed, 1 failed" in page and "FAIL" in page and "camera (test pinhole" in page
    assert re.search(r"FLIP \(HDR, not part of the verdict\): mean 0\.\d{4}", page), page  # flip-evaluator
    pics = re.findall(r"src='([^']+)'", page)
    assert pics and all((rep / p).is_file() for p in pics), pics
    test.write_text(body.format(SMALL).replace("KIND", "oblique"))
    r = pytester.runpytest_subprocess(*args, "--lincam-report", str(rep))
    r.assert_outcomes(passed=1)
    assert not obtained.exists()
    assert "1 comparison(s): 1 passed, 0 failed" in (rep / "index.html").read_text()
    # a foreign index.html in the report folder is left alone
    (rep / "index.html").write_text("mine")
    r = pytester.runpytest_subprocess(*args, "--lincam-report", str(rep))
    r.assert_outcomes(passed=1)
    assert (rep / "index.html").read_text() == "mine"
    json.dumps(page)  # the page is text
