"""Camera files: the canonical JSON form (TOML accepted on input), read and written atomically."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser from PyPI (pyproject's tomli dependency)
    import tomli as tomllib

from . import constructors as c
from ._validate import is_number
from .admissible import classify
from .atomic import write_text_atomic
from .camera import CAMERA_TYPES, LinearCamera
from .errors import CameraError, CameraFileError, NotAdmissibleError
from .safeio import MAX_DATA_FILE, read_input

__all__ = ["camera_from_dict", "load_camera", "save_camera", "write_text_atomic", "read_data_file"]

_GENERAL = {"orthographic": "pinhole", "pushbroom": "two-slit"}
_KEYS = {"type", "width", "height", "map", "retina", "name", "comment"}
_TYPED = {"centre", "target", "up", "fov", "fov_axis", "slits", "direction", "distance"}


def _get(d: dict, key: str, where: str = "camera file") -> Any:
    if key not in d:
        raise CameraFileError(f"{where}: missing key {key!r} (a camera file has type, width, height, map, retina)")
    return d[key]


def camera_from_dict(d: dict[str, Any]) -> LinearCamera:
    """Build a camera from a camera-file dict.

    The canonical form has ``width``, ``height``, ``map`` (4x4) and ``retina`` (``origin``, ``ex``,
    ``ey``); ``type`` is optional and must agree with the classification of ``map``. Typed forms are
    accepted without ``map``: ``{"type": "pinhole", "centre", "target", "up", "fov"}`` and
    ``{"type": "two-slit", "slits": [{"point", "direction"}, {...}], "retina"}``.

    Raises
    ------
    CameraFileError
        Missing key, wrong shape, unknown key, or a ``type`` that disagrees with ``map``.
    """
    if not isinstance(d, dict):
        raise CameraFileError(f"camera file: expected a JSON object, got {type(d).__name__}")
    unknown = set(d) - _KEYS - _TYPED
    if unknown:
        raise CameraFileError(f"camera file: unknown key(s) {sorted(unknown)}; valid keys are "
                              f"{sorted(_KEYS | _TYPED)}")
    typ = d.get("type")
    if typ is not None and typ not in CAMERA_TYPES:
        raise CameraFileError(f"camera file: `type` must be one of {', '.join(CAMERA_TYPES)}, got {typ!r}")
    width, height = _get(d, "width"), _get(d, "height")
    for k in ("width", "height"):
        v = d[k]
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= MAX_SIDE:
            raise CameraFileError(f"camera file: `{k}` must be an integer in [1, {MAX_SIDE}], got {v!r}")
    _check_numbers(d, ("map", "centre", "target", "up", "fov", "direction", "distance"))
    if isinstance(d.get("retina"), dict):
        _check_numbers(d["retina"], ("origin", "ex", "ey"), "camera file `retina`")
    if isinstance(d.get("slits"), list):
        for sl in d["slits"]:
            if isinstance(sl, dict):
                _check_numbers(sl, ("point", "direction"), "camera file `slits`")
    try:
        if "map" not in d:
            cam = _typed(d, typ, width, height)
        else:
            retina = _get(d, "retina")
            if not isinstance(retina, dict):
                raise CameraFileError(f"camera file: `retina` must be an object with origin, ex, ey; got "
                                      f"{type(retina).__name__}")
            extra = set(retina) - {"origin", "ex", "ey"}
            if extra:
                raise CameraFileError(f"camera file: `retina`: unknown key(s) {sorted(extra)}; valid keys are "
                                      "['ex', 'ey', 'origin']")
            o = _get(retina, "origin", "camera file `retina`")
            ex = _get(retina, "ex", "camera file `retina`")
            ey = _get(retina, "ey", "camera file `retina`")
            A = np.asarray(d["map"], dtype=float) if _is_numeric(d["map"]) else None
            if A is None or A.shape != (4, 4):
                raise CameraFileError(f"camera file: `map` must be a 4x4 array of numbers, got "
                                      f"{np.shape(d['map']) if A is not None else repr(d['map'])[:60]}")
            cam = LinearCamera(A, o, ex, ey, width, height)
    except CameraFileError:
        raise
    except NotAdmissibleError as e:
        raise CameraFileError(f"camera file: {e}") from None
    except CameraError as e:
        raise CameraFileError(f"camera file: {e}") from None
    if typ is not None and typ not in (cam.type, cam.kind) and _GENERAL.get(typ, typ) != cam.kind:
        raise CameraFileError(f"camera file: `type` is {typ!r} but `map` is a {cam.type} map "
                              f"({classify(cam.map).locus.describe()})")
    if typ is not None and typ in _GENERAL and typ != cam.type:
        raise CameraFileError(f"camera file: `type` is {typ!r} but `map` is a {cam.type} map")
    return cam


def _is_numeric(x: Any) -> bool:
    """Whether ``x`` is a number or nested lists of numbers (``bool`` and numeric strings are not numbers)."""
    if isinstance(x, (list, tuple)):
        return all(_is_numeric(v) for v in x)
    if isinstance(x, np.ndarray):
        return x.dtype.kind in "iuf"
    return is_number(x)


#: Largest image side of a camera file (Mitsuba's film sizes are 32-bit).
MAX_SIDE = 2**31 - 1
#: Largest magnitude of a number in a camera file: products of two such numbers stay finite in float64.
MAX_COORDINATE = 1e100


def _check_numbers(d: dict, keys: tuple[str, ...], where: str = "camera file") -> None:
    for k in keys:
        if k not in d:
            continue
        if not _is_numeric(d[k]):
            raise CameraFileError(f"{where}: `{k}` must be numbers, got {repr(d[k])[:60]} (strings and booleans "
                                  "are not numbers)")
        a = np.asarray(d[k], dtype=float)
        if a.size and not np.all(np.abs(a) <= MAX_COORDINATE):
            raise CameraFileError(f"{where}: `{k}` must be finite numbers of magnitude at most {MAX_COORDINATE:g} "
                                  f"(larger ones overflow in float64), got {repr(d[k])[:60]}")


def _typed(d: dict, typ: str | None, width: Any, height: Any) -> LinearCamera:
    if typ == "pinhole" and "centre" in d:
        if "retina" in d:
            return c.pinhole(d["centre"], retina=d["retina"], width=width, height=height)
        return c.pinhole(d["centre"], target=_get(d, "target"), up=d.get("up", (0, 1, 0)), fov=_get(d, "fov"),
                         fov_axis=d.get("fov_axis", "x"), width=width, height=height)
    if typ == "orthographic" and "direction" in d:
        return c.orthographic(d["direction"], retina=_get(d, "retina"), width=width, height=height)
    if typ == "two-slit" and "slits" in d:
        slits = d["slits"]
        if not isinstance(slits, list) or len(slits) != 2:
            raise CameraFileError("camera file: `slits` must be a list of two {point, direction} objects")
        return c.two_slit(slits[0], slits[1], retina=_get(d, "retina"), width=width, height=height)
    raise CameraFileError("camera file: missing key 'map' (typed forms without a map: pinhole with centre, "
                          "orthographic with direction, two-slit with slits)")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    d: dict[str, Any] = {}
    for k, v in pairs:
        if k in d:
            raise ValueError(f"duplicate key {k!r}")
        d[k] = v
    return d


def read_data_file(path: str | os.PathLike, what: str = "camera file", error: type[Exception] = CameraFileError,
                   max_bytes: int = MAX_DATA_FILE, *, follow_symlinks: bool = True) -> Any:
    """Parse a JSON file (TOML when the name ends in ``.toml``), every failure as one ``error`` message.

    Not a regular file (a device, FIFO, socket or folder: refused without reading, see
    :mod:`cameras.safeio`), unreadable, too large (> ``max_bytes``), not UTF-8 text (binary, UTF-16), not
    valid JSON/TOML, a key given twice in one object, or nested too deeply: ``error("<what> '<path>': ...")``.
    """
    p = Path(path)
    lang = "TOML" if p.suffix.lower() == ".toml" else "JSON"
    try:
        text = read_input(p, what, max_bytes, error, follow_symlinks=follow_symlinks).decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{what} {str(p)!r}: not UTF-8 text (byte {e.start}: {e.reason}); save it as UTF-8 "
                    f"{lang}") from None
    try:
        if lang == "TOML":
            return tomllib.loads(text)
        return json.loads(text, object_pairs_hook=_no_duplicates)
    except ValueError as e:
        raise error(f"{what} {str(p)!r}: not valid {lang}: {e}") from None
    except RecursionError:
        raise error(f"{what} {str(p)!r}: nested too deeply to be a {what}") from None


def load_camera(path: str | os.PathLike) -> LinearCamera:
    """Read a camera file: JSON, or TOML when the name ends in ``.toml``."""
    p = Path(path)
    d = read_data_file(p)
    try:
        return camera_from_dict(d)
    except CameraFileError as e:
        raise CameraFileError(f"{p}: {e}") from None


def save_camera(camera: LinearCamera, path: str | os.PathLike) -> None:
    """Write the canonical camera file (JSON) atomically; a name ending in ``.toml`` is refused (TOML is read,
    for hand-written files, but lincam writes JSON: a ``.toml`` name would hold JSON that no TOML reader takes)."""
    if Path(path).suffix.lower() == ".toml":
        raise CameraFileError(f"camera file {str(path)!r}: lincam writes camera files as JSON; name it .json "
                              "(TOML is accepted on input only)")
    write_text_atomic(path, json.dumps(camera.to_dict(), indent=2) + "\n")
