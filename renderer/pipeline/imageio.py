"""Image I/O with OpenImageIO: float EXR with named channels and metadata, sRGB PNG; atomic writes."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import OpenImageIO as oiio

from cameras.atomic import atomic_path, write_bytes_atomic
from cameras.safeio import MAX_IMAGE_FILE, check_input

from ..errors import ImageIOError, WriteError

__all__ = ["PIXEL_FORMAT_CHANNELS", "write_exr", "exr_planes", "read_exr", "read_header", "read_pixels", "write_png",
           "write_pfm", "read_pfm", "write_flo", "FLO_MAGIC", "FLO_UNKNOWN", "to_srgb8", "atomic_path"]


def _reason(path: Path, oiio_msg: str) -> str:
    """The OS reason for a failed image write (OpenImageIO's messages do not carry errno)."""
    try:
        st = os.statvfs(path.parent)
        if st.f_bavail == 0 or st.f_favail == 0:
            return os.strerror(errno.ENOSPC) + (f" ({oiio_msg.strip().splitlines()[0]})" if oiio_msg.strip() else "")
    except OSError:
        pass
    return oiio_msg.strip().splitlines()[0] if oiio_msg.strip() else "the image library reported a failure"


def _write_image(path: str | os.PathLike, spec: Any, data: np.ndarray, *, verify: bool = True) -> None:
    """Write one image through OpenImageIO atomically; every step checked (see :func:`atomic_path`)."""
    oiio = _oiio()
    path = Path(path)

    def check(tmp: Path) -> None:
        if not verify:
            return
        inp = oiio.ImageInput.open(str(tmp))
        back = inp.read_image() if inp is not None else None
        if inp is not None:
            inp.close()
        if back is None or np.asarray(back).size != data.size:
            raise WriteError(f"cannot write {path}: {_reason(path, oiio.geterror())} (read-back failed)")

    with atomic_path(path, check=check) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None:
            raise WriteError(f"cannot write {path}: {_reason(path, oiio.geterror())}")
        if not out.open(str(tmp), spec):
            raise WriteError(f"cannot write {path}: {_reason(path, out.geterror() or oiio.geterror())}")
        ok = out.write_image(data)
        msg = out.geterror() if (not ok or out.has_error) else ""
        closed = out.close()
        if not ok or msg or not closed or out.has_error:
            msg = (msg or out.geterror() or oiio.geterror()).replace(str(tmp), str(path))
            raise WriteError(f"cannot write {path}: {_reason(path, msg)}")


def _oiio():  # noqa: ANN202

    return oiio


#: Mitsuba's EXR channel names of each film ``pixel_format`` (what ``mi.render`` + ``Bitmap.write`` give).
PIXEL_FORMAT_CHANNELS = {"rgb": ("R", "G", "B"), "rgba": ("R", "G", "B", "A"), "luminance": ("Y",),
                         "luminance_alpha": ("Y", "A"), "xyz": ("X", "Y", "Z"), "xyza": ("X", "Y", "Z", "A")}


def _film_format(metadata: dict[str, Any] | None) -> str | None:
    """The film's ``pixel_format`` recorded in a render's ``settings`` metadata, if any."""
    st = (metadata or {}).get("settings")
    try:
        st = json.loads(st) if isinstance(st, str) else st
        fmt = ((st or {}).get("film") or {}).get("pixel_format")
    except (ValueError, AttributeError, TypeError, RecursionError):  # a header that is no settings object
        return None
    return fmt if isinstance(fmt, str) else None


def write_exr(path: str | os.PathLike, channels: dict[str, np.ndarray], metadata: dict[str, Any] | None = None,
              pixel_format: str | None = None) -> None:
    """Write float32 channels to an OpenEXR file atomically.

    Parameters
    ----------
    channels : dict
        Name -> (H, W) or (H, W, k) array, named as :func:`exr_planes` says.
    metadata : dict, optional
        Stored as string attributes ``lincam:<key>`` (dicts as JSON).
    pixel_format : str, optional
        The film's pixel format, for Mitsuba's channel names of the ``rgb`` plane (default: the one recorded
        in ``metadata["settings"]["film"]``, if any).
    """
    oiio = _oiio()
    names, data = exr_planes(channels, pixel_format or _film_format(metadata))
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], "float")
    spec.channelnames = tuple(names)
    spec.attribute("compression", "zip")
    for k, v in (metadata or {}).items():
        spec.attribute(f"lincam:{k}", v if isinstance(v, str) else json.dumps(v))
    _write_image(path, spec, data)


