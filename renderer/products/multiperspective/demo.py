"""`lincam demo`: every camera kind on every standard scene, a labelled contact sheet, and the checks."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import mitsuba as mi

import cameras
import scenes
from cameras.atomic import write_text_atomic

from ...errors import RendererError, UnknownSceneError
from ...pipeline.check import check_scene
from ...pipeline.limits import check_out_folder
from ...pipeline.progress import Progress
from ...pipeline.render import RenderResult, film_channels, save_result
from ...pipeline.scene import resolve_scene
from ...plugins.variants import set_variant
from .contact import contact_sheet

__all__ = ["run_demo", "DEMO_SCENES"]

#: The demo's scenes (the standard ones but `random`, which `lincam stereo --scenes random` shows off).
DEMO_SCENES = ("cornell-box", "checker-room", "markers", "street")


def run_demo(out: Path = Path("outputs/demo"), width: int = 192, height: int = 144, spp: int = 256,
             scene_names: Sequence[str] | None = None, kinds: Sequence[str] | None = None,
             variant: str | None = None, stream=None) -> int:  # noqa: ANN001 - a text stream
    """Render, check and tile; returns 0 when every check passes, 1 otherwise."""
    stream = stream or sys.stdout
    out = check_out_folder(out, "--out")
    scene_names = list(scene_names or DEMO_SCENES)
    kinds = list(kinds or cameras.VIEW_KINDS)
    resolved = [resolve_scene(s) for s in scene_names]
    for s, scene in zip(scene_names, resolved):
        try:
            scene.check()
        except UnknownSceneError:
            raise RendererError(f"`--scenes`: unknown scene {s!r}: not a standard scene ({', '.join(scenes.SCENES)}) "
                                "and not a Mitsuba XML file") from None
    for k in kinds:
        if k not in cameras.VIEW_KINDS:
            raise RendererError(f"`--kinds`: unknown kind {k!r}; valid: {', '.join(cameras.VIEW_KINDS)}")
    v = set_variant(variant)
    t0 = time.perf_counter()
    n = len(scene_names) * len(kinds)
    print(f"lincam demo: {len(scene_names)} scenes x {len(kinds)} cameras, {width}x{height}, {spp} spp, {v} "
          f"-> {out}/", file=stream)
    images, labels, rows, failed = [], [], [], 0
    i = 0

    bar = Progress(n, "renders", records=False)
    for s, scene in zip(scene_names, resolved):
        for k in kinds:
            i += 1
            cam = scene.default_camera(k, width, height)
            t1 = time.perf_counter()
            sc, _ = scene.load(cam, spp=spp, seed=0)
            mi.render(sc, spp=spp, seed=0)
            res = RenderResult(film_channels(sc.sensors()[0].film()), cam,
                               {"scene": s, "spp": spp, "seed": 0, "variant": v})
            res.seconds = time.perf_counter() - t1
            base = out / scene.slug / k  # a scene file: cameras from its sensor, outputs under its stem
            save_result(res, base.with_suffix(".exr"))
            cameras.save_camera(cam, base.with_suffix(".json"))
            chk = check_scene(sc, cam)
            failed += not chk.ok
            rows.append((s, k, chk, res.seconds))
            images.append(res.rgb)
            labels.append(f"{scene.slug.split('-')[0]} {k} {chk.max:.0e}px")
            bar.update()
            bar.write(f"{bar.tag()} {s:13s} {k:13s} {res.seconds:5.2f} s  check {chk.row()}", file=stream)
            del sc  # released before the next load, so the next camera reuses the kernel (docs/kernel-reuse.md)
    bar.close()
    sheet = out / "contact_sheet.png"
    contact_sheet(sheet, images, labels, columns=len(kinds))
    total = time.perf_counter() - t0
    summary = {"variant": v, "width": width, "height": height, "spp": spp, "seconds": round(total, 2),
               "checks": [{"scene": s, "camera": k, "max_px": c.max, "median_px": c.median, "p99_px": c.p99,
                           "hits": c.hits, "ok": c.ok, "render_s": round(t, 3)} for s, k, c, t in rows]}
    write_text_atomic(out / "checks.json", json.dumps(summary, indent=2) + "\n")
    print("", file=stream)
    print(f"{'scene':13s} {'camera':13s} {'max px':>9s} {'median px':>10s} {'p99 px':>9s}  result", file=stream)
    for s, k, c, _ in rows:
        print(f"{s:13s} {k:13s} {c.max:9.2e} {c.median:10.2e} {c.p99:9.2e}  {'ok' if c.ok else 'FAIL'}", file=stream)
    print(f"\ncontact sheet: {sheet}\n{n - failed}/{n} checks passed (tolerance {rows[0][2].tolerance:g} px); "
          f"demo took {total:.1f} s", file=stream)
    return 0 if failed == 0 else 1
