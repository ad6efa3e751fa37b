"""Outputs users can trust (issue 12): modes, checked writes on a full disk, one dataset state under concurrent
writers and kills, compare's exit codes and report names, paths inside their folders, no file-resolver leaks.

Full and read-only disks are real small tmpfs mounts when the tests run as root (and may mount); otherwise
those tests are skipped, and the full-disk case is also simulated by making the low-level write fail with
ENOSPC (``test_enospc_simulated_*``).
"""

import contextlib
import errno
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import renderer
from renderer.cli import main
from renderer.pipeline.imageio import write_exr, write_png
from renderer.products.stereo import dataset as stereo

LINCAM = [sys.executable, "-m", "renderer.cli"]
SMALL = ["--width", "24", "--height", "18", "--spp", "1"]


def cli(*argv):
    """Run ``lincam`` in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as e:
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def one_line_error(err):
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines and "Traceback" not in err, err
    assert "error:" in lines[-1] and "see above" not in err, err
    assert not lines[-1].rstrip().endswith(":"), err  # a reason follows
    return lines[-1]


def snapshot(folder):
    """{relative path: bytes} of every file under ``folder``."""
    folder = Path(folder)
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _mount(path, size, readonly=False):
    if os.geteuid() != 0:
        return False
    path.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True)
    if r.returncode != 0:
        return False
    return True


def _umount(path):
    subprocess.run(["umount", "-l", str(path)], capture_output=True)  # lazy: a file may still be open


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs (root only; skipped where it cannot be mounted)."""
    d = tmp_path / "disk"
    if not _mount(d, "1m"):
        pytest.skip("cannot mount a small tmpfs here (not root, or mounting refused)")
    yield d
    _umount(d)


def fill(disk):
    """Fill ``disk`` to the last byte (one file, ``filler``)."""
    fd = os.open(disk / "filler", os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        for chunk in (65536, 4096, 512, 1):
            with contextlib.suppress(OSError):
                while os.write(fd, b"\0" * chunk):
                    pass
    finally:
        os.close(fd)


@pytest.fixture
def readonly_dir(tmp_path):
    """A folder this process cannot write into: a read-only tmpfs as root, else a 0o555 folder."""
    d = tmp_path / "ro"
    if os.geteuid() == 0:
        if not _mount(d, "64k"):
            pytest.skip("cannot mount a tmpfs here")
        subprocess.run(["mount", "-o", "remount,ro", str(d)], check=True)
        yield d
        _umount(d)
    else:
        d.mkdir()
        d.chmod(0o555)
        yield d
        d.chmod(0o755)


@pytest.fixture(scope="module", autouse=True)
def _variant():
    renderer.set_variant("llvm_ad_rgb")


# ------------------------------------------------------------------ 1. modes honour the umask
@contextlib.contextmanager
def umask(m):
    old = os.umask(m)
    try:
        yield
    finally:
        os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o002])
def test_outputs_get_the_modes_of_open_and_mkdir(tmp_path, mask):
    with umask(mask):
        rc, _, err = cli("render", "cornell-box", "--camera", "pinhole", *SMALL, "--out", tmp_path / "a.exr",
                         "--quiet")
        assert rc == 0, err
        rc, _, err = cli("camera", "pinhole", "--out", tmp_path / "c.json")
        assert rc == 0, err
        rc, _, err = cli("compare", tmp_path / "a.exr", tmp_path / "a.exr")
        assert rc == 0, err
        stereo.generate(tmp_path / "ds", pairs=1, kinds=["pinhole"], scene_names=["cornell-box"], width=24,
                        height=18, spp=1, stream=io.StringIO())
    files = ["a.exr", "a.png", "c.json", "a.compare.json", "a.compare.png", "ds/dataset.json",
             "ds/pair_0000/im0.exr", "ds/pair_0000/matches.npz", "ds/pair_0000/epipolar.json"]
    for f in files:
        assert (tmp_path / f).stat().st_mode & 0o777 == 0o666 & ~mask, f
    for d in ("ds", "ds/pair_0000"):
        assert (tmp_path / d).stat().st_mode & 0o777 == 0o777 & ~mask, d


