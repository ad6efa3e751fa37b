"""Relative pose of a non-central stereo pair from its matches: a lincam dataset, noisy matches, one call.

Run: ``.venv/bin/python examples/relative_pose_from_dataset.py [--out data/pose-demo] [--noise 0.5]``.
``StereoDataset.local_pair`` gives both cameras in their own rigid frames and the true relative pose between
them; ``estimate_relative_pose`` recovers it from pixel matches (here the dataset's exact matches with Gaussian
noise in both images and 20 % of them replaced by wrong ones), and says how well the matches determine it
(``rotation_std_deg``, ``translation_std``: the rms errors its first-order covariance predicts).
"""

from __future__ import annotations

import argparse

import numpy as np

import lincam


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="data/pose-demo", help="dataset folder (made if missing)")
    ap.add_argument("--noise", type=float, default=0.5, help="pixel noise added to both images (default 0.5)")
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    args = ap.parse_args()
    lincam.generate_stereo(args.out, pairs=1, kind_pairs=[("two-slit", "pencil")], scene_names=["checker-room"],
                           width=args.width, height=args.height, spp=4, stride=4)
    ds = lincam.StereoDataset(args.out)

    # the three lines: local cameras and truth, matches, the estimate
    cam0, cam1, R_true, t_true = ds.local_pair(0)
    m = ds.pair(0).matches
    rng = np.random.default_rng(1)
    pick = rng.choice(len(m["px0"]), min(300, len(m["px0"])), replace=False)
    px0 = m["px0"][pick] + rng.normal(0, args.noise, (len(pick), 2))
    px1 = m["px1"][pick] + rng.normal(0, args.noise, (len(pick), 2))
    wrong = rng.random(len(pick)) < 0.2
    px1[wrong] = rng.uniform([0, 0], [cam1.width, cam1.height], (int(wrong.sum()), 2))
    est = lincam.estimate_relative_pose(cam0, cam1, px0, px1)
    if not est:
        raise SystemExit(f"no pose: {est.message}")
    angle = np.degrees(np.arccos(np.clip((np.trace(est.R.T @ R_true) - 1) / 2, -1, 1)))
    t_err = np.linalg.norm(est.t - t_true) / np.linalg.norm(t_true)
    print(f"{len(pick)} matches ({int(wrong.sum())} wrong), noise {args.noise} px in both images")
    print(f"the estimate's own uncertainty (first-order, noise sigma {est.sigma:.2f} px estimated from its "
          f"{int(est.inliers.sum())} inliers): rms {est.rotation_std_deg:.3f} deg, "
          f"{est.translation_std / np.linalg.norm(est.t):.2%} of |t|")
    print(f"rotation error {angle:.3f} deg, translation error {t_err:.2%} of |t| = {np.linalg.norm(t_true):.4g} "
          f"scene units, {int(est.inliers.sum())} inliers")


if __name__ == "__main__":
    main()
