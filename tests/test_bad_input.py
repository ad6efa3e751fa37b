"""Every bad input gets an error naming the argument, what was expected and what was received."""

import json

import numpy as np
import pytest
from conftest import make_camera, run_cli

import cameras
from cameras import CameraError, CameraFileError, NotAdmissibleError
from renderer.errors import RendererError

RET = cameras.look_at_retina([0, 0, 0], [0, 0, 1], [0, 1, 0], 2.0, 32, 24)


def test_non_admissible_map():
    with pytest.raises(NotAdmissibleError, match="multiple of the identity"):
        cameras.LinearCamera(2 * np.eye(4), *RET, 32, 24)
    with pytest.raises(NotAdmissibleError, match="degree 3 or 4"):
        cameras.LinearCamera(np.diag([1.0, 2, 3, 4]), *RET, 32, 24)


def test_slits_that_meet_or_are_parallel():
    with pytest.raises(CameraError, match="slits meet"):
        cameras.two_slit(([0, 0, -1], [0, 1, 0]), ([0, 0, -1], [1, 0, 0]), retina=RET, width=32, height=24)
    with pytest.raises(CameraError, match="parallel"):
        cameras.two_slit(([0, 0, -1], [0, 1, 0]), ([1, 0, -2], [0, 2, 0]), retina=RET, width=32, height=24)
    with pytest.raises(CameraError, match="plane_normal"):
        cameras.pushbroom(([0, 0, -1], [1, 0, 0]), plane_normal=[0, 1, 0], retina=RET, width=32, height=24)


def test_retina_containing_slit_centre_or_axis():
    o, ex, ey = RET  # the plane z = 0
    with pytest.raises(CameraError, match="contains the slit"):
        cameras.two_slit(([0, 0, 0], [0, 1, 0]), ([0, 0, -1], [1, 0, 0]), retina=RET, width=32, height=24)
    with pytest.raises(CameraError, match="contains the pinhole centre"):
        cameras.pinhole([0.3, 0.2, 0], retina=RET, width=32, height=24)
    with pytest.raises(CameraError, match="contains the axis"):
        cameras.pencil(([0, 0, 0], [1, 0, 0]), plane_direction=[0, 0, 1], twist=0.3, retina=RET, width=32,
                       height=24)


def test_retina_parallel_to_all_rays():
    with pytest.raises(CameraError, match="parallel to all rays"):
        cameras.orthographic([1, 0, 0], retina=RET, width=32, height=24)
    # and through the general constructor
    C = np.array([1.0, 0, 0, 0])
    with pytest.raises(CameraError, match="parallel to all rays"):
        cameras.LinearCamera(np.outer(C, [1, 0, 1, 5.0]), *RET, 32, 24)


@pytest.mark.parametrize("w, h, name", [(0, 24, "width"), (32, -1, "height"), (2.5, 24, "width"),
                                        ("32", 24, "width"), (32, True, "height")])
def test_bad_sizes(w, h, name):
    with pytest.raises(CameraError, match=f"`{name}`: expected a positive integer"):
        cameras.LinearCamera(np.diag([0.0, 0, 1, 1]), [0, 0, 3], [0.1, 0, 0], [0, 0.1, 0], w, h)


@pytest.mark.parametrize("arg", ["map", "retina_origin", "ex", "ey"])
def test_nan_and_inf(arg):
    kw = dict(map=np.diag([0.0, 0, 1, 1]), retina_origin=[0.5, 0.5, 3], ex=[0.1, 0, 0], ey=[0, 0.1, 0])
    bad = np.array(kw[arg], dtype=float)
    bad.flat[0] = np.nan
    kw[arg] = bad
    with pytest.raises(CameraError, match=f"`{arg}`: expected finite numbers"):
        cameras.LinearCamera(**kw, width=8, height=8)
    bad.flat[0] = np.inf
    with pytest.raises(CameraError, match=f"`{arg}`"):
        cameras.LinearCamera(**kw, width=8, height=8)


