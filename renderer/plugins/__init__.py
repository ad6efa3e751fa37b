"""Everything Mitsuba instantiates: lincam's sensor, sampler and integrator plugins, and variant activation.

The bottom layer of :mod:`renderer`. It imports :mod:`cameras`, :mod:`renderer.errors`, Mitsuba and Dr.Jit, and
nothing above it (never :mod:`renderer.pipeline`, :mod:`renderer.products` or :mod:`renderer.cli`). Inside it,
imports go downwards: :mod:`~renderer.plugins.base` and :mod:`~renderer.plugins.defaults` at the bottom, then
``sensors/``, ``samplers/``, ``integrators/``, and :mod:`~renderer.plugins.llvm` below
:mod:`~renderer.plugins.variants`. This module is the one place that registers every plugin: importing it
registers them for the active variant, and for every variant set later (a Mitsuba variant callback).

A new sensor goes in ``sensors/`` (a mixin over :class:`~renderer.plugins.sensors.rayfield.RayFieldSensor`, or a
subclass of :class:`~renderer.plugins.sensors.linear.LinearSensor`) and into :data:`PLUGINS` or
:func:`register` here.
"""

from __future__ import annotations

import mitsuba as mi

from .base import register_mixin, variant_class
from .defaults import DEFAULT_FILTER, DEFAULT_SAMPLER, FILTERS, SAMPLERS
from .integrators.camera_ad import register_integrators
from .samplers.pixel import register_samplers
from .sensors import (
    LinearSensor,
    MosaicSensor,
    ObliqueSensor,
    OdsSensor,
    OrthographicSensor,
    PencilSensor,
    PinholeSensor,
    PropertyError,
    PushbroomSensor,
    TwoSlitSensor,
    format_map,
    parse_map,
    sensor_dict,
    set_camera,
)
from .variants import DEFAULT_VARIANT, choose_variant, set_variant

__all__ = [
    "DEFAULT_FILTER", "DEFAULT_SAMPLER", "DEFAULT_VARIANT", "FILTERS", "LinearSensor", "PLUGINS", "PropertyError",
    "SAMPLERS", "format_map", "parse_map", "choose_variant",
    "plugin_class", "register", "sensor_dict", "set_camera", "set_variant",
]

#: Plugin name -> class of the linear-camera sensors (``glc_mosaic`` and ``ods`` are registered too).
PLUGINS = {c.PLUGIN_NAME: c for c in (LinearSensor, TwoSlitSensor, PushbroomSensor, PencilSensor, ObliqueSensor,
                                      PinholeSensor, OrthographicSensor)}


def plugin_class(name: str) -> type:
    """The concrete ``mi.Sensor`` subclass of plugin ``name`` for the active variant (see
    :func:`renderer.plugins.base.variant_class`)."""
    return variant_class(PLUGINS[name])


def register(variant: str | None = None) -> None:
    """Register every lincam plugin for the active Mitsuba variant (registration is per variant)."""
    if (variant or mi.variant()) is None:
        return
    for name in PLUGINS:
        mi.register_sensor(name, plugin_class(name))
    register_mixin("glc_mosaic", MosaicSensor, variant)
    register_mixin("ods", OdsSensor, variant)
    register_samplers(variant)
    register_integrators(variant)


def _on_variant_change(old: str | None, new: str | None) -> None:
    if new is not None:
        register(new)


mi.detail.add_variant_callback(_on_variant_change)
register()
