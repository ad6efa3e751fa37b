"""Shared pieces of the ``lincam`` command line: exit statuses, the one-line user error, argument types."""

from __future__ import annotations

import argparse
import math
from typing import Any

import cameras

from ..pipeline.limits import SEED_MAX, check_render_size
from ..pipeline.scene import SceneSource

__all__ = ["EXIT_FAILED", "EXIT_USAGE", "EXIT_INTERNAL", "EXIT_INTERRUPTED", "VERDICT_COMMANDS", "CLIError",
           "check_executor_options"]

EXIT_FAILED = 1  # an output could not be written (full disk, read-only folder, ...), or a verdict "no"
EXIT_USAGE = 2  # bad input: invalid arguments or files; also every error of the verdict commands below
EXIT_INTERNAL = 70  # a bug in lincam (EX_SOFTWARE); LINCAM_DEBUG=1 shows the traceback
EXIT_INTERRUPTED = 130
#: Commands whose exit status 1 is a verdict (different, check failed): any error there exits 2.
VERDICT_COMMANDS = ("compare", "regress", "check")


class CLIError(Exception):
    """A user error the CLI reports in one line (exit status 2)."""


def check_executor_options(args: argparse.Namespace) -> None:
    """``--address``, ``--workers`` and ``--gpus`` configure Ray: refused, in one line, without ``--executor ray``
    (they would be ignored silently)."""
    if getattr(args, "executor", None) == "ray":
        return
    for flag, value, default in (("--address", getattr(args, "address", None), None),
                                 ("--workers", getattr(args, "workers", None), None),
                                 ("--gpus", getattr(args, "gpus", 0.0), 0.0)):
        if value != default:
            raise CLIError(f"{flag}: only used with --executor ray (without it the work runs in this process); "
                           f"got {flag} {value} alone")


def _csv(text: str) -> tuple[str, ...]:
    return tuple(t.strip() for t in text.split(",") if t.strip())


def _floats(text: str) -> tuple[float, ...]:
    items = [t.strip() for t in text.split(",")]
    try:
        v = tuple(float(t) for t in items)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated finite numbers, got {text!r}") from None
    if not all(math.isfinite(x) and abs(x) <= MAX_NUMBER for x in v):
        raise argparse.ArgumentTypeError(f"expected comma-separated finite numbers (magnitude at most "
                                         f"{MAX_NUMBER:g}), got {text!r}")
    return v


def _kind_pairs_arg(text: str) -> tuple[tuple[str, ...], ...]:
    pairs = tuple(tuple(k.strip() for k in t.split("/")) for t in text.split(",") if t.strip())
    if not pairs or any(len(p) != 2 or not all(p) for p in pairs):
        raise argparse.ArgumentTypeError(f"expected ordered pairs KIND/KIND, comma-separated (e.g. "
                                         f"two-slit/pencil,pinhole/pinhole), got {text!r}")
    return pairs


def _integer(lo: int, what: str, hi: int | None = None):  # noqa: ANN202 - an argparse type factory
    """An argparse type: an integer in ``[lo, hi]``, the error saying ``expected {what}``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"expected {what}, got {v}")
        return v

    return parse


_positive = _integer(1, "a positive integer")
_nonneg = _integer(0, "an integer >= 0")
#: An image side: Mitsuba's film sizes are 32-bit (a larger one is refused here, before any arithmetic on it).
_size = _integer(1, "a positive integer of at most 2^31 - 1", hi=2**31 - 1)
#: Mitsuba's ``max_depth``: -1 (no limit) or a depth, a 32-bit integer.
_max_depth = _integer(-1, "-1 (no limit) or an integer in [0, 2^31 - 1]", hi=2**31 - 1)


def _param(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE (a $NAME of the XML scene), got {text!r}")
    return name.strip(), value


def _params(args: argparse.Namespace) -> dict[str, str] | None:
    return dict(args.param) if getattr(args, "param", None) else None


def _scene_args(sp: argparse.ArgumentParser) -> None:
    """--sensor-index and --param, for commands that take a Mitsuba XML scene."""
    sp.add_argument("--sensor-index", type=_nonneg, default=0, metavar="N",
                    help="XML scenes: which of the scene's sensors gives the view, film, filter and sampler "
                         "(default 0, as mi.render)")
    sp.add_argument("--param", "-D", type=_param, action="append", default=None, metavar="NAME=VALUE",
                    help="XML scenes: a $NAME substitution (as mi.load_file's keyword arguments); repeatable")


def _csv_nonempty(text: str) -> tuple[str, ...]:
    items = [t.strip() for t in text.split(",")]
    if not any(items):
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    if not all(items):  # `random,` or `a,,b`: a name left out by mistake
        raise argparse.ArgumentTypeError(f"expected comma-separated names without an empty one, got {text!r}")
    return tuple(items)


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, {SEED_MAX}], got {text!r}") from None
    if not 0 <= v <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, {SEED_MAX}], got {v}")
    return v


#: Largest magnitude of a number on the command line: Mitsuba renders in float32, and products of numbers
#: beyond this overflow or lose every digit (1e300 gave overflow warnings and garbage images).
MAX_NUMBER = 1e15


def _number(lo: float = -MAX_NUMBER, hi: float = MAX_NUMBER, *, lo_open: bool = False, hi_open: bool = False,
            nonzero: bool = False):  # noqa: ANN202 - an argparse type factory
    """An argparse type: a finite float in the interval [lo, hi] (ends open when asked; default +-1e15)."""
    lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
    what = f"a finite number in {lb}{lo:g}, {hi:g}{rb}" + (", not 0" if nonzero else "")

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if (not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi)
                or (nonzero and v == 0)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return parse


_UNIT = _number(0.0, 1.0, lo_open=True, hi_open=True)
_POSITIVE_NUMBER = _number(0.0, lo_open=True)
_NONNEGATIVE = _number(0.0)
_FINITE = _number()
_ANGLE = _number(0.0, 180.0, lo_open=True, hi_open=True)


def _camera_arg(value: str, scene: SceneSource, width: int | None, height: int | None,
                spp: int = 1) -> cameras.LinearCamera:
    """A camera file, or a camera kind name (placed at the scene's default view:
    :meth:`~renderer.pipeline.scene.SceneSource.camera`); its size is checked against memory before anything is
    rendered."""
    if width and height:
        check_render_size(width, height, spp, what="--width/--height")
    cam = scene.camera(value, width, height)
    check_render_size(cam.width, cam.height, spp, what=f"camera {value!r}")
    return cam


class _GridAction(argparse.Action):
    """``--grid NX,NY`` (as its help and default print it) or ``--grid NX NY``: two positive integers."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        parts = [t for v in values for t in v.split(",") if t.strip()]
        if len(parts) != 2:
            raise argparse.ArgumentError(self, f"expected NX,NY (two positive integers), got {' '.join(values)!r}")
        try:
            grid = tuple(_positive(t) for t in parts)
        except argparse.ArgumentTypeError as e:
            raise argparse.ArgumentError(self, f"expected NX,NY (two positive integers): {e}") from None
        setattr(namespace, self.dest, grid)


def _vec(text: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,z, got {text!r}") from None
    if len(v) != 3 or not all(math.isfinite(x) and abs(x) <= MAX_NUMBER for x in v):
        raise argparse.ArgumentTypeError(f"expected three comma-separated finite numbers of magnitude at most "
                                         f"{MAX_NUMBER:g}, got {text!r}")
    return v  # type: ignore[return-value]
