"""Oblique stereo pairs rectified by resampling (``cameras.epipolar.rectify_quadrics``), scored with OpenCV's SGBM.

For each scene, a Pajdla-like oblique pair: the left and right Clifford parallels about an axis beside the view
(maps ``diag(S, S)`` and ``diag(S, -S)``, the axis ``2 E`` from the retina centre, ``E`` the width of the scene's
default orthographic view, the axis direction stretched so that the rays tilt by a few degrees), view 1's retina
moved across so that both see the same part of a plane ``Pi`` behind the scene. Their epipolar surfaces are
hyperboloids of one sheet (``stereo_compatible`` says ``family="quadrics"``); no linear camera rectifies them, so
each view is rendered by lincam on a retina that covers what the rectified view needs (2x finer) and resampled
bilinearly at the rectified pixels (``QuadricRectification.source_pixels``).

Ground truth is cast exactly along each rectified pixel's ray of view 0 (Mitsuba ``ray_intersect``): the hit
``X``, its pixel in rectified view 1 (``rectified_coordinates``), visibility there (view 1's ray through ``X``
hits ``X`` first, from the same side), so ``disp0 = x0 - x1`` and a 0 / 128 / 255 mask as MiddEval3 uses. Checked
on every visible pixel: ``|y0 - y1|`` (rows of corresponding points), the triangulated point against the cast
hit (``triangulate``, relative to the depth).

Baselines, scored the same way (``bench_rectified.sgbm``: blockSize 5, the disparity range from the ground truth):
"pinhole, same view": two pinholes at the oblique view's retina centre whose image width at ``Pi`` is the oblique
view's (they see the same surfaces), view 1 moved along the rows for the same disparity range, rendered directly,
the same ground-truth code; "pinhole, dataset": ``lincam stereo --rectified`` pinhole pairs of the same scenes (their
own default views). Needs ``opencv-python-headless`` (``pip install -e '.[bench]'``).

    nice -n 10 .venv/bin/python benchmarks/bench_quadric_rectified.py [--scenes cornell-box,checker-room,street]
        [--size 320x240] [--spp 32] [--out DIR]

Measured here (320x240, 32 spp, ``--scenes cornell-box,checker-room,street,random:1,random:2``, about 4 minutes):
every visible pixel's rows agree to 2e-11 px and the triangulated point to 1.5e-12 of the depth; SGBM bad-2
oblique 42.9 %, pinhole same view 31.6 % (1.36x), pinhole dataset 28.2 % (1.52x); per scene 18.5-84.5 % (oblique)
against 19.0-69.4 % (pinhole, same view); cornell-box's smooth walls defeat SGBM in both.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from functools import partial
from pathlib import Path

import numpy as np


def score(est: np.ndarray, gt: np.ndarray, mask: np.ndarray) -> tuple[float, ...]:
    err = np.abs(est - gt)[mask]
    ok = np.isfinite(err)
    return (100 * np.mean(~ok | (err > 1)), 100 * np.mean(~ok | (err > 2)),
            float(np.mean(err[ok])) if ok.any() else float("nan"), 100 * ok.mean(),
            100 * np.mean(err[ok] > 2) if ok.any() else float("nan"))


def pinhole_pair(ortho, W: int, H: int, plane_depth: float, near_depth: float, max_disp_frac: float):
    """Two pinholes at the orthographic view's retina centre, looking the same way, the image width at
    ``plane_depth`` equal to the orthographic view's: they see what the oblique pair sees. View 1 is moved along
    the rows (a rectified pair as it is) so that the disparity range ``d(near) - d(plane)`` equals the oblique
    pair's ``max_disp_frac`` of the width."""
    import cameras

    o, d = ortho.rays(np.array([[0.5 * ortho.width, 0.5 * ortho.height]]))
    eye, f = o[0], d[0] / np.linalg.norm(d[0])
    E = float(np.linalg.norm(ortho.ex) * ortho.width)
    fov = float(np.degrees(2 * np.arctan(0.5 * E / plane_depth)))
    up = -ortho.ey / np.linalg.norm(ortho.ey)
    p0 = cameras.pinhole(eye, target=eye + f, up=up, fov=fov, width=W, height=H)
    fpx = 0.5 * W / np.tan(np.radians(fov) / 2)
    near_depth = min(near_depth, 0.75 * plane_depth)  # as the oblique pair: a depth range of at least a quarter
    b = max_disp_frac * W / (fpx * (1 / near_depth - 1 / plane_depth))
    T = np.eye(4)
    T[:3, 3] = b * p0.ex / np.linalg.norm(p0.ex)  # view 1 to the right: positive disparity x0 - x1
    return p0, p0.transformed(T)


