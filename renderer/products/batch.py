"""`lincam batch FILE`: a list of renders (scene, camera, settings, output), in-process or on Ray."""

from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Any

import mitsuba as mi

import cameras
from cameras.atomic import write_text_atomic
from cameras.camfile import read_data_file

from ..errors import ImageIOError, RendererError
from ..pipeline.executor import run_tasks
from ..pipeline.imageio import read_exr
from ..pipeline.limits import SEED_MAX, check_inside, check_int, check_render_size
from ..pipeline.progress import Progress
from ..pipeline.render import render, save_result
from ..pipeline.scene import resolve_scene
from ..plugins.variants import set_variant

__all__ = ["load_batch", "render_job", "run_batch", "job_key", "state_path"]

#: The first key of a batch's state file (:func:`state_path`); a file without it is never read or replaced.
STATE_TOOL = "lincam batch"

_KEYS = {"scene", "camera", "out", "spp", "seed", "width", "height", "variant"}


def load_batch(path: str | Path, *, allow_outside: bool = False) -> list[dict[str, Any]]:
    """Read a batch: a JSON list of jobs, or TOML ``[[render]]`` tables; relative paths are resolved
    against the batch file's folder. Each job: ``scene``, ``camera`` (file or kind), ``out`` (.exr or .png);
    optional ``spp`` (64; an XML scene: its sampler's count), ``seed`` (0), ``width``/``height``, ``variant``.

    Every value is checked here, before anything renders; an ``out`` must stay inside the batch file's
    folder unless ``allow_outside``.

    Raises
    ------
    RendererError
        Naming the render (``#k``), the key, what was expected and what was found.
    """
    p = Path(path)
    data = read_data_file(p, "batch", RendererError)
    jobs = data.get("render", []) if p.suffix.lower() == ".toml" else data
    if not isinstance(jobs, list) or not jobs:
        raise RendererError(f"batch {p}: expected a non-empty list of renders"
                            + (" ([[render]] tables)" if p.suffix.lower() == ".toml" else " (a JSON list)"))
    variants = _installed_variants()
    out = []
    outs: dict[Path, int] = {}
    for i, j in enumerate(jobs):
        where = f"batch {p}: render #{i + 1}"
        if not isinstance(j, dict):
            raise RendererError(f"{where} is not an object (got {type(j).__name__})")
        missing = [k for k in ("scene", "camera", "out") if k not in j]
        if missing:
            raise RendererError(f"{where} lacks {', '.join(missing)}")
        unknown = set(j) - _KEYS
        if unknown:
            raise RendererError(f"{where}: unknown key(s) {sorted(unknown)}; valid: {sorted(_KEYS)}")
        for k in ("scene", "camera", "out"):
            if not isinstance(j[k], str) or not j[k].strip():
                raise RendererError(f"{where}: `{k}`: expected a {'file name' if k == 'out' else 'name or file'}, "
                                    f"got {j[k]!r}")
        job = dict(j)
        for k in ("spp", "width", "height"):
            if k in job:
                check_int(job[k], f"{where}: `{k}`")
        if "seed" in job:
            check_int(job["seed"], f"{where}: `seed`", 0, SEED_MAX)
        if "variant" in job and (not isinstance(job["variant"], str) or job["variant"] not in variants):
            raise RendererError(f"{where}: `variant`: expected one of {', '.join(variants)}, got {job['variant']!r}")
        if Path(job["out"]).suffix.lower() not in (".exr", ".png"):
            raise RendererError(f"{where}: `out`: expected a file name ending in .exr or .png, got {job['out']!r}")
        for k in ("camera", "scene"):
            cand = p.parent / str(job[k])
            if cand.exists():
                job[k] = str(cand)
        if job["camera"] not in cameras.VIEW_KINDS and not Path(job["camera"]).is_file():
            raise RendererError(f"{where}: `camera`: expected a camera file or one of "
                                f"{', '.join(cameras.VIEW_KINDS)}, got {j['camera']!r}")
        if "width" in job and "height" in job:
            check_render_size(job["width"], job["height"], job.get("spp", 64), what=f"{where}:")
        target = check_inside(p.parent, job["out"], f"{where}: `out`", allow_outside=allow_outside)
        key = target.resolve()
        written = [key] + ([key.with_suffix(".png")] if key.suffix.lower() == ".exr" else [])  # an EXR's preview
        for f in written:
            if f in outs:
                raise RendererError(f"{where}: `out` {job['out']!r} writes {f.name}, which render #{outs[f] + 1} "
                                    "writes too (an .exr's .png preview counts)")
        outs.update(dict.fromkeys(written, i))
        job["out"] = str(target)
        out.append(job)
    return out


