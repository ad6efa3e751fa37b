"""`lincam regress`: render a suite of cases, compare each with its reference, print a table, write HTML."""

from __future__ import annotations

import dataclasses
import html
import json
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
from cameras.camfile import read_data_file, write_text_atomic

from ...errors import ImageIOError, RendererError
from ...pipeline.imageio import write_exr, write_png
from ...pipeline.limits import (
    SEED_MAX,
    check_choice,
    check_inside,
    check_int,
    check_out_folder,
    check_render_size,
)
from ...pipeline.progress import Progress
from ...pipeline.render import DEFAULT_FILTER, DEFAULT_SAMPLER, film_channels, load_scene, resolve_camera
from ...plugins.variants import set_variant
from .compare import (
    CRITERIA,
    DEFAULT_ALPHA,
    DEFAULT_CRITERION,
    CompareResult,
    Image,
    compare,
    comparison_picture,
    heatmap,
    load_image,
    settings_differences,
)
from .references import render_reference, write_reference
from .stats import RGB_TO_XYZ

__all__ = ["Case", "CaseSettings", "load_suite", "render_case", "run_suite", "update_reference", "DEFAULTS"]

#: Settings a suite's ``[defaults]`` table (or each case) may override.
DEFAULTS: dict[str, Any] = {"spp": 1024, "ref_spp": 16384, "seed": 7, "ref_seed": 12345, "width": 40, "height": 30,
                            "alpha": DEFAULT_ALPHA, "criterion": DEFAULT_CRITERION}
_CASE_KEYS = {"name", "scene", "camera", "reference"} | set(DEFAULTS)
#: Case names the report's own files use (its colour bar, ``colorbar.png``: a case names its image ``NAME.png``).
RESERVED_NAMES = ("colorbar",)
_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,127}")


def _check_settings(s: dict[str, Any], where: str) -> None:
    """Types and ranges of a case's settings (refused before anything renders)."""
    for k in ("spp", "ref_spp", "width", "height"):
        check_int(s[k], f"{where}: `{k}`")
    for k in ("seed", "ref_seed"):
        check_int(s[k], f"{where}: `{k}`", 0, SEED_MAX)
    a = s["alpha"]
    if isinstance(a, bool) or not isinstance(a, int | float) or not 0 < a < 1:
        raise RendererError(f"{where}: `alpha`: expected a significance level in (0, 1), got {a!r}")
    check_choice(s["criterion"], f"{where}: `criterion`", CRITERIA)
    check_render_size(s["width"], s["height"], max(s["spp"], s["ref_spp"]), what=f"{where}:")


@dataclass(frozen=True)
class CaseSettings:
    """A case's settings (:data:`DEFAULTS` overridden by the suite's ``[defaults]`` and the case), validated once
    (:meth:`from_table`). Read as a mapping too (``settings["spp"]``, ``dict(settings)``: the keys in
    :data:`DEFAULTS`' order), which is what reports and headers record."""

    spp: int = DEFAULTS["spp"]
    ref_spp: int = DEFAULTS["ref_spp"]
    seed: int = DEFAULTS["seed"]
    ref_seed: int = DEFAULTS["ref_seed"]
    width: int = DEFAULTS["width"]
    height: int = DEFAULTS["height"]
    alpha: float = DEFAULTS["alpha"]
    criterion: str = DEFAULTS["criterion"]

    @classmethod
    def from_table(cls, table: dict[str, Any], where: str = "case") -> CaseSettings:
        """The settings of ``table`` over :data:`DEFAULTS`, refused in one line (naming ``where`` and the key)
        when a key is unknown or a value has the wrong type or range."""
        unknown = set(table) - set(DEFAULTS)
        if unknown:
            raise RendererError(f"{where}: unknown setting(s) {sorted(unknown)}; valid: {sorted(DEFAULTS)}")
        s = dict(DEFAULTS, **table)
        _check_settings(s, where)
        return cls(**s)

    def keys(self) -> list[str]:
        return list(DEFAULTS)

    def __getitem__(self, key: str) -> Any:
        if key not in DEFAULTS:
            raise KeyError(key)
        return getattr(self, key)