def test_wrong_shapes():
    with pytest.raises(CameraError, match="`map`: expected 4x4"):
        cameras.LinearCamera(np.eye(3), [0, 0, 3], [0.1, 0, 0], [0, 0.1, 0], 8, 8)
    with pytest.raises(CameraError, match="`ex`: expected 3 numbers"):
        cameras.LinearCamera(np.diag([0.0, 0, 1, 1]), [0, 0, 3], [0.1, 0], [0, 0.1, 0], 8, 8)
    with pytest.raises(CameraError, match="`ex`, `ey`: expected two non-parallel"):
        cameras.LinearCamera(np.diag([0.0, 0, 1, 1]), [0, 0, 3], [0.1, 0, 0], [0.2, 0, 0], 8, 8)
    with pytest.raises(CameraError, match="`points`"):
        make_camera("pinhole").project(np.zeros((3, 5)))


def test_bad_constructor_arguments():
    with pytest.raises(CameraError, match="`twist`"):
        cameras.oblique([0, 0, 0], [0, 0, 1], twist=0, retina=RET, width=32, height=24)
    with pytest.raises(CameraError, match="`fov`"):
        cameras.pinhole([0, 0, -1], target=[0, 0, 1], fov=190, width=32, height=24)
    with pytest.raises(CameraError, match="`fov_axis`: expected one of x, y, diagonal"):
        cameras.pinhole([0, 0, -1], target=[0, 0, 1], fov=40, fov_axis="z", width=32, height=24)
    with pytest.raises(CameraError, match="`up`"):
        cameras.pinhole([0, 0, -1], target=[0, 0, 1], up=[0, 0, 1], fov=40, width=32, height=24)
    with pytest.raises(CameraError, match="`slit1`: expected \\(point, direction\\)"):
        cameras.two_slit([1, 2, 3], ([0, 0, -1], [1, 0, 0]), retina=RET, width=32, height=24)
    with pytest.raises(CameraError, match="`retina`: missing key 'ey'"):
        cameras.orthographic([0, 0, 1], retina={"origin": [0, 0, 0], "ex": [1, 0, 0]}, width=3, height=3)


# ---------------------------------------------------------------- camera files
def good_file():
    return make_camera("two-slit", 3).to_dict()


@pytest.mark.parametrize("key", ["width", "height", "map", "retina"])
def test_file_missing_key(key):
    d = good_file()
    del d[key]
    with pytest.raises(CameraFileError, match=f"missing key '{key}'"):
        cameras.camera_from_dict(d)


def test_file_missing_retina_key():
    d = good_file()
    del d["retina"]["ex"]
    with pytest.raises(CameraFileError, match="missing key 'ex'"):
        cameras.camera_from_dict(d)


def test_file_wrong_shape():
    d = good_file()
    d["map"] = d["map"][:3]
    with pytest.raises(CameraFileError, match="`map` must be a 4x4"):
        cameras.camera_from_dict(d)
    d = good_file()
    d["retina"]["origin"] = [1, 2]
    with pytest.raises(CameraFileError, match="retina_origin"):
        cameras.camera_from_dict(d)


def test_file_type_disagrees_with_map():
    d = good_file()
    d["type"] = "pencil"
    with pytest.raises(CameraFileError, match="`type` is 'pencil' but `map` is a two-slit map"):
        cameras.camera_from_dict(d)
    d["type"] = "pushbroom"
    with pytest.raises(CameraFileError, match="`type` is 'pushbroom'"):
        cameras.camera_from_dict(d)
    d["type"] = "fisheye"
    with pytest.raises(CameraFileError, match="`type` must be one of pinhole, orthographic"):
        cameras.camera_from_dict(d)


def test_file_unknown_key_and_not_object():
    d = good_file()
    d["foo"] = 1
    with pytest.raises(CameraFileError, match=r"unknown key\(s\) \['foo'\]"):
        cameras.camera_from_dict(d)
    with pytest.raises(CameraFileError, match="expected a JSON object"):
        cameras.camera_from_dict([1, 2])


def test_file_not_admissible_map():
    d = good_file()
    d["map"] = np.eye(4).tolist()
    with pytest.raises(CameraFileError, match="multiple of the identity"):
        cameras.camera_from_dict(d)


