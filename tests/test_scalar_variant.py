"""`scalar_rgb`, as the README offers it: what works there (stereo, sensors' bbox/str, moving a sensor) and
what is refused in one line (tiled renders). Each runs in its own process, so this process keeps its variant."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

LINCAM = [sys.executable, "-m", "renderer.cli"]


def run(*args):
    return subprocess.run(list(args), capture_output=True, text=True, timeout=600)


def test_stereo_in_scalar_rgb_matches_the_llvm_dataset(tmp_path):
    common = ["stereo", "--pairs", "2", "--width", "16", "--height", "12", "--spp", "1", "--kinds",
              "two-slit,pencil"]
    for v in ("scalar_rgb", "llvm_ad_rgb"):
        r = run(*LINCAM, *common, "--out", str(tmp_path / v), "--variant", v)
        assert r.returncode == 0, r.stderr
    for pair in ("pair_0000", "pair_0001"):
        a = np.load(tmp_path / "scalar_rgb" / pair / "matches.npz")
        b = np.load(tmp_path / "llvm_ad_rgb" / pair / "matches.npz")
        assert len(a["px0"]) > 20
        # the same pixels match (the float32 rays of both variants hit the same surfaces)
        assert abs(len(a["px0"]) - len(b["px0"])) <= 0.02 * len(b["px0"])
        for f in ("cam0.json", "cam1.json"):
            assert (tmp_path / "scalar_rgb" / pair / f).read_text() == (tmp_path / "llvm_ad_rgb" / pair / f).read_text()


def test_tiled_render_is_refused_in_scalar_rgb(tmp_path):
    out = tmp_path / "t.exr"
    r = run(*LINCAM, "render", "cornell-box", "--camera", "two-slit", "--width", "16", "--height", "12", "--spp",
            "1", "--tile", "8", "--variant", "scalar_rgb", "--out", str(out))
    assert r.returncode == 2
    assert r.stderr.startswith("lincam: error: tiled renders need a JIT variant") and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("variant", ["scalar_rgb", "llvm_ad_rgb"])
def test_every_sensor_has_bbox_str_and_moves_in_any_variant(variant):
    code = f"""
import json, mitsuba as mi, numpy as np, renderer
renderer.set_variant({variant!r})
from renderer.pipeline.render import default_camera, load_scene
from renderer.plugins import PLUGINS, sensor_dict, set_camera
out = {{}}
for name in PLUGINS:
    d = {{"type": name, "film": {{"type": "hdrfilm", "width": 8, "height": 6}}}}
    if name == "linear":
        d = sensor_dict(default_camera("cornell-box", "two-slit", 8, 6))
    if name == "linear_pinhole":
        d["fov"] = 50
    s = mi.load_dict(d)
    bb = s.bbox()
    out[name] = [str(s).splitlines()[0], [float(bb.min[i]) for i in range(3)], [float(bb.max[i]) for i in range(3)]]
sc = load_scene("cornell-box", default_camera("cornell-box", "pinhole", 8, 6), spp=1)
set_camera(sc.sensors()[0], default_camera("cornell-box", "pencil", 8, 6))
out["moved"] = sc.sensors()[0].camera.type
print(json.dumps(out))
"""
    r = run(sys.executable, "-c", code)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out.pop("moved") == "pencil"
    for name, (head, lo, hi) in out.items():
        assert head.endswith("Sensor["), (name, head)
        assert all(a <= b for a, b in zip(lo, hi)) and np.all(np.isfinite(lo + hi)), name


def test_render_and_check_in_scalar_rgb(tmp_path):
    out = tmp_path / "s.exr"
    r = run(*LINCAM, "render", "cornell-box", "--camera", "pencil", "--width", "16", "--height", "12", "--spp", "2",
            "--variant", "scalar_rgb", "--out", str(out), "--quiet")
    assert r.returncode == 0 and out.exists() and out.with_suffix(".png").exists(), r.stderr
    r = run(*LINCAM, "check", "cornell-box", "--camera", "pencil", "--width", "16", "--height", "12", "--variant",
            "scalar_rgb")
    assert r.returncode == 0 and "ok" in r.stdout, r.stdout + r.stderr


def test_xml_scene_with_a_kind_name_in_scalar_rgb(tmp_path):
    """A kind name on an XML scene reads the scene's sensor (rays and a depth grid): one ray at a time there."""
    code = f"""
import sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
import renderer
renderer.set_variant("scalar_rgb")
from user_scenes import write_room
print(write_room({str(tmp_path / 'room')!r}))
"""
    r = run(sys.executable, "-c", code)
    assert r.returncode == 0, r.stderr
    scene = r.stdout.strip().splitlines()[-1]
    r = run(*LINCAM, "check", scene, "--camera", "two-slit", "--width", "16", "--height", "12", "--variant",
            "scalar_rgb")
    assert r.returncode == 0 and "ok" in r.stdout, r.stdout + r.stderr