@dataclass
class Case:
    """One regression case: a scene, a camera (file or kind name), settings and the reference path."""

    name: str
    scene: str
    camera: Any  # a camera file path, a kind name, or a cameras.LinearCamera
    reference: Path
    settings: CaseSettings = field(default_factory=CaseSettings)

    def __post_init__(self) -> None:
        if not isinstance(self.settings, CaseSettings):  # a table of settings: validated once, here
            self.settings = CaseSettings.from_table(dict(self.settings), f"case {self.name!r}")

    def camera_object(self) -> Any:
        w, h = int(self.settings["width"]), int(self.settings["height"])
        if isinstance(self.camera, cameras.LinearCamera):
            return self.camera if (self.camera.width, self.camera.height) == (w, h) else self.camera.with_size(w, h)
        return resolve_camera(self.camera, self.scene, w, h)


def load_suite(path: str | Path) -> list[Case]:
    """Read a suite TOML: an optional ``[defaults]`` table and ``[[case]]`` entries (name, scene, camera,
    reference; paths relative to the suite file)."""
    p = Path(path)
    if p.suffix.lower() != ".toml":
        raise RendererError(f"suite {str(p)!r}: expected a .toml file")
    data = read_data_file(p, "suite", RendererError)
    if not isinstance(data.get("defaults", {}), dict) or not isinstance(data.get("case", []), list):
        raise RendererError(f"suite {p}: expected a [defaults] table and [[case]] tables")
    defaults = dict(DEFAULTS)
    unknown = set(data.get("defaults", {})) - set(DEFAULTS)
    if unknown:
        raise RendererError(f"suite {p}: unknown key(s) {sorted(unknown)} in [defaults]; valid: {sorted(DEFAULTS)}")
    defaults.update(data.get("defaults", {}))
    _check_settings(defaults, f"suite {p}: [defaults]")
    cases = []
    names: set[str] = set()
    for i, c in enumerate(data.get("case", [])):
        if not isinstance(c, dict):
            raise RendererError(f"suite {p}: case #{i + 1} is not a table")
        missing = [k for k in ("name", "scene", "camera", "reference") if k not in c]
        if missing:
            raise RendererError(f"suite {p}: case #{i + 1} lacks {', '.join(missing)}")
        for k in ("name", "scene", "camera", "reference"):
            if not isinstance(c[k], str) or not c[k].strip():
                raise RendererError(f"suite {p}: case #{i + 1}: `{k}`: expected a non-empty string, got {c[k]!r}")
        unknown = set(c) - _CASE_KEYS
        if unknown:
            raise RendererError(f"suite {p}: case {c['name']!r}: unknown key(s) {sorted(unknown)}")
        if not _NAME.fullmatch(c["name"]):
            raise RendererError(f"suite {p}: case #{i + 1}: `name`: expected letters, digits, '.', '_' or '-' (not "
                                f"starting with '.'; it names the report image), got {c['name']!r}")
        if c["name"].lower() in RESERVED_NAMES:
            raise RendererError(f"suite {p}: case #{i + 1}: `name` {c['name']!r} is the report's own "
                                f"{c['name'].lower()}.png; choose another name")
        if c["name"] in names:
            raise RendererError(f"suite {p}: case #{i + 1}: `name` {c['name']!r} is used twice")
        names.add(c["name"])
        if Path(c["reference"]).suffix.lower() != ".exr":
            raise RendererError(f"suite {p}: case {c['name']!r}: `reference`: expected an .exr file, got "
                                f"{c['reference']!r}")
        settings = dict(defaults)
        settings.update({k: v for k, v in c.items() if k in DEFAULTS})
        settings = CaseSettings.from_table(settings, f"suite {p}: case {c['name']!r}")
        scene = c["scene"]
        if (p.parent / scene).exists():
            scene = str(p.parent / scene)
        camera = c["camera"]
        if (p.parent / camera).exists():
            camera = str(p.parent / camera)
        cases.append(Case(c["name"], scene, camera, p.parent / c["reference"], settings))
    if not cases:
        raise RendererError(f"suite {p}: no [[case]] entries")
    return cases


