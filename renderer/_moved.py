"""Old module paths of the renderer (before its four layers) forwarded to where the code lives now.

``import renderer.stereo`` still works and warns (``DeprecationWarning``) with the new path; new code imports
from :mod:`lincam`, whose names do not move. Imports: :mod:`importlib` only (the target on first use).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from collections.abc import Sequence
from types import ModuleType
from typing import Any

__all__ = ["MOVED", "install"]

#: Old module -> its module now (the restructure of release 0.1's renderer into plugins/pipeline/products/cli).
MOVED = {
    "renderer.check": "renderer.pipeline.check", "renderer.distributed": "renderer.pipeline.executor",
    "renderer.imageio": "renderer.pipeline.imageio", "renderer.limits": "renderer.pipeline.limits",
    "renderer.progress": "renderer.pipeline.progress", "renderer.render": "renderer.pipeline.render",
    "renderer.tiled": "renderer.pipeline.tiles", "renderer.xmlscene": "renderer.pipeline.xmlscene",
    "renderer.ad": "renderer.plugins.integrators.camera_ad", "renderer.llvm": "renderer.plugins.llvm",
    "renderer.sensors": "renderer.plugins.sensors.linear", "renderer.mosaic": "renderer.plugins.sensors.mosaic",
    "renderer.ods": "renderer.plugins.sensors.ods", "renderer.rayfield": "renderer.plugins.sensors.rayfield",
    "renderer.variants": "renderer.plugins.variants", "renderer.batch": "renderer.products.batch",
    "renderer.contact": "renderer.products.multiperspective.contact",
    "renderer.demo": "renderer.products.multiperspective.demo",
    "renderer.gallery": "renderer.products.multiperspective.gallery",
    "renderer.panorama": "renderer.products.multiperspective.panorama",
    "renderer.compare": "renderer.products.regression.compare",
    "renderer.pytest_plugin": "renderer.products.regression.pytest_plugin",
    "renderer.suite": "renderer.products.regression.suite", "renderer.stereo": "renderer.products.stereo.dataset",
    "renderer.stereo_truth": "renderer.products.stereo.truth",
}


class _Forward(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """A finder and loader that answers an old module name with the module now at its new path."""

    def find_spec(self, name: str, path: Sequence[str] | None, target: ModuleType | None = None) -> Any:
        return importlib.util.spec_from_loader(name, self) if name in MOVED else None

    def create_module(self, spec: Any) -> ModuleType:
        new = MOVED[spec.name]
        warnings.warn(f"{spec.name} moved to {new}; import it from there, or its public names from lincam "
                      f"(which do not move)", DeprecationWarning, stacklevel=2)
        module = importlib.import_module(new)
        return _Alias(spec.name, module)

    def exec_module(self, module: ModuleType) -> None:
        pass


class _Alias(ModuleType):
    """The old name of a module: every attribute is the new module's (the new module itself stays untouched)."""

    def __init__(self, name: str, target: ModuleType) -> None:
        super().__init__(name, target.__doc__)
        self.__dict__["_target"] = target

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["_target"], name)

    def __dir__(self) -> list[str]:
        return dir(self.__dict__["_target"])


def install() -> None:
    """Put the forwarding finder on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, _Forward) for f in sys.meta_path):
        sys.meta_path.append(_Forward())