def _installed_variants() -> list[str]:
    return list(mi.variants())


def _outputs(out: Path) -> list[Path]:
    return [out, out.with_suffix(".png")] if out.suffix.lower() == ".exr" else [out]


def _done(out: Path) -> bool:
    """A finished output: every file of it (the .exr and its .png preview) present and not empty."""
    try:
        return all(p.is_file() and p.stat().st_size > 0 for p in _outputs(out))
    except OSError:
        return False


def _digest(path: str) -> str | None:
    """SHA-256 of a file's bytes (a scene or camera file: a job made from an edited file is another job)."""
    p = Path(path)
    try:
        if not p.is_file():
            return None
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None


def job_key(job: dict[str, Any]) -> str:
    """What makes a job's output: scene and camera (names, or files with their contents' SHA-256), ``spp``,
    ``seed``, ``width``, ``height``, ``variant`` and the output path, as one SHA-256 hex string. An output is
    up to date only when the key recorded for it equals its job's."""
    rec = {k: job.get(k) for k in sorted(_KEYS)}
    rec["scene_file"] = _digest(job["scene"])
    rec["camera_file"] = _digest(job["camera"])
    rec["lincam_batch"] = 1
    return hashlib.sha256(json.dumps(rec, sort_keys=True, default=str).encode()).hexdigest()


def state_path(batch: str | Path) -> Path:
    """The state file of a batch: ``<batch file>.state.json`` beside it, mapping each output to the
    :func:`job_key` of the job that rendered it."""
    p = Path(batch)
    return p.with_name(p.name + ".state.json")


def _read_state(path: Path) -> dict[str, str]:
    try:
        if not path.is_file() or path.stat().st_size > 64 << 20:
            return {}
        d = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    if not isinstance(d, dict) or d.get("tool") != STATE_TOOL or not isinstance(d.get("outputs"), dict):
        return {}
    return {str(k): str(v) for k, v in d["outputs"].items()}


def _recorded_key(out: Path, state: dict[str, str]) -> str | None:
    """The key recorded for an output: in the batch's state file, else in an EXR output's header."""
    if str(out) in state:
        return state[str(out)]
    if out.suffix.lower() == ".exr":
        try:
            st = json.loads(read_exr(out)[1].get("settings", "{}"))
        except (ImageIOError, OSError, ValueError):
            return None
        return st.get("batch_job") if isinstance(st, dict) else None
    return None


def up_to_date(job: dict[str, Any], state: dict[str, str] | None = None) -> bool:
    """True when every file of the job's output exists and its recorded settings are the job's."""
    out = Path(job["out"])
    return _done(out) and _recorded_key(out, state or {}) == job_key(job)


def _state_is_ours(path: Path) -> bool:
    try:
        d = json.loads(path.read_text()) if path.stat().st_size <= 64 << 20 else None
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return isinstance(d, dict) and d.get("tool") == STATE_TOOL


