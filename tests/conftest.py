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


# ----------------------------------------------------------------------------------------------------------------
# Random cameras over each kind's whole family, and relative-pose problems built from them (tests/test_relpose_*.py
# and benchmarks/bench_relpose.py). Unlike make_camera (one jittered design per kind), every design parameter is
# drawn: field of view, retina size and tilt, slit depths, directions and offsets, twist, image size.

SIZES = ((640, 480), (800, 600), (320, 240), (1024, 768))


def _tilted(rng: np.random.Generator, axis: np.ndarray, max_deg: float) -> np.ndarray:
    """``axis`` turned by up to ``max_deg`` degrees about a random direction orthogonal to it."""
    a = axis / np.linalg.norm(axis)
    k = np.cross(a, rng.standard_normal(3))
    k /= np.linalg.norm(k)
    return Rotation.from_rotvec(k * np.radians(rng.uniform(0, max_deg))).apply(a)


def _in_plane(phi: float, tilt: float = 0.0) -> np.ndarray:
    """A direction at angle ``phi`` in the xy plane, raised by ``tilt`` radians towards z."""
    return np.array([np.cos(phi) * np.cos(tilt), np.sin(phi) * np.cos(tilt), np.sin(tilt)])


def random_camera(kind: str, rng: np.random.Generator, size: tuple[int, int] | None = None) -> cameras.LinearCamera:
    """A camera of ``kind`` drawn over its whole family, returned in its rigid local frame (:meth:`local`).

    Design frame: the scene lies along +z; the retina (``extent`` 0.4-2 wide, tilted up to 12 degrees, centred near
    the origin) and a horizontal field of view of 30-90 degrees set the depth ``f`` of the centre or slits behind
    it. pinhole: centre at ``-f`` z, offset up to 0.15 extent; orthographic: rays up to 20 degrees off z;
    two-slit: slits at ``-f`` and ``-f r`` (``r`` in 0.3-0.75 or 1.35-3), directions 45-135 degrees apart, tilted
    up to 15 degrees out of the xy plane; pushbroom: slit at ``-f``, plane normal up to 25 degrees off the slit;
    pencil: axis at ``-f``, plane direction up to 20 degrees off z, the plane turning by 6-45 degrees over half
    the retina; oblique: axis up to 20 degrees off z, twist turning rays by 3-30 degrees at the retina's edge.
    """
    w, h = SIZES[rng.integers(len(SIZES))] if size is None else size
    ext = rng.uniform(0.4, 2.0)
    retina = cameras.look_at_retina(rng.uniform(-0.05, 0.05, 3) * ext, _tilted(rng, np.array([0, 0, 1.0]), 12) * 5,
                                    _tilted(rng, np.array([0, 1.0, 0]), 10), ext, w, h)
    f = 0.5 * ext / np.tan(np.radians(rng.uniform(30, 90)) / 2)
    off = rng.uniform(-0.15, 0.15, 3) * ext * np.array([1, 1, 0])
    sign = rng.choice([-1.0, 1.0])
    if kind == "pinhole":
        cam = cameras.pinhole(np.array([0, 0, -f]) + off, retina=retina, width=w, height=h)
    elif kind == "orthographic":
        cam = cameras.orthographic(_tilted(rng, np.array([0, 0, 1.0]), 20), retina=retina, width=w, height=h)
    elif kind == "two-slit":
        r = rng.uniform(0.3, 0.75) if rng.random() < 0.5 else rng.uniform(1.35, 3.0)
        phi = rng.uniform(0, np.pi)
        d1 = _in_plane(phi, np.radians(rng.uniform(-15, 15)))
        d2 = _in_plane(phi + np.radians(rng.uniform(45, 135)), np.radians(rng.uniform(-15, 15)))
        cam = cameras.two_slit((np.array([0, 0, -f]) + off, d1), (np.array([0, 0, -f * r]) - off, d2),
                               retina=retina, width=w, height=h)
    elif kind == "pushbroom":
        d = _in_plane(rng.uniform(0, np.pi), np.radians(rng.uniform(-10, 10)))
        cam = cameras.pushbroom((np.array([0, 0, -f]) + off, d), plane_normal=_tilted(rng, d, 25), retina=retina,
                                width=w, height=h)
    elif kind == "pencil":
        d = _in_plane(rng.uniform(0, np.pi), np.radians(rng.uniform(-10, 10)))
        k = np.tan(np.radians(rng.uniform(6, 45))) / (0.5 * ext)
        cam = cameras.pencil((np.array([0, 0, -f]) + off, d), plane_direction=_tilted(rng, np.array([0, 0, 1.0]), 20),
                             twist=sign * k, retina=retina, width=w, height=h)
    elif kind == "oblique":
        k = np.tan(np.radians(rng.uniform(3, 30))) / (0.5 * ext)
        cam = cameras.oblique(off, _tilted(rng, np.array([0, 0, 1.0]), 20), twist=sign * k, retina=retina,
                              width=w, height=h)
    else:
        raise ValueError(f"`kind`: expected one of {KINDS}, got {kind!r}")
    return cam.local()[0]


def _covisible(c0: cameras.LinearCamera, c1: cameras.LinearCamera, X: np.ndarray) -> np.ndarray:
    """Points in front of both retinas that project inside both images."""
    ok = c0.visible(X) & c1.visible(X)
    for c in (c0, c1):
        with np.errstate(all="ignore"):
            u = c.project(X)
        ok &= np.isfinite(u).all(axis=1) & c.in_image(np.nan_to_num(u, nan=-1.0))
    return ok