def exr_planes(channels: dict[str, np.ndarray], pixel_format: str | None = None) -> tuple[list[str], np.ndarray]:
    """The EXR channel names and the stacked (H, W, C) float32 data of named planes.

    The film's own plane ``rgb`` (or ``color``) gets Mitsuba's names for the film's ``pixel_format``
    (:data:`PIXEL_FORMAT_CHANNELS`: ``R, G, B`` for rgb, ``Y`` for luminance, ``X, Y, Z`` for xyz; without
    the format, by its channel count: 1 ``Y``, 2 ``Y, A``, 3 ``R, G, B``, 4 ``R, G, B, A``); the film's
    ``alpha`` plane is ``A``, as Mitsuba names it. Other k-channel planes ``name``: ``name.R/G/B`` (k = 3),
    ``name.X/Y/Z`` for ``position``/``normal``, ``depth.Z`` for ``depth``, else ``name.0..``.
    """
    planes, names = [], []
    shape = None
    for name, arr in channels.items():
        a = np.asarray(arr, dtype=np.float32)
        if a.ndim == 2:
            a = a[:, :, None]
        if shape is None:
            shape = a.shape[:2]
        elif a.shape[:2] != shape:
            raise ImageIOError(f"channel {name!r}: size {a.shape[:2]} differs from {shape}")
        k = a.shape[2]
        film = PIXEL_FORMAT_CHANNELS.get(pixel_format or "", ())
        if film and film[-1] == "A" and k == len(film) - 1:
            film = film[:-1]  # the alpha split off as its own plane
        if name in ("rgb", "color") and k == len(film):
            sub = list(film)
        elif name in ("rgb", "color") and k in (1, 2, 3, 4):
            sub = {1: ["Y"], 2: ["Y", "A"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}[k]
        elif name == "alpha" and k == 1:
            sub = ["A"]
        elif name in ("position", "normal") and k == 3:
            sub = [f"{name}.{c}" for c in "XYZ"]
        elif k == 1:
            sub = [name if name != "depth" else "depth.Z"]
        elif k == 3:
            sub = [f"{name}.{c}" for c in "RGB"]
        else:
            sub = [f"{name}.{i}" for i in range(k)]
        planes.append(a)
        names.extend(sub)
    if shape is None:
        raise ImageIOError("write_exr: no channels given")
    return names, np.ascontiguousarray(np.concatenate(planes, axis=2))


@contextlib.contextmanager
def _library_stderr() -> Any:
    """Capture what C libraries write to file descriptor 2 inside the block (libpng prints "libpng error: ..."
    there before OpenImageIO reports the same failure), so that a bad image is one line of lincam's; the
    text is in the yielded list (empty when nothing was written)."""
    said: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no fd 2 (embedded): nothing to capture
        yield said
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read(65536).decode("utf-8", "replace")
            if text:
                said.append(text)


def read_pixels(path: str | os.PathLike, pixel_type: str = "float") -> tuple[np.ndarray, Any]:
    """Every pixel of an image file as ``(H, W, C)`` of ``pixel_type`` (OpenImageIO's name: ``"float"``,
    ``"uint8"``) and its ``ImageSpec``; any failure (unreadable, truncated, short) as one :class:`ImageIOError`."""
    oiio = _oiio()
    check_input(path, "image", MAX_IMAGE_FILE, ImageIOError)  # a regular file of bounded size: no FIFO to block on
    with _library_stderr() as library_said:  # libpng prints its errors itself; they are in OIIO's message too
        inp = oiio.ImageInput.open(str(path))
        if inp is None:
            raise ImageIOError(f"cannot read {path}: {oiio.geterror().strip()[:300]}")
        spec = inp.spec()
        data = inp.read_image(pixel_type)
        err = inp.geterror() if data is None else ""
        inp.close()
    if data is not None and library_said:
        sys.stderr.write(library_said[0])  # a warning of a read that worked: shown, as the library meant it
    if data is None:
        raise ImageIOError(f"cannot read pixels of {path}: {(err or oiio.geterror()).strip()[:300] or 'truncated?'}")
    data = np.asarray(data)
    if data.size != spec.height * spec.width * spec.nchannels:
        raise ImageIOError(f"cannot read pixels of {path}: got {data.size} values for {spec.width}x{spec.height}"
                           f"x{spec.nchannels}")
    return data.reshape(spec.height, spec.width, spec.nchannels), spec


def read_header(path: str | os.PathLike) -> tuple[dict[str, Any], dict[str, str]]:
    """An image's header without its pixels: ``({"width", "height", "channels", "format"}, {lincam metadata key:
    value})``; any failure as one :class:`ImageIOError`."""
    oiio = _oiio()
    check_input(path, "image", MAX_IMAGE_FILE, ImageIOError)
    with _library_stderr():
        inp = oiio.ImageInput.open(str(path))
        if inp is None:
            raise ImageIOError(f"cannot read {path}: {oiio.geterror().strip()[:300]}")
        spec = inp.spec()
        fmt = inp.format_name()
        inp.close()
    info = {"width": int(spec.width), "height": int(spec.height), "channels": list(spec.channelnames),
            "format": fmt}
    return info, _lincam_meta(spec)


def _lincam_meta(spec: Any) -> dict[str, str]:
    """The ``lincam:*`` attributes of an ``ImageSpec``, without the prefix."""
    return {a.name[7:]: str(a.value) for a in spec.extra_attribs if a.name.startswith("lincam:")}


def read_exr(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read an image: ``({channel name: (H, W) float32}, {lincam metadata key: value})``."""
    data, spec = read_pixels(path, "float")
    chans = {n: data[:, :, i] for i, n in enumerate(spec.channelnames)}
    return chans, _lincam_meta(spec)


def to_srgb8(rgb: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """Linear RGB -> 8-bit sRGB (clipped).

    The IEC 61966-2-1 curve in float64, rounded to nearest. Kept by hand: Mitsuba's ``Bitmap.convert(...,
    UInt8, srgb_gamma=True)`` is one code off on 24 % of 2^24 even steps of [0, 1] (its own curve and rounding;
    inf -> 0), OpenImageIO's ``colorconvert`` on 0.05 % (float32), and the datasets' PNGs must stay
    bit-identical (measured by ``benchmarks/srgb_libraries.py``).
    """
    x = np.clip(np.asarray(rgb, dtype=np.float64) * (2.0 ** exposure), 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


def write_png(path: str | os.PathLike, image: np.ndarray, *, linear: bool = True,
              metadata: dict[str, str] | None = None) -> None:
    """Write an (H, W, 3) image as PNG atomically (linear RGB converted to sRGB unless ``linear=False``);
    ``metadata`` become PNG text attributes (e.g. ``Software``)."""
    oiio = _oiio()
    img = np.asarray(image)
    if img.ndim == 2:
        img = img[:, :, None]
    data = to_srgb8(img) if linear else np.asarray(img, dtype=np.uint8)
    data = np.ascontiguousarray(data)
    spec = oiio.ImageSpec(data.shape[1], data.shape[0], data.shape[2], "uint8")
    for k, v in (metadata or {}).items():
        spec.attribute(k, str(v))
    _write_image(path, spec, data)


def write_pfm(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an (H, W) or (H, W, 3) float32 image as PFM atomically (Middlebury's depth/disparity format).

    PFM stores rows bottom to top; a negative scale marks little-endian floats. ``inf`` marks invalid pixels
    in Middlebury's files. Kept by hand: OpenImageIO writes ``-1.0000`` and Mitsuba ``-1`` as the scale line,
    so the datasets' files would change (the pixels are the same); OpenCV is only a bench extra.
    """
    a = np.asarray(image, dtype="<f4")
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] != 3):
        raise ImageIOError(f"write_pfm: expected an (H, W) or (H, W, 3) image, got shape {a.shape}")
    header = f"{'PF' if a.ndim == 3 else 'Pf'}\n{a.shape[1]} {a.shape[0]}\n-1.0\n".encode("ascii")
    write_bytes_atomic(path, header + np.ascontiguousarray(a[::-1]).tobytes())