# ------------------------------------------------------------------ 2. every write checked
def test_full_disk_render_png_keeps_the_old_file(small_disk):
    old = small_disk / "old.png"
    write_png(old, np.full((4, 4, 3), 0.5))
    before = old.read_bytes()
    fill(small_disk)
    rc, out, err = cli("render", "cornell-box", "--camera", "pinhole", "--width", "64", "--height", "48",
                       "--spp", "1", "--out", old, "--quiet")
    line = one_line_error(err)
    assert rc == 1 and "wrote" not in out
    assert "cannot write" in line and str(old) in line and "No space left on device" in line
    assert old.read_bytes() == before
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler", "old.png"]  # no temporary


def test_full_disk_render_exr_and_preview(small_disk):
    write_exr(small_disk / "old.exr", {"rgb": np.ones((2, 2, 3))})
    write_png(small_disk / "old.png", np.ones((2, 2, 3)))
    before = snapshot(small_disk)
    fill(small_disk)
    rc, _, err = cli("render", "cornell-box", "--camera", "pinhole", "--width", "64", "--height", "48",
                     "--spp", "1", "--out", small_disk / "old.exr", "--quiet")
    assert rc == 1 and "No space left on device" in one_line_error(err)
    after = snapshot(small_disk)
    assert {k: after[k] for k in before} == before
    assert sorted(after) == ["filler", "old.exr", "old.png"]


def test_full_disk_tiled_render(small_disk):
    write_exr(small_disk / "old.exr", {"rgb": np.ones((2, 2, 3))})
    before = (small_disk / "old.exr").read_bytes()
    fill(small_disk)
    rc, _, err = cli("render", "cornell-box", "--camera", "pinhole", "--width", "256", "--height", "192", "--spp",
                     "1", "--tile", "64", "--out", small_disk / "old.exr")
    assert rc == 1 and "No space left on device" in one_line_error(err)
    assert (small_disk / "old.exr").read_bytes() == before
    assert sorted(p.name for p in small_disk.iterdir()) == ["filler", "old.exr"]


def test_full_disk_camera_file(small_disk):
    rc, _, _ = cli("camera", "pinhole", "--out", small_disk / "c.json")
    assert rc == 0
    before = (small_disk / "c.json").read_bytes()
    fill(small_disk)
    rc, _, err = cli("camera", "two-slit", "--out", small_disk / "c.json")
    assert rc == 1 and "No space left on device" in one_line_error(err)
    assert (small_disk / "c.json").read_bytes() == before
    assert sorted(p.name for p in small_disk.iterdir()) == ["c.json", "filler"]


def test_full_disk_batch_writes_no_empty_outputs_and_reruns(small_disk):
    (small_disk / "b.json").write_text(json.dumps([
        {"scene": "cornell-box", "camera": "pinhole", "out": "x.png", "width": 64, "height": 48, "spp": 1}]))
    fill(small_disk)
    rc, _, err = cli("batch", small_disk / "b.json")
    assert rc == 1 and "No space left on device" in one_line_error(err)
    assert not (small_disk / "x.png").exists()
    assert sorted(p.name for p in small_disk.iterdir()) == ["b.json", "filler"]
    (small_disk / "filler").unlink()
    rc, out, err = cli("batch", small_disk / "b.json")
    assert rc == 0 and "rendered" in out and (small_disk / "x.png").stat().st_size > 0, err


def test_full_disk_stereo_leaves_no_half_pair(small_disk):
    ds = small_disk / "ds"
    rc, _, err = cli("stereo", "--out", ds, "--pairs", "1", "--kinds", "pinhole", "--scenes", "cornell-box",
                     "--width", "64", "--height", "48", "--spp", "1")
    assert rc == 0, err
    fill(small_disk)
    rc, _, err = cli("stereo", "--out", ds, "--pairs", "3", "--kinds", "pinhole", "--scenes", "cornell-box",
                     "--width", "64", "--height", "48", "--spp", "1")
    assert rc == 1 and "No space left on device" in one_line_error(err)
    names = sorted(p.name for p in ds.iterdir())
    assert names == ["README.md", "dataset.json", "dataset.lock", "pair_0000"], names  # no half pair, no temporary
    assert len(stereo.load(ds)) == 1