def test_file_bad_json_and_missing(tmp_path):
    p = tmp_path / "cam.json"
    p.write_text("{not json")
    with pytest.raises(CameraFileError, match="not valid JSON"):
        cameras.load_camera(p)
    with pytest.raises(CameraFileError, match="cannot read"):
        cameras.load_camera(tmp_path / "missing.json")
    (tmp_path / "bad.toml").write_text("width = ")
    with pytest.raises(CameraFileError, match="not valid TOML"):
        cameras.load_camera(tmp_path / "bad.toml")


def test_file_round_trip_json_and_toml(tmp_path, kind):
    cam = make_camera(kind, 9)
    p = tmp_path / "cam.json"
    cameras.save_camera(cam, p)
    back = cameras.load_camera(p)
    assert back.type == kind == json.loads(p.read_text())["type"]
    np.testing.assert_array_equal(back.map, cam.map)
    d = cam.to_dict()
    rows = "\n".join(f"  [{', '.join(repr(x) for x in r)}]," for r in d["map"])
    toml = (f'type = "{d["type"]}"\nwidth = {d["width"]}\nheight = {d["height"]}\nmap = [\n{rows}\n]\n'
            f'[retina]\norigin = {d["retina"]["origin"]}\nex = {d["retina"]["ex"]}\ney = {d["retina"]["ey"]}\n')
    (tmp_path / "cam.toml").write_text(toml)
    t = cameras.load_camera(tmp_path / "cam.toml")
    np.testing.assert_array_equal(t.map, cam.map)
    np.testing.assert_array_equal(t.ex, cam.ex)


def test_typed_camera_files():
    cam = cameras.camera_from_dict({"type": "pinhole", "width": 32, "height": 24, "centre": [0, 0, -1],
                                    "target": [0, 0, 1], "fov": 60})
    assert cam.type == "pinhole"
    cam = cameras.camera_from_dict({"type": "two-slit", "width": 32, "height": 24,
                                    "slits": [{"point": [0, 0, -1], "direction": [0, 1, 0]},
                                              {"point": [0, 0, -2], "direction": [1, 0, 0]}],
                                    "retina": {"origin": RET[0].tolist(), "ex": RET[1].tolist(),
                                               "ey": RET[2].tolist()}})
    assert cam.type == "two-slit"
    with pytest.raises(CameraFileError, match="slits meet"):
        cameras.camera_from_dict({"type": "two-slit", "width": 32, "height": 24,
                                  "slits": [{"point": [0, 0, -1], "direction": [0, 1, 0]},
                                            {"point": [0, 0, -1], "direction": [1, 0, 0]}],
                                  "retina": {"origin": [0, 0, 0], "ex": [0.1, 0, 0], "ey": [0, 0.1, 0]}})


# ---------------------------------------------------------------- the command line: no traceback, ever (issue 12)
_lincam = run_cli  # lincam in this process, in a folder (conftest)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A folder of bad input files, named by what is wrong with them."""
    d = tmp_path_factory.mktemp("inputs")
    (d / "binary.json").write_bytes(bytes(range(256)) * 4)
    (d / "utf16.json").write_text(json.dumps(good_file()), encoding="utf-16")
    (d / "deep.json").write_text("[" * 200000 + "]" * 200000)
    (d / "folder.png").mkdir()
    (d / "afile").write_text("x")
    bad_retina = good_file()
    bad_retina["retina"]["extra"] = 1
    (d / "retina.json").write_text(json.dumps(bad_retina))
    batches = {"spp_many": {"spp": "many"}, "spp_float": {"spp": 1.5}, "camera5": {"camera": 5},
               "variant": {"variant": "bogus"}, "seed": {"seed": -1}, "width0": {"width": 0}}
    for name, over in batches.items():
        job = {"scene": "cornell-box", "camera": "pinhole", "out": "x.png", "width": 8, "height": 6} | over
        (d / f"batch_{name}.json").write_text(json.dumps([job]))
    (d / "batch_toml.toml").write_text('[[render]]\nscene = "cornell-box"\ncamera = "pinhole"\nout = "x.png"\n'
                                       'spp = "many"\n')
    suites = {"criterion": 'criterion = "whatever"', "width0": "width = 0", "spp_float": "spp = 1.5",
              "alpha": "alpha = 2.0"}
    for name, line in suites.items():
        (d / f"suite_{name}.toml").write_text(f"[defaults]\n{line}\n\n[[case]]\nname = \"a\"\nscene = "
                                              "\"cornell-box\"\ncamera = \"pinhole\"\nreference = \"a.exr\"\n")
    (d / "stereo_spp.toml").write_text('out = "ds"\nspp = "many"\n')
    (d / "stereo_kinds.toml").write_text('out = "ds"\nkinds = 5\n')
    (d / "ds").mkdir()
    (d / "ds" / "dataset.json").write_text("{corrupt")
    (d / "mosaic.json").write_text(json.dumps({"format": "lincam-mosaic", "grid": [1000, 1000], "width": 8,
                                               "height": 6, "rays": []}))
    return d