#: Middlebury ``.flo`` files: the magic float (the bytes ``PIEH``), and the value of an unknown flow component
#: (readers treat any ``|u| > 1e9`` as unknown).
FLO_MAGIC, FLO_UNKNOWN = 202021.25, 1e10


def write_flo(path: str | os.PathLike, flow: np.ndarray) -> None:
    """Write an (H, W, 2) optical flow (u, v in pixels) as a Middlebury ``.flo`` file atomically.

    The format: float32 :data:`FLO_MAGIC`, int32 width, int32 height, then the rows top to bottom of
    interleaved float32 ``u, v`` (little-endian). NaN (no flow) is written as :data:`FLO_UNKNOWN`, as
    Middlebury's own files mark unknown flow (OpenCV's ``readOpticalFlow`` reads the file as it is).
    """
    a = np.asarray(flow, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 2:
        raise ImageIOError(f"write_flo: expected an (H, W, 2) flow, got shape {a.shape}")
    a = np.where(np.isfinite(a), a, FLO_UNKNOWN).astype("<f4")
    header = np.array([FLO_MAGIC], "<f4").tobytes() + np.array([a.shape[1], a.shape[0]], "<i4").tobytes()
    write_bytes_atomic(path, header + np.ascontiguousarray(a).tobytes())


def read_pfm(path: str | os.PathLike) -> np.ndarray:
    """Read a PFM file: (H, W) or (H, W, 3) float32, top row first.

    Kept by hand: OpenImageIO 3.2 returns a PFM's rows bottom row first (Mitsuba's ``Bitmap`` and this reader
    give the top row first), and ``Bitmap`` needs a Mitsuba variant set in a process that only reads a dataset.
    """
    with open(path, "rb") as f:
        kind = f.readline().strip()
        if kind not in (b"Pf", b"PF"):
            raise ImageIOError(f"{path}: not a PFM file (header {kind[:8]!r})")
        try:
            w, h = (int(x) for x in f.readline().split())
            scale = float(f.readline())
        except ValueError:
            raise ImageIOError(f"{path}: malformed PFM header") from None
        ch = 3 if kind == b"PF" else 1
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    if data.size != w * h * ch:
        raise ImageIOError(f"{path}: expected {w * h * ch} floats, got {data.size}")
    data = data.reshape((h, w, ch) if ch == 3 else (h, w))[::-1]
    return np.ascontiguousarray(data.astype(np.float32))