def render_case(case: Case, spp: int | None = None, seed: int | None = None) -> np.ndarray:
    """The case's RGB image (lincam's default box filter and independent sampler, so pixels are independent
    estimates)."""
    cam = case.camera_object()
    n = int(spp or case.settings["spp"])
    s = int(case.settings["seed"] if seed is None else seed)
    # lincam's defaults, box filter and independent samples: the z-test's assumptions (an XML scene's own
    # filter and sampler are replaced)
    sc = load_scene(case.scene, cam, spp=n, seed=s, rfilter={"type": DEFAULT_FILTER}, sampler=DEFAULT_SAMPLER)
    mi.render(sc, spp=n, seed=s)
    return film_channels(sc.sensors()[0].film())["rgb"]


def case_meta(case: Case, cam: cameras.LinearCamera, variant: str) -> dict[str, str]:
    """The header of a case's test render (:func:`render_case`): camera, spp and settings as a render records
    them (box filter, independent sampler), for :func:`~renderer.products.regression.compare.settings_differences`
    against the reference's."""
    n = int(case.settings["spp"])
    settings = {"scene": case.scene, "spp": n, "seed": int(case.settings["seed"]), "variant": variant,
                "film": {"type": "hdrfilm", "rfilter": {"type": DEFAULT_FILTER}},
                "sampler": {"type": DEFAULT_SAMPLER, "sample_count": n}}
    return {"camera": json.dumps(cam.to_dict()), "spp": str(n), "settings": json.dumps(settings)}


def update_reference(case: Case) -> Path:
    """Render the case's mean, per-sample variance and third moment
    (:func:`~renderer.products.regression.references.render_reference`) and write the reference atomically."""
    cam = case.camera_object()
    mean, var, m3 = render_reference(case.scene, cam, int(case.settings["ref_spp"]),
                                     seed=int(case.settings["ref_seed"]))

    n = int(case.settings["ref_spp"])
    settings = {"scene": case.scene, "spp": n, "seed": int(case.settings["ref_seed"]), "variant": mi.variant(),
                "integrator": {"type": "moment"}, "film": {"type": "hdrfilm", "rfilter": {"type": DEFAULT_FILTER}},
                "sampler": {"type": DEFAULT_SAMPLER, "sample_count": n}, "reference": "mean/variance/m3"}
    write_reference(case.reference, mean, var, {"camera": json.dumps(cam.to_dict()), "spp": str(n),
                                                "scene": case.scene, "settings": json.dumps(settings)}, m3=m3)
    return case.reference


