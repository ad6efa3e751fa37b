"""The lincam command line: every command, and bad input reported in one line without a traceback."""

import argparse
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import make_camera

import cameras
from renderer.cli import main

LINCAM = [sys.executable, "-m", "renderer.cli"]


def run(*args, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run(LINCAM + list(args), capture_output=True, text=True, timeout=300, env=e)


def test_classify_numbers(capsys):
    assert main(["classify", *map(str, np.diag([0.0, 0, 1, 1]).ravel())]) == 0
    out = capsys.readouterr().out
    # one eigenspace is the line at infinity {(x, y, 0, 0)}: a pushbroom map (an independent check: the plane
    # z = 0 holds that line, so the rays are parallel to it)
    assert "kind:          pushbroom (a two-slit map with a slit at infinity)" in out and "slits:" in out


@pytest.mark.parametrize("kind, family", [("pushbroom", "two-slit"), ("orthographic", "pinhole"),
                                          ("two-slit", "two-slit"), ("pinhole", "pinhole")])
def test_classify_names_the_files_type(kind, family, tmp_path, capsys):
    """A pushbroom file classifies as pushbroom (a two-slit map with a slit at infinity), not "two-slit"."""
    p = tmp_path / "cam.json"
    assert main(["camera", kind, "--scene", "street", "--out", str(p)]) == 0
    capsys.readouterr()
    assert main(["classify", str(p)]) == 0
    assert capsys.readouterr().out.splitlines()[0].split()[:2] == ["kind:", kind]
    assert main(["classify", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (d["kind"], d["family"]) == (kind, family) == (cameras.load_camera(p).type, cameras.load_camera(p).kind)


def test_every_option_of_every_command_has_help():
    from renderer.cli.main import build_parser

    def missing(parser, name):
        for a in parser._actions:
            if isinstance(a, argparse._SubParsersAction):
                for sub, sp in a.choices.items():
                    yield from missing(sp, f"{name} {sub}")
            elif not isinstance(a, argparse._HelpAction) and not a.help:
                yield f"{name} {'/'.join(a.option_strings) or a.dest}"

    assert list(missing(build_parser(), "lincam")) == []


@pytest.mark.parametrize("grid", [["8,6"], ["8", "6"]])
def test_mosaic_grid_as_its_help_prints_it_or_as_two_numbers(grid):
    from renderer.cli.main import build_parser

    args = build_parser().parse_args(["mosaic", "cubist", "--out", "x.png", "--grid", *grid])
    assert args.grid == (8, 6)
    assert "(default: 8,6)" in build_parser()._subparsers._group_actions[0].choices["mosaic"].format_help()


def test_a_missing_camera_or_scene_says_so_and_lists_the_choices(tmp_path, capsys):
    out = str(tmp_path / "x.png")
    assert main(["render", "cornell-box", "--camera", "fisheye", "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert "not a camera kind (pinhole, orthographic, two-slit" in err and "no such camera file" in err
    assert "\n" not in err
    assert main(["render", str(tmp_path / "nosuch.xml"), "--camera", "pinhole", "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert "no such file" in err and "cornell-box" in err and "\n" not in err
    assert main(["render", str(tmp_path), "--camera", "pinhole", "--out", out]) == 2
    assert "not a regular file" in capsys.readouterr().err


def test_classify_file_and_json(tmp_path, capsys):
    cam = make_camera("pencil", 2)
    p = tmp_path / "cam.json"
    cameras.save_camera(cam, p)
    assert main(["classify", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["kind"] == "pencil" and "axis" in d["locus"]


@pytest.mark.parametrize("args, msg", [
    (["classify", "1", "2", "3"], "expected 16 numbers"),
    (["classify", *["1" if i % 5 == 0 else "0" for i in range(16)]], "multiple of the identity"),
    (["classify", "nosuchfile.json"], "no such file"),
    (["render", "no-such-scene", "--camera", "pinhole", "--out", "x.png"],
     "unknown scene 'no-such-scene': not a standard scene"),
    (["check", "cornell-box", "--camera", "missing.json"], "camera file 'missing.json': no such file"),
])
def test_bad_input_one_line(args, msg, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err and err.startswith("lincam: error:")


def test_unknown_scene_and_variant(tmp_path):
    cam = make_camera("two-slit", 1)
    p = tmp_path / "cam.json"
    cameras.save_camera(cam, p)
    r = run("render", "nowhere.xml", "--camera", str(p), "--out", str(tmp_path / "a.png"))
    assert r.returncode == 2 and "unknown scene 'nowhere.xml'" in r.stderr and "Traceback" not in r.stderr
    r = run("render", "cornell-box", "--camera", str(p), "--out", str(tmp_path / "a.png"), "--variant", "gpu_magic")
    assert r.returncode == 2 and "`variant`: expected one of" in r.stderr and "llvm_ad_rgb" in r.stderr


def test_bad_camera_file_via_cli(tmp_path):
    d = make_camera("two-slit", 1).to_dict()
    d["type"] = "oblique"
    p = tmp_path / "cam.json"
    p.write_text(json.dumps(d))
    r = run("check", "cornell-box", "--camera", str(p))
    assert r.returncode == 2 and "`type` is 'oblique' but `map` is a two-slit map" in r.stderr
    assert "Traceback" not in r.stderr


def test_missing_llvm_is_reported_with_the_fix(tmp_path):
    env = {"DRJIT_LIBLLVM_PATH": "/nonexistent/libLLVM.so", "XDG_CACHE_HOME": str(tmp_path)}
    r = run("render", "cornell-box", "--camera", "two-slit", "--out", str(tmp_path / "a.png"), env=env)
    assert r.returncode == 2, r.stderr
    assert "libLLVM >= 16" in r.stderr and "apt-get install libllvm19" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "a.png").exists()


def test_render_exr_with_aovs_and_metadata(tmp_path):
    out = tmp_path / "img.exr"
    r = run("render", "cornell-box", "--camera", "two-slit", "--width", "32", "--height", "24", "--spp", "4",
            "--aov", "depth,position", "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    from renderer.pipeline.imageio import read_exr
    ch, meta = read_exr(out)
    assert {"R", "G", "B", "depth.Z", "position.X", "position.Y", "position.Z"} <= set(ch)
    assert json.loads(meta["camera"])["type"] == "two-slit"
    assert json.loads(meta["settings"])["spp"] == 4
    assert (tmp_path / "img.png").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_check_command_and_camera_command(tmp_path):
    cam = tmp_path / "c.json"
    r = run("camera", "oblique", "--scene", "checker-room", "--width", "40", "--height", "30", "--out", str(cam))
    assert r.returncode == 0 and cam.exists()
    r = run("check", "checker-room", "--camera", str(cam))
    assert r.returncode == 0 and "ok" in r.stdout
    r = run("check", "checker-room", "--camera", str(cam), "--tol", "1e-12")
    assert r.returncode == 1 and "FAIL" in r.stdout


def test_user_xml_scene_with_camera_replaced(tmp_path):
    xml = tmp_path / "scene.xml"
    xml.write_text("""<scene version="3.0.0">
      <sensor type="perspective"><float name="fov" value="40"/></sensor>
      <shape type="sphere"><point name="center" x="0" y="0" z="0"/><float name="radius" value="1"/>
        <bsdf type="diffuse"/></shape>
      <emitter type="constant"/>
    </scene>""")
    cam = tmp_path / "c.json"
    r = run("camera", "two-slit", "--scene", "markers", "--width", "32", "--height", "24", "--out", str(cam))
    assert r.returncode == 0
    r = run("check", str(xml), "--camera", str(cam))
    assert r.returncode == 0, r.stdout + r.stderr
    r = run("render", str(xml), "--camera", str(cam), "--spp", "4", "--out", str(tmp_path / "s.png"), "--quiet")
    assert r.returncode == 0 and (tmp_path / "s.png").exists()


def test_demo_small(tmp_path):
    r = run("demo", "--out", str(tmp_path / "demo"), "--width", "48", "--height", "36", "--spp", "4",
            "--scenes", "cornell-box,markers", "--kinds", "pinhole,two-slit,oblique")
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "demo" / "contact_sheet.png").exists()
    assert "6/6 checks passed" in r.stdout
    checks = json.loads((tmp_path / "demo" / "checks.json").read_text())
    assert all(c["ok"] for c in checks["checks"])


def test_help_for_every_command():
    for cmd in ("demo", "render", "check", "classify", "camera", "scenes", "info"):
        r = run(cmd, "--help")
        assert r.returncode == 0 and "usage: lincam" in r.stdout


@pytest.mark.parametrize("args, msg", [
    (["stereo", "--width", "0"], "stereo: argument --width"),
    (["stereo", "--split", "a,b,c"], "stereo: argument --split"),
    (["check", "cornell-box", "--camera", "pinhole", "--tol", "-1"], "check: argument --tol"),
    (["bogus"], "invalid choice"),
])
def test_argument_errors_are_one_line(args, msg, tmp_path):
    r = run(*args)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("lincam: error: ") and msg in lines[0] and "--help" in lines[0]


def test_render_refuses_an_unknown_output_type_before_rendering(tmp_path):
    r = run("render", "cornell-box", "--camera", "pinhole", "--width", "16", "--height", "12", "--out",
            str(tmp_path / "a.jpg"))
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        f"lincam: error: --out: expected a file name ending in .exr or .png, got {str(tmp_path / 'a.jpg')!r}"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text, msg", [
    ('rectified = "no"', "`rectified`: expected true or false"),
    ('split = "0.8,0.1,0.1"', "`split`: expected a list of numbers"),
    ('baseline = "0.1,0.2"', "`baseline`: expected a list of numbers"),
    ('kind_pairs = ["two-slit/pencil"]', "`kind_pairs`: expected a list of [KIND, KIND] pairs"),
])
def test_stereo_config_values_of_the_wrong_type(tmp_path, text, msg):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(text + "\n")
    r = run("stereo", str(cfg), "--out", str(tmp_path / "out"), "--pairs", "1", "--width", "8", "--height", "6")
    assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "out").exists()


KINDS = ("pinhole", "orthographic", "two-slit", "pushbroom", "pencil", "oblique")


@pytest.mark.parametrize("kind", KINDS)
def test_reframed_keeps_the_pixel_aspect_and_the_centre(kind):
    """Another aspect ratio shows more or less above and below: the centre ray and the pixel pitch stay."""
    cam = make_camera(kind, 3, width=40, height=30)
    for w, h in ((40, 20), (80, 30), (20, 15)):
        r = cam.reframed(w, h)
        assert (r.width, r.height) == (w, h)
        np.testing.assert_allclose(np.linalg.norm(r.ey) / np.linalg.norm(r.ex),
                                   np.linalg.norm(cam.ey) / np.linalg.norm(cam.ex), rtol=1e-12)  # not squashed
        o0, d0 = cam.rays(np.array([[20.0, 15.0]]))
        o1, d1 = r.rays(np.array([[w / 2, h / 2]]))
        np.testing.assert_allclose(o1, o0, atol=1e-9)
        np.testing.assert_allclose(d1 / np.linalg.norm(d1), d0 / np.linalg.norm(d0), atol=1e-9)
    # the same aspect: with_size
    a, b = cam.reframed(80, 60), cam.with_size(80, 60)
    np.testing.assert_allclose(a.retina_origin, b.retina_origin, atol=1e-12)
    np.testing.assert_allclose(a.ex, b.ex, atol=1e-15)


def test_width_alone_keeps_the_aspect_ratio(tmp_path, capsys):
    from renderer.pipeline.imageio import read_exr

    assert main(["render", "cornell-box", "--camera", "pinhole", "--width", "64", "--spp", "1", "--quiet",
                 "--out", str(tmp_path / "a.exr")]) == 0
    assert read_exr(tmp_path / "a.exr")[0]["R"].shape == (48, 64)  # 320x240's 4:3
    cameras.save_camera(make_camera("two-slit", 1, width=40, height=20), tmp_path / "cam.json")
    assert main(["render", "cornell-box", "--camera", str(tmp_path / "cam.json"), "--height", "30", "--spp", "1",
                 "--quiet", "--out", str(tmp_path / "b.exr")]) == 0
    assert read_exr(tmp_path / "b.exr")[0]["R"].shape == (30, 60)  # the file's 2:1
    assert main(["camera", "oblique", "--scene", "street", "--width", "100", "--out", str(tmp_path / "c.json")]) == 0
    c = json.loads((tmp_path / "c.json").read_text())
    assert (c["width"], c["height"]) == (100, 75)


def test_help_shows_defaults(capsys):
    for cmd, expect in (("render", ["--seed SEED           default: 0", "default: 64", "default: box"]),
                        ("compare", ["(default: 0.01)", "(default: pooled)", "(default: 0.01)"]),
                        ("demo", ["default: 192", "default: 144"])):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        out = " ".join(capsys.readouterr().out.split())
        for e in expect:
            assert " ".join(e.split()) in out, (cmd, e, out)
        assert "default: None" not in out and "(default: False)" not in out


def test_a_camera_file_named_toml_is_refused_before_writing_json_into_it(tmp_path, capsys):
    """`camera --out cam.toml` wrote JSON that `--camera cam.toml` then could not read (fresh-eyes review)."""
    out = tmp_path / "cam.toml"
    assert main(["camera", "two-slit", "--scene", "street", "--out", str(out)]) == 2
    assert "writes camera files as JSON" in capsys.readouterr().err and not out.exists()
    with pytest.raises(cameras.CameraFileError, match="name it .json"):
        cameras.save_camera(make_camera("pinhole"), out)
    assert not out.exists()


def test_the_header_records_the_samples_drawn(tmp_path, capsys):
    """A stratified sampler draws a square number of samples (8 -> 9), the low-discrepancy one a power of two
    (6 -> 16): the header and the output line say what was drawn, and the requested count beside it."""
    from renderer.pipeline.imageio import read_exr as _read_exr

    flags = ["render", "cornell-box", "--camera", "pinhole", "--width", "24", "--height", "16", "--quiet",
             "--sampler", "stratified"]
    assert main(flags + ["--spp", "8", "--out", str(tmp_path / "s8.exr")]) == 0
    assert "24x16, 9 spp, path, stratified sampler" in capsys.readouterr().out
    assert main(flags + ["--spp", "9", "--out", str(tmp_path / "s9.exr")]) == 0
    (c8, m8), (c9, m9) = _read_exr(tmp_path / "s8.exr"), _read_exr(tmp_path / "s9.exr")
    st8, st9 = json.loads(m8["settings"]), json.loads(m9["settings"])
    assert (st8["spp"], st8["spp_requested"], st8["sampler"]["sample_count"]) == (9, 8, 9)
    assert st9["spp"] == 9 and "spp_requested" not in st9
    assert all(np.array_equal(c8[k], c9[k]) for k in "RGB")  # the same 9 samples


def test_info_prints_what_the_header_says(tmp_path, capsys):
    out = tmp_path / "r.exr"
    assert main(["render", "cornell-box", "--camera", "two-slit", "--width", "20", "--height", "14", "--spp", "3",
                 "--seed", "4", "--aov", "depth", "--quiet", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"{out}: 20x14 openexr, channels R, G, B, A, depth.Z" in text, text
    assert "camera: two-slit, 20x14" in text and "  spp: 3" in text and "  seed: 4" in text, text
    assert main(["info", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["settings"]["integrator"]["integrator"]["type"] == "path" and d["camera"]["retina"]
    assert main(["info", str(tmp_path / "r.png")]) == 0
    assert "no lincam header" in capsys.readouterr().out
    assert main(["info", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lincam: error:") and "not a regular file" in err[0], err

