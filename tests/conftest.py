"""Shared fixtures: one `make_camera(kind, **overrides)` factory for every camera kind."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import settings
from scipy.spatial.transform import Rotation

import cameras

# property-based tests are seeded: the same examples on every machine and run
settings.register_profile("lincam", derandomize=True, deadline=None)
settings.load_profile("lincam")

KINDS = ("pinhole", "orthographic", "two-slit", "pushbroom", "pencil", "oblique")


def random_rigid(rng: np.random.Generator) -> np.ndarray:
    """A random rotation and translation (4x4)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    T = np.eye(4)
    T[:3, :3] = q
    T[:3, 3] = rng.uniform(-3, 3, 3)
    return T


def make_camera(kind: str, seed: int | None = 0, *, width: int = 64, height: int = 48, world: bool = True,
                **overrides) -> cameras.LinearCamera:
    """A camera of the given kind looking along +z at a scene in z in [2, 10], jittered by ``seed``.

    ``seed=None`` gives the nominal camera; ``world=True`` also moves it by a random rigid transform.
    Keyword overrides replace constructor arguments.
    """
    rng = np.random.default_rng(seed)

    def j(scale: float, n: int = 3) -> np.ndarray:
        return np.zeros(n) if seed is None else rng.uniform(-scale, scale, n)

    retina = cameras.look_at_retina(j(0.1), np.array([0, 0, 1.0]) + j(0.1), [0, 1, 0], 2.0, width, height)
    if kind == "pinhole":
        args = dict(centre=np.array([0, 0, -1.5]) + j(0.2), retina=retina, width=width, height=height)
        args.update(overrides)
        cam = cameras.pinhole(args.pop("centre"), **args)
    elif kind == "orthographic":
        args = dict(direction=np.array([0.1, 0.05, 1]) + j(0.1), retina=retina, width=width, height=height)
        args.update(overrides)
        cam = cameras.orthographic(args.pop("direction"), **args)
    elif kind == "two-slit":
        args = dict(slit1=(np.array([0, 0, -1.0]) + j(0.1), np.array([0, 1, 0.0]) + j(0.1)),
                    slit2=(np.array([0, 0, -2.0]) + j(0.1), np.array([1, 0, 0.0]) + j(0.1)),
                    retina=retina, width=width, height=height)
        args.update(overrides)
        cam = cameras.two_slit(args.pop("slit1"), args.pop("slit2"), **args)
    elif kind == "pushbroom":
        args = dict(slit=(np.array([0, 0, -1.0]) + j(0.1), np.array([1, 0, 0.0]) + j(0.1)),
                    plane_normal=np.array([1, 0, 0.0]) + j(0.1), retina=retina, width=width, height=height)
        args.update(overrides)
        cam = cameras.pushbroom(args.pop("slit"), **args)
    elif kind == "pencil":
        args = dict(axis=(np.array([0, 0, -1.0]) + j(0.1), np.array([1, 0, 0.0]) + j(0.1)),
                    plane_direction=np.array([0, 0, 1.0]) + j(0.1), twist=0.3 + j(0.1, 1)[0],
                    retina=retina, width=width, height=height)
        args.update(overrides)
        cam = cameras.pencil(args.pop("axis"), **args)
    elif kind == "oblique":
        args = dict(point=j(0.2), axis=np.array([0, 0, 1.0]) + j(0.1), twist=0.25 + j(0.1, 1)[0],
                    retina=retina, width=width, height=height)
        args.update(overrides)
        cam = cameras.oblique(args.pop("point"), args.pop("axis"), **args)
    else:
        raise ValueError(f"unknown kind {kind!r}")
    if world and seed is not None:
        cam = cam.transformed(random_rigid(rng))
    return cam


def synthetic_matches(k0: str, k1: str, rng: np.random.Generator, seed: int, n: int, *, sigma: float = 0.0,
                      frac: float = 0.0, size: tuple[int, int] = (640, 480), oversample: int = 3) -> tuple:
    """A synthetic relative-pose problem, the one of ``tests/test_relative_pose.py`` and ``bench_epipolar.py``.

    Camera 0 (kind ``k0``, seed ``10 + seed``) and camera 1 (``k1``, ``20 + seed``) in their local frames; camera
    1 moved by a motion ``T`` drawn from ``rng`` (``X1 = T X0``: a turn of up to 0.1 rad per axis, a translation
    of up to 0.4 per axis); ``oversample n`` random points at depth 3-7, those seen by both split into ``n``
    matches and as many held-out ones; image 1 of the matches gets ``sigma`` px of Gaussian noise, and a fraction
    ``frac`` of them is replaced by uniform outliers.

    Returns ``(c0, c1_local, T, px0, px1, held0, held1, inlier_mask)``.
    """
    w, h = size
    c0 = make_camera(k0, 10 + seed, world=False, width=w, height=h)
    c1l = make_camera(k1, 20 + seed, world=False, width=w, height=h)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.uniform(-0.1, 0.1, 3)).as_matrix()
    T[:3, 3] = rng.uniform(-0.4, 0.4, 3)
    c1 = c1l.transformed(np.linalg.inv(T))  # camera 1 in camera 0's frame
    X = rng.uniform([-1.5, -1.2, 3], [1.5, 1.2, 7], (oversample * n, 3))
    u0, u1 = c0.project(X), c1.project(X)
    ok = c0.in_image(u0) & c1.in_image(u1)
    u0, u1 = u0[ok], u1[ok]
    m = min(n, len(u0) // 2)
    p0, p1, h0, h1 = u0[:m], u1[:m].copy(), u0[m:2 * m], u1[m:2 * m]
    p1 += rng.normal(0, sigma, p1.shape)
    bad = rng.random(m) < frac
    p1[bad] = rng.uniform([0, 0], [w, h], (int(bad.sum()), 2))
    return c0, c1l, T, p0, p1, h0, h1, ~bad


def scene_points(cam: cameras.LinearCamera, n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Random pixels inside the image and points on their rays at distances 1..8 from the retina."""
    rng = np.random.default_rng(seed)
    px = rng.uniform([0, 0], [cam.width, cam.height], (n, 2))
    o, d = cam.rays(px)
    t = rng.uniform(1, 8, (n, 1))
    return px, o + t * d


@pytest.fixture(params=KINDS)
def kind(request) -> str:
    return request.param