def test_enospc_simulated_text_write(tmp_path, monkeypatch):
    """Full disk without a mount: the low-level write of the text writer fails with ENOSPC."""
    import cameras.atomic as atomic

    (tmp_path / "c.json").write_text("old")
    real_open = open

    class Full:
        def __init__(self, *a, **k):
            self.f = real_open(*a, **k)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def flush(self):
            pass

    monkeypatch.setattr(atomic, "open", Full, raising=False)
    rc, _, err = cli("camera", "pinhole", "--out", tmp_path / "c.json")
    line = one_line_error(err)
    assert rc == 1 and f"cannot write {tmp_path / 'c.json'}: No space left on device" in line
    assert (tmp_path / "c.json").read_text() == "old" and os.listdir(tmp_path) == ["c.json"]


def test_enospc_simulated_image_write(tmp_path, monkeypatch):
    """Full disk without a mount: OpenImageIO's write reports an error (and returns True, as its PNG writer
    does on a full disk)."""
    import OpenImageIO as oiio

    write_png(tmp_path / "old.png", np.ones((2, 2, 3)))
    before = (tmp_path / "old.png").read_bytes()
    real_create = oiio.ImageOutput.create

    class Failing:
        def __init__(self, out):
            self.out = out
            self.has_error = False

        def open(self, *a):
            return self.out.open(*a)

        def write_image(self, data):
            self.has_error = True
            return True

        def geterror(self):
            return "Write error at position 100, could only write 3/8192 bytes"

        def close(self):
            return self.out.close()

    monkeypatch.setattr(oiio.ImageOutput, "create", lambda p: Failing(real_create(p)))
    rc, _, err = cli("render", "cornell-box", "--camera", "pinhole", *SMALL, "--out", tmp_path / "old.png",
                     "--quiet")
    assert rc == 1 and "could only write" in one_line_error(err)
    assert (tmp_path / "old.png").read_bytes() == before and os.listdir(tmp_path) == ["old.png"]


def test_own_stale_temporaries_removed_others_kept(tmp_path):
    from cameras.atomic import TMP_TAG, host_tag

    dead = tmp_path / f".a{TMP_TAG}-{host_tag()}-999999999-0000.png"  # this host, no such process
    live = tmp_path / f".a{TMP_TAG}-{host_tag()}-{os.getpid()}-0000.png"  # a live writer (this process)
    other = tmp_path / f".a{TMP_TAG}-otherhost-1-0000.png"  # another machine's: not ours to judge
    for p in (dead, live, other):
        p.write_bytes(b"x")
    write_png(tmp_path / "a.png", np.ones((2, 2, 3)))
    assert not dead.exists() and live.exists() and other.exists()


# ------------------------------------------------------------------ 3. one dataset, one consistent state
DS = dict(kinds=["pinhole", "two-slit"], scene_names=["cornell-box"], width=24, height=18, spp=1)


def _complete(ds, n):
    d = stereo.load(ds)
    assert [p.path.name for p in d.pairs] == [f"pair_{i:04d}" for i in range(n)]
    for p in d.pairs:
        files = {"im0.exr", "im1.exr", "im0.png", "im1.png", "cam0.json", "cam1.json", "matches.npz",
                 "epipolar.json", "mask0nocc.png"}
        assert files <= {f.name for f in p.path.iterdir()}
        assert "matches" in p.info
        assert len(p.matches["px0"]) == p.info["matches"]
        p.cameras, p.epipolar, p.view(1)  # every file loads
    assert not list(Path(ds).glob(".tmp-*"))


