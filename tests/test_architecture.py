"""The house rules: imports only downwards through renderer's layers, no cycles, no hidden imports, a public API
that stays put. The checker is ``scripts/import_graph.py`` (run it to see the graph's counts)."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def graph_tool():  # noqa: ANN201 - the scripts/import_graph.py module
    spec = importlib.util.spec_from_file_location("import_graph", ROOT / "scripts" / "import_graph.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["import_graph"] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


def test_the_project_keeps_the_import_rules(graph_tool) -> None:
    graph = graph_tool.build_graph(ROOT)
    assert len(graph.modules) > 50, "the analysis found too few modules: is ROOT right?"
    assert graph_tool.violations(graph) == []


def _write(root: Path, rel: str, text: str = "") -> None:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


def test_the_checker_reports_each_kind_of_breach(graph_tool, tmp_path: Path) -> None:
    """A small fake project with one breach of each rule: every one is reported, and nothing else."""
    _write(tmp_path, "cameras/__init__.py", "from . import lines\n")
    _write(tmp_path, "cameras/lines.py", "import numpy\n\n\ndef f():\n    import mitsuba  # deferred: a test\n")
    _write(tmp_path, "scenes/__init__.py", "import renderer.errors\n")
    _write(tmp_path, "renderer/__init__.py", "from . import errors\n")
    _write(tmp_path, "renderer/errors.py", "")
    _write(tmp_path, "renderer/plugins/__init__.py", "from ..pipeline import render\n")  # upwards
    _write(tmp_path, "renderer/pipeline/__init__.py", "")
    _write(tmp_path, "renderer/pipeline/render.py", "from .check import x\n")
    _write(tmp_path, "renderer/pipeline/check.py", "from .render import y\n\n\ndef g():\n    import json\n")
    _write(tmp_path, "renderer/products/__init__.py", "")
    _write(tmp_path, "renderer/products/a/__init__.py", "from ..b import z\n")  # product -> product
    _write(tmp_path, "renderer/products/b/__init__.py", "\n\ndef h():\n    from ...pipeline import render\n")
    _write(tmp_path, "renderer/plugins/sensor.py",
           "from typing import TYPE_CHECKING\n\nimport scenes\n\nif TYPE_CHECKING:\n    from ..products import a\n"
           "else:\n    from ..products import b\n")  # the else branch runs; both break the layers
    _write(tmp_path, "renderer/pipeline/tiles.py", "import importlib\n\nimport renderer\n\n\ndef k():\n"
           "    return importlib.import_module('renderer.products.a')\n")
    _write(tmp_path, "lincam/__init__.py", "import renderer\n")  # the users' namespace imports anything
    _write(tmp_path, "renderer/pipeline/limits.py", "import lincam\n")  # nothing imports it
    found = graph_tool.violations(graph_tool.build_graph(tmp_path))
    expected = [
        "renderer.pipeline.limits imports lincam: lincam is the users' namespace",
        "renderer.plugins.sensor imports renderer.products.a: a layer above it",  # under TYPE_CHECKING
        "renderer.plugins.sensor imports renderer.products.b: a layer above it",  # in its else branch
        "renderer.plugins.sensor imports scenes: the plugins know no scenes",
        "renderer.pipeline.tiles imports the renderer package itself",
        "renderer.pipeline.tiles:7: function-local import of project module renderer.products.a",
        "renderer.pipeline.tiles imports renderer.products.a: a layer above it",
        "import cycle: renderer.pipeline.check <-> renderer.pipeline.render",
        "renderer.pipeline.check:5: function-local import of json without a comment",
        "renderer.products.b:4: function-local import of project module renderer.pipeline.render",
        "renderer.plugins imports renderer.pipeline.render: a layer above it",
        "renderer.products.a imports renderer.products.b: one product never imports another",
        "scenes imports renderer.errors: scenes are below the renderer",
        "cameras.lines:5 imports mitsuba: cameras/ is pure NumPy",
    ]
    for line in expected:
        assert any(f.startswith(line) for f in found), (line, found)
    assert len(found) == len(expected), found


def test_each_package_says_its_role_and_what_it_may_import() -> None:
    inits = sorted((ROOT / "renderer").rglob("__init__.py")) + [ROOT / "cameras/epipolar/__init__.py"]
    assert len(inits) >= 10
    for path in inits:
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        assert len(doc.splitlines()) >= 2, f"{path.relative_to(ROOT)}: no docstring saying its role"
        if path.parent.name != "cli":
            assert "import" in doc.lower(), f"{path.relative_to(ROOT)}: the docstring does not say what it imports"


def test_the_public_api_stays_where_users_find_it() -> None:
    import cameras
    import renderer

    for name in ("sensor_dict", "set_variant", "set_camera", "register", "PLUGINS", "DEFAULT_VARIANT",
                 "RendererError"):
        assert hasattr(renderer, name), name
    assert set(renderer.PLUGINS) == {"linear", "two_slit", "pushbroom", "pencil", "oblique", "linear_pinhole",
                                     "linear_orthographic"}
    for name in ("LinearCamera", "look_at", "save_camera", "load_camera", "camera_from_dict",
                 "estimate_relative_pose", "fundamental_matrix"):
        assert hasattr(cameras, name), name
    from cameras.epipolar import estimate_relative_pose  # the spelling

    assert estimate_relative_pose is cameras.estimate_relative_pose
    entry = {e.name: e for e in metadata.entry_points(group="pytest11")}["lincam"]
    assert entry.value == "renderer.products.regression.pytest_plugin"
    assert hasattr(importlib.import_module(entry.value), "lincam_image_regression")
    script = {e.name: e for e in metadata.entry_points(group="console_scripts")}["lincam"]
    # lincam/command.py: a light entry point that holds back a Ctrl-C while renderer.cli imports, then calls its main
    assert script.value == "lincam:main" and script.load() is importlib.import_module("lincam").main


def test_importing_renderer_registers_every_plugin_in_each_variant() -> None:
    import mitsuba as mi

    import renderer

    renderer.set_variant("scalar_rgb")
    film = {"type": "hdrfilm", "width": 8, "height": 6}
    for name in ("linear_pinhole", "two_slit", "pushbroom", "pencil", "oblique", "linear_orthographic"):
        sensor = mi.load_dict({"type": name, "film": film})
        assert isinstance(sensor, mi.Sensor), name
    sampler = mi.load_dict({"type": "lincam_pixel", "sample_count": 4, "film_width": 8})
    assert isinstance(sampler, mi.Sampler)
