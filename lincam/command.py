"""The ``lincam`` command's entry point (``[project.scripts]``, ``python -m lincam``), light so that it imports in
milliseconds: a Ctrl-C during start-up, while NumPy, Mitsuba and Dr.Jit import (the first ~0.5 s), ends the
command with one line ``lincam: interrupted`` and exit status 130, as a Ctrl-C later does (see
:func:`renderer.cli.main`), never with a traceback of the import machinery.

The interrupt is held back until the imports are done (a ``KeyboardInterrupt`` raised inside Dr.Jit's
extension initialization turns into an ``ImportError``), then honoured before any work.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence
from typing import Any

__all__ = ["main", "EXIT_INTERRUPTED"]

EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Import the renderer's command line and run it (see :func:`renderer.cli.main`)."""
    pressed: list[int] = []

    def hold(signum: int, frame: Any) -> None:
        pressed.append(signum)

    try:
        previous = signal.signal(signal.SIGINT, hold)
    except ValueError:  # not the main thread: nothing to hold back
        previous = None
    try:
        from renderer.cli import main as cli_main  # heavy: Mitsuba and Dr.Jit, the part a Ctrl-C may hit
    except KeyboardInterrupt:  # a Ctrl-C before the handler above was in place
        pressed.append(signal.SIGINT)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
    if pressed:
        print("lincam: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return cli_main(argv)