S = ["--width", "16", "--height", "12", "--spp", "1"]
BAD_ARGV = [  # (argv, exit status, a fragment of the message)
    (["render", "cornell-box", "--camera", "pinhole", *S, "--out", "folder.png"], 1, "is a folder"),
    (["render", "cornell-box", "--camera", "pinhole", *S, "--out", "afile/x.png"], 1, "afile"),
    (["render", "cornell-box", "--camera", "binary.json", "--out", "x.png"], 2, "not UTF-8"),
    (["render", "cornell-box", "--camera", "utf16.json", "--out", "x.png"], 2, "not UTF-8"),
    (["render", "cornell-box", "--camera", "deep.json", "--out", "x.png"], 2, "nested too deeply"),
    (["render", "cornell-box", "--camera", "retina.json", "--out", "x.png"], 2, "'extra'"),
    (["render", "cornell-box", "--camera", "pinhole", "--seed", "-1", "--out", "x.png"], 2, "--seed"),
    (["render", "cornell-box", "--camera", "pinhole", "--seed", str(2**40), "--out", "x.png"], 2, "--seed"),
    (["render", "cornell-box", "--camera", "pinhole", "--spp", str(10**12), "--out", "x.png"], 2, "2^32"),
    # --width alone keeps the 4:3 of the default view
    (["check", "cornell-box", "--camera", "pinhole", "--width", str(10**9)], 2, "1000000000x750000000"),
    (["check", "cornell-box", "--camera", "pinhole", "--tol", "nan"], 2, "--tol"),
    (["classify", *(["1e308", "0", "0", "0", "0"] * 3), "1"], 2, "overflow"),
    (["classify", "nan", *["0"] * 15], 2, "finite"),
    (["camera", "pinhole", "--scene", "nowhere"], 2, "unknown scene 'nowhere'"),
    (["stereo", "--out", "ds2", "--stride", "1000", "--pairs", "1", *S], 2, "`stride`"),
    (["stereo", "--out", "ds2", "--kinds", ","], 2, "--kinds"),
    (["stereo", "stereo_spp.toml"], 2, "`spp`"),
    (["stereo", "stereo_kinds.toml"], 2, "`kinds`"),
    (["stereo", "--out", "ds", "--pairs", "1", *S], 2, "dataset.json"),
    (["panorama", "--stereo", "--radius", "-1", "--out", "p.png"], 2, "--radius"),
    (["mosaic", "cubist", "--strength", "nan", "--out", "m.png"], 2, "--strength"),
    (["mosaic", "cubist", "--grid", "1000", "1000", "--out", "m.png"], 2, "`grid`"),
    (["mosaic", "mosaic.json", "--out", "m.png"], 2, "`grid`"),
    (["mosaic", "binary.json", "--out", "m.png"], 2, "not UTF-8"),
    (["compare", "x.exr", "x.exr", "--alpha", "2"], 2, "--alpha"),
    (["batch", "binary.json"], 2, "not UTF-8"),
    (["batch", "deep.json"], 2, "nested too deeply"),
    *[(["batch", f"batch_{n}.json"], 2, f) for n, f in [("spp_many", "`spp`"), ("spp_float", "`spp`"),
                                                         ("camera5", "`camera`"), ("variant", "`variant`"),
                                                         ("seed", "`seed`"), ("width0", "`width`")]],
    (["batch", "batch_toml.toml"], 2, "`spp`"),
    *[(["regress", f"suite_{n}.toml"], 2, f) for n, f in [("criterion", "`criterion`"), ("width0", "`width`"),
                                                           ("spp_float", "`spp`"), ("alpha", "`alpha`")]],
    (["demo", "--kinds", ",", "--out", "demo"], 2, "--kinds"),
    (["stereo", "--out", "ds", "--scenes", "random,"], 2, "without an empty one"),
    (["demo", "--scenes", "cornell-box,,street", "--out", "demo"], 2, "without an empty one"),
]


