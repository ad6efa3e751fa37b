"""False-alarm rate of `renderer.products.regression.compare` over same-distribution seeds (alpha 0.01, Sidak).

Run: ``.venv/bin/python benchmarks/bench_false_alarm.py [--seeds 50]``. For the Cornell box through a
two-slit camera (40x30), one 16384-spp moment reference, then ``--seeds`` independent renders per spp:
prints how many each criterion (``fwer``: any pixel value rejected; ``mitsuba``: < 99.75 % pass) calls
different. A correct test sits near alpha; heavy-tailed Monte Carlo estimates push ``fwer`` above it at low spp.
"""

from __future__ import annotations

import argparse

import mitsuba as mi

import renderer
from renderer.pipeline.render import default_camera, film_channels, scene_dict
from renderer.products.regression.compare import Image, compare
from renderer.products.regression.references import render_moments


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--alpha", type=float, default=0.01)
    args = ap.parse_args()
    renderer.set_variant("llvm_ad_rgb")
    for scene, kind in (("cornell-box", "two-slit"), ("checker-room", "pencil")):
        cam = default_camera(scene, kind, 40, 30)
        mean, var = render_moments(scene, cam, 16384, seed=4242)
        ref = Image(mean, var, "xyz")
        for spp in (64, 256, 1024):
            alarms = {"fwer": 0, "mitsuba": 0}
            for s in range(args.seeds):
                d = scene_dict(scene, cam, spp=spp, seed=10_000 + s, rfilter={"type": "box"})
                sc = mi.load_dict(d)
                mi.render(sc, spp=spp, seed=10_000 + s)
                img = Image(film_channels(sc.sensors()[0].film())["rgb"])
                for c in alarms:
                    alarms[c] += not compare(img, ref, spp=spp, alpha=args.alpha, criterion=c)[0].same
            print(f"{scene:13s} {kind:9s} {spp:5d} spp: false alarms fwer {alarms['fwer']}/{args.seeds} "
                  f"({alarms['fwer'] / args.seeds:.0%}), mitsuba {alarms['mitsuba']}/{args.seeds} (alpha {args.alpha})",
                  flush=True)


if __name__ == "__main__":
    main()
