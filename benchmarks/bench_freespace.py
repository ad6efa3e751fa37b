"""Do the planned stereo pairs start their rays in free space? Before/after :func:`cameras_in_free_space`.

For pairs ``0 .. N-1`` of the plan of ``lincam stereo --kind-sampling random --seed S`` (every kind, the default
scenes; ``--rectified`` for the rectified kinds' same-kind pairs) this casts the ground truth of both views twice:
with the viewpoint as first drawn (what ``lincam stereo`` made before ``freespace.py``) and with the cameras that
:func:`~renderer.products.stereo.freespace.cameras_in_free_space` keeps (what it makes now). Nothing is rendered.

Reported per pair and in total:

- ``opp``: the issue's measure, pixels whose point the other view sees from the other side of its surface over the
  pixels the other view sees at all (``VISIBLE`` + those): the share of "visible in both" pixels that showed a back
  face before the same-side rule (issue 26: 4.2 % over 36 pairs, above 1 % in 16 of them);
- ``bad``: every pixel's ray, from its retina point: the fraction that hits a one-sided back face, hits within the
  near distance, or whose retina point is hidden from the scene's nominal eye (:func:`free_space` at full
  resolution);
- the seconds of the free-space check against those of the two views' dense ground truth (same run).

Usage: ``nice -n 10 .venv/bin/python benchmarks/bench_freespace.py --pairs 36 --width 320 --height 240``
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import numpy as np

import cameras
import renderer
from renderer.pipeline.render import load_scene, scene_viewpoint
from renderer.products.stereo import dataset as ds
from renderer.products.stereo.freespace import cameras_in_free_space, free_space
from renderer.products.stereo.rectified import RECTIFIED_KINDS
from renderer.products.stereo.truth import VISIBLE, dense_ground_truth


def measure(sc: object, cams: tuple, reference: np.ndarray) -> dict[str, float]:
    """The two views' opposite-side and bad-ray counts."""
    out = {"opp": 0, "seen": 0, "bad": 0, "rays": 0, "opp_max": 0.0, "t_gt": 0.0}
    for cam, other in ((cams[0], cams[1]), (cams[1], cams[0])):
        t0 = time.perf_counter()
        gt = dense_ground_truth(sc, cam, other)
        out["t_gt"] += time.perf_counter() - t0
        opp, seen = int(gt["opposite_side"].sum()), int((gt["status"] == VISIBLE).sum() + gt["opposite_side"].sum())
        out["opp"] += opp
        out["seen"] += seen
        out["opp_max"] = max(out["opp_max"], opp / max(seen, 1))
        fs = free_space(sc, cam, reference=reference, grid=(cam.width, cam.height))
        out["bad"] += fs.bad
        out["rays"] += fs.rays
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=36)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rectified", action="store_true")
    ap.add_argument("--viewpoints", default="default", choices=ds.VIEWPOINTS)
    ap.add_argument("--scenes", default=",".join(ds.DEFAULT_SCENES))
    a = ap.parse_args()
    renderer.set_variant("llvm_ad_rgb")
    kinds = list(RECTIFIED_KINDS if a.rectified else cameras.VIEW_KINDS)
    settings = {"seed": a.seed, "kinds": kinds, "kind_sampling": "random", "scenes": a.scenes.split(","),
                "kind_pairs": [[k, k] for k in kinds] if a.rectified else None}
    scs: dict = {}
    tot = {"before": [], "after": []}
    t_check = t_truth = 0.0
    print(f"{'pair':>4} {'scene':<14} {'kinds':<24} {'opp before':>10} {'opp after':>9} {'bad before':>10} "
          f"{'bad after':>9} redraws scale")
    for i in range(a.pairs):
        e = ds.pair_plan(settings, i)
        plan = partial(ds.pair_cameras, e["scene"], tuple(e["kinds"]), a.width, a.height, rectified=a.rectified,
                       viewpoints=a.viewpoints, with_rectification=a.rectified)
        first = plan(np.random.default_rng([a.seed, i]))
        key = (e["scene"], first[0].width, first[0].height)
        if key not in scs:
            scs[key] = load_scene(e["scene"], first[0], spp=1)
        sc = scs[key]
        ref = scene_viewpoint(e["scene"]).eye
        t0 = time.perf_counter()
        chosen, info = cameras_in_free_space(sc, first, lambda k, i=i, plan=plan: plan(np.random.default_rng(
            [a.seed, i, 7, k])), reference=ref)
        t1 = time.perf_counter()
        before = measure(sc, first, ref)
        after = measure(sc, chosen, ref)
        t_check += t1 - t0
        t_truth += after["t_gt"]
        tot["before"].append(before)
        tot["after"].append(after)
        print(f"{i:4d} {e['scene'][:14]:<14} {'/'.join(e['kinds']):<24} {before['opp'] / max(before['seen'], 1):10.4f} "
              f"{after['opp'] / max(after['seen'], 1):9.4f} {before['bad'] / before['rays']:10.4f} "
              f"{after['bad'] / after['rays']:9.4f} {info['redraws']:7d} {info['retina_scale']:5.2f}"
              f"{'' if info['in_free_space'] else '  NOT IN FREE SPACE'}", flush=True)
    for name, rows in tot.items():
        opp = sum(r["opp"] for r in rows) / max(sum(r["seen"] for r in rows), 1)
        over = sum(r["opp"] / max(r["seen"], 1) > 0.01 for r in rows)
        bad = sum(r["bad"] for r in rows) / sum(r["rays"] for r in rows)
        print(f"{name}: opposite-side share of seen-in-both pixels {100 * opp:.2f} %, pairs above 1 %: {over} of "
              f"{len(rows)}, worst view {100 * max(r['opp_max'] for r in rows):.1f} %; bad rays {100 * bad:.2f} %")
    print(f"free-space check {t_check:.2f} s in all, {t_check / t_truth:.2f} x the dense ground truth of the chosen "
          f"pairs' two views ({t_truth:.2f} s), same run")


if __name__ == "__main__":
    main()