def test_concurrent_writer_refused_and_killed_writer_taken_over(tmp_path):
    ds = tmp_path / "ds"
    args = ["stereo", "--out", str(ds), "--pairs", "6", "--kinds", "pinhole,two-slit", "--scenes", "cornell-box",
            "--width", "48", "--height", "36", "--spp", "64"]
    first = subprocess.Popen(LINCAM + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lock = ds / "dataset.lock"
        t0 = time.time()
        while time.time() - t0 < 120:
            if lock.exists() and lock.read_text().strip() and (ds / "pair_0000").is_dir():
                break
            time.sleep(0.2)
        assert json.loads(lock.read_text())["pid"] == first.pid
        second = subprocess.run(LINCAM + args, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stderr
        assert f"dataset is being written by pid {first.pid}" in one_line_error(second.stderr)
        first.send_signal(signal.SIGKILL)  # mid-run: no clean-up at all
        first.wait(60)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    rerun = subprocess.run(LINCAM + args, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    _complete(ds, 6)


def test_incomplete_pair_folder_is_made_again(tmp_path):
    ds = tmp_path / "ds"
    stereo.generate(ds, pairs=2, stream=io.StringIO(), **DS)
    for f in (ds / "pair_0001").iterdir():  # what a killed Ray driver's worker left: only epipolar.png
        if f.name != "epipolar.png":
            f.unlink()
    out = io.StringIO()
    stereo.generate(ds, pairs=2, stream=out, **DS)
    assert "pair_0001: incomplete" in out.getvalue()
    _complete(ds, 2)


def test_manifest_rebuilt_from_pair_folders(tmp_path):
    ds = tmp_path / "ds"
    stereo.generate(ds, pairs=3, stream=io.StringIO(), **DS)
    man = json.loads((ds / "dataset.json").read_text())
    full = {p["id"]: p for p in man["pairs"]}
    man["pairs"] = man["pairs"][:1]  # killed between a folder's rename and the manifest write
    (ds / "dataset.json").write_text(json.dumps(man))
    stereo.generate(ds, pairs=3, stream=io.StringIO(), **DS)
    again = {p["id"]: p for p in json.loads((ds / "dataset.json").read_text())["pairs"]}
    assert again == full
    (ds / "dataset.json").unlink()  # even without a manifest
    stereo.generate(ds, pairs=3, stream=io.StringIO(), **DS)
    assert {p["id"]: p for p in json.loads((ds / "dataset.json").read_text())["pairs"]} == full


def test_vanished_temporary_folder_never_becomes_a_pair(tmp_path, monkeypatch):
    """Another program removes a pair's temporary folder while it is written: the pair is not renamed into
    place with the files written after (the writers would recreate the folder)."""
    import shutil

    real = stereo.write_png

    def sabotage(path, *a, **k):
        if Path(path).name == "epipolar.png":
            shutil.rmtree(Path(path).parent)
        return real(path, *a, **k)

    monkeypatch.setattr(stereo, "write_png", sabotage)
    ds = tmp_path / "ds"
    with pytest.raises(renderer.RendererError, match="lost files"):
        stereo.generate(ds, pairs=1, stream=io.StringIO(), **DS)
    assert not (ds / "pair_0000").exists() and not list(ds.glob(".tmp-*"))


def test_fewer_pairs_or_other_variant_refused(tmp_path):
    ds = tmp_path / "ds"
    stereo.generate(ds, pairs=2, stream=io.StringIO(), **DS)
    before = snapshot(ds)
    with pytest.raises(renderer.RendererError, match="more than --pairs 1"):
        stereo.generate(ds, pairs=1, stream=io.StringIO(), **DS)
    rc, _, err = cli("stereo", "--out", ds, "--pairs", "2", "--kinds", "pinhole,two-slit", "--scenes",
                     "cornell-box", *SMALL, "--stride", "1", "--variant", "scalar_rgb")
    assert rc == 2 and "other settings" in one_line_error(err) and "variant" in err
    renderer.set_variant("llvm_ad_rgb")
    after = snapshot(ds)
    after.pop("dataset.lock"), before.pop("dataset.lock")
    assert after == before


def test_corrupt_manifest_is_one_line(tmp_path):
    ds = tmp_path / "ds"
    stereo.generate(ds, pairs=1, stream=io.StringIO(), **DS)
    (ds / "dataset.json").write_text('{"format": "lincam-stereo", "pairs": [')
    rc, _, err = cli("stereo", "--out", ds, "--pairs", "1", "--kinds", "pinhole,two-slit", "--scenes",
                     "cornell-box", *SMALL)
    assert rc == 2 and "dataset.json" in one_line_error(err) and "not valid JSON" in err


# ------------------------------------------------------------------ 4. compare means what it says
@pytest.fixture
def images(tmp_path):
    rng = np.random.default_rng(3)
    mean = rng.uniform(0.2, 0.8, (6, 8, 3))
    var = np.full_like(mean, 0.01)
    write_exr(tmp_path / "ref.exr", {"mean": mean, "var": var}, {"space": "rgb"})
    write_exr(tmp_path / "refnovar.exr", {"rgb": mean})
    write_exr(tmp_path / "good.exr", {"rgb": mean}, {"settings": json.dumps({"spp": 16})})
    return tmp_path, mean


@pytest.mark.parametrize("ref", ["ref.exr", "refnovar.exr"])
@pytest.mark.parametrize("bad, everywhere", [(np.nan, True), (np.nan, False), (np.inf, False), (-np.inf, False)])
def test_compare_non_finite_is_unusable(images, ref, bad, everywhere):
    d, mean = images
    t = np.full_like(mean, bad) if everywhere else mean.copy()
    t[2, 3, 1] = bad
    write_exr(d / "t.exr", {"rgb": t}, {"settings": json.dumps({"spp": 16})})
    rc, out, err = cli("compare", d / "t.exr", d / ref)
    assert rc == 2 and "not finite" in one_line_error(err) and "SAME" not in out


def test_compare_negative_variance_and_truncated_png(images):
    d, mean = images
    write_exr(d / "negvar.exr", {"mean": mean, "var": np.full_like(mean, -1.0)}, {"space": "rgb"})
    rc, _, err = cli("compare", d / "good.exr", d / "negvar.exr")
    assert rc == 2 and "negative" in one_line_error(err)
    write_png(d / "a.png", np.random.default_rng(1).uniform(0, 1, (64, 64, 3)))
    data = (d / "a.png").read_bytes()
    (d / "trunc.png").write_bytes(data[: len(data) // 2])
    rc, _, err = cli("compare", d / "trunc.png", d / "a.png")
    assert rc == 2 and "trunc.png" in one_line_error(err)


@pytest.mark.parametrize("opt", [["--alpha", "2"], ["--alpha", "-1"], ["--alpha", "nan"], ["--alpha", "0"],
                                 ["--psnr-min", "nan"], ["--rel-mse-max", "-1"], ["--rel-mse-max", "inf"]])
def test_compare_invalid_options(images, opt):
    d, _ = images
    rc, _, err = cli("compare", d / "good.exr", d / "ref.exr", *opt)
    assert rc == 2 and opt[0] in one_line_error(err)
    assert not (d / "good.compare.json").exists()


def test_compare_report_never_overwrites_inputs_or_foreign_files(images):
    d, mean = images
    write_exr(d / "shot.exr", {"rgb": mean}, {"settings": json.dumps({"spp": 16})})
    (d / "shot.json").write_text('{"camera": "mine"}')  # the user's camera file beside the render
    rc, _, err = cli("compare", d / "shot.exr", d / "ref.exr")
    assert rc == 0, err
    assert (d / "shot.json").read_text() == '{"camera": "mine"}'
    rep = json.loads((d / "shot.compare.json").read_text())
    assert rep["tool"] == "lincam compare" and rep["same"] and (d / "shot.compare.png").exists()
    rc, _, err = cli("compare", d / "shot.exr", d / "ref.exr")  # its own report: rewritten
    assert rc == 0, err
    (d / "x.compare.json").write_text("notes")  # a file compare did not write
    rc, _, err = cli("compare", d / "shot.exr", d / "ref.exr", "--out", d / "x")
    assert rc == 2 and "not written by lincam compare" in one_line_error(err)
    assert (d / "x.compare.json").read_text() == "notes"
    rc, _, err = cli("compare", d / "shot.exr", d / "ref.exr", "--out", d / "ref")  # ref.compare.* is no input
    assert rc == 0
    write_exr(d / "r.compare.png", {"rgb": mean})
    rc, _, err = cli("compare", d / "shot.exr", d / "r.compare.png", "--out", d / "r")
    assert rc == 2 and "would overwrite the input" in one_line_error(err)


def test_compare_internal_error_is_not_different(images, monkeypatch):
    d, _ = images
    import renderer.products.regression.compare as cmp

    monkeypatch.setattr(cmp, "compare", lambda *a, **k: 1 / 0)
    rc, _, err = cli("compare", d / "good.exr", d / "ref.exr")
    assert rc not in (0, 1) and "internal error: ZeroDivisionError" in one_line_error(err)


# ------------------------------------------------------------------ 5. paths stay where they belong
def _suite(d, **case):
    c = {"name": "a", "scene": "cornell-box", "camera": "pinhole", "reference": "a.exr"} | case
    body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in c.items())
    (d / "suite.toml").write_text("[defaults]\nspp = 4\nref_spp = 4\nwidth = 8\nheight = 6\n\n[[case]]\n"
                                  + body + "\n")
    return d / "suite.toml"


@pytest.mark.parametrize("case", [{"name": "../../escaped"}, {"name": "sub/x"}, {"name": ".hidden"},
                                  {"reference": "../../x.exr"}, {"reference": "ABSOLUTE"}])
def test_suite_outputs_stay_inside(tmp_path, case):
    outside = tmp_path.parent / f"{tmp_path.name}-outside.exr"  # absolute, outside, unique to this test
    case = {k: str(outside) if v == "ABSOLUTE" else v for k, v in case.items()}
    d = tmp_path / "a" / "b" / "suite"
    d.mkdir(parents=True)
    outside = tmp_path / "outside.exr"
    s = _suite(d, **{k: str(outside) if v == "ABSOLUTE" else v for k, v in case.items()})
    rc, _, err = cli("regress", s, "--update")
    assert rc == 2 and "name" in case or "--allow-outside" in one_line_error(err), err
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["suite.toml"]
    rc, out, err = cli("regress", s)  # a bad name is refused; a reference outside is only read (missing here)
    assert rc == 2, out + err
    assert [p for p in tmp_path.rglob("*") if p.is_file() and d not in p.parents] == []
    assert not outside.exists()


def test_suite_allow_outside(tmp_path):
    d = tmp_path / "suite"
    d.mkdir()
    s = _suite(d, reference="../ref-outside.exr")
    rc, _, err = cli("regress", s, "--update", "--allow-outside")
    assert rc == 0, err
    assert (tmp_path / "ref-outside.exr").exists()


@pytest.mark.parametrize("out", ["../../x.png", "ABSOLUTE", "sub/../../x.png"])
def test_batch_outputs_stay_inside(tmp_path, out):
    outside = tmp_path.parent / f"{tmp_path.name}-outside.png"  # absolute, outside, unique to this test
    out = str(outside) if out == "ABSOLUTE" else out
    d = tmp_path / "a" / "b"
    d.mkdir(parents=True)
    outside = tmp_path / "outside.png"
    out = str(outside) if out == "ABSOLUTE" else out
    (d / "batch.json").write_text(json.dumps([{"scene": "cornell-box", "camera": "pinhole", "out": out,
                                               "width": 8, "height": 6, "spp": 1}]))
    rc, _, err = cli("batch", d / "batch.json")
    assert rc == 2 and "--allow-outside" in one_line_error(err)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["batch.json"]
    assert not outside.exists()
    if not out.startswith("/"):
        rc, _, err = cli("batch", d / "batch.json", "--allow-outside")
        assert rc == 0 and (d / out).resolve().is_file(), err


def test_batch_file_resolver_does_not_leak_between_jobs(tmp_path):
    mesh = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n"
    xml = """<scene version="3.0.0"><shape type="obj"><string name="filename" value="mesh.obj"/></shape>
             <emitter type="constant"/></scene>"""
    for name in ("A", "B"):
        (tmp_path / name).mkdir()
        (tmp_path / name / f"{name.lower()}.xml").write_text(xml)
    (tmp_path / "A" / "mesh.obj").write_text(mesh)  # B has no mesh.obj
    cam = tmp_path / "cam.json"
    assert cli("camera", "pinhole", "--scene", "markers", "--width", "8", "--height", "6", "--out", cam)[0] == 0
    (tmp_path / "batch.json").write_text(json.dumps([
        {"scene": "A/a.xml", "camera": "cam.json", "out": "a.png", "spp": 1},
        {"scene": "B/b.xml", "camera": "cam.json", "out": "b.png", "spp": 1}]))
    rc, out, err = cli("batch", tmp_path / "batch.json")
    assert (tmp_path / "a.png").exists()
    assert rc == 2 and "mesh.obj" in one_line_error(err), out + err
    assert not (tmp_path / "b.png").exists()


# ------------------------------------------------------------------ 6. Ctrl-C
def test_ctrl_c_mid_render(tmp_path):
    out = tmp_path / "old.exr"
    out.write_bytes(b"old")
    p = subprocess.Popen(LINCAM + ["render", "cornell-box", "--camera", "pinhole", "--width", "256", "--height",
                                   "192", "--spp", "16", "--out", str(out), "--tile", "8"],  # 768 tiles: seconds
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.time()
    while time.time() - t0 < 120 and p.poll() is None:  # until the tiles have started
        time.sleep(0.3)
        if list(tmp_path.glob(".old.lincam-tmp-*")):
            break
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert err.rstrip().endswith("lincam: interrupted") and "Traceback" not in err
    assert out.read_bytes() == b"old" and sorted(os.listdir(tmp_path)) == ["old.exr"]
