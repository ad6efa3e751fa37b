"""``lincam classify``, ``lincam scenes`` and ``lincam camera``: cameras and scenes, no rendering."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import cameras
import scenes
from cameras.camfile import read_data_file, write_text_atomic
from cameras.safeio import read_input

from ..pipeline.scene import resolve_scene
from .args import (
    CLIError,
)

__all__ = ["cmd_classify", "cmd_scenes", "cmd_camera"]


#: What refines a kind of Table 2 into a camera file's type.
FAMILY_NOTE = {"orthographic": " with its centre at infinity", "pushbroom": " with a slit at infinity"}


def cmd_classify(args: argparse.Namespace) -> int:
    vals = args.matrix
    if len(vals) == 1:
        p = Path(vals[0])
        if not p.exists():
            raise CLIError(f"MATRIX: expected 16 numbers or a file, got {vals[0]!r} (no such file)")
        if not p.is_file():
            raise CLIError(f"MATRIX: expected 16 numbers or a file, got {vals[0]!r} (not a regular file)")
        if p.suffix.lower() in (".json", ".toml"):
            d = read_data_file(p, "MATRIX file", CLIError)
            if not isinstance(d, dict) or "map" not in d:
                raise CLIError(f"{p}: expected a camera file with a `map` key")
            A = d["map"]
        else:
            try:
                A = read_input(p, "MATRIX file", error=CLIError).decode("utf-8").replace(",", " ").split()
            except (OSError, UnicodeDecodeError) as e:
                raise CLIError(f"MATRIX file {str(p)!r}: cannot read it as text: {e}") from None
    else:
        A = vals
    try:
        A = np.asarray(A, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise CLIError(f"MATRIX: expected 16 numbers, got {' '.join(map(str, vals))[:80]!r}") from None
    if A.size != 16:
        raise CLIError(f"MATRIX: expected 16 numbers (a row-major 4x4), got {A.size}")
    if not np.all(np.isfinite(A)):
        raise CLIError("MATRIX: expected finite numbers, got " + ", ".join(str(x) for x in A.ravel()
                                                                       if not np.isfinite(x))[:80])
    if np.abs(A).max() > 1e150:
        raise CLIError(f"MATRIX: entries of magnitude up to {np.abs(A).max():.3g} overflow in the classification; "
                       "scale the matrix (a camera map is defined up to scale) below 1e150")
    c = cameras.classify(A.reshape(4, 4), rtol=args.rtol)
    ev = ", ".join(f"{e.real:.6g}" if abs(e.imag) < 1e-15 else f"{e.real:.6g}{e.imag:+.6g}i" for e in c.eigenvalues)
    if args.json:
        print(json.dumps({"kind": c.type, "family": c.kind, "eigenvalues": [[e.real, e.imag] for e in c.eigenvalues],
                          "locus": c.locus.describe(), "reduced": c.reduced.tolist(), "basis": c.basis.tolist(),
                          "eigenspace_dims": list(c.eigenspace_dims)}, indent=2))
        return 0
    refined = f" (a {c.kind} map{FAMILY_NOTE[c.type]})" if c.type != c.kind else ""
    print(f"kind:          {c.type}{refined}{'' if c.is_camera else ' (not a camera)'}")
    print(f"eigenvalues:   {ev}" + (f"  (eigenspace dims {c.eigenspace_dims})" if c.eigenspace_dims else ""))
    mp = c.minimal_polynomial
    print(f"minimal poly:  X^2 {mp.coefficients[1]:+.6g} X {mp.coefficients[0]:+.6g}")
    print(f"locus:         {c.locus.describe()}")
    red = np.array2string(c.reduced, precision=4, suppress_small=True)
    print("reduced form:  " + red.replace("\n", "\n" + " " * 15))
    return 0


def cmd_scenes(args: argparse.Namespace) -> int:
    for name, sc in scenes.SCENES.items():
        print(f"{name:14s} {sc.description}")
    return 0


def cmd_camera(args: argparse.Namespace) -> int:
    if args.out and Path(args.out).suffix.lower() == ".toml":
        raise CLIError(f"--out: lincam writes camera files as JSON; name it .json, got {args.out!r} (TOML is "
                       "accepted on input only)")
    params = dict(args.param) if getattr(args, "param", None) else None
    scene = resolve_scene(args.scene, sensor_index=args.sensor_index, params=params)
    note = scene.camera_note(args.kind)  # how the camera sits in the scene's units (None: the viewpoint says it)
    cam = scene.default_camera(args.kind, args.width, args.height)
    d = cam.to_dict() if note is None else dict(cam.to_dict(), comment=note)
    if args.out:
        write_text_atomic(args.out, json.dumps(d, indent=2) + "\n")
        print(f"wrote {args.out} ({cam.type}, {cam.width}x{cam.height})")
    else:
        print(json.dumps(d, indent=2))
    return 0
