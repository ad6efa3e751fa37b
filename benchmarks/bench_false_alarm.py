"""False-alarm rate and power of lincam's image regression test (`renderer.products.regression.compare`).

False alarms: for every (scene, camera kind) cell, one reference made as the docs say (``render_reference``:
``--ref-spp`` samples in 256 batches, mean, per-sample variance and third moment, box filter, independent
sampler), then ``--seeds`` independent same-distribution renders per ``spp``; each criterion's count of
"different" verdicts is printed with the one-sided binomial p-value ``P(X >= count | seeds, alpha)`` (a cell
whose p-value is below 0.01 is flagged ``EXCESS``).

Power (``--power``): on ``--power-cells`` (default the Cornell box, pinhole and two-slit), the probability that
the test says "different" for four regressions, by spp, over ``--power-seeds`` renders each: the camera moved by
a quarter pixel (along its retina's x), the light 2 % brighter, the small box's albedo +5 % (the box covers the
share of the image printed), the small box removed.

Runs (2 shared cores; the whole grid is hours, ``--cells`` picks a part)::

    .venv/bin/python benchmarks/bench_false_alarm.py --spp 16 64 256 --seeds 200 --json far.jsonl
    .venv/bin/python benchmarks/bench_false_alarm.py --cells cornell-box:pinhole --spp 1024 4096 --seeds 200
    .venv/bin/python benchmarks/bench_false_alarm.py --no-far --power --power-seeds 40
    .venv/bin/python benchmarks/bench_false_alarm.py --table far.jsonl power.jsonl   # the README's tables

The k-th cell of a run (0-based, in ``--cells`` order or scenes x kinds) has its reference rendered with seed
``900 + k`` (power cells: ``700 + k``); test renders use seeds ``100000 + 1000 spp + i``. Each result is one
JSON line in ``--json`` (appended as it is measured, so a stopped run keeps its cells).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
from typing import Any

import mitsuba as mi
import numpy as np

import cameras
import renderer
import scenes
from renderer.pipeline.render import default_camera, film_channels, scene_dict
from renderer.products.regression.compare import CRITERIA, Image, compare
from renderer.products.regression.references import render_reference


def binom_sf(k: int, n: int, p: float) -> float:
    """P(X >= k) for X ~ Binomial(n, p)."""
    return float(sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(k, n + 1)))


def render(scene: str, cam: Any, spp: int, seed: int, edit: Any = None) -> np.ndarray:
    d = scene_dict(scene, cam, spp=spp, seed=seed, rfilter={"type": "box"})
    if edit is not None:
        d = copy.deepcopy(d)
        edit(d)
    sc = mi.load_dict(d)
    mi.render(sc, spp=spp, seed=seed)
    return film_channels(sc.sensors()[0].film())["rgb"]


class Renderer:
    """One loaded scene re-rendered with many seeds (the kernel is compiled once)."""

    def __init__(self, scene: str, cam: Any, spp: int, edit: Any = None) -> None:
        d = scene_dict(scene, cam, spp=spp, seed=0, rfilter={"type": "box"})
        if edit is not None:
            edit(d)
        self.sc, self.spp = mi.load_dict(d), spp

    def __call__(self, seed: int) -> np.ndarray:
        mi.render(self.sc, spp=self.spp, seed=seed)
        return film_channels(self.sc.sensors()[0].film())["rgb"]


def emit(path: str | None, rec: dict) -> None:
    if path:
        with open(path, "a") as f:
            f.write(json.dumps(rec) + "\n")


def make_ref(scene: str, cam: Any, ref_spp: int, seed: int) -> Image:
    mean, var, m3 = render_reference(scene, cam, ref_spp, seed=seed)
    return Image(mean, var, "xyz", {"spp": str(ref_spp)}, m3=m3)


def false_alarms(args: argparse.Namespace) -> None:
    cells = [c.split(":") for c in args.cells] if args.cells else [(s, k) for s in args.scenes for k in args.kinds]
    for ci, (scene, kind) in enumerate(cells):
        cam = default_camera(scene, kind, args.width, args.height)
        t0 = time.perf_counter()
        ref = make_ref(scene, cam, args.ref_spp, seed=900 + ci)
        t_ref = time.perf_counter() - t0
        for spp in args.spp:
            r = Renderer(scene, cam, spp)
            alarms = dict.fromkeys(args.criteria, 0)
            t0 = time.perf_counter()
            for s in range(args.seed0, args.seed0 + args.seeds):
                img = Image(r(100_000 + 1000 * spp + s))
                for c in alarms:
                    alarms[c] += not compare(img, ref, spp=spp, alpha=args.alpha, criterion=c)[0].same
            pv = {c: binom_sf(a, args.seeds, args.alpha) for c, a in alarms.items()}
            rec = {"kind": "far", "scene": scene, "camera": kind, "spp": spp, "seeds": args.seeds, "seed0": args.seed0,
                   "alpha": args.alpha, "ref_spp": args.ref_spp, "size": [args.width, args.height],
                   "alarms": alarms, "p_value": pv, "seconds": round(time.perf_counter() - t0, 1),
                   "ref_seconds": round(t_ref, 1)}
            emit(args.json, rec)
            txt = ", ".join(f"{c} {a}/{args.seeds}{' EXCESS' if pv[c] < 0.01 else ''}" for c, a in alarms.items())
            print(f"{scene:13s} {kind:12s} {spp:5d} spp: false alarms {txt}  ({rec['seconds']} s)", flush=True)


def _cornell_edits() -> dict[str, Any]:
    def brighter(d: dict) -> None:
        v = d["light"]["emitter"]["radiance"]["value"]
        d["light"]["emitter"]["radiance"]["value"] = [1.02 * x for x in v]

    def albedo(d: dict) -> None:
        b = copy.deepcopy(d["white"])
        b["reflectance"]["value"] = [1.05 * x for x in b["reflectance"]["value"]]
        d["small-box"]["bsdf"] = b

    def removed(d: dict) -> None:
        del d["small-box"]

    return {"light +2%": brighter, "small-box albedo +5%": albedo, "small-box removed": removed}


def _coverage(cam: Any) -> float:
    """Share of the image the Cornell box's small box covers (it alone, white and emitting, direct light only)."""
    d = scene_dict("cornell-box", cam, spp=16, seed=0, rfilter={"type": "box"})
    keep = {k: v for k, v in d.items() if k in ("type", "sensor", "small-box")}
    light = {"type": "area", "radiance": {"type": "rgb", "value": 1.0}}
    keep["small-box"] = dict(keep["small-box"], bsdf={"type": "diffuse"}, emitter=light)
    keep["integrator"] = {"type": "direct"}
    sc = mi.load_dict(keep)
    mi.render(sc, spp=64, seed=0)
    return float(np.mean(film_channels(sc.sensors()[0].film())["rgb"][:, :, 1] > 0.5))


