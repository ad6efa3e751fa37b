"""Reprojection error of every camera kind against its distance from the origin, through the CLI.

For each distance ``d`` the script writes a Cornell-box-like Mitsuba XML scene and, per kind, the
camera file of ``cameras.look_at(kind, eye, target, fov=39.3)`` (a world-space ``linear`` camera:
small retina, as users get it), then runs ``lincam check SCENE --camera cam.json``
and reads its largest error, with the float32 bound ``lincam check`` reports for that camera (``b``).

* ``--mode scale`` (default): the canonical box's coordinates (0..556) scaled by ``d / 800``, eye at
  ``(278, 273, -800) d / 800``: at ``d = 800`` it is the real thing. Same picture at every ``d``: the
  error should not depend on ``d``.
* ``--mode translate``: the box at 1/100 of its size (5.6 units), moved so that the eye is ``d`` from the
  origin: the error grows as float32 allows, ``6e-8 x d x`` pixels per unit.

Run: ``PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_precision.py [--distances 1,100,800,1e4]
[--kinds ...] [--size 128] [--keep DIR]``. The CLI runs with this process's ``PYTHONPATH``, so pointing
it at another checkout measures that checkout.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

KINDS = ("pinhole", "orthographic", "two-slit", "pushbroom", "pencil", "oblique")


def _m(T: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in T.ravel())


def box_scene(s: float, shift: np.ndarray | None = None) -> str:
    """The Cornell box's walls and two blocks (as rectangles and cubes), coordinates times ``s``, moved by
    ``shift``."""

    def rect(centre, u, v, name):  # rectangle spanning centre +- u +- v
        n = np.cross(u, v)
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = u, v, n / np.linalg.norm(n), centre
        return (f'<shape type="rectangle" id="{name}"><transform name="to_world"><matrix value="{_m(_scaled(T, s))}"/>'
                '</transform><ref id="white"/></shape>')

    def block(centre, half, angle, name):
        c, sn = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        R = np.array([[c, 0, sn], [0, 1, 0], [-sn, 0, c]])
        T = np.eye(4)
        T[:3, :3] = R * half
        T[:3, 3] = centre
        return (f'<shape type="cube" id="{name}"><transform name="to_world"><matrix value="{_m(_scaled(T, s))}"/>'
                '</transform><ref id="white"/></shape>')

    global _SHIFT
    _SHIFT = np.zeros(3) if shift is None else np.asarray(shift, dtype=float)
    parts = [
        rect([278, 0, 280], [278, 0, 0], [0, 0, -280], "floor"),
        rect([278, 548.8, 280], [278, 0, 0], [0, 0, 280], "ceiling"),
        rect([278, 274.4, 559.2], [-278, 0, 0], [0, 274.4, 0], "back"),
        rect([556, 274.4, 280], [0, 0, 280], [0, 274.4, 0], "left"),
        rect([0, 274.4, 280], [0, 0, -280], [0, 274.4, 0], "right"),
        block([185, 82.5, 169], [82.5, 82.5, 82.5], -17, "short"),
        block([368, 165, 351], [82.5, 165, 82.5], 18, "tall"),
    ]
    return ('<scene version="3.0.0"><bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.7"/></bsdf>'
            + "".join(parts) + f'<emitter type="point"><point name="position" x="{float(278 * s + _SHIFT[0])!r}" '
            f'y="{float(500 * s + _SHIFT[1])!r}" z="{float(280 * s + _SHIFT[2])!r}"/><rgb name="intensity" '
            f'value="{(300 * s) ** 2!r}"/></emitter></scene>')


_SHIFT = np.zeros(3)


def _scaled(T: np.ndarray, s: float) -> np.ndarray:
    S = np.diag([s, s, s, 1.0])
    S[:3, 3] = _SHIFT
    return S @ T


def run_check(scene: Path, cam: Path, env: dict) -> tuple[str, str]:
    out = subprocess.run([sys.executable, "-m", "renderer.cli", "check", str(scene), "--camera", str(cam)],
                         capture_output=True, text=True, env=env, cwd=scene.parent)
    text = (out.stdout + out.stderr).strip()
    m = re.search(r"max ([0-9.e+-]+|nan) px.*?\((\d+)/(\d+) pixels hit\)", text)
    bound = re.search(r"float32 error scale ([0-9.e+-]+) px", text)
    if not m:
        return ("ERR: " + text.splitlines()[-1][:100] if text else "ERR"), "-"
    if int(m.group(2)) < int(m.group(3)) // 2:
        return f"{m.group(1)} ({m.group(2)} hits)", "-"
    return m.group(1), (bound.group(1) if bound else "-")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--distances", default="1,100,800,1e4")
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--mode", choices=("scale", "translate"), default="scale")
    ap.add_argument("--keep", default=None, help="write the scenes and cameras here (default: a temp dir)")
    args = ap.parse_args()
    import cameras

    root = Path(args.keep or tempfile.mkdtemp(prefix="lincam-precision-"))
    root.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    print(f"cameras from {cameras.__file__}; files in {root}; mode {args.mode}")
    print(f"{'kind':13s} " + " ".join(f"{'d=' + d:>22s}" for d in args.distances.split(",")))
    rows = {}
    for d_text in args.distances.split(","):
        d = float(d_text)
        if args.mode == "scale":
            s, shift = d / 800.0, np.zeros(3)
        else:  # eye at (278, 273, -800) / 100 + shift, |eye| = d
            s = 0.01
            eye0 = np.array([278, 273, -800.0]) * s
            direction = np.array([0.6, 0.48, -0.64])
            shift = direction * d - eye0
        scene = root / f"box-{args.mode}-{d_text}.xml"
        scene.write_text(box_scene(s, shift))
        eye, target = np.array([278, 273, -800.0]) * s + shift, np.array([278, 273, 0.0]) * s + shift
        for kind in args.kinds.split(","):
            path = root / f"{kind}-{args.mode}-{d_text}.json"
            try:
                cam = cameras.look_at(kind, eye, target, fov=39.3, width=args.size, height=args.size)
                cameras.save_camera(cam, str(path))
            except cameras.CameraError as e:
                rows.setdefault(kind, []).append(f"refused ({type(e).__name__})")
                continue
            err, bound = run_check(scene, path, env)
            rows.setdefault(kind, []).append(err if bound == "-" else f"{err} (b {bound})")
    for kind, vals in rows.items():
        print(f"{kind:13s} " + " ".join(f"{v:>22s}" for v in vals))


if __name__ == "__main__":
    main()