def run_suite(path: str | Path, *, update: bool = False, report_dir: str | Path | None = None,
              stream: Any = None, allow_outside: bool = False) -> int:
    """Run (or, with ``update``, regenerate) a suite. Exit status: 0 all same, 1 some different,
    2 unusable input (a missing or unreadable reference, a size mismatch).

    With ``update`` every reference must lie inside the suite's folder (no ``..``, absolute paths or links
    leading out) unless ``allow_outside``; report images are named after the (validated) case names.
    """
    stream = stream or sys.stdout
    cases = load_suite(path)
    if update:
        for c in cases:
            check_inside(Path(path).parent, c.reference, f"suite {path}: case {c.name!r}: `reference`",
                         allow_outside=allow_outside)
    set_variant(None)

    if update:
        with Progress(len(cases), "references", records=False) as bar:
            for c in cases:
                existed = c.reference.exists()
                path = update_reference(c)
                bar.update()
                bar.write(f"{bar.tag()} {'updated' if existed else 'created'} {path}  ({c.name}, "
                          f"{c.settings['ref_spp']} spp)", file=stream)
        return 0
    out = check_out_folder(report_dir if report_dir else Path(path).parent / "regress-report", "--report")
    rows: list[tuple[Case, CompareResult | None, str]] = []
    status = 0
    with Progress(len(cases), "cases", records=False) as bar:
        for c in cases:
            res, msg = _run_case(c, out)
            rows.append((c, res, msg))
            status = max(status, 2 if res is None else (0 if res.same else 1))
            bar.update()
            verdict = "unusable" if res is None else ("same" if res.same else "DIFFERENT")
            bar.write(f"{bar.tag()} {c.name}: {verdict}", file=stream)
    print(f"\n{'case':24s} {'result':10s} details", file=stream)
    for c, res, msg in rows:
        verdict = "unusable" if res is None else ("same" if res.same else "DIFFERENT")
        print(f"{c.name:24s} {verdict:10s} {msg}", file=stream)
    _write_html(out / "index.html", rows, out)
    _forget_old_cases(out, [c.name for c in cases])
    print(f"\nreport: {out / 'index.html'}", file=stream)
    return status


#: The report folder's record of the case files it holds (so that a later run removes those of cases it no longer
#: has: the index lists only the current ones).
REPORT_RECORD = "regress-cases.json"


def _forget_old_cases(out: Path, names: list[str]) -> None:
    """Remove ``<case>.png`` / ``<case>.exr`` of the cases an earlier run of this report folder recorded and this
    suite no longer has (only regular files, only names the record lists), then record this run's cases."""
    rec = out / REPORT_RECORD
    old: list[str] = []
    try:
        d = json.loads(rec.read_text()) if rec.is_file() and rec.stat().st_size < 1 << 20 else {}
        if isinstance(d, dict) and d.get("tool") == "lincam regress" and isinstance(d.get("cases"), list):
            old = [n for n in d["cases"] if isinstance(n, str) and _NAME.fullmatch(n)]
    except (OSError, ValueError, UnicodeDecodeError):
        old = []
    for n in set(old) - set(names):
        for f in (out / f"{n}.png", out / f"{n}.exr"):
            if f.is_file() and not f.is_symlink():
                f.unlink()
    write_text_atomic(rec, json.dumps({"tool": "lincam regress", "cases": sorted(names)}) + "\n")


def _run_case(c: Case, out: Path) -> tuple[CompareResult | None, str]:
    """Render and compare one case; writes ``<name>.png`` (test | reference | ``|z|``, enlarged for small images,
    the colour bar with its numbers under the heat map: :func:`~renderer.products.regression.compare.
    comparison_picture`) and the test render
    ``<name>.exr`` into ``out``. ``(None, reason)`` when the case is unusable (a missing, unreadable or other-size
    reference). A reference whose header says another camera, filter or variant is DIFFERENT whatever the pixels
    say, the message naming what differs (as the pytest fixture)."""
    if not c.reference.exists():
        return None, f"missing reference {c.reference} (run with --update)"
    try:
        ref = load_image(c.reference)
    except ImageIOError as e:
        return None, str(e)
    img = render_case(c)
    cam = c.camera_object()
    test = Image(img, meta=case_meta(c, cam, mi.variant()))
    diffs = settings_differences(test, ref)  # as the fixture: a reference of another camera... is no pass
    try:
        res, score = compare(test, ref, spp=int(c.settings["spp"]), alpha=float(c.settings["alpha"]),
                             criterion=str(c.settings["criterion"]))
    except ImageIOError as e:
        return None, str(e)
    if diffs:
        res = dataclasses.replace(res, same=False)
    vmax = 2 * res.thresholds["z"] if res.method == "z-test" else 1.0
    ref_rgb = ref.rgb @ np.linalg.inv(RGB_TO_XYZ).T if ref.space == "xyz" else ref.rgb
    write_png(out / f"{c.name}.png", comparison_picture(img, ref_rgb, score, vmax)[0], linear=False)
    write_exr(out / f"{c.name}.exr", {"rgb": img}, {"camera": json.dumps(cam.to_dict()),
                                                   "settings": json.dumps(dict(c.settings, scene=c.scene))})
    return res, (f"settings differ: {'; '.join(diffs)}; " if diffs else "") + res.summary()