def power(args: argparse.Namespace) -> None:
    for ci, cell in enumerate(args.power_cells):
        scene, kind = cell.split(":")
        if scene != "cornell-box":
            raise SystemExit("--power-cells: the regressions are defined on the cornell-box scene")
        cam = default_camera(scene, kind, args.width, args.height)
        ref = make_ref(scene, cam, args.ref_spp, seed=700 + ci)
        T = np.eye(4)
        T[:3, 3] = 0.25 * np.asarray(cam.ex, dtype=np.float64)  # a quarter of a pixel along the retina's x
        cases: list[tuple[str, Any, Any]] = [("camera moved 0.25 px", cam.transformed(T), None)]
        cases += [(name, cam, e) for name, e in _cornell_edits().items()]
        cover = _coverage(cam)
        print(f"{scene} {kind}: the small box covers {cover:.1%} of the image", flush=True)
        for name, c, edit in cases:
            for spp in args.spp:
                r = Renderer(scene, c, spp, edit)
                hits = dict.fromkeys(args.criteria, 0)
                for s in range(args.power_seeds):
                    img = Image(r(200_000 + 1000 * spp + s))
                    for crit in hits:
                        hits[crit] += not compare(img, ref, spp=spp, alpha=args.alpha, criterion=crit)[0].same
                rec = {"kind": "power", "scene": scene, "camera": kind, "change": name, "spp": spp,
                       "seeds": args.power_seeds, "alpha": args.alpha, "ref_spp": args.ref_spp,
                       "size": [args.width, args.height], "detected": hits, "small_box_cover": cover}
                emit(args.json, rec)
                txt = ", ".join(f"{k} {v}/{args.power_seeds}" for k, v in hits.items())
                print(f"{scene:11s} {kind:9s} {name:22s} {spp:5d} spp: detected {txt}", flush=True)


