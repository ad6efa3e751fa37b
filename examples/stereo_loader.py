"""Make a small stereo dataset of random scenes and read it back as a training set would.

Run: ``.venv/bin/python examples/stereo_loader.py [--out data/stereo-demo] [--pairs 2]``.
``StereoDataset`` is map-style (``len``, ``ds[i]``), so ``torch.utils.data.DataLoader(ds, batch_size=...)``
takes it as it is; here the batch is stacked with NumPy to show the same thing without torch.
"""

from __future__ import annotations

import argparse

import numpy as np

import lincam


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="data/stereo-demo", help="dataset folder (default: data/stereo-demo)")
    ap.add_argument("--pairs", type=int, default=2, help="stereo pairs (default 2)")
    ap.add_argument("--width", type=int, default=96, help="image width (default 96)")
    ap.add_argument("--height", type=int, default=72, help="image height (default 72)")
    args = ap.parse_args()
    lincam.generate_stereo(args.out, pairs=args.pairs, kind_pairs=[("two-slit", "pencil")], scene_names=["random"],
                           width=args.width, height=args.height, spp=8, split=(0.5, 0.5, 0.0))
    ds = lincam.StereoDataset(args.out)
    batch = {k: np.stack([ds[i][k] for i in range(len(ds))]) for k in ds[0]}  # what a default collate does
    print({k: v.shape for k, v in batch.items()})
    # the ground truth is exact: view 0's points project to corr0 in view 1's camera
    item, cam1 = ds[0], ds.camera(0, 1)
    vis = item["status0"] == lincam.VISIBLE
    err = np.abs(cam1.project(item["points0"][vis].astype(np.float64)) - item["corr0"][vis]).max()
    print(f"{vis.sum()} pixels of view 0 visible in view 1; |project(points0) - corr0| max {err:.1e} px")


if __name__ == "__main__":
    main()
