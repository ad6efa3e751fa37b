"""Per-variant concrete classes of lincam's Python plugins, and their registration with Mitsuba.

Each Mitsuba variant has its own ``mi.Sensor`` / ``mi.Sampler`` and nanobind allows a single base, so a plugin is
written as a mixin and turned into the variant's class here. The bottom of :mod:`renderer.plugins`.
"""

from __future__ import annotations

from typing import Any

import mitsuba as mi

__all__ = ["register_mixin", "variant_class"]

_classes: dict[tuple[str, str], type] = {}


def variant_class(mixin: type, base: str = "Sensor") -> type:
    """The concrete ``mi.<base>`` subclass (``Sensor``, ``Sampler``) of a plugin mixin for the active variant.

    Each variant has its own ``mi.Sensor`` and nanobind allows a single base, so the class is assembled
    from the mixin's methods (its whole MRO, most basic first) and cached. Mixins therefore call their
    bases explicitly (``mi.Sensor.traverse(self, ...)``), never ``super()``.
    """
    key = (mi.variant(), f"{mixin.__module__}.{mixin.__qualname__}")
    if key not in _classes:
        ns: dict[str, Any] = {}
        for klass in reversed(mixin.__mro__[:-1]):  # `object` left out
            ns.update({k: v for k, v in vars(klass).items() if k not in ("__dict__", "__weakref__")})
        ns["__doc__"] = mixin.__doc__
        _classes[key] = type(mixin.__name__, (getattr(mi, base),), ns)
    return _classes[key]


def register_mixin(name: str, mixin: type, variant: str | None = None) -> None:
    """Register plugin ``name`` (a mixin class) for the active variant."""
    if (variant or mi.variant()) is None:
        return
    mi.register_sensor(name, variant_class(mixin))
