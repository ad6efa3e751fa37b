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


# ------------------------------------------------------------------------------ one scene type (issue 25)
#: The scene module: the one place that asks what kind a scene is (and xmlscene, which defines is_xml_scene).
SCENE_MODULES = {"renderer/pipeline/scene.py", "renderer/pipeline/xmlscene.py"}
#: Names that test a scene's kind.
KIND_TESTS = {"is_xml_scene", "is_standard"}
#: The scene classes: an isinstance() of one of them is a kind test too.
SCENE_CLASSES = {"XmlScene", "StandardScene", "DictScene", "RandomScene"}
#: Modules not converted yet, each with the lines the check finds in it now (the test fails while an entry is
#: stale: its file gone, or no longer branching). Empty since the stereo product asks the scene object (issue 25b).
_NOT_YET: set[str] = set()


def scene_kind_branches(root: Path) -> list[str]:
    """``path:line: what`` for every scene-kind test outside the scene module in ``root``'s ``renderer/`` and
    ``lincam/``: a use of ``is_xml_scene`` / ``scenes.is_standard``, an ``isinstance`` of a scene class, or a
    membership test ``... in scenes.SCENES``."""
    found = []
    for path in sorted([*root.glob("renderer/**/*.py"), *root.glob("lincam/**/*.py")]):
        rel = path.relative_to(root).as_posix()
        if rel in SCENE_MODULES:
            continue
        for node in ast.walk(ast.parse(path.read_text(), filename=rel)):
            what = None
            if isinstance(node, ast.Name) and node.id in KIND_TESTS:
                what = node.id
            elif isinstance(node, ast.Attribute) and node.attr in KIND_TESTS:
                what = node.attr
            elif isinstance(node, ast.ImportFrom):
                names = {a.name for a in node.names} & KIND_TESTS
                what = f"imports {', '.join(sorted(names))}" if names else None
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance" \
                    and len(node.args) == 2:
                classes = {n.id if isinstance(n, ast.Name) else getattr(n, "attr", None)
                           for n in ast.walk(node.args[1])}
                if classes & SCENE_CLASSES:
                    what = f"isinstance of {', '.join(sorted(classes & SCENE_CLASSES))}"
            elif isinstance(node, ast.Compare) and any(isinstance(op, (ast.In, ast.NotIn)) for op in node.ops):
                if any(isinstance(c, ast.Attribute) and c.attr == "SCENES" for c in node.comparators):
                    what = "membership in scenes.SCENES"
            if what:
                found.append(f"{rel}:{node.lineno}: {what}")
    return found


def test_no_scene_kind_branch_outside_the_scene_module() -> None:
    """Issue 25: a scene is resolved once (``renderer.pipeline.scene.resolve_scene``); products and commands ask
    the scene object, never what kind of scene they were given."""
    found = scene_kind_branches(ROOT)
    outside = [f for f in found if f.split(":")[0] not in _NOT_YET]
    assert outside == [], "scene-kind branches outside renderer/pipeline/scene.py:\n" + "\n".join(outside)
    for rel in _NOT_YET:  # a stale entry fails: remove it once the module is converted (or gone)
        assert (ROOT / rel).is_file(), f"{rel} no longer exists: remove it from _NOT_YET"
        assert any(f.startswith(rel + ":") for f in found), f"{rel} no longer branches on the kind: remove it " \
                                                           "from _NOT_YET"


def test_the_scene_kind_check_finds_each_kind_of_branch(tmp_path: Path) -> None:
    """A fake project with one of each kind-test outside the scene module: each is found, the scene module's own
    use is not, and neither are the uses that do not test a kind."""
    _write(tmp_path, "renderer/pipeline/scene.py", "from .xmlscene import is_xml_scene\n\n\n"
           "def resolve(s):\n    return is_xml_scene(s) or isinstance(s, XmlScene)\n")
    _write(tmp_path, "renderer/cli/a.py", "from ..pipeline.xmlscene import is_xml_scene\n\n\n"
           "def f(s):\n    return is_xml_scene(s)\n")
    _write(tmp_path, "renderer/products/b.py", "import scenes\n\n\ndef g(s):\n    return scenes.is_standard(s)\n")
    _write(tmp_path, "renderer/products/c.py", "from ..pipeline import scene\n\n\n"
           "def h(s):\n    return isinstance(s, (int, scene.XmlScene))\n")
    _write(tmp_path, "lincam/d.py", "import scenes\n\n\ndef k(s):\n    return s not in scenes.SCENES\n")
    _write(tmp_path, "renderer/products/fine.py", "import scenes\n\n\ndef m(s):\n"
           "    return ', '.join(scenes.SCENES), s.viewpoint(), isinstance(s, str)\n")
    found = scene_kind_branches(tmp_path)
    assert found == ["lincam/d.py:5: membership in scenes.SCENES",
                     "renderer/cli/a.py:1: imports is_xml_scene",
                     "renderer/cli/a.py:5: is_xml_scene",
                     "renderer/products/b.py:5: is_standard",
                     "renderer/products/c.py:5: isinstance of XmlScene"], found