@pytest.mark.parametrize("argv, code, fragment", BAD_ARGV, ids=[" ".join(a[0])[:60] for a in BAD_ARGV])
def test_cli_bad_input_is_one_line(inputs, argv, code, fragment):
    before = [n for n in sorted(p.name for p in inputs.rglob("*")) if n != "dataset.lock"]
    rc, out, err = _lincam(argv, inputs)
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == code, err
    assert "Traceback" not in err and "internal error" not in err and lines, err
    assert "error:" in lines[-1] and fragment in lines[-1], err
    assert "see above" not in err and not lines[-1].rstrip().endswith(":")
    after = [n for n in sorted(p.name for p in inputs.rglob("*")) if n != "dataset.lock"]  # taken to read ds
    assert after == before  # nothing written, no temporary left


def test_cli_ray_without_cluster(inputs):
    pytest.importorskip("ray")
    import os

    os.environ.pop("RAY_ADDRESS", None)
    rc, _, err = _lincam(["stereo", "--out", "dsr", "--executor", "ray", "--address", "auto", "--pairs", "1", *S],
                         inputs)
    assert rc == 2 and "--address" in err and "Traceback" not in err, err


def test_cli_size_checked_against_memory_before_allocating(inputs, monkeypatch):
    import renderer.pipeline.limits

    monkeypatch.setattr(renderer.pipeline.limits, "available_memory", lambda: 2**30)  # a 1 GiB machine
    for argv in (["render", "cornell-box", "--camera", "pinhole", "--width", "4000", "--height", "4000", "--spp",
                  "1", "--out", "x.png"], ["check", "cornell-box", "--camera", "pinhole", "--width", "4000",
                                           "--height", "4000"]):
        rc, _, err = _lincam(argv, inputs)
        assert rc == 2 and "4000x4000 needs about 3.8 GiB of memory; 1.0 GiB available" in err, err


def test_batch_outputs_that_collide_on_a_preview_are_refused(tmp_path):
    """Issue 21: jobs x.exr and x.png both write x.png (the EXR's preview): refused before any render."""
    from renderer.products.batch import load_batch

    batch = tmp_path / "b.json"
    batch.write_text(json.dumps([{"scene": "cornell-box", "camera": "pinhole", "out": "x.exr"},
                                 {"scene": "cornell-box", "camera": "pencil", "out": "x.png"}]))
    with pytest.raises(RendererError, match=r"writes x.png, which render #1 writes too"):
        load_batch(batch)
    assert list(tmp_path.iterdir()) == [batch]


def test_a_regress_case_named_like_the_reports_colour_bar_is_refused(tmp_path):
    from renderer.products.regression.suite import load_suite

    suite = tmp_path / "s.toml"
    suite.write_text('[[case]]\nname = "colorbar"\nscene = "cornell-box"\ncamera = "pinhole"\nreference = "r.exr"\n')
    with pytest.raises(RendererError, match="the report's own colorbar.png"):
        load_suite(suite)


def test_a_truncated_png_is_one_line_without_libpngs_own(tmp_path):
    """libpng wrote "libpng error: IDAT: ..." to fd 2 before lincam's line (issue 21); now only lincam's line."""
    import subprocess
    import sys

    from renderer.pipeline.imageio import write_png

    write_png(tmp_path / "ok.png", np.random.default_rng(0).random((20, 30, 3)).astype(np.float32))
    (tmp_path / "trunc.png").write_bytes((tmp_path / "ok.png").read_bytes()[:300])
    r = subprocess.run([sys.executable, "-m", "renderer.cli", "compare", "trunc.png", "ok.png"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("lincam: error: cannot read pixels"), r.stderr
