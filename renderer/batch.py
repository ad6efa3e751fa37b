"""`lincam batch FILE`: a list of renders (scene, camera, settings, output), in-process or on Ray."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from .errors import RendererError

__all__ = ["load_batch", "render_job", "run_batch"]

_KEYS = {"scene", "camera", "out", "spp", "seed", "width", "height", "variant"}


def load_batch(path: str | Path) -> list[dict[str, Any]]:
    """Read a batch: a JSON list of jobs, or TOML ``[[render]]`` tables; relative paths are resolved
    against the batch file's folder. Each job: ``scene``, ``camera`` (file or kind), ``out``; optional
    ``spp`` (64; an XML scene: its sampler's count), ``seed`` (0), ``width``/``height``."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise RendererError(f"batch {str(p)!r}: cannot read it ({e.strerror})") from None
    try:
        if p.suffix.lower() == ".toml":
            import tomllib

            jobs = tomllib.loads(text).get("render", [])
        else:
            jobs = json.loads(text)
    except ValueError as e:
        raise RendererError(f"batch {p}: cannot parse it: {e}") from None
    if not isinstance(jobs, list) or not jobs:
        raise RendererError(f"batch {p}: expected a non-empty list of renders")
    out = []
    for i, j in enumerate(jobs):
        if not isinstance(j, dict):
            raise RendererError(f"batch {p}: render #{i + 1} is not an object")
        missing = [k for k in ("scene", "camera", "out") if k not in j]
        if missing:
            raise RendererError(f"batch {p}: render #{i + 1} lacks {', '.join(missing)}")
        unknown = set(j) - _KEYS
        if unknown:
            raise RendererError(f"batch {p}: render #{i + 1}: unknown key(s) {sorted(unknown)}; valid: {sorted(_KEYS)}")
        job = dict(j)
        for k in ("camera", "scene"):
            cand = p.parent / str(job[k])
            if cand.exists():
                job[k] = str(cand)
        job["out"] = str(p.parent / job["out"])
        out.append(job)
    return out


def render_job(job: dict[str, Any]) -> dict[str, Any]:
    """One render of a batch (a task): skipped when its output exists; written atomically otherwise."""
    import mitsuba as mi

    from .render import render, resolve_camera, save_result
    from .variants import set_variant
    from .xmlscene import is_xml_scene

    out = Path(job["out"])
    if out.exists():
        return {"out": str(out), "skipped": True}
    if mi.variant() is None:
        set_variant(job.get("variant"))
    cam = resolve_camera(job["camera"], job["scene"], job.get("width"), job.get("height"))
    t0 = time.perf_counter()
    spp = job.get("spp", None if is_xml_scene(job["scene"]) else 64)  # an XML scene: its own sample count
    res = render(job["scene"], cam, spp=None if spp is None else int(spp), seed=int(job.get("seed", 0)),
                 progress=False)
    save_result(res, out)
    return {"out": str(out), "skipped": False, "seconds": round(time.perf_counter() - t0, 3)}


def run_batch(path: str | Path, *, executor: str | None = None, address: str | None = None,
              workers: int | None = None, gpus_per_task: float = 0.0, stream: Any = None) -> int:
    """Run every render of a batch file; returns 0."""
    stream = stream or sys.stdout
    jobs = load_batch(path)
    if executor == "ray":
        from .distributed import run_tasks

        results = run_tasks(render_job, [(j,) for j in jobs], address=address, workers=workers,
                            gpus_per_task=gpus_per_task, stream=stream)
    elif executor is None:
        from .variants import set_variant

        set_variant(None)
        results = (render_job(j) for j in jobs)
    else:
        raise RendererError(f"`executor`: expected 'ray' (or none for this process), got {executor!r}")
    t0 = time.perf_counter()
    for k, r in enumerate(results):
        what = "exists, skipped" if r["skipped"] else f"rendered in {r['seconds']:.1f} s"
        print(f"[{k + 1}/{len(jobs)}] {r['out']} {what}", file=stream, flush=True)
    print(f"batch: {len(jobs)} renders in {time.perf_counter() - t0:.1f} s", file=stream)
    return 0
