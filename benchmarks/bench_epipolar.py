"""Epipolar estimation under pixel noise and outliers, against PoseLib's generalized relative pose.

Run: ``.venv/bin/pip install poselib && .venv/bin/python benchmarks/bench_epipolar.py [--trials 3]``.
For each camera pair, noise level (0-2 px Gaussian on image 1) and outlier fraction (0-40 %):

* lincam: RANSAC over the calibrated essential matrix (15 matches per sample, Sampson threshold 3 sigma,
  at least 1 px), then `cameras.relative_pose` on the inliers (ray-incidence least squares from 8 random
  starts, polished on robust Sampson distances), inliers re-selected under that pose and polished again;
* PoseLib: a RANSAC loop around `gen_relpose_6pt` scored by the 3D line-to-line distance, then
  `refine_generalized_relative_pose` with one camera per ray (its own RANSAC hangs with one camera per ray).

Reported per cell (median over trials): Sampson error in px of held-out exact matches under the estimated
epipolar geometry (E's for lincam-E; the F of the estimated pose for both pose pipelines), rotation error
(degrees) and translation error (world units).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
from conftest import make_camera  # noqa: E402

from cameras.epipolar import OMEGA, CalibratedEssentialModel, ransac, relative_pose, sampson_residuals  # noqa: E402
from cameras.lines import line_map  # noqa: E402


def rot_err(Ra, Rb):
    return np.degrees(np.linalg.norm(Rotation.from_matrix(Ra @ Rb.T).as_rotvec()))


def poselib_pose(o0, d0, o1, d1, thr, rng, max_trials=400):
    import poselib

    n = len(o0)
    best, best_inl = None, None
    for _ in range(max_trials):
        idx = rng.choice(n, 6, replace=False)
        for pose in poselib.gen_relpose_6pt(o0[idx], d0[idx], o1[idx], d1[idx]):
            R, t = np.asarray(pose.R), np.asarray(pose.t)
            po, pd = o0 @ R.T + t, d0 @ R.T
            c = np.cross(pd, d1)
            cn = np.linalg.norm(c, axis=1)
            dist = np.abs(np.einsum("ij,ij->i", o1 - po, c)) / np.maximum(cn, 1e-12)
            inl = dist < thr
            if best_inl is None or inl.sum() > best_inl.sum():
                best, best_inl = pose, inl
    if best is None:
        return None
    # refine with one camera per ray: camera centre at the ray origin, the ray along its +z
    matches, ext1, ext2, cams = [], [], [], []
    for i in np.flatnonzero(best_inl):
        for o, d, ext in ((o0[i], d0[i], ext1), (o1[i], d1[i], ext2)):
            Rz = Rotation.align_vectors([[0, 0, 1.0]], [d])[0].as_matrix()
            p = poselib.CameraPose()
            p.R = Rz
            p.t = -Rz @ o
            ext.append(p)
        m = poselib.PairwiseMatches()
        m.cam_id1 = m.cam_id2 = len(matches)
        m.x1 = np.zeros((1, 2))
        m.x2 = np.zeros((1, 2))
        matches.append(m)
        cams.append(poselib.Camera("SIMPLE_PINHOLE", [1.0, 0.0, 0.0], 2, 2))
    try:
        refined, _ = poselib.refine_generalized_relative_pose(matches, best, ext1, cams, ext2, cams, {})
    except Exception:  # noqa: BLE001 - keep the RANSAC pose if refinement fails
        refined = best
    return np.asarray(refined.R), np.asarray(refined.t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--matches", type=int, default=200)
    ap.add_argument("--pairs", default="two-slit:two-slit,pencil:oblique,pushbroom:two-slit")
    args = ap.parse_args()
    try:
        import poselib  # noqa: F401
        have_poselib = True
    except ImportError:
        have_poselib = False
        print("(poselib not installed: `pip install poselib` for the baseline columns)")
    noises = (0.0, 0.25, 0.5, 1.0, 2.0)
    outliers = (0.0, 0.2, 0.4)
    print("cell: median over trials of [held-out Sampson px | rotation err deg | translation err]")
    for spec in args.pairs.split(","):
        k0, k1 = spec.split(":")
        print(f"\n== {k0} / {k1} (640x480) ==")
        print(f"{'noise':>5s} {'out':>4s} | {'lincam E':>9s} | {'lincam pose':>28s} | {'PoseLib 6pt+refine':>28s}")
        for sigma in noises:
            for frac in outliers:
                cells = {"E": [], "ours": [], "pl": []}
                t_ours = t_pl = 0.0
                for trial in range(args.trials):
                    rng = np.random.default_rng([trial, int(sigma * 100), int(frac * 100)])
                    c0 = make_camera(k0, 10 + trial, world=False, width=640, height=480)
                    c1l = make_camera(k1, 20 + trial, world=False, width=640, height=480)
                    T = np.eye(4)
                    T[:3, :3] = Rotation.from_rotvec(rng.uniform(-0.1, 0.1, 3)).as_matrix()
                    T[:3, 3] = rng.uniform(-0.4, 0.4, 3)
                    c1 = c1l.transformed(np.linalg.inv(T))
                    X = rng.uniform([-1.5, -1.2, 3], [1.5, 1.2, 7], (2 * args.matches, 3))
                    u0, u1 = c0.project(X), c1.project(X)
                    ok = c0.in_image(u0) & c1.in_image(u1)
                    u0, u1 = u0[ok], u1[ok]
                    n = min(args.matches, len(u0) // 2)
                    tr0, tr1, ho0, ho1 = u0[:n], u1[:n].copy(), u0[n:2 * n], u1[n:2 * n]
                    tr1 += rng.normal(0, sigma, tr1.shape)
                    bad = rng.random(n) < frac
                    tr1[bad] = rng.uniform([0, 0], [640, 480], (bad.sum(), 2))
                    thr = max(3 * sigma, 1.0)
                    t0 = time.perf_counter()
                    Model = CalibratedEssentialModel.for_cameras(c0, c1l)
                    em, inl = ransac(Model, (tr0, tr1), min_samples=Model.min_samples, residual_threshold=thr,
                                     max_trials=20000, rng=trial)
                    if em:
                        cells["E"].append(np.median(em.residuals(ho0, ho1)))
                        # the pose is found in camera 1's local frame: c1 pixels are those of c1l moved by T^-1
                        pose = relative_pose(c0, c1l, tr0[inl], tr1[inl], starts=8, rng=trial, robust_scale=thr)
                        P0, P1 = c0.inverse_projection_matrix(), c1l.inverse_projection_matrix()
                        F = P0.T @ OMEGA @ line_map(np.linalg.inv(pose.matrix)) @ P1
                        # re-select the inliers under the pose and polish once more
                        inl2 = sampson_residuals(F, tr0, tr1) < thr
                        if inl2.sum() >= 8:
                            pose = relative_pose(c0, c1l, tr0[inl2], tr1[inl2], starts=0, init=pose,
                                                 robust_scale=thr)
                            F = P0.T @ OMEGA @ line_map(np.linalg.inv(pose.matrix)) @ P1
                        cells["ours"].append((np.median(sampson_residuals(F, ho0, ho1)), rot_err(pose.R, T[:3, :3]),
                                              np.linalg.norm(pose.t - T[:3, 3])))
                    t_ours += time.perf_counter() - t0
                    if have_poselib:
                        t0 = time.perf_counter()
                        o0, d0 = c0.rays(tr0)
                        o1, d1 = c1l.rays(tr1)
                        # a random rotation of the frames avoids PoseLib's degenerate axis-aligned pushbroom case
                        Q = Rotation.from_rotvec(rng.uniform(-1, 1, 3)).as_matrix()
                        res = poselib_pose(o0 @ Q.T, d0 @ Q.T, o1 @ Q.T, d1 @ Q.T,
                                           thr * np.linalg.norm(c0.ex) * 5, rng)
                        if res is not None:
                            Rq, tq = res
                            R, t = Q.T @ Rq @ Q, Q.T @ tq
                            Tm = np.eye(4)
                            Tm[:3, :3], Tm[:3, 3] = R, t
                            P0, P1 = c0.inverse_projection_matrix(), c1l.inverse_projection_matrix()
                            F = P0.T @ OMEGA @ line_map(np.linalg.inv(Tm)) @ P1
                            cells["pl"].append((np.median(sampson_residuals(F, ho0, ho1)), rot_err(R, T[:3, :3]),
                                                np.linalg.norm(t - T[:3, 3])))
                        t_pl += time.perf_counter() - t0

                def fmt(v):
                    if not v:
                        return f"{'failed':>28s}"
                    a = np.median(np.array(v), axis=0)
                    return f"{a[0]:8.3f} px {a[1]:7.3f} deg {a[2]:7.4f}"

                e = f"{np.median(cells['E']):6.3f} px" if cells["E"] else "   failed"
                print(f"{sigma:5.2f} {frac:4.0%} | {e:>9s} | {fmt(cells['ours'])} | {fmt(cells['pl'])}"
                      f"   ({t_ours / args.trials:.1f} s / {t_pl / args.trials:.1f} s)", flush=True)


if __name__ == "__main__":
    main()
