"""Fuzzing the real entry points (issue 12, item 7): hypothesis-made camera dicts and matrices, CLI argument
vectors, and truncated or bit-flipped EXR, PNG, JSON and TOML files, each run through ``lincam``'s ``main``.

Every example must end without a traceback and without an internal error (exit 70): exit 0, or exit 1 or 2
with a one-line ``error:`` message; no input file is changed and no temporary file is left anywhere. The
default run tries a bounded number of examples (``FUZZ_EXAMPLES`` per test, a few seconds each test);
``-m slow`` runs ``FUZZ_EXAMPLES_SLOW`` per test. Each test prints how many examples it tried.
"""

import contextlib
import io
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import KINDS, make_camera
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cameras
import renderer
from renderer.cli import main
from renderer.pipeline.imageio import write_exr, write_png

FUZZ_EXAMPLES = int(os.environ.get("LINCAM_FUZZ_EXAMPLES", 50))
FUZZ_EXAMPLES_SLOW = int(os.environ.get("LINCAM_FUZZ_EXAMPLES_SLOW", 600))
COUNTS: dict[str, int] = {}
VERDICT_COMMANDS = ("check", "compare", "regress")  # their exit 1 is a verdict


def snapshot(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(Path(folder).rglob("*")) if p.is_file()}