def _write_html(path: Path, rows: list, out: Path | None = None) -> None:
    """The HTML report: a summary (how many same / different / unusable), one row per case with column
    headers, the test | reference | |z| picture, links to the test render and the reference EXR, and a colour
    bar of the heat map (``colorbar.png``: black 0, red, yellow, white = twice the Sidak z threshold)."""
    out = out or path.parent
    out.mkdir(parents=True, exist_ok=True)
    n_same = sum(1 for _, r, _ in rows if r is not None and r.same)
    n_diff = sum(1 for _, r, _ in rows if r is not None and not r.same)
    n_bad = sum(1 for _, r, _ in rows if r is None)
    bar = np.tile(np.linspace(0.0, 1.0, 256)[None, :], (12, 1))
    write_png(out / "colorbar.png", heatmap(bar, 1.0), linear=False)
    z_thr = next((r.thresholds.get("z") for _, r, _ in rows if r is not None and "z" in r.thresholds), None)

    def link(target: Path, text: str) -> str:
        try:
            rel = os.path.relpath(Path(target).resolve(), Path(out).resolve())
        except ValueError:
            rel = str(Path(target).resolve())
        return f"<a href='{html.escape(Path(rel).as_posix())}'>{html.escape(text)}</a>"

    thr = f" (z = {2 * z_thr:.2f})" if z_thr else ""
    parts = ["<!doctype html><meta charset=utf-8><title>lincam regress</title>",
             "<style>body{font-family:sans-serif;background:#222;color:#ddd}img.cmp{image-rendering:pixelated;"
             "width:720px}td,th{padding:6px;vertical-align:top;text-align:left}th{border-bottom:1px solid #666}"
             ".bad{color:#f66}.ok{color:#6d6}.cb{width:256px;height:12px;vertical-align:middle}a{color:#9cf}</style>",
             "<h1>lincam regress</h1>",
             f"<p class={'ok' if not (n_diff or n_bad) else 'bad'}><b>{len(rows)} case(s): {n_same} same, {n_diff} "
             f"different, {n_bad} unusable</b></p>",
             f"<p>Heat map of |z|: 0 <img class=cb src='colorbar.png' alt='colour bar'> twice the pixel threshold"
             f"{thr} and above (each row gives its own scale in numbers)</p>",
             "<table><tr><th>case</th><th>result</th><th>test | reference | |z|</th><th>files</th></tr>"]
    for c, res, msg in rows:
        verdict = "unusable" if res is None else ("same" if res.same else "DIFFERENT")
        cls = "bad" if res is None or not res.same else "ok"
        img = f"<img class=cmp src='{html.escape(c.name)}.png'>" if res is not None else ""
        if res is not None and "z" in res.thresholds:
            v = 2 * res.thresholds["z"]
            img += (f"<br>|z|: 0 <img class=cb src='colorbar.png' alt='colour bar'> {v:.2f} (red {v / 3:.2f}, "
                    f"yellow {2 * v / 3:.2f})")
        files = [link(out / f"{c.name}.exr", "test EXR")] if res is not None else []
        if Path(c.reference).exists():
            files.append(link(Path(c.reference), "reference EXR"))
        parts.append(f"<tr><td><b>{html.escape(c.name)}</b><br>{html.escape(c.scene)} / "
                     f"{html.escape(str(c.camera))}</td><td class={cls}><b>{verdict}</b><br>{html.escape(msg)}</td>"
                     f"<td>{img}</td><td>{'<br>'.join(files)}</td></tr>")
    parts.append("</table>")
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, "\n".join(parts) + "\n")