def random_relpose_problem(k0: str, k1: str, rng: np.random.Generator, n: int, *, sigma: float = 0.0,
                           frac: float = 0.0, near_miss: float = 0.5, max_turn_deg: float = 30.0,
                           baseline: tuple[float, float] = (0.01, 1.0), held: int = 40) -> tuple:
    """A relative-pose problem over the families of :func:`random_camera` (noise in both images).

    Camera 0 is at the origin of its local frame; scene points lie on its rays at depths (local z) ``z0`` to
    ``z0 * (1.5..3)``, ``z0`` in 2-8, centre depth ``D``. The baseline (distance between the retina centres) is
    ``b D``, ``b`` log-uniform in ``baseline``; camera 1 is turned by ``theta`` (uniform in 0 to
    ``max_turn_deg``, random axis) about the point of camera 0's axis at ``lam D`` that gives that baseline
    (``lam`` at most 2; the rest of the baseline, if any, is a shift backwards and somewhat sideways).
    ``n`` matches and ``held`` held-out exact matches are drawn among the points both cameras see (drawn again,
    up to 40 times, when too few are seen; after 10, 20 and 30 draws with halved turn and baseline). Both images
    get Gaussian noise ``sigma`` px; a fraction ``frac`` of the matches are outliers, a share ``near_miss`` of
    them near misses (image-1 pixel moved 3-8 sigma plus 3-10 px in a random direction: a wrong match close to
    the right one), the rest uniform over image 1.

    Returns a dict: ``c0``, ``c1`` (local cameras), ``T`` (``X1 = T X0``), ``px0``, ``px1``, ``held0``,
    ``held1``, ``good`` (inlier mask), ``theta_deg``, ``baseline`` (``|t| / D``), ``depth`` (``D``).
    """
    c0, c1 = random_camera(k0, rng), random_camera(k1, rng)
    for attempt in range(40):
        shrink = 0.5 ** (attempt // 10)  # after 10, 20, 30 draws without a common view: half the turn and baseline
        z0 = rng.uniform(2, 8)
        z1 = z0 * rng.uniform(1.5, 3)
        D = 0.5 * (z0 + z1)
        theta = np.radians(rng.uniform(0, max_turn_deg)) * shrink
        axis = rng.standard_normal(3)
        Q = Rotation.from_rotvec(axis / np.linalg.norm(axis) * theta).as_matrix()  # camera 1's axes in frame 0
        b = np.exp(rng.uniform(*np.log(baseline))) * D * shrink
        # orbit about a point of camera 0's axis at lam D (the scene stays in view), lam up to 2; the rest of the
        # baseline a shift backwards and sideways (a shift across the view loses narrow, orthographic-like views)
        lam = min(b / max(2 * D * np.sin(theta / 2), 1e-12), 2.0)
        pivot = np.array([0, 0, lam * D])
        centre = pivot - Q @ pivot
        extra = np.append(rng.uniform(-0.3, 0.3, 2), -1.0)
        extra /= np.linalg.norm(extra)
        cb = centre @ extra
        s = -cb + np.sqrt(max(cb * cb - centre @ centre + b * b, 0.0))  # |centre + s extra| = b, s >= 0
        centre = centre + s * extra
        W = np.eye(4)  # camera 1's local frame in camera 0's (world from camera 1)
        W[:3, :3], W[:3, 3] = Q, centre
        T = np.linalg.inv(W)
        c1w = c1.transformed(W)
        X = np.zeros((0, 3))
        for _batch in range(8):  # points on rays of either camera (their common field can be a small part of one)
            m = 2 * (n + held)
            cam = c0 if _batch % 2 == 0 else c1w
            o, d = cam.rays(rng.uniform([0, 0], [cam.width, cam.height], (m, 2)))
            with np.errstate(divide="ignore", invalid="ignore"):
                Xb = o + d * ((rng.uniform(z0, z1, m) - o[:, 2]) / d[:, 2])[:, None]
            Xb = Xb[np.isfinite(Xb).all(axis=1) & (np.abs(d[:, 2]) > 0.05)]
            Xb = Xb[_covisible(c0, c1w, Xb)]
            X = np.concatenate([X, Xb])
            if len(X) >= 2 * (n + held):
                break
        if len(X) >= n + held:
            break
    else:
        raise RuntimeError(f"no co-visible scene for {k0}/{k1} after 40 draws")
    X = X[rng.permutation(len(X))[: n + held]]
    u0, u1 = c0.project(X), c1w.project(X)
    p0 = u0[:n] + rng.normal(0, sigma, (n, 2))
    p1 = u1[:n] + rng.normal(0, sigma, (n, 2))
    bad = rng.random(n) < frac
    near = bad & (rng.random(n) < near_miss)
    ang = rng.uniform(0, 2 * np.pi, n)
    r = rng.uniform(3, 8, n) * sigma + rng.uniform(3, 10, n)
    p1[near] = u1[:n][near] + (r[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1))[near]
    far = bad & ~near
    p1[far] = rng.uniform([0, 0], [c1.width, c1.height], (int(far.sum()), 2))
    return dict(c0=c0, c1=c1, T=T, px0=p0, px1=p1, held0=u0[n:], held1=u1[n:], good=~bad,
                theta_deg=float(np.degrees(theta)), baseline=float(np.linalg.norm(T[:3, 3]) / D), depth=float(D))


def run_cli(argv, cwd):
    """``lincam ARGV`` in this process with ``cwd`` as the working directory: ``(exit status, stdout, stderr)``
    (argparse's own exits included)."""
    import contextlib
    import io
    import os

    from renderer.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main([str(a) for a in argv])
            except SystemExit as e:
                rc = e.code
    finally:
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue()


def one_line_error(capsys, args):
    """``lincam ARGS`` in process must exit 2 with exactly one ``lincam: error:`` line and no traceback; the line."""
    from renderer.cli import main

    rc = main([str(a) for a in args])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("lincam: error:") and "Traceback" not in err, err
    return lines[0]