class Workspace:
    """Valid input files (``inp/``), a scratch folder for corrupted copies, and an output folder."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.inp, self.scratch, self.out = root / "inp", root / "scratch", root / "out"
        for d in (self.inp, self.scratch, self.out):
            d.mkdir(parents=True, exist_ok=True)
        renderer.set_variant("llvm_ad_rgb")
        cam = make_camera("two-slit", 1, width=8, height=6)
        cameras.save_camera(cam, self.inp / "cam.json")
        d = cam.to_dict()
        rows = ", ".join("[" + ", ".join(repr(float(x)) for x in r) + "]" for r in d["map"])
        (self.inp / "cam.toml").write_text(
            f'type = "{d["type"]}"\nwidth = 8\nheight = 6\nmap = [{rows}]\n[retina]\norigin = '
            f'{list(map(float, d["retina"]["origin"]))}\nex = {list(map(float, d["retina"]["ex"]))}\n'
            f'ey = {list(map(float, d["retina"]["ey"]))}\n')
        rng = np.random.default_rng(0)
        img = rng.uniform(0.1, 0.9, (6, 8, 3))
        write_exr(self.inp / "t.exr", {"rgb": img}, {"settings": json.dumps({"spp": 4})})
        write_exr(self.inp / "ref.exr", {"mean": img, "var": np.full_like(img, 0.01)}, {"space": "rgb"})
        write_png(self.inp / "t.png", img)
        (self.inp / "batch.json").write_text(json.dumps([{"scene": "cornell-box", "camera": "cam.json",
                                                          "out": "b.png", "spp": 1, "width": 8, "height": 6}]))
        self.batch = self.out / "batch" / "batch.json"  # a batch writes beside itself: run a copy in out/
        self.batch.parent.mkdir()
        self.batch.write_bytes((self.inp / "batch.json").read_bytes())
        (self.batch.parent / "cam.json").write_bytes((self.inp / "cam.json").read_bytes())
        (self.inp / "suite.toml").write_text('[defaults]\nspp = 1\nref_spp = 1\nwidth = 8\nheight = 6\n\n'
                                             '[[case]]\nname = "a"\nscene = "cornell-box"\ncamera = "pinhole"\n'
                                             'reference = "missing.exr"\n')
        (self.inp / "stereo.toml").write_text(f'out = "{self.out / "ds"}"\npairs = 1\nkinds = ["pinhole"]\n'
                                              'scenes = ["cornell-box"]\nwidth = 8\nheight = 6\nspp = 1\n')
        (self.inp / "mosaic.json").write_text(json.dumps({"format": "lincam-mosaic", "version": 1, "width": 8,
                                                          "height": 6, "grid": [1, 1],
                                                          "world_from_glc": np.eye(4).tolist(),
                                                          "rays": np.zeros((2, 2, 4)).tolist()}))
        self.inputs = snapshot(self.inp)

    def run(self, argv, name):
        """Run one example; check the contract; return the exit status."""
        COUNTS[name] = COUNTS.get(name, 0) + 1
        before_out = snapshot(self.out)
        out, err = io.StringIO(), io.StringIO()
        cwd = os.getcwd()
        os.chdir(self.out)  # relative names an example makes up land in the output folder
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    rc = main([str(a) for a in argv])
                except SystemExit as e:  # argparse: exit 2 after one error line
                    rc = e.code
        finally:
            os.chdir(cwd)
        e = err.getvalue()
        assert "Traceback" not in e and "internal error" not in e, (argv, e)
        assert rc in (0, 1, 2), (argv, rc, e)
        lines = [line for line in e.splitlines() if line.strip()]
        if rc == 1 and not lines:  # a verdict, not an error: check FAIL, compare DIFFERENT, regress DIFFERENT
            assert str(argv[0]) in VERDICT_COMMANDS and any(w in out.getvalue() for w in ("FAIL", "DIFFERENT")), argv
        elif rc == 2 and not lines:  # regress reports unusable cases in its table
            assert str(argv[0]) == "regress" and "unusable" in out.getvalue(), (argv, out.getvalue())
        elif rc:
            assert lines and "error:" in lines[-1], (argv, e)
            assert not re.search(r"(cannot \w+ \S+|error):\s*$", lines[-1]), (argv, e)  # a reason follows
            after = snapshot(self.out)
            changed = [k for k in before_out if after.get(k) != before_out[k] and not k.endswith("dataset.lock")]
            assert not changed, (argv, changed, e)
        assert snapshot(self.inp) == self.inputs, argv  # inputs are never written
        left = [p for p in self.root.rglob("*") if ".lincam-tmp" in p.name]
        assert not left, (argv, left)
        for p in self.scratch.iterdir():
            p.unlink() if p.is_file() else None
        return rc


@pytest.fixture(scope="module")
def ws(tmp_path_factory):
    return Workspace(tmp_path_factory.mktemp("fuzz"))


def _report(name):
    print(f"\nfuzz {name}: {COUNTS.get(name, 0)} examples")


# ------------------------------------------------------------------ camera dicts and matrices
JSONISH = st.recursive(st.none() | st.booleans() | st.integers(-10**20, 10**20) | st.floats(allow_nan=True)
                       | st.text(max_size=8), lambda c: st.lists(c, max_size=5) | st.dictionaries(
                           st.text(max_size=6), c, max_size=4), max_leaves=12)
NUMBERS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, 1.0, -1.0, 1e308, 1e-308, 5e-324])


def _mutated_camera(data):
    d = make_camera(data.draw(st.sampled_from(KINDS), "kind"), data.draw(st.integers(0, 5), "seed"), width=8,
                    height=6).to_dict()
    for _ in range(data.draw(st.integers(0, 3), "edits")):
        how = data.draw(st.sampled_from(["drop", "value", "matrix", "retina", "extra"]), "how")
        if how == "drop" and d:
            d.pop(data.draw(st.sampled_from(sorted(d)), "key"))
        elif how == "value" and d:
            d[data.draw(st.sampled_from(sorted(d)), "key")] = data.draw(JSONISH, "v")
        elif how == "matrix":
            d["map"] = data.draw(st.lists(st.lists(NUMBERS, min_size=0, max_size=5), min_size=0, max_size=5), "m")
        elif how == "retina" and isinstance(d.get("retina"), dict):
            d["retina"][data.draw(st.sampled_from(["origin", "ex", "ey", "bogus"]), "rk")] = data.draw(
                st.lists(NUMBERS, max_size=4) | JSONISH, "rv")
        else:
            d[data.draw(st.text(max_size=5), "newkey")] = data.draw(JSONISH, "nv")
    return d


def _camera_examples(ws, data):
    d = _mutated_camera(data)
    p = ws.scratch / data.draw(st.sampled_from(["c.json", "c.toml"]), "name")
    try:
        text = json.dumps(d, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(d)
    p.write_text(text if p.suffix == ".json" else "x = " + text)
    cmd = data.draw(st.sampled_from(["classify", "check", "render"]), "cmd")
    argv = {"classify": ["classify", p, "--json"],
            "check": ["check", "cornell-box", "--camera", p, "--width", "8", "--height", "6"],
            "render": ["render", "cornell-box", "--camera", p, "--width", "8", "--height", "6", "--spp", "1",
                       "--quiet", "--out", ws.out / "r.png"]}[cmd]
    ws.run(argv, "camera dicts")


def _matrix_examples(ws, data):
    nums = data.draw(st.lists(NUMBERS, min_size=0, max_size=20), "nums")
    ws.run(["classify", *[repr(x) for x in nums]] if nums else ["classify", "x"], "matrices")


# ------------------------------------------------------------------ argument vectors
VALUES = ["1", "2", "0", "-1", "-3", "1.5", "nan", "inf", "-inf", "1e308", "x", "", ",", "99999999999",
          str(2**40), "4294967296", "0.5", "1e-9"]
OPTIONS = {
    "render": ["--seed", "--spp", "--width", "--height", "--aov", "--tile", "--variant", "--camera"],
    "check": ["--tol", "--width", "--height", "--variant", "--camera"],
    "classify": ["--rtol"],
    "camera": ["--scene", "--width", "--height"],
    "compare": ["--alpha", "--psnr-min", "--rel-mse-max", "--spp", "--criterion", "--ref-var"],
    "mosaic": ["--grid", "--strength", "--frames", "--seed", "--width", "--height", "--spp", "--scene"],
    "panorama": ["--vfov", "--slit-distance", "--depth", "--strips", "--radius", "--start", "--look", "--seed",
                 "--width", "--height", "--spp", "--method"],
    "stereo": ["--pairs", "--kinds", "--scenes", "--width", "--height", "--spp", "--seed", "--stride"],
    "batch": ["--workers", "--gpus"],
    "regress": ["--report"],
}


def _base(ws, cmd):
    o = ws.out
    return {"render": ["render", "cornell-box", "--camera", "pinhole", "--width", "8", "--height", "6", "--spp",
                       "1", "--quiet", "--out", o / "r.exr"],
            "check": ["check", "cornell-box", "--camera", ws.inp / "cam.json"],
            "classify": ["classify", ws.inp / "cam.json"],
            "camera": ["camera", "pinhole", "--out", o / "c.json"],
            "compare": ["compare", ws.inp / "t.exr", ws.inp / "ref.exr", "--out", o / "cmp"],
            "mosaic": ["mosaic", "cubist", "--width", "8", "--height", "6", "--spp", "1", "--grid", "2", "2",
                       "--out", o / "m.png"],
            "panorama": ["panorama", "--width", "8", "--height", "6", "--spp", "1", "--strips", "2",
                         "--out", o / "p.png"],
            "stereo": ["stereo", "--out", o / "ds", "--pairs", "1", "--kinds", "pinhole", "--scenes",
                       "cornell-box", "--width", "8", "--height", "6", "--spp", "1"],
            "batch": ["batch", ws.batch],
            "regress": ["regress", ws.inp / "suite.toml", "--report", o / "rep"]}[cmd]


def _argv_examples(ws, data):
    cmd = data.draw(st.sampled_from(sorted(OPTIONS)), "cmd")
    argv = list(_base(ws, cmd))
    for _ in range(data.draw(st.integers(1, 3), "n")):
        opt = data.draw(st.sampled_from(OPTIONS[cmd] + ["--bogus"]), "opt")
        n = 2 if opt == "--grid" else 1
        argv += [opt] + [data.draw(st.sampled_from(VALUES + ["pinhole", "cornell-box", "fwer"]), "val")
                         for _ in range(n)]
    # keep renders small: a large accepted value must not make the example slow
    for i, a in enumerate(argv[:-1]):
        if a in ("--spp", "--pairs", "--frames", "--strips", "--tile") and argv[i + 1].isdigit():
            argv[i + 1] = str(min(int(argv[i + 1]), 2)) if int(argv[i + 1]) < 10**6 else argv[i + 1]
    ws.run(argv, "argument vectors")


# ------------------------------------------------------------------ corrupted files
FILES = {"t.exr": lambda ws, p: ["compare", p, ws.inp / "ref.exr", "--out", ws.out / "cmp"],
         "ref.exr": lambda ws, p: ["compare", ws.inp / "t.exr", p, "--out", ws.out / "cmp"],
         "t.png": lambda ws, p: ["compare", p, ws.inp / "t.png", "--out", ws.out / "cmp"],
         "cam.json": lambda ws, p: ["check", "cornell-box", "--camera", p],
         "cam.toml": lambda ws, p: ["classify", p],
         "batch.json": lambda ws, p: ["batch", p],
         "suite.toml": lambda ws, p: ["regress", p, "--report", ws.out / "rep"],
         "stereo.toml": lambda ws, p: ["stereo", p],
         "mosaic.json": lambda ws, p: ["mosaic", p, "--width", "8", "--height", "6", "--spp", "1",
                                       "--out", ws.out / "m.png"]}


def _corrupt_examples(ws, data):
    name = data.draw(st.sampled_from(sorted(FILES)), "file")
    raw = bytearray((ws.inp / name).read_bytes())
    how = data.draw(st.sampled_from(["truncate", "flip", "both"]), "how")
    if how in ("truncate", "both"):
        raw = raw[: data.draw(st.integers(0, max(len(raw) - 1, 0)), "cut")]
    if how in ("flip", "both") and raw:
        for _ in range(data.draw(st.integers(1, 8), "flips")):
            i = data.draw(st.integers(0, len(raw) - 1), "at")
            raw[i] ^= 1 << data.draw(st.integers(0, 7), "bit")
    p = ws.scratch / name
    p.write_bytes(bytes(raw))
    if name in ("batch.json",):  # relative paths of the batch resolve against its folder
        (ws.scratch / "cam.json").write_bytes((ws.inp / "cam.json").read_bytes())
    ws.run(FILES[name](ws, p), "corrupted files")


STRATEGIES = {"camera dicts": _camera_examples, "matrices": _matrix_examples,
              "argument vectors": _argv_examples, "corrupted files": _corrupt_examples}


def _fuzz(ws, name, n):
    fn = STRATEGIES[name]

    @settings(max_examples=n, suppress_health_check=list(HealthCheck), deadline=None, database=None)
    @given(st.data())
    def run(data):
        fn(ws, data)

    run()
    _report(name)
    assert COUNTS[name] >= min(n, 10)


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_fuzz(ws, name):
    _fuzz(ws, name, FUZZ_EXAMPLES)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_fuzz_long(ws, name):
    _fuzz(ws, name, FUZZ_EXAMPLES_SLOW)


def test_fuzz_workspace_is_valid(ws):
    """The unmutated inputs work, so the fuzz starts from real files (not from garbage only)."""
    assert ws.run(["classify", ws.inp / "cam.json"], "baseline") == 0
    assert ws.run(["classify", ws.inp / "cam.toml"], "baseline") == 0
    assert ws.run(["compare", ws.inp / "t.exr", ws.inp / "ref.exr", "--out", ws.out / "cmp"], "baseline") == 0
    assert ws.run(["mosaic", ws.inp / "mosaic.json", "--width", "8", "--height", "6", "--spp", "1", "--out",
                   ws.out / "m.png"], "baseline") == 0
    assert ws.run(["batch", ws.batch], "baseline") == 0
    assert ws.run(["regress", ws.inp / "suite.toml", "--report", ws.out / "rep"], "baseline") == 2  # no reference
