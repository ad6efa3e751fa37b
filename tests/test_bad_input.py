"""Every bad input gets an error naming the argument, what was expected and what was received."""

import json

import numpy as np
import pytest
from conftest import make_camera

import cameras
from cameras import CameraError, CameraFileError, NotAdmissibleError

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
    cam.save(p)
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
