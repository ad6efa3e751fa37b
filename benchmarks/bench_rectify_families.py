"""Accuracy of the rectification of stereo-compatible pairs, per family (pure NumPy, no render).

For each family: view 0 placed with ``cameras.look_at`` (or built by hand for the mixed pairs), view 1 from
``stereo_partner`` or by hand, then ``rectify``; random scene points on rays of rectified view 0 at distances
1..8 that rectified view 1 sees are projected into both views with the cameras' own direct projection. Reported:
``max |y0 - y1|`` (px), the largest relative error of ``depth_from_disparity`` (both views) against
``|X - ray origin|`` (also over the points at least 2 px from their row's epipole, where depth is
well conditioned: at the epipole both views see along one ray), and the time of ``stereo_compatible`` +
``rectify`` next to the time of ``fundamental_matrix`` for the same pair (the ratio is the cost of the test
in units of one F).

    nice -n 10 .venv/bin/python benchmarks/bench_rectify_families.py [--size 320x240] [--points 200000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cameras
from cameras.epipolar import fundamental_matrix, rectify, stereo_compatible, stereo_partner


def _pairs(W: int, H: int) -> dict[str, tuple[cameras.LinearCamera, cameras.LinearCamera]]:
    eye, target = [0.4, 0.3, 4.0], [0.0, 0.0, 0.0]
    out = {}
    for kind in ("pinhole", "two-slit", "pushbroom", "pencil"):
        c0 = cameras.look_at(kind, eye, target, width=W, height=H)
        out[f"{kind}/{kind} (stereo_partner)"] = (c0, stereo_partner(c0, 0.25))
    ret = cameras.look_at_retina([0, 0, 0], [0, 0, 1], [0, 1, 0], 2.0, W, H)
    ret1 = cameras.look_at_retina([-0.3, 0, 0], [-0.3, 0, 1], [0, 1, 0], 2.0, W, H)
    out["pinhole/two-slit (slit through the centre)"] = (
        cameras.pinhole([0, 0, -1.0], retina=ret, width=W, height=H),
        cameras.two_slit(([-0.3, 0, -1.0], [1.0, 0, 0]), ([-0.3, 0, -2.5], [0, 1.0, 0]), retina=ret1, width=W,
                         height=H))
    s = ([0, 0, -1.0], [1.0, 0, 0])
    out["pushbroom/pushbroom (one path, fore/aft)"] = (
        cameras.pushbroom(s, plane_normal=[1, 0, 0.25], retina=ret, width=W, height=H),
        cameras.pushbroom(s, plane_normal=[1, 0, -0.25], retina=ret1, width=W, height=H))
    out["two-slit/pencil (slit = axis)"] = (
        cameras.two_slit(([0, 0, -1.0], [1.0, 0, 0]), ([0, 0, -2.5], [0, 1.0, 0]), retina=ret, width=W, height=H),
        cameras.pencil(([0, 0, -1.0], [1.0, 0, 0]), plane_direction=[0, 0, 1.0], twist=0.3, retina=ret1, width=W,
                       height=H))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    W, H = (int(v) for v in a.size.split("x"))
    rng = np.random.default_rng(a.seed)
    print(f"{'family':46s} {'rect WxH':>9s} {'points':>7s} {'max|dy| px':>11s} {'depth0 rel':>11s} "
          f"{'depth1 rel':>11s} {'>=2px epi':>10s} {'test+rect / F':>13s}")
    for name, (c0, c1) in _pairs(W, H).items():
        t0 = time.perf_counter()
        for _ in range(5):
            fundamental_matrix(c0, c1)
        tf = (time.perf_counter() - t0) / 5
        t0 = time.perf_counter()
        for _ in range(5):
            comp = stereo_compatible(c0, c1)
            rp = rectify(c0, c1)
        tr = (time.perf_counter() - t0) / 5
        assert comp, comp.reason
        px = rng.uniform([0, 0], [rp.width, rp.height], (a.points, 2))
        o0, d0 = rp.cam0.rays(px)
        X = o0 + rng.uniform(1, 8, (a.points, 1)) * d0
        u1 = rp.cam1.project(X)
        ok = rp.cam1.in_image(u1) & rp.cam1.visible(X)
        px, X, o0, u1 = px[ok], X[ok], o0[ok], u1[ok]
        u0 = rp.cam0.project(X)
        dy = np.max(np.abs(u0[:, 1] - u1[:, 1]))
        disp = u0[:, 0] - u1[:, 0]
        e0 = np.max(np.abs(rp.depth_from_disparity(u0, disp) / np.linalg.norm(X - o0, axis=1) - 1))
        o1, _ = rp.cam1.rays(u1)
        e1 = np.max(np.abs(rp.depth_from_disparity(u1, disp, view=1) / np.linalg.norm(X - o1, axis=1) - 1))
        far = np.abs(u0[:, 0] - rp.row_epipoles(u0[:, 1])[:, 0]) >= 2
        depth_far = rp.depth_from_disparity(u0[far], disp[far])
        e2 = np.max(np.abs(depth_far / np.linalg.norm(X[far] - o0[far], axis=1) - 1))
        print(f"{name:46s} {rp.width:4d}x{rp.height:<4d} {len(X):7d} {dy:11.2e} {e0:11.2e} {e1:11.2e} {e2:10.2e} "
              f"{tr / tf:13.1f}")


if __name__ == "__main__":
    main()
