"""The stated public API: ``import lincam`` gives these names, ``python -m lincam`` is the CLI."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

import lincam
from renderer._moved import MOVED

ROOT = Path(__file__).resolve().parents[1]

#: The promise to users (README "Python"): removing or renaming one of these is a breaking change, so this
#: list is written out here, not derived from the package (adding a name means adding it here too).
PUBLIC = {
    # geometry
    "LinearCamera", "CAMERA_TYPES", "VIEW_KINDS", "classify", "classify_nd", "Classification", "pinhole",
    "orthographic", "two_slit", "pushbroom", "pencil", "oblique", "from_lines", "from_map", "from_glc",
    "from_perspective", "look_at", "look_at_retina", "load_camera", "save_camera", "camera_from_dict",
    "direct_projection", "inverse_projection", "lift", "fundamental_matrix", "essential_matrix",
    "estimate_relative_pose", "relative_pose", "RelativePose", "RelativePoseEstimate", "EstimationFailure",
    "ransac", "LinearCongruence", "glc_congruence", "CameraError", "CameraFileError", "NotAdmissibleError",
    "IllConditionedWarning", "stereo_compatible", "rectify", "stereo_partner", "StereoCompatibility", "RectifiedPair",
    # rendering
    "set_variant", "choose_variant", "DEFAULT_VARIANT", "sensor_dict", "set_camera", "render", "RenderResult",
    "save_result", "load_scene", "default_camera", "check_scene", "CheckResult", "read_exr", "write_exr",
    "write_png", "RendererError", "UnknownSceneError", "UnknownVariantError", "LLVMUnavailableError",
    "ImageIOError", "RenderSettings", "resolve_scene", "SceneSource", "DictScene",
    # products, scenes, CLI
    "StereoDataset", "generate_stereo", "STATUS", "NO_HIT", "OUTSIDE", "OCCLUDED", "VISIBLE", "compare",
    "compare_files", "CompareResult", "load_image",
    "render_panorama", "PanoramaSpec", "scene_names", "main", "__version__",
}


def test_all_is_the_stated_api_and_every_name_resolves():
    assert set(lincam.__all__) == PUBLIC
    for name in lincam.__all__:
        assert getattr(lincam, name) is not None, name
    assert set(lincam.__all__) <= set(dir(lincam))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        lincam.nope  # noqa: B018


def test_the_names_are_the_implementations_objects():
    import cameras
    import renderer.products.stereo
    from renderer.pipeline.render import render

    assert lincam.LinearCamera is cameras.LinearCamera and lincam.render is render
    assert lincam.main is importlib.import_module("lincam.command").main  # the light entry point, then main
    assert lincam.generate_stereo is renderer.products.stereo.generate
    assert lincam.scene_names() == __import__("scenes").names()
    assert lincam.__version__ == __import__("importlib.metadata").metadata.version("lincam")


def test_geometry_without_mitsuba_and_the_command_as_a_module():
    code = ("import sys, lincam; cam = lincam.look_at('pinhole', [0, 0, 0], [0, 0, 1], fov=40, width=8, height=6); "
            "print(cam.kind, 'mitsuba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode == 0 and out.stdout.split() == ["pinhole", "False"], out.stderr
    cli = subprocess.run([sys.executable, "-m", "lincam", "--help"], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert cli.returncode == 0 and cli.stdout.startswith("usage: lincam"), cli.stderr


def test_the_package_is_typed():
    for package in ("lincam", "cameras", "renderer", "scenes"):
        assert (ROOT / package / "py.typed").is_file(), package


def test_the_readmes_python_example_runs(tmp_path):
    """The README's "Python" block, as a user pastes it (in a fresh process, in an empty folder)."""
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("\n## Python\n"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert "import numpy as np, lincam" in code
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith(")") and " ok " in out.stdout  # the check's row: within tolerance
    assert (tmp_path / "cam.json").is_file() and (tmp_path / "box.exr").is_file() and (tmp_path / "box.png").is_file()


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_module_paths_still_import_and_say_where_the_code_went(old):
    """Release 0.1's module paths (before the renderer's four layers) forward to the modules now, warning."""
    new = importlib.import_module(MOVED[old])
    sys.modules.pop(old, None)  # a first import, whatever ran before in this process
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {MOVED[old]}"):
        alias = importlib.import_module(old)
    public = [n for n in getattr(new, "__all__", dir(new)) if not n.startswith("_")]
    assert public and all(getattr(alias, n) is getattr(new, n) for n in public)
    assert new.__name__ == MOVED[old]  # the module itself is untouched by the alias


def test_the_api_page_lists_every_public_name():
    page = (ROOT / "docs" / "api" / "lincam.md").read_text()
    listed = set(re.findall(r"^\| `(\w+)` \|", page, re.M))
    assert listed == PUBLIC - {"__version__"}