def tables(paths: list[str]) -> None:
    """Markdown tables of the JSON lines in ``paths``: false alarms (pooled, and fwer / mitsuba) per cell and
    spp, runs of one cell with disjoint seeds added up; then detections per change and spp."""
    far: dict[tuple, dict] = {}
    power: dict[tuple, dict] = {}
    for path in paths:
        with open(path) as f:
            for line in f:
                r = json.loads(line)
                if r["kind"] == "far":
                    k = (r["scene"], r["camera"], r["spp"])
                    acc = far.setdefault(k, {"seeds": 0, "alarms": {}, "alpha": r["alpha"]})
                    acc["seeds"] += r["seeds"]
                    for c, a in r["alarms"].items():
                        acc["alarms"][c] = acc["alarms"].get(c, 0) + a
                else:
                    power[(r["camera"], r["change"], r["spp"])] = r
    spps = sorted({k[2] for k in far})
    if far:
        print("| scene | camera | " + " | ".join(f"{s} spp" for s in spps) + " |")
        print("|---|---|" + "---|" * len(spps))

    def order(k: tuple) -> tuple:
        return (scenes.names().index(k[0]) if k[0] in scenes.names() else 99,
                cameras.VIEW_KINDS.index(k[1]) if k[1] in cameras.VIEW_KINDS else 99)

    for scene, cam in sorted({k[:2] for k in far}, key=order):
        cells = []
        for s in spps:
            a = far.get((scene, cam, s))
            if a is None:
                cells.append("-")
                continue
            p = binom_sf(a["alarms"]["pooled"], a["seeds"], a["alpha"])
            extra = "/".join(str(a["alarms"].get(c, "-")) for c in ("fwer", "mitsuba"))
            cells.append(f"**{a['alarms']['pooled']}**/{a['seeds']}{' (!)' if p < 0.01 else ''} ({extra})")
        print(f"| {scene} | {cam} | " + " | ".join(cells) + " |")
    if power:
        ps = sorted({k[2] for k in power})
        print(("\n" if far else "") + "| camera | small box covers | change | "
              + " | ".join(f"{s} spp" for s in ps) + " |")
        print("|---|---|---|" + "---|" * len(ps))
        for cam, change in dict.fromkeys(k[:2] for k in power):
            cover = next((r.get("small_box_cover") for k, r in power.items() if k[0] == cam), None)
            row = []
            for s in ps:
                r = power.get((cam, change, s))
                row.append("-" if r is None else f"**{r['detected']['pooled']}**/{r['seeds']} "
                           f"({r['detected'].get('fwer', '-')}/{r['detected'].get('mitsuba', '-')})")
            covers = "-" if cover is None else f"{100 * cover:.1f} %"
            print(f"| {cam} | {covers} | {change} | " + " | ".join(row) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=[s for s in scenes.names()])
    ap.add_argument("--kinds", nargs="+", default=list(cameras.VIEW_KINDS))
    ap.add_argument("--cells", nargs="+", default=None, help="SCENE:KIND pairs instead of --scenes x --kinds")
    ap.add_argument("--spp", nargs="+", type=int, default=[16, 64, 256, 1024, 4096])
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--seed0", type=int, default=0, help="first test seed index (to split a cell into runs whose "
                    "seeds do not overlap; the counts then add up)")
    ap.add_argument("--ref-spp", type=int, default=16384)
    ap.add_argument("--width", type=int, default=32)
    ap.add_argument("--height", type=int, default=24)
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--criteria", nargs="+", default=list(CRITERIA), choices=CRITERIA)
    ap.add_argument("--no-far", action="store_true", help="skip the false-alarm table")
    ap.add_argument("--power", action="store_true", help="measure the power curves too")
    ap.add_argument("--power-cells", nargs="+", default=["cornell-box:pinhole", "cornell-box:two-slit"])
    ap.add_argument("--power-seeds", type=int, default=40)
    ap.add_argument("--json", default=None, help="append one JSON line per measured cell to this file")
    ap.add_argument("--table", nargs="+", default=None, metavar="JSONL",
                    help="print the Markdown tables of earlier --json files and exit")
    args = ap.parse_args()
    if args.table:
        tables(args.table)
        return
    renderer.set_variant("llvm_ad_rgb")
    if not args.no_far:
        false_alarms(args)
    if args.power:
        power(args)


if __name__ == "__main__":
    main()