def ground_truth(sc, cast, o0: np.ndarray, d0: np.ndarray, coords1, cam1, g: np.ndarray, W: int, H: int):
    """Exact disparity and a 0 / 128 / 255 mask of view 0's rays ``(o0, d0)``: hit ``X``, its pixel in view 1
    (``coords1(X)``), visible there when ``cam1``'s ray through ``X`` hits ``X`` first from the same side."""
    valid0, t0, n0, _ = cast(sc, o0, d0)
    X = o0 + t0[:, None] * d0
    xy1 = np.full((W * H, 2), np.nan)
    xy1[valid0] = coords1(X[valid0])
    u1 = np.full((W * H, 2), np.nan)
    u1[valid0] = cam1.project(X[valid0])
    o1, d1 = cam1.rays(np.nan_to_num(u1))
    valid1, t1, _, _ = cast(sc, o1, d1)
    with np.errstate(invalid="ignore"):
        same_point = np.linalg.norm(o1 + t1[:, None] * d1 - X, axis=1) <= 1e-3 * np.maximum(t0, 1e-9) + 1e-5
        same_side = np.sign(np.sum(n0 * d0, 1)) == np.sign(np.sum(n0 * d1, 1))
        inside = (np.isfinite(xy1).all(1) & (xy1[:, 0] >= 0) & (xy1[:, 0] < W) & (xy1[:, 1] >= 0)
                  & (xy1[:, 1] < H))
    vis = valid0 & valid1 & same_point & same_side & inside
    disp = np.where(valid0, g[:, 0] - xy1[:, 0], np.inf)
    mask = np.where(vis, 255, np.where(valid0 & inside, 128, 0)).astype(np.uint8)
    rows = float(np.max(np.abs(xy1[vis, 1] - g[vis, 1]))) if vis.any() else float("nan")
    x1g, visg = xy1[:, 0].reshape(H, W), vis.reshape(H, W)
    both = visg[:, 1:] & visg[:, :-1]
    row_scale = float(np.median(np.diff(x1g, axis=1)[both])) if both.any() else float("nan")
    return disp.reshape(H, W), mask.reshape(H, W), X, t0, vis, rows, row_scale


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="cornell-box,checker-room,street")
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--spp", type=int, default=32)
    ap.add_argument("--out", default="/tmp/lincam_bench_quadric")
    ap.add_argument("--max-disparity", type=float, default=0.05,
                    help="both pairs' disparity range (from the 10th percentile of the oblique view's depths to the "
                         "plane behind the scene), as a fraction of the width (default 0.05)")
    ap.add_argument("--no-dataset", action="store_true", help="skip the lincam stereo --rectified pinhole pairs")
    a = ap.parse_args()
    import cv2
    from bench_rectified import sgbm, sgbm_pair

    import renderer
    from cameras.epipolar import rectify_quadrics, stereo_compatible
    from renderer.pipeline.imageio import to_srgb8
    from renderer.pipeline.render import render
    from renderer.pipeline.scene import resolve_scene
    from renderer.products.stereo import dataset as stereo
    from renderer.products.stereo.freespace import _cast
    from renderer.products.stereo.resampled import oblique_pair, source_camera, source_size

    renderer.set_variant("llvm_ad_rgb")
    W, H = (int(v) for v in a.size.split("x"))
    names = a.scenes.split(",")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    g = np.stack(np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5), -1).reshape(-1, 2)
    results = {}

    def scored(key, ims, gt, mask, rows, tri):
        dv = gt[mask == 255]
        est = sgbm(ims[0], ims[1], float(dv.min()), float(dv.max()))
        results[key] = score(est, gt, mask == 255) + (rows, tri, int((mask == 255).sum()),
                                                      f"{dv.min():.1f}..{dv.max():.1f}")

    for name in names:
        stem = name.replace(":", "-")  # random:1 -> random-1 in file names
        source = resolve_scene(name)
        ortho = source.default_camera("orthographic", W, H)
        sc, _ = source.load(ortho, spp=1)
        valid, t, _, _ = _cast(sc, *ortho.rays(g))
        near, far = float(np.percentile(t[valid], 10)), float(np.percentile(t[valid], 99.5))
        c0, c1, info = oblique_pair(ortho, far * 1.05, near, a.max_disparity)
        # the oblique view sees other things than the orthographic one: its own depths, then the pair again
        valid, t, _, _ = _cast(sc, *c0.rays(g))
        near, far = float(np.percentile(t[valid], 10)), float(np.percentile(t[valid], 99.5))
        D = far * 1.05
        c0, c1, info = oblique_pair(ortho, D, near, a.max_disparity)
        comp = stereo_compatible(c0, c1)
        rect = rectify_quadrics(c0, c1, depth=D, width=W, height=H)
        # the rectified images: each view rendered on a retina covering its source pixels, resampled
        ims = []
        size = source_size(rect)
        for v, cam in ((0, c0), (1, c1)):
            sp = rect.source_pixels(v, g)
            src, to_idx = source_camera(cam, sp, size)
            img = render(source, src, spp=a.spp, progress=False).rgb.astype(np.float32)
            m = to_idx(sp).astype(np.float32).reshape(H, W, 2)
            rs = cv2.remap(img, m[..., 0], m[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                           borderValue=(0, 0, 0))
            ims.append(to_srgb8(rs)[..., ::-1].copy())   # OpenCV's BGR
            cv2.imwrite(str(out / f"{stem}_oblique_im{v}.png"), ims[-1])
        gt, mask, X, t0, vis, rows, row_scale = ground_truth(
            sc, _cast, *rect.rays(0, g), partial(rect.rectified_coordinates, 1), c1, g, W, H)
        Xt = rect.triangulate(g[vis], gt.ravel()[vis])
        tri = float(np.max(np.linalg.norm(Xt - X[vis], axis=1) / t0[vis])) if vis.any() else float("nan")
        cv2.imwrite(str(out / f"{stem}_oblique_mask0nocc.png"), mask)
        scored((name, "oblique/oblique"), ims, gt, mask, rows, tri)
        dv = gt[mask == 255]
        print(f"{name}: oblique pair {comp.case}; r0 {info['r0']:.3g}, stretch {info['k']:.3g}, tilt "
              f"{info['tilt_deg']:.1f} deg, plane at {D:.3g}; disparity {dv.min():.1f}..{dv.max():.1f} px; "
              f"max |y0 - y1| {rows:.2g} px, triangulation {tri:.2g} of the depth; row scale {row_scale:.3f}",
              file=sys.stderr)
        # the pinhole pair that sees the same: rendered directly, the same ground truth
        p0, p1 = pinhole_pair(ortho, W, H, D, near, a.max_disparity)
        pims = [to_srgb8(render(source, p, spp=a.spp, progress=False).rgb)[..., ::-1].copy() for p in (p0, p1)]
        for v in (0, 1):
            cv2.imwrite(str(out / f"{stem}_pinhole_im{v}.png"), pims[v])
        gt, mask, X, t0, vis, rows, _ = ground_truth(sc, _cast, *p0.rays(g), p1.project, p1, g, W, H)
        scored((name, "pinhole, same view"), pims, gt, mask, rows, float("nan"))
    if not a.no_dataset:  # lincam stereo --rectified pinhole pairs of the same scenes (their own views)
        ds_dir = out / "pinhole"
        shutil.rmtree(ds_dir, ignore_errors=True)  # made anew: the settings may have changed
        stereo.generate(ds_dir, pairs=len(names), rectified=True, kind_pairs=[("pinhole", "pinhole")],
                        scene_names=names, width=W, height=H, spp=a.spp, seed=0, stream=sys.stderr)
        for pr in stereo.load(ds_dir).pairs:
            est, gt, mask, cal = sgbm_pair(Path(pr.path))
            results[(pr.info["scene"], "pinhole, dataset")] = score(est, gt, mask) + (
                float("nan"), float("nan"), int(mask.sum()), f"{float(cal['vmin']):.1f}..{float(cal['vmax']):.1f}")
    print("\n| scene | pair | disparity px | non-occluded | bad-1 % | bad-2 % | avg err px | density % | "
          "bad-2 given % | max abs(y0 - y1) px | triangulation |\n|---|---|---|---|---|---|---|---|---|---|---|")
    for (name, fam), (b1, b2, avg, dens, b2g, rows, tri, n, vr) in sorted(results.items()):
        print(f"| {name} | {fam} | {vr} | {n} | {b1:.1f} | {b2:.1f} | {avg:.2f} | {dens:.1f} | {b2g:.1f} | "
              f"{rows:.2g} | {tri:.2g} |")
    fams = sorted({f for _, f in results})
    mean = {f: np.mean([v[:5] for (_, ff), v in results.items() if ff == f], axis=0) for f in fams}
    for f, m in mean.items():
        print(f"mean {f:20s} bad-1 {m[0]:5.1f} %  bad-2 {m[1]:5.1f} %  avgerr {m[2]:5.2f} px  density {m[3]:5.1f} %  "
              f"bad-2 given {m[4]:5.1f} %")
    for f in fams:
        if f != "oblique/oblique":
            print(f"bad-2 oblique / {f}: {mean['oblique/oblique'][1] / mean[f][1]:.2f}  "
                  f"(bad-2 given: {mean['oblique/oblique'][4] / mean[f][4]:.2f})")


if __name__ == "__main__":
    main()
