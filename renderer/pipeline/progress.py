"""Progress of long jobs: a tqdm bar (percent, ETA) on a terminal, plain one-line records in logs."""

from __future__ import annotations

import os
import sys
import threading
import time
from typing import Any

__all__ = ["Progress", "Ticker", "is_terminal", "format_seconds", "MIN_COLUMNS"]


#: Fewest columns a bar is drawn in; a terminal that reports fewer (``script`` and some CI runners report 0)
#: gets the plain one-line records a log gets.
MIN_COLUMNS = 20


def is_terminal(stream: Any) -> bool:
    """Whether ``stream`` is an interactive terminal at least :data:`MIN_COLUMNS` wide (a bar is drawn only
    there; elsewhere progress is plain lines)."""
    try:
        if not stream.isatty():
            return False
        return os.get_terminal_size(stream.fileno()).columns >= MIN_COLUMNS
    except (AttributeError, ValueError, OSError):
        return False


def format_seconds(s: float) -> str:
    """``12.3 s``, ``4 min 05 s`` or ``2 h 03 min``."""
    if s < 60:
        return f"{s:.1f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


class Progress:
    """Progress of ``total`` items (tiles, pairs, frames, cases, renders).

    On a terminal (``stream``, default stderr, is a TTY) and ``enabled``: a tqdm bar with percent, count,
    elapsed time and ETA, removed when done. Elsewhere (a log, a pipe) nothing but plain lines: with
    ``records`` one line per update, throttled to the first, about every tenth of the job and the last, e.g.
    ``tiles 30/100 (30%), 4.1 s elapsed, ETA 9.6 s``; without, callers print their own records and may
    prefix them with :meth:`tag` (``[3/20 15%, ETA 12.0 s]``). :meth:`write` prints a line above the bar.

    Parameters
    ----------
    total : int
        Number of items.
    desc : str
        What is counted (``"tiles"``, ``"pairs"``, ...).
    enabled : bool
        False (``--quiet``): no bar and no records.
    records : bool
        Write the throttled one-line records when there is no terminal.
    stream : text stream, optional
        Where the bar and records go (default ``sys.stderr``).
    initial : int, optional
        Items done before (a resumed job): the count starts there, the ETA from this run's rate.
    """

    def __init__(self, total: int, desc: str, *, enabled: bool = True, records: bool = True,
                 stream: Any = None, initial: int = 0) -> None:
        self.total = max(int(total), 0)
        self.desc = desc
        self.n0 = min(max(int(initial), 0), self.total)
        self.n = self.n0
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.records = records and enabled
        self.t0 = time.perf_counter()
        self._next_record = 0
        self.bar = None
        if enabled and is_terminal(self.stream):
            from tqdm import tqdm  # deferred: loaded only when a bar is drawn on a terminal

            self.bar = tqdm(total=self.total, initial=self.n0, desc=desc, unit=desc.rstrip("s") or "item",
                            file=self.stream, leave=False, dynamic_ncols=True)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def eta(self) -> float | None:
        """Seconds left at the mean rate so far (None before the first item)."""
        if self.n <= self.n0:
            return None
        return self.elapsed / (self.n - self.n0) * max(self.total - self.n, 0)

    def tag(self) -> str:
        """``[n/total pct%, ETA t]`` for a caller's own record line."""
        pct = 100.0 * self.n / self.total if self.total else 100.0
        eta = None if self.n >= self.total else self.eta()
        return f"[{self.n}/{self.total} {pct:3.0f}%{'' if eta is None else ', ETA ' + format_seconds(eta)}]"

    def update(self, k: int = 1) -> None:
        self.n += k
        if self.bar is not None:
            self.bar.update(k)
        elif self.records:
            step = max(self.total // 10, 1)
            if self.n >= self._next_record or self.n >= self.total:
                self._next_record = (self.n // step + 1) * step
                pct = 100.0 * self.n / self.total if self.total else 100.0
                eta = self.eta()
                print(f"{self.desc} {self.n}/{self.total} ({pct:.0f}%), {format_seconds(self.elapsed)} elapsed"
                      + ("" if eta is None or self.n >= self.total else f", ETA {format_seconds(eta)}"),
                      file=self.stream, flush=True)

    def write(self, msg: str, file: Any = None) -> None:
        """Print ``msg`` (to ``file``, default stdout) without breaking the bar."""
        file = file or sys.stdout
        if self.bar is not None:
            from tqdm import tqdm  # deferred: loaded only when a bar is drawn on a terminal

            tqdm.write(msg, file=file)
        else:
            print(msg, file=file, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class Ticker:
    """Elapsed time of a one-pass render on a terminal (a tqdm status line refreshed twice a second: one
    kernel renders all its samples, so there is no count; long renders run in sample passes and use
    :class:`Progress`). Nothing when stderr is not a TTY."""

    def __init__(self, label: str, enabled: bool | None = None, stream: Any = None) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = (enabled is not False) and is_terminal(self.stream)
        self._stop = threading.Event()
        self.seconds = 0.0

    def __enter__(self) -> Ticker:
        self.t0 = time.perf_counter()
        if self.enabled:
            from tqdm import tqdm  # deferred: loaded only when a bar is drawn on a terminal

            self._bar = tqdm(total=None, desc=self.label, file=self.stream, leave=False,
                             bar_format="{desc} ... {elapsed}")
            self._thread = threading.Thread(target=self._run, daemon=True)
            self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            self._bar.refresh()

    def __exit__(self, *exc: Any) -> None:
        self.seconds = time.perf_counter() - self.t0
        self._stop.set()
        if self.enabled:
            self._thread.join()
            self._bar.close()
