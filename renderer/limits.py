"""Checks before work starts: sizes, sample counts and seeds against memory and Mitsuba's limits; output paths
against the folder they belong in."""

from __future__ import annotations

import math
import os
from pathlib import Path

from .errors import RendererError

__all__ = ["SEED_MAX", "MAX_SAMPLES", "BYTES_PER_PIXEL", "BYTES_PER_SAMPLE", "available_memory", "check_seed",
           "check_render_size", "format_bytes", "check_inside", "check_int", "check_choice", "OUTSIDE_HINT"]

OUTSIDE_HINT = "pass --allow-outside to write there anyway"

#: Mitsuba seeds are 32-bit unsigned integers.
SEED_MAX = 2**32 - 1
#: Mitsuba refuses more than 2^32 samples in one pass (``spp * width * height``).
MAX_SAMPLES = 2**32
#: A lower bound of the memory one pixel costs in a render (film with AOVs, developed bitmap, the
#: NumPy copies): 3 colour + weight + up to 10 AOV channels in float32, twice, plus float64 copies.
BYTES_PER_PIXEL = 256
#: A lower bound of the memory one sample lane costs in a JIT variant's wavefront (ray, sampler state,
#: throughput, a few registers; measured well above this with the path integrator).
BYTES_PER_SAMPLE = 64


def format_bytes(n: float) -> str:
    """``n`` bytes in words: ``1.5 GiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


def available_memory() -> int:
    """Bytes of memory this process may still use (``MemAvailable``, bounded by the cgroup limit)."""
    avail = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = 2**40
    for cg in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = open(cg).read().strip()
        except OSError:
            continue
        if text.isdigit():
            avail = min(avail, int(text))
    return int(avail)


def check_seed(seed: object, what: str = "--seed") -> int:
    """``seed`` as an int in ``[0, 2^32 - 1]`` (Mitsuba's range), else :class:`RendererError`."""
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise RendererError(f"{what}: expected an integer in [0, {SEED_MAX}], got {seed!r}")
    if not 0 <= seed <= SEED_MAX:
        raise RendererError(f"{what}: expected an integer in [0, {SEED_MAX}], got {seed}")
    return seed


def check_render_size(width: int, height: int, spp: int = 1, *, what: str = "image",
                      factor: float = 1.0) -> None:
    """Refuse a render whose size cannot work before anything is allocated.

    Needs ``spp * W * H <= 2^32`` (Mitsuba's one-pass limit) and the lower-bound memory estimate
    ``factor * W * H * (BYTES_PER_PIXEL + spp * BYTES_PER_SAMPLE)`` bytes below :func:`available_memory`.

    Raises
    ------
    RendererError
        Naming the size, the estimate and the memory available.
    """
    W, H, n = int(width), int(height), int(spp)
    samples = W * H * n
    if samples > MAX_SAMPLES:
        raise RendererError(f"{what} {W}x{H} at {n} spp: {samples:.3g} samples in one pass, more than Mitsuba's "
                            f"limit of 2^32 ({MAX_SAMPLES}); lower --spp or the size")
    need = factor * W * H * (BYTES_PER_PIXEL + n * BYTES_PER_SAMPLE)
    have = available_memory()
    if need > have:
        raise RendererError(f"{what} {W}x{H} at {n} spp needs at least {format_bytes(need)} of memory; "
                            f"{format_bytes(have)} available")
    if not math.isfinite(need):  # pragma: no cover - int arithmetic
        raise RendererError(f"{what} {W}x{H}: size out of range")


def check_inside(base: str | os.PathLike, path: str | os.PathLike, what: str, *, allow_outside: bool = False) -> Path:
    """``path`` (relative paths are taken relative to ``base``) as a path that stays inside ``base``.

    ``..`` components, absolute paths and symbolic links that lead out of ``base`` are refused (after
    resolving them) unless ``allow_outside``.

    Raises
    ------
    RendererError
        Naming ``what``, the path and the folder it must stay in.
    """
    b = Path(base)
    p = b / Path(path)
    if allow_outside:
        return p
    rb, rp = b.resolve(), p.resolve()
    if rp != rb and rb not in rp.parents:
        raise RendererError(f"{what}: {str(path)!r} leads outside {str(b) or '.'!r} (to {str(rp)!r}); "
                            f"{OUTSIDE_HINT}")
    return p


def check_int(value: object, what: str, lo: int = 1, hi: int | None = None) -> int:
    """``value`` as an int in ``[lo, hi]``; ``bool``, floats (even 2.0) and strings are refused."""
    rng = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
    if isinstance(value, bool) or not isinstance(value, int):
        raise RendererError(f"{what}: expected an integer {rng}, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        raise RendererError(f"{what}: expected an integer {rng}, got {value}")
    return value


def check_choice(value: object, what: str, choices: tuple | list) -> str:
    """``value`` as one of ``choices`` (strings)."""
    if not isinstance(value, str) or value not in choices:
        raise RendererError(f"{what}: expected one of {', '.join(map(str, choices))}, got {value!r}")
    return value
