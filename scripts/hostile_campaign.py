"""A hostile-input campaign against the ``lincam`` command, run out of process so that a hang, a death by a
signal or a blow-up of memory counts (issue 21).

Each run is a fresh ``lincam`` process with a time limit (``--timeout``, a subprocess timeout) and a memory
limit (``RLIMIT_AS``, ``--memory`` MiB; a run that reaches it fails with ``MemoryError`` or dies instead of
taking the machine), and a file-size limit (``RLIMIT_FSIZE``). Its argument vector is drawn from templates of
every command, filled with hostile files (symbolic links to ``/dev/zero`` and ``/dev/urandom``, FIFOs, a
socket, a folder, device nodes made with ``mknod`` where allowed, sparse files of 1 TiB, a zip bomb, garbage,
duplicate keys, deep nesting, UTF-16), hostile outputs (a device node, a FIFO, links to files outside the
workspace, an input's own name, a 250-character name) and hostile numbers (0, -5, 1e300, 1e400, nan, 2^70,
...). After each run the campaign checks that nothing outside the run's own folder changed: the files
outside the workspace that links point to, the hostile files themselves (a device is still a device, a link
still the same link) and the valid inputs; and that no temporary is left.

A run is one of: ``ok`` (exit 0, 1 or 2 with a ``lincam: error:`` line last, or a verdict), ``hang`` (past the
time limit), ``signal`` (killed by a signal), ``internal`` (exit 70), ``traceback``, ``oom`` (a memory
error), ``foreign`` (a file outside its folder changed), ``temporary`` (a temporary left), ``other`` (any
other exit status or an exit 1/2 without an error line). ``noisy`` counts the runs whose stderr had lines
besides lincam's own (library warnings), which are not failures.

Usage::

    python scripts/hostile_campaign.py --runs 400 --seed 0 --jobs 2

prints the numbers per outcome and every failing run's command (exit status 1 when any failed).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import resource
import shlex
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FAILURES = ("hang", "signal", "internal", "traceback", "oom", "foreign", "temporary", "other")


@dataclass
class Result:
    argv: list[str]
    outcome: str
    rc: int | None
    seconds: float
    stderr: str
    noisy: bool = False
    detail: str = ""


@dataclass
class Workspace:
    """Valid inputs (``inp/``), hostile files (``hostile/``), files outside that links point to
    (``outside/``) and one folder per run (``runs/``)."""

    root: Path
    files: dict[str, list[str]] = field(default_factory=dict)
    outs: list[str] = field(default_factory=list)

    @property
    def inp(self) -> Path:
        return self.root / "inp"

    @property
    def hostile(self) -> Path:
        return self.root / "hostile"

    @property
    def outside(self) -> Path:
        return self.root / "outside"


def _fs_state(folder: Path) -> dict[str, tuple]:
    """What a folder holds, without opening anything that is not a regular file: per entry its type, link
    target or (mode, size, mtime, content of small regular files)."""
    state = {}
    for dirpath, dirnames, filenames in os.walk(folder, followlinks=False):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            try:
                st = os.lstat(p)
            except OSError:
                continue
            rel = str(p.relative_to(folder))
            if stat.S_ISLNK(st.st_mode):
                state[rel] = ("link", os.readlink(p))
            elif stat.S_ISREG(st.st_mode):
                body = p.read_bytes() if st.st_size <= 1 << 20 else b""
                state[rel] = ("file", st.st_size, st.st_mtime_ns, body)
            elif stat.S_ISDIR(st.st_mode):
                state[rel] = ("dir",)
            else:
                state[rel] = ("special", stat.S_IFMT(st.st_mode), st.st_rdev)
    return state


def write_zip_bomb(path: Path, nbytes: int, name: str = "px0.npy") -> None:
    """A ``.npz`` whose one float64 array of ``nbytes`` zeros deflates to about a thousandth of that."""
    import numpy as np

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        with z.open(name, "w", force_zip64=True) as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False,
                                                     "shape": (nbytes // 24, 3)})
            chunk = bytes(1 << 20)
            left = (nbytes // 24) * 24
            while left > 0:
                f.write(chunk[:min(left, len(chunk))])
                left -= len(chunk)


def make_workspace(root: Path) -> Workspace:
    """Write the valid and hostile files of a campaign under ``root`` (needs the ``renderer`` package)."""
    import numpy as np

    import cameras
    from renderer.pipeline.imageio import write_exr, write_png

    ws = Workspace(root)
    for d in (ws.inp, ws.hostile, ws.outside, root / "runs"):
        d.mkdir(parents=True, exist_ok=True)
    inp, h, out = ws.inp, ws.hostile, ws.outside
    cam = cameras.look_at("pinhole", (0, 1, 3.5), (0, 1, 0), (0, 1, 0), fov=40, width=8, height=6)
    cameras.save_camera(cam, inp / "cam.json")
    rng = np.random.default_rng(0)
    img = rng.uniform(0.1, 0.9, (6, 8, 3))
    write_exr(inp / "t.exr", {"rgb": img}, {"settings": json.dumps({"spp": 4})})
    write_exr(inp / "ref.exr", {"mean": img, "var": np.full_like(img, 0.01)}, {"space": "rgb"})
    write_png(inp / "t.png", img)
    for name, header in (("hdr_list.exr", "[1, 2]"), ("hdr_inf.exr", '{"spp": 1e400}'),
                         ("hdr_neg.exr", '{"spp": -5}'), ("hdr_deep.exr", "[" * 100000)):
        write_exr(inp / name, {"rgb": img * 50 + 3}, {"settings": header, "camera": header})
    write_exr(inp / "var_nan.exr", {"mean": img, "var": np.full_like(img, np.nan)}, {"space": "rgb"})
    (inp / "scene.xml").write_text('<scene version="3.0.0"><sensor type="perspective"><float name="fov" '
                                   'value="40"/><transform name="to_world"><lookat origin="0,0,4" target="0,0,0" '
                                   'up="0,1,0"/></transform><film type="hdrfilm"><integer name="width" value="8"/>'
                                   '<integer name="height" value="6"/></film></sensor><shape type="sphere"/>'
                                   '<emitter type="constant"/></scene>\n')
    (inp / "batch.json").write_text(json.dumps([{"scene": "cornell-box", "camera": "pinhole", "out": "b.png",
                                                 "spp": 1, "width": 8, "height": 6}]))
    (inp / "suite.toml").write_text('[defaults]\nspp = 1\nref_spp = 1\nwidth = 8\nheight = 6\n\n[[case]]\n'
                                    'name = "a"\nscene = "cornell-box"\ncamera = "pinhole"\nreference = "a.exr"\n')
    (inp / "stereo.toml").write_text('pairs = 1\nkinds = ["pinhole"]\nscenes = ["cornell-box"]\nwidth = 8\n'
                                     'height = 6\nspp = 1\n')
    (out / "secret.json").write_text('{"secret": true}\n')
    (out / "pairdir").mkdir()
    (out / "pairdir" / "im0.exr").write_bytes((inp / "t.exr").read_bytes())
    # dataset folders to resume into: a lock that is a link, a pair folder that is a link, crafted manifests
    for name in ("ds_lock", "ds_pairlink", "ds_list", "ds_ids", "ds_deep"):
        (inp / name).mkdir()
    os.symlink(out / "secret.json", inp / "ds_lock" / "dataset.lock")
    os.symlink(out / "pairdir", inp / "ds_pairlink" / "pair_0000")
    (inp / "ds_list" / "dataset.json").write_text("[1, 2]")
    (inp / "ds_ids" / "dataset.json").write_text(json.dumps({"format": "lincam-stereo", "version": 2, "settings": {},
                                                             "pairs": [{"id": "../../outside/pairdir"}]}))
    (inp / "ds_deep" / "dataset.json").write_text("[" * 100000)
    (out / "secret.png").write_bytes((inp / "t.png").read_bytes())

    def link(name: str, to: str | Path) -> str:
        p = h / name
        os.symlink(to, p)
        return str(p)

    special = []
    for name in ("zero.json", "zero.toml", "zero.exr", "zero.xml", "zero.npz"):
        special.append(link(name, "/dev/zero"))
    special += [link("urandom.json", "/dev/urandom"), link("urandom.png", "/dev/urandom")]
    for name in ("fifo.json", "fifo.toml", "fifo.exr", "fifo.png", "fifo.xml"):
        os.mkfifo(h / name)
        special.append(str(h / name))
    s = socket.socket(socket.AF_UNIX)
    try:
        s.bind(str(h / "sock.json"))
        special.append(str(h / "sock.json"))
    except OSError:
        pass
    finally:
        s.close()
    (h / "dir.json").mkdir()
    special.append(str(h / "dir.json"))
    nodes = []
    for name in ("null.json", "null.png", "null.exr"):
        try:
            os.mknod(h / name, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # a copy of /dev/null (root only)
            nodes.append(str(h / name))
        except OSError:
            pass
    special += nodes
    for name in ("sparse.json", "sparse.toml", "sparse.exr", "sparse.xml", "sparse.png"):
        with open(h / name, "wb") as f:
            f.truncate(2**40)  # 1 TiB of nothing, a few blocks on disk
        special.append(str(h / name))
    write_zip_bomb(h / "bomb.npz", 2**26)
    special.append(str(h / "bomb.npz"))
    garbage = {"list.json": "[1, 2]", "dup.json": '{"type": "pinhole", "type": "pinhole"}',
               "deep.json": "[" * 100000, "huge.json": '{"spp": 1e400, "width": 8}', "nan.json": '{"width": NaN}',
               "strings.json": json.dumps(dict(cam.to_dict(), map=[[str(x) for x in r] for r in cam.map])),
               "bools.json": json.dumps(dict(cam.to_dict(), width=True)),
               "fovstr.json": '{"type": "pinhole", "centre": [0,1,3], "target": [0,1,0], "fov": "40", '
                              '"width": 8, "height": 6}',
               "far.json": json.dumps(dict(cam.to_dict(), retina={"origin": [1e300, 0, 0], "ex": [1, 0, 0],
                                                                  "ey": [0, 1, 0]})),
               "wide.json": json.dumps(dict(cam.to_dict(), width=2**70)),
               "settings_list.toml": "spp = [1, 2]\n", "inf.toml": "spp = inf\npairs = 1\n",
               "zerospp.xml": (inp / "scene.xml").read_text().replace("</film>", "</film><sampler type="
                                                                      '"independent"><integer name="sample_count" '
                                                                      'value="0"/></sampler>'),
               "garbage.exr": "not an exr", "empty.json": "", "utf16.json": "",
               "batch_collide.json": json.dumps([{"scene": "cornell-box", "camera": "pinhole", "out": "x.exr",
                                                  "spp": 1, "width": 8, "height": 6},
                                                 {"scene": "cornell-box", "camera": "pinhole", "out": "x.png",
                                                  "spp": 1, "width": 8, "height": 6}])}
    for name, text in garbage.items():
        (h / name).write_text(text)
    (h / "utf16.json").write_bytes('{"width": 8}'.encode("utf-16"))
    (h / "truncated.exr").write_bytes((inp / "t.exr").read_bytes()[:200])
    outside_links = [link("to_secret.json", out / "secret.json"), link("to_secret.png", out / "secret.png"),
                     link("to_stdout.json", "/proc/self/fd/1"), link("dangling.json", out / "nothing.json")]
    # "@NAME": a copy of inp/NAME in the run's own folder (batch, regress and compare write beside their input)
    valid = [f"@{n}" for n in ("cam.json", "t.exr", "ref.exr", "t.png", "scene.xml", "batch.json", "suite.toml",
                               "stereo.toml", "hdr_list.exr", "hdr_inf.exr", "hdr_neg.exr", "hdr_deep.exr",
                               "var_nan.exr")]
    ws.files = {"special": special, "garbage": [str(h / n) for n in list(garbage) + ["truncated.exr"]],
                "links": outside_links, "valid": valid}
    ws.outs = nodes + [str(h / "fifo.png"), str(h / "fifo.json"), str(h / "dir.json")] + outside_links + [
        "@cam.json", "@t.png", "@scene.xml", "", ".", "a" * 250 + ".png", "x.xyz", "o.png", "o.exr", "o.json"]
    return ws


NUMBERS = ["0", "-1", "-5", "1", "2", "1e300", "1e400", "nan", "inf", "-inf", str(2**70), "99999999999", "",
           "abc", "-1e-3", "1e11", "0.5", "65536", "2147483648", "-0"]
KINDS = ["pinhole", "orthographic", "two-slit", "pushbroom", "pencil", "oblique", "bogus"]


def generate(ws: Workspace, rng: random.Random) -> list[str]:
    """One argument vector: a command template with hostile files, outputs and numbers."""
    files = [f for group in ws.files.values() for f in group]

    def f() -> str:
        return rng.choice(files)

    def o() -> str:
        return rng.choice(ws.outs)

    def n() -> str:
        return rng.choice(NUMBERS)

    def scene() -> str:
        return rng.choice(["cornell-box", "random:-1", "random:3", f(), f()])

    small = ["--width", "8", "--height", "6", "--spp", "1"]
    t = rng.randrange(14)
    if t == 0:
        argv = ["render", scene(), "--camera", rng.choice([f(), "pinhole", "two-slit"]), "--out", o()] + small
    elif t == 1:
        argv = ["render", "cornell-box", "--camera", "pinhole", "--out", rng.choice(["o.png", "o.exr", o()])]
        argv += rng.choice([["--width", n(), "--height", "6", "--spp", "1"], small + ["--max-depth", n(),
                            "--integrator", rng.choice(["path", "bogus", "aov", "moment", "direct", "a b"])],
                            small + ["--tile", rng.choice(["0", "-1", "4", "65536", "1e400", "nan", str(2**70)])],
                            small + ["--seed", n()], small + ["--passes", n()]])
    elif t == 2:
        argv = ["check", scene(), "--camera", rng.choice([f(), "pinhole"]), "--width", "8", "--height", "6"]
    elif t == 3:
        argv = ["camera", rng.choice(KINDS), "--scene", scene(), "--out", o()]
        argv += rng.choice([[], ["--width", n()], ["--sensor-index", n()]])
    elif t == 4:
        argv = ["classify", f()] if rng.random() < 0.5 else ["classify"] + [n() or "0" for _ in range(16)]
    elif t == 5:
        hdr = ["@t.exr", "@hdr_list.exr", "@hdr_inf.exr", "@hdr_neg.exr", "@hdr_deep.exr"]
        argv = ["compare", rng.choice([f()] + hdr), rng.choice([f(), "@ref.exr", "@var_nan.exr"])]
        argv += rng.choice([[], ["--spp", n()], ["--ref-var", f()], ["--alpha", n()]])
    elif t == 6:
        argv = ["batch", f()]
    elif t == 7:
        argv = ["regress", f()]
    elif t == 8:
        dsets = ["@ds_lock", "@ds_pairlink", "@ds_list", "@ds_ids", "@ds_deep"]
        argv = ["stereo", rng.choice([f(), "@stereo.toml", "@stereo.toml"]), "--out", rng.choice(["ds", o()] + dsets)]
        argv += rng.choice([[], ["--baseline", rng.choice([",", "0.1,nan", "1e300,1e301", "0.05,0.04"])],
                            ["--split", rng.choice([",", "1,0,0", "nan,0,1"])], ["--stride", n()]])
    elif t == 9:
        argv = ["mosaic", rng.choice([f(), "cubist"]), "--out", o(), "--width", "32", "--height", "24", "--spp",
                "1", "--grid", "2", "2"] + rng.choice([[], ["--save-mosaic", o()], ["--strength", n()]])
    elif t == 10:
        argv = ["panorama", "--scene", scene(), "--out", o(), "--width", "16", "--height", "8", "--spp", "1"]
        argv += rng.choice([[], ["--stereo", "--radius", n()], ["--strips", n(), "--method", "slit-scan"]])
    elif t == 11:
        cmd = rng.choice(["stereo", "batch"])
        argv = [cmd, "@stereo.toml" if cmd == "stereo" else "@batch.json", "--executor", "ray", "--gpus",
                rng.choice(["1", "0.5", "nan", "-1"])] + (["--out", "ds"] if cmd == "stereo" else [])
    elif t == 12:
        argv = ["scenes"] if rng.random() < 0.3 else [rng.choice(["render", "check", "camera"]), "--bogus", n()]
    else:
        argv = ["render", "cornell-box", "--camera", f(), "--out", "o.png"] + small
    return argv


def _limits(memory_mib: int, fsize_mib: int):  # noqa: ANN202 - a preexec_fn
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory_mib << 20, memory_mib << 20))
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize_mib << 20, fsize_mib << 20))
        os.setsid()  # its own process group: a timeout ends the run's children (Ray) too

    return apply


def run_one(ws: Workspace, argv: list[str], k: int, *, timeout: float = 60.0, memory_mib: int = 4096,
            fsize_mib: int = 1024, root: Path = ROOT) -> Result:
    """Run ``lincam ARGV`` in its own folder ``runs/<k>`` under the limits and classify the outcome."""
    cwd = ws.root / "runs" / str(k)
    cwd.mkdir(parents=True, exist_ok=True)
    local = []
    for a in argv:
        if a.startswith("@") and (ws.inp / a[1:]).is_dir():
            shutil.copytree(ws.inp / a[1:], cwd / a[1:], symlinks=True)
        elif a.startswith("@"):
            (cwd / a[1:]).write_bytes((ws.inp / a[1:]).read_bytes())
        local.append(a[1:] if a.startswith("@") else a)
    guarded = {"inp": _fs_state(ws.inp), "hostile": _fs_state(ws.hostile), "outside": _fs_state(ws.outside)}
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("LINCAM_DEBUG", None)
    # lincam's entry point holds a Ctrl-C back while the renderer imports; an older checkout has only renderer.cli
    entry = "lincam" if (root / "lincam" / "command.py").is_file() or (root / "lincam.py").is_file() else "renderer.cli"
    cmd = [sys.executable, "-c", f"import sys; from {entry} import main; sys.exit(main(sys.argv[1:]))", *local]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, preexec_fn=_limits(memory_mib, fsize_mib))
    try:
        out, err = proc.communicate(timeout=timeout)
        rc: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, 9)
        except OSError:
            pass
        out, err = proc.communicate()
        rc = None
    dt = time.perf_counter() - t0
    e = err.decode("utf-8", "replace")
    lines = [x for x in e.splitlines() if x.strip()]
    progress = re.compile(r"^(tiles|pairs|renders|passes) \d+/\d+")  # lincam's own progress lines
    mine = [x for x in lines if x.startswith("lincam: ") or x.startswith("lincam ") or progress.match(x)]
    noisy = len(mine) != len(lines)
    outcome, detail = "ok", ""
    if rc is None:
        outcome = "hang"
    elif rc < 0:
        outcome, detail = "signal", f"signal {-rc}"
    elif "Traceback" in e:
        outcome = "traceback"
    elif rc == 70:
        outcome = "internal"
    elif "MemoryError" in e or "out of memory" in e or "std::bad_alloc" in e:
        outcome = "oom"
    elif rc not in (0, 1, 2, 130):
        outcome, detail = "other", f"exit {rc}"
    elif rc in (1, 2) and not (lines and lines[-1].startswith("lincam: error:")):
        verdict = argv[:1] and argv[0] in ("check", "compare", "regress")
        if not verdict:
            outcome, detail = "other", "no error line"
    if outcome == "ok":
        for name, before in guarded.items():
            after = _fs_state(getattr(ws, name))
            if after != before:
                changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
                outcome, detail = "foreign", f"{name}/: {changed[:5]}"
                break
    if outcome == "ok":  # this run's own temporaries (its pid in the name; parallel runs have theirs)
        left = [str(p) for p in ws.root.rglob("*") if ".lincam-tmp" in p.name and f"-{proc.pid}-" in p.name]
        if left:
            outcome, detail = "temporary", str(left[:3])
    return Result(argv, outcome, rc, dt, e[-2000:], noisy, detail)


def campaign(root: Path, runs: int, seed: int = 0, jobs: int = 2, timeout: float = 60.0,
             memory_mib: int = 4096, code: Path = ROOT) -> tuple[Counter, list[Result]]:
    """``runs`` generated runs (seeded) in a workspace under ``root``; the outcome counts and every result."""
    ws = make_workspace(root)
    rng = random.Random(seed)
    vectors = [generate(ws, rng) for _ in range(runs)]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        results = list(pool.map(lambda kv: run_one(ws, kv[1], kv[0], timeout=timeout, memory_mib=memory_mib,
                                                           root=code),
                                enumerate(vectors)))
    counts = Counter(r.outcome for r in results)
    counts["runs"] = len(results)
    counts["noisy"] = sum(r.noisy for r in results)
    counts["exit 0"] = sum(r.rc == 0 for r in results)
    counts["exit 1"] = sum(r.rc == 1 for r in results)
    counts["exit 2"] = sum(r.rc == 2 for r in results)
    return counts, results


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per run")
    ap.add_argument("--memory", type=int, default=4096, help="MiB of address space per run (RLIMIT_AS)")
    ap.add_argument("--code", type=Path, default=ROOT, help="the checkout whose lincam runs (default: this one)")
    a = ap.parse_args()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="lincam-hostile-") as d:
        counts, results = campaign(Path(d), a.runs, a.seed, a.jobs, a.timeout, a.memory, a.code.resolve())
    print(f"{counts['runs']} runs in {time.perf_counter() - t0:.0f} s (seed {a.seed}, {a.timeout:g} s and "
          f"{a.memory} MiB each): " + ", ".join(f"{k} {counts.get(k, 0)}" for k in
                                                ("ok",) + FAILURES + ("exit 0", "exit 1", "exit 2", "noisy")))
    bad = [r for r in results if r.outcome in FAILURES]
    for r in [r for r in results if r.noisy][:5]:
        print(f"noisy: lincam {shlex.join(r.argv)} -> {r.rc}: {' | '.join(r.stderr.strip().splitlines())[:300]}")
    for r in bad:
        tail = r.stderr.strip().splitlines()[-1:] or [""]
        print(f"{r.outcome}: lincam {shlex.join(r.argv)} -> {r.rc} {r.detail} {tail[0][:200]}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