class _own_file_resolver:  # noqa: N801 - a context manager
    """Run with a copy of Mitsuba's file resolver and put the original back after: a scene's folder added for
    one job must not resolve another job's relative file names (``mesh.obj`` of the wrong folder)."""

    def __enter__(self) -> None:
        self.saved = list(mi.file_resolver())

    def __exit__(self, *exc: Any) -> None:
        fr = mi.file_resolver()  # the same object Mitsuba's loader consults, emptied and refilled in place
        fr.clear()
        for p in self.saved:
            fr.append(p)


def render_job(job: dict[str, Any]) -> dict[str, Any]:
    """One render of a batch (a task), written atomically; its :func:`job_key` goes into an EXR's header
    (``settings.batch_job``) and into the result (the driver records it in the batch's state file)."""
    out = Path(job["out"])
    key = job_key(job)
    if mi.variant() is None:
        set_variant(job.get("variant"))
    scene = resolve_scene(job["scene"])
    spp = job.get("spp", scene.default_spp(64))  # None: a scene file's own sample count
    spp = None if spp is None else int(spp)
    with _own_file_resolver():
        cam = scene.camera(job["camera"], job.get("width"), job.get("height"))
        check_render_size(cam.width, cam.height, spp or 1, what=f"{out.name}:")
        t0 = time.perf_counter()
        res = render(scene, cam, spp=spp, seed=int(job.get("seed", 0)), progress=False)
    res.settings = dict(res.settings, batch_job=key)
    save_result(res, out)
    return {"out": str(out), "skipped": False, "seconds": round(time.perf_counter() - t0, 3), "key": key}


def run_batch(path: str | Path, *, executor: str | None = None, address: str | None = None,
              workers: int | None = None, gpus_per_task: float = 0.0, stream: Any = None,
              allow_outside: bool = False, force: bool = False) -> int:
    """Run every render of a batch file (outputs inside its folder unless ``allow_outside``); returns 0.

    A job is skipped ("up to date, skipped") only when its output files exist and the settings recorded for
    them (:func:`job_key`, in the state file :func:`state_path` or an EXR's header) equal the job's: an output
    of another ``spp``, seed, size, variant, scene or camera (file contents included) is rendered again
    ("stale, re-rendered"), and ``force`` renders every job again.
    """
    stream = stream or sys.stdout
    jobs = load_batch(path, allow_outside=allow_outside)
    spath = state_path(path)
    if spath.exists() and not (spath.is_file() and _state_is_ours(spath)):
        raise RendererError(f"batch {path}: {spath} exists and is not a lincam batch state file; not replacing it "
                            "(move it away)")
    state = _read_state(spath)
    todo, skipped, stale = [], [], {}
    for j in jobs:
        if not force and up_to_date(j, state):
            skipped.append(j)
        else:
            todo.append(j)
            if _done(Path(j["out"])):
                known = _recorded_key(Path(j["out"]), state) is not None
                stale[j["out"]] = "stale (other settings)" if known else "existed without a record of its settings"
    if executor == "ray":
        results = run_tasks(render_job, [(j,) for j in todo], address=address, workers=workers,
                            gpus_per_task=gpus_per_task, stream=stream) if todo else iter(())
    elif executor is None:
        set_variant(None)
        results = (render_job(j) for j in todo)
    else:
        raise RendererError(f"`executor`: expected 'ray' (or none for this process), got {executor!r}")

    t0 = time.perf_counter()
    with Progress(len(jobs), "renders", records=False) as bar:
        for j in skipped:
            bar.update()
            bar.write(f"{bar.tag()} {j['out']} up to date, skipped", file=stream)
        for r in results:
            state[r["out"]] = r["key"]
            write_text_atomic(spath, json.dumps({"tool": STATE_TOOL, "outputs": state}, indent=1) + "\n")
            what = (f"{stale[r['out']]}, re-rendered" if r["out"] in stale and not force else
                    "rendered") + f" in {r['seconds']:.1f} s"
            bar.update()
            bar.write(f"{bar.tag()} {r['out']} {what}", file=stream)
    print(f"batch: {len(jobs)} renders in {time.perf_counter() - t0:.1f} s", file=stream)
    return 0
