"""Progress: a tqdm bar (percent, ETA) only on a terminal; plain one-line records, never carriage returns, in logs."""

import fcntl
import io
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest

from renderer.pipeline.progress import Progress, Ticker, format_seconds

ROOT = Path(__file__).resolve().parent.parent


def test_records_in_a_log_are_plain_lines_every_tenth():
    log = io.StringIO()
    with Progress(100, "tiles", stream=log) as p:
        for _ in range(100):
            p.update()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and "\x1b" not in log.getvalue()
    assert len(lines) == 11, lines  # 1/100 (an early ETA), 10/100, ..., 100/100
    assert lines[0].startswith("tiles 1/100 (1%), ") and lines[1].startswith("tiles 10/100 (10%), ")
    assert "ETA" in lines[1]
    assert lines[-1].startswith("tiles 100/100 (100%), ") and "ETA" not in lines[-1]


def test_tag_counts_percent_and_eta_and_quiet_prints_nothing():
    log = io.StringIO()
    p = Progress(4, "pairs", records=False, stream=log)
    assert p.tag() == "[0/4   0%]"
    p.update()
    assert p.tag().startswith("[1/4  25%, ETA ") and log.getvalue() == ""
    q = Progress(3, "tiles", enabled=False, stream=log)
    q.update(3)
    assert log.getvalue() == ""
    assert format_seconds(5) == "5.0 s" and format_seconds(125) == "2 min 05 s" and format_seconds(7380) == "2 h 03 min"


def _on_a_terminal(code: str, columns: int = 100) -> str:
    """Run ``code`` with stderr on a pseudo-terminal; returns what the terminal got (the slave end stays open
    here until the child is done, so nothing written is lost; tqdm's output is far below the pty buffer)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))  # 100 columns, as a terminal has
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", code], stderr=slave, stdout=subprocess.DEVNULL, env=env,
                          timeout=60)
    assert proc.returncode == 0
    os.set_blocking(master, False)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except (BlockingIOError, OSError):
            break
        if not data:
            break
        chunks.append(data)
    os.close(slave)
    os.close(master)
    return b"".join(chunks).decode(errors="replace")


def test_a_terminal_gets_a_tqdm_bar_with_percent():
    out = _on_a_terminal("import time\nfrom renderer.pipeline.progress import Progress\n"
                         "with Progress(4, 'tiles') as p:\n"
                         "    for _ in range(4):\n        time.sleep(0.05); p.update()\n")
    assert "%|" in out and "/4" in out and "tiles" in out, out  # tqdm's "tiles:  50%|#####     | 2/4 [...]"
    assert "tiles 4/4 (100%)" not in out  # no log records on a terminal


def test_a_terminal_of_zero_columns_gets_plain_lines():
    """``script -q -c ... /dev/null`` gives a terminal that reports 0 columns: tqdm drew nothing there (a
    166 s render showed no progress at all); the records of a log are written instead."""
    code = ("from renderer.pipeline.progress import Progress\n"
            "with Progress(4, 'tiles') as p:\n    for _ in range(4):\n        p.update()\n")
    out = _on_a_terminal(code, columns=0)
    assert "tiles 4/4 (100%" in out and "%|" not in out, out
    assert "%|" in _on_a_terminal(code, columns=80)  # the same code on a real terminal width: the bar


def test_ticker_shows_elapsed_only_on_a_terminal():
    err = io.StringIO()
    with Ticker("render x", stream=err) as t:
        pass
    assert err.getvalue() == "" and t.seconds >= 0
    out = _on_a_terminal("import time\nfrom renderer.pipeline.progress import Ticker\n"
                         "with Ticker('render box'):\n    time.sleep(1.2)\n")
    assert "render box ... 00:0" in out, out


@pytest.mark.parametrize("quiet", [False, True])
def test_tiled_render_in_a_pipe_logs_lines_not_carriage_returns(tmp_path, quiet):
    args = [sys.executable, "-m", "renderer.cli", "render", "cornell-box", "--camera", "pinhole", "--width", "40",
            "--height", "20", "--spp", "1", "--tile", "10", "--out", str(tmp_path / "t.exr")]
    r = subprocess.run(args + (["--quiet"] if quiet else []), capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("tiles ")]
    if quiet:
        assert lines == []
    else:
        assert lines[-1].startswith("tiles 8/8 (100%)") and len(lines) == 8, r.stderr  # 8 tiles: one line each


def test_a_resumed_job_counts_on_from_what_was_done():
    log = io.StringIO()
    p = Progress(12, "pairs", records=False, stream=log, initial=7)
    assert p.tag() == "[7/12  58%]"  # no ETA before this run's first item
    p.update()
    assert p.tag().startswith("[8/12  67%, ETA ")
    assert Progress(3, "pairs", records=False, stream=log, initial=9).n == 3  # never past the total
