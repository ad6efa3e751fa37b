"""Checks before work starts: sizes, sample counts and seeds against memory and Mitsuba's limits; output paths
against the folder they belong in."""

from __future__ import annotations

import os
from pathlib import Path

from cameras.safeio import file_kind

from ..errors import RendererError

__all__ = ["SEED_MAX", "MAX_SAMPLES", "BYTES_PER_PIXEL", "available_memory", "check_seed",
           "check_render_size", "format_bytes", "check_inside", "check_int", "check_choice", "OUTSIDE_HINT"]

OUTSIDE_HINT = "pass --allow-outside to write there anyway"

#: Mitsuba seeds are 32-bit unsigned integers.
SEED_MAX = 2**32 - 1
#: More than 2^32 samples (``spp * width * height``) make Mitsuba split the render into passes, which fails in
#: the AD variants lincam uses (a ``RuntimeError`` after the warning "exceeds the upper limit of 2^32").
MAX_SAMPLES = 2**32
#: An estimate of the memory one pixel costs in a render or a check (film with AOVs, the developed bitmap,
#: the NumPy copies, the hit points of ``check``): 3 colour + weight + up to 10 AOV channels in float32,
#: twice, plus float64 copies. The samples themselves cost no memory per sample (measured: a 320x240 render
#: peaks at the same resident size at 16 and 256 spp), so only their count is bounded.
BYTES_PER_PIXEL = 256


def format_bytes(n: float) -> str:
    """``n`` bytes in words: ``1.5 GiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


def available_memory() -> int:
    """Bytes of memory this process may still use: psutil's available memory (``MemAvailable`` on Linux),
    bounded by the cgroup v2/v1 limit, which psutil does not read (a container's limit is not the machine's)."""
    import psutil  # deferred: 25 ms, only a size check needs it

    try:
        avail = int(psutil.virtual_memory().available)
    except (OSError, RuntimeError, AttributeError):  # an unreadable /proc: no bound from the machine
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

    Needs ``spp * W * H < 2^32`` (:data:`MAX_SAMPLES`) and the memory estimate
    ``factor * W * H * BYTES_PER_PIXEL`` bytes below :func:`available_memory`.

    Raises
    ------
    RendererError
        Naming the size, the estimate and the memory available.
    """
    W, H, n = int(width), int(height), int(spp)
    samples = W * H * n
    if samples >= MAX_SAMPLES:  # Mitsuba counts samples (and spp) in 32-bit unsigned integers
        raise RendererError(f"{what} {W}x{H} at {n} spp: {samples:.3g} samples in one pass, not below Mitsuba's "
                            f"limit of 2^32 ({MAX_SAMPLES}); lower --spp or the size")
    need = factor * W * H * BYTES_PER_PIXEL
    have = available_memory()
    if need > have:
        raise RendererError(f"{what} {W}x{H} needs about {format_bytes(need)} of memory; {format_bytes(have)} "
                            "available")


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


def check_out_folder(path: str | os.PathLike, what: str) -> Path:
    """``path`` as a Path when it is a folder or does not exist yet; else :class:`RendererError` in one line
    (before any work: a file, device or FIFO where an output folder goes)."""
    p = Path(path)
    if str(path) == "":
        raise RendererError(f"`{what}`: expected a folder name, got ''")
    if (p.exists() or p.is_symlink()) and not p.is_dir():
        raise RendererError(f"`{what}`: {p} is {file_kind(os.lstat(p).st_mode)}, not a folder (the outputs go into "
                            "a folder)")
    return p

