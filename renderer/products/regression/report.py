"""``pytest --lincam-report DIR``: one HTML page of every image comparison of a pytest run."""

from __future__ import annotations

import html
import re
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from cameras.atomic import write_text_atomic

from ...pipeline.imageio import write_png
from .compare import heatmap

__all__ = ["write_report", "REPORT_MARK"]

#: The first line of every page :func:`write_report` writes; an ``index.html`` without it is never replaced.
REPORT_MARK = "<!-- lincam pytest report -->"
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def write_report(out: Path, records: list[dict[str, Any]]) -> Path | None:
    """Write ``out/index.html``: a summary (n passed / failed), then one row per comparison: the test id,
    PASS/FAIL, the statistic and its thresholds, what differs in the headers, the FLIP mean (when the record has
    one), the test | reference | |z| picture and the colour bar of its heat map with numbers. The pictures are
    copied into ``out`` as ``lincam-<k>-<test>.png``. An existing ``index.html`` that this function did not
    write is left alone (returns None, with a warning on stderr)."""
    out.mkdir(parents=True, exist_ok=True)
    page = out / "index.html"
    if page.exists():
        try:
            ours = page.is_file() and page.read_text(errors="replace").startswith(REPORT_MARK)
        except OSError:
            ours = False
        if not ours:
            print(f"lincam: {page} exists and was not written by lincam; report not written", file=sys.stderr)
            return None
    n_fail = sum(1 for r in records if not r["same"])
    parts = [REPORT_MARK, "<!doctype html><meta charset=utf-8><title>lincam image comparisons</title>",
             "<style>body{font-family:sans-serif;background:#222;color:#ddd}img.cmp{image-rendering:pixelated;"
             "max-width:900px}td,th{padding:6px;vertical-align:top;text-align:left}th{border-bottom:1px solid #666}"
             ".bad{color:#f66}.ok{color:#6d6}.cb{width:256px;height:12px;vertical-align:middle}</style>",
             "<h1>lincam image comparisons</h1>",
             f"<p class={'bad' if n_fail else 'ok'}><b>{len(records)} comparison(s): {len(records) - n_fail} "
             f"passed, {n_fail} failed</b></p>",
             "<table><tr><th>test</th><th>result</th><th>test | reference | |z| (colour bar below the heat map)"
             "</th></tr>"]
    for k, r in enumerate(records):
        name = f"lincam-{k:04d}-{_UNSAFE.sub('_', r['test'])[-80:]}.png"
        pic = Path(r["picture"])
        img = ""
        if pic.is_file():
            shutil.copyfile(pic, out / name)
            img = f"<img class=cmp src='{html.escape(name)}'>"
        cb = f"lincam-{k:04d}-colorbar.png"
        write_png(out / cb, heatmap(np.tile(np.linspace(0.0, 1.0, 256)[None, :], (12, 1)), 1.0), linear=False)
        vmax = float(r["vmax"])
        scale = (f"|z|: 0 <img class=cb src='{cb}' alt='colour bar'> {vmax:.2f} "
                 f"(red {vmax / 3:.2f}, yellow {2 * vmax / 3:.2f})")
        thr = ", ".join(f"{key} {v:.3g}" for key, v in r.get("thresholds", {}).items())
        diffs = ("<br><span class=bad>settings differ: " + html.escape("; ".join(r["settings_differ"])) + "</span>"
                 if r.get("settings_differ") else "")
        flip = ("" if r.get("flip") is None else
                f"<br>FLIP (HDR, not part of the verdict): mean {float(r['flip']):.4f}")
        cls, verdict = ("ok", "PASS") if r["same"] else ("bad", "FAIL")
        parts.append(f"<tr><td><b>{html.escape(r['test'])}</b><br>reference {html.escape(r['reference'])}</td>"
                     f"<td class={cls}><b>{verdict}</b><br>{html.escape(r['summary'])}<br>thresholds: "
                     f"{html.escape(thr)}{diffs}{flip}</td><td>{img}<br>{scale}</td></tr>")
    parts.append("</table>")
    write_text_atomic(page, "\n".join(parts) + "\n")
    return page
