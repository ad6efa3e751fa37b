"""A real consumer of rectified pairs: OpenCV's StereoSGBM on pinhole and non-central rectified pairs.

Generates (or reuses) one ``lincam stereo --rectified`` dataset whose kind pairs cycle through pinhole/pinhole,
two-slit/two-slit, pushbroom/pushbroom and pencil/pencil over the same scenes (pair ``i``: kind pair ``i % 4``,
scene shifted after each cycle, so every family meets every scene), runs ``cv2.StereoSGBM`` on ``im0.png`` /
``im1.png`` of every pair and scores it against ``disp0.pfm`` on the non-occluded pixels (``mask0nocc.png`` = 255)
as Middlebury does: bad-1 and bad-2 (% of pixels whose error exceeds 1 or 2 px; pixels SGBM leaves invalid count
as bad; "bad-2 given" counts only the pixels SGBM gives), the average absolute error (over the pixels SGBM gives)
and the density (share of non-occluded pixels SGBM gives); "row scale" is view 1's scale along the rows against
view 0's (median ``d corr0.x / dx`` between visible neighbours: 1 for translated pairs; mixed pairs can be far
from it, which no block matcher tolerates; lincam matches view 1's columns to view 0's, so it is about 1 at the
median); "matchable" is the pair's ``free_space.extra_passed`` (mixed pairs: planned so that a matcher can use them,
``renderer.products.stereo.rectified.match_score``; "-" for same-kind pairs), and the per-family summary is given
over all pairs and over the matchable ones. The disparity range is calib.txt's
``vmin``..``vmax`` (widened by 2 px each side, rounded to a multiple of 16), as MiddEval3 gives it.

Needs ``opencv-python-headless`` (``pip install -e '.[bench]'``).

    nice -n 10 .venv/bin/python benchmarks/bench_rectified.py [--out DIR] [--pairs 12] [--size 320x240] [--spp 16]
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

KIND_PAIRS = [("pinhole", "pinhole"), ("two-slit", "two-slit"), ("pushbroom", "pushbroom"), ("pencil", "pencil")]


def sgbm(im0: np.ndarray, im1: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    import cv2

    lo = int(np.floor(vmin)) - 2
    n = int(16 * np.ceil((np.ceil(vmax) + 2 - lo) / 16))
    bs = 5
    m = cv2.StereoSGBM_create(minDisparity=lo, numDisparities=n, blockSize=bs, P1=8 * 3 * bs * bs,
                              P2=32 * 3 * bs * bs, disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100,
                              speckleRange=2, mode=cv2.STEREO_SGBM_MODE_SGBM)
    try:
        d = m.compute(im0, im1).astype(np.float64) / 16.0
    except cv2.error:  # OpenCV 5 refuses a disparity range wider than the image: nothing matched
        return np.full(im0.shape[:2], np.nan)
    d[d < lo] = np.nan  # SGBM's invalid marker is minDisparity - 1
    return d


def sgbm_pair(p: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, str]]:
    """SGBM on a rectified pair folder's ``im0/im1.png``: ``(estimate, disp0, non-occluded mask, calib.txt)``."""
    import cv2

    from renderer.pipeline.imageio import read_pfm

    gt = read_pfm(p / "disp0.pfm")
    mask = cv2.imread(str(p / "mask0nocc.png"), cv2.IMREAD_GRAYSCALE) == 255
    cal = dict(line.split("=", 1) for line in (p / "calib.txt").read_text().splitlines())
    im0, im1 = (cv2.imread(str(p / f"im{v}.png"), cv2.IMREAD_COLOR) for v in (0, 1))
    return sgbm(im0, im1, float(cal["vmin"]), float(cal["vmax"])), gt, mask, cal


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="/tmp/lincam_bench_rectified")
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenes", default="checker-room,cornell-box,street")
    ap.add_argument("--kind-pairs", default=None, metavar="A/B,...",
                    help="kind pairs (default: the four same-kind families; e.g. pinhole/pinhole,pinhole/two-slit for "
                         "mixed pairs, whose in-row epipoles the masks leave out)")
    a = ap.parse_args()
    kind_pairs = [tuple(t.split("/")) for t in a.kind_pairs.split(",")] if a.kind_pairs else KIND_PAIRS

    import renderer
    from renderer.products.stereo import dataset as stereo

    renderer.set_variant("llvm_ad_rgb")
    W, H = (int(v) for v in a.size.split("x"))
    stereo.generate(a.out, pairs=a.pairs, rectified=True, kind_pairs=kind_pairs, scene_names=a.scenes.split(","),
                    width=W, height=H, spp=a.spp, seed=a.seed, stream=sys.stderr)
    rows, matchable = defaultdict(list), defaultdict(list)
    scenes, matchable_scenes = defaultdict(list), defaultdict(list)
    print(f"{'pair':10s} {'scene':13s} {'kinds':20s} {'size':>8s} {'nonocc':>7s} {'bad-1 %':>8s} {'bad-2 %':>8s} "
          f"{'avgerr':>7s} {'density %':>9s} {'bad-2 given %':>13s} {'row scale':>9s} {'matchable':>9s}")
    for pr in stereo.load(a.out).pairs:
        est, gt, mask, cal = sgbm_pair(Path(pr.path))
        err = np.abs(est - gt)[mask]
        ok = np.isfinite(err)
        bad1 = 100 * np.mean(~ok | (err > 1))
        bad2 = 100 * np.mean(~ok | (err > 2))
        avg = float(np.mean(err[ok])) if ok.any() else float("nan")
        dens = 100 * ok.mean()
        bad2g = 100 * np.mean(err[ok] > 2) if ok.any() else float("nan")
        fam = "/".join(pr.info["kinds"])
        # view 1's scale along the rows against view 0's: the median of d corr0.x / dx between visible neighbours
        t0 = pr.truth(0)
        both = (t0["status"][:, 1:] == 255) & (t0["status"][:, :-1] == 255)
        dx = np.diff(t0["corr"][..., 0], axis=1)[both]
        scale = float(np.median(dx)) if dx.size else float("nan")
        ok_pair = pr.info.get("free_space", {}).get("extra_passed")
        rows[fam].append((bad1, bad2, avg, dens, bad2g))
        scenes[fam].append(pr.info["scene"])
        if ok_pair is not False:
            matchable[fam].append((bad1, bad2, avg, dens, bad2g))
            matchable_scenes[fam].append(pr.info["scene"])
        print(f"{pr.info['id']:10s} {pr.info['scene']:13s} {fam:20s} {gt.shape[1]:4d}x{gt.shape[0]:<4d} "
              f"{mask.sum():7d} {bad1:8.1f} {bad2:8.1f} {avg:7.2f} {dens:9.1f} {bad2g:13.1f} {scale:9.3f} "
              f"{'-' if ok_pair is None else 'yes' if ok_pair else 'no':>9s}")
    # the reference: the pinhole pairs of the same scenes (their per-scene mean, over the family's pairs' scenes)
    pin = defaultdict(list)
    for r, sc in zip(rows.get("pinhole/pinhole", []), scenes.get("pinhole/pinhole", [])):
        pin[sc].append(r)
    pin_mean = {sc: np.mean(rs, axis=0) for sc, rs in pin.items()}
    print("\n'/ pinhole's': against the pinhole pairs of the same scenes (their mean per scene, averaged over the "
          "family's pairs)")
    for title, table, where in (("all its pairs", rows, scenes), ("its matchable pairs", matchable, matchable_scenes)):
        print(f"\nper family (mean over {title}):")
        for fam, rs in table.items():
            m = np.mean(rs, axis=0)
            ref = np.mean([pin_mean.get(sc, np.full(5, np.nan)) for sc in where[fam]], axis=0)
            print(f"  {fam:20s} pairs {len(rs)}  bad-1 {m[0]:5.1f} %  bad-2 {m[1]:5.1f} %  avgerr {m[2]:5.2f} px  "
                  f"density {m[3]:5.1f} %  bad-2 given {m[4]:5.1f} %  bad-2 / pinhole's {m[1] / ref[1]:4.2f} "
                  f"(given: {m[4] / ref[4]:4.2f})")


if __name__ == "__main__":
    main()
