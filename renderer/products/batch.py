"""`lincam batch FILE`: a list of renders (scene, camera, settings, output), in-process or on Ray."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import mitsuba as mi

import cameras
from cameras.camfile import read_data_file

from ..errors import RendererError
from ..pipeline.executor import run_tasks
from ..pipeline.limits import SEED_MAX, check_inside, check_int, check_render_size
from ..pipeline.progress import Progress
from ..pipeline.render import render, resolve_camera, save_result
from ..pipeline.xmlscene import is_xml_scene
from ..plugins.variants import set_variant

__all__ = ["load_batch", "render_job", "run_batch"]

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
        if key in outs:
            raise RendererError(f"{where}: `out` {job['out']!r} is also the output of render #{outs[key] + 1}")
        outs[key] = i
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
    """One render of a batch (a task): skipped when all its outputs exist; written atomically otherwise."""
    out = Path(job["out"])
    if _done(out):
        return {"out": str(out), "skipped": True}
    if mi.variant() is None:
        set_variant(job.get("variant"))
    spp = job.get("spp", None if is_xml_scene(job["scene"]) else 64)  # an XML scene: its own sample count
    spp = None if spp is None else int(spp)
    with _own_file_resolver():
        cam = resolve_camera(job["camera"], job["scene"], job.get("width"), job.get("height"))
        check_render_size(cam.width, cam.height, spp or 1, what=f"{out.name}:")
        t0 = time.perf_counter()
        res = render(job["scene"], cam, spp=spp, seed=int(job.get("seed", 0)), progress=False)
    save_result(res, out)
    return {"out": str(out), "skipped": False, "seconds": round(time.perf_counter() - t0, 3)}


def run_batch(path: str | Path, *, executor: str | None = None, address: str | None = None,
              workers: int | None = None, gpus_per_task: float = 0.0, stream: Any = None,
              allow_outside: bool = False) -> int:
    """Run every render of a batch file (outputs inside its folder unless ``allow_outside``); returns 0."""
    stream = stream or sys.stdout
    jobs = load_batch(path, allow_outside=allow_outside)
    if executor == "ray":
        results = run_tasks(render_job, [(j,) for j in jobs], address=address, workers=workers,
                            gpus_per_task=gpus_per_task, stream=stream)
    elif executor is None:
        set_variant(None)
        results = (render_job(j) for j in jobs)
    else:
        raise RendererError(f"`executor`: expected 'ray' (or none for this process), got {executor!r}")

    t0 = time.perf_counter()
    with Progress(len(jobs), "renders", records=False) as bar:
        for r in results:
            what = "exists, skipped" if r["skipped"] else f"rendered in {r['seconds']:.1f} s"
            bar.update()
            bar.write(f"{bar.tag()} {r['out']} {what}", file=stream)
    print(f"batch: {len(jobs)} renders in {time.perf_counter() - t0:.1f} s", file=stream)
    return 0
