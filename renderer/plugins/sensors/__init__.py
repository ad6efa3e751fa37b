"""lincam's sensor plugins, one module each: ``linear`` (any admissible map), the typed ones, ``glc_mosaic``, ``ods``.

Imports: :mod:`cameras`, :mod:`renderer.errors` and the rest of :mod:`renderer.plugins` below it
(:mod:`~renderer.plugins.base`, :mod:`~renderer.plugins.defaults`); the shared ray-field base is
:mod:`~renderer.plugins.sensors.rayfield`.
"""

from .linear import LinearSensor, PropertyError, format_map, parse_map, sensor_dict, set_camera
from .mosaic import Mosaic, MosaicSensor, mosaic_sensor_dict
from .ods import OdsSensor, ods_project, ods_rays, ods_sensor_dict
from .rayfield import RayFieldSensor
from .typed import ObliqueSensor, OrthographicSensor, PencilSensor, PinholeSensor, PushbroomSensor, TwoSlitSensor

__all__ = [
    "LinearSensor", "Mosaic", "MosaicSensor", "ObliqueSensor", "OdsSensor", "OrthographicSensor", "PencilSensor",
    "PinholeSensor", "PropertyError", "PushbroomSensor", "RayFieldSensor", "TwoSlitSensor", "format_map",
    "mosaic_sensor_dict", "ods_project", "ods_rays", "ods_sensor_dict", "parse_map", "sensor_dict", "set_camera",
]
