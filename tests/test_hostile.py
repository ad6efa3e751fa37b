"""Hostile inputs and special files (issue 21): no hang, no crash, no foreign file touched.

Three kinds of test: the bounded reader, the atomic writer and the stereo loader in process (each guarded by
an alarm, so a regression that blocks fails instead of hanging the run); the issue's CLI cases through
``main`` in process where they cannot hang, out of process (``scripts/hostile_campaign.py``'s runner: time,
memory and file-size limits) where they could; and a bounded share of the generated campaign (``-m slow``:
many more runs). Every case here failed before the fix (hang, OOM kill, SIGFPE, exit 70, a replaced device
node or link, a file outside the dataset opened).
"""

import importlib.util
import io
import itertools
import json
import os
import shutil
import signal
import stat
import sys
import time
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

import cameras
from cameras.atomic import check_output, host_tag, tmp_stem, write_text_atomic
from cameras.safeio import InputFileError, check_input, load_npz, read_input

ROOT = Path(__file__).resolve().parent.parent
CAMPAIGN_RUNS = int(os.environ.get("LINCAM_HOSTILE_RUNS", 10))
CAMPAIGN_RUNS_SLOW = int(os.environ.get("LINCAM_HOSTILE_RUNS_SLOW", 300))
RUN_IDS = itertools.count()  # a folder of its own per out-of-process run


@pytest.fixture(scope="module")
def campaign():  # the scripts/hostile_campaign.py module
    spec = importlib.util.spec_from_file_location("hostile_campaign", ROOT / "scripts" / "hostile_campaign.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["hostile_campaign"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def alarm():
    """Fail (instead of hanging) a test whose call blocks for more than 10 s."""

    def ring(signum, frame):
        raise TimeoutError("blocked for 10 s")

    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _can_mknod(folder: Path) -> bool:
    try:
        os.mknod(folder / ".probe", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except OSError:
        return False
    os.unlink(folder / ".probe")
    return True


# ------------------------------------------------------------------ the bounded reader


def test_reader_refuses_special_files_without_blocking(tmp_path, alarm):
    os.mkfifo(tmp_path / "fifo.json")  # no writer: a plain open() would block for ever
    os.symlink("/dev/zero", tmp_path / "zero.json")  # st_size 0, endless: read to EOF grew to 23 GB
    os.symlink("/dev/urandom", tmp_path / "urandom.json")
    (tmp_path / "dir.json").mkdir()
    for name, kind in (("fifo.json", "named pipe"), ("zero.json", "character device"),
                       ("urandom.json", "character device"), ("dir.json", "folder")):
        with pytest.raises(InputFileError, match=f"{kind}.*not a regular file"):
            read_input(tmp_path / name, "camera file")
        with pytest.raises(InputFileError, match="not a regular file"):
            check_input(tmp_path / name, "image")


def test_reader_bounds_size_and_links(tmp_path, alarm):
    with open(tmp_path / "sparse.json", "wb") as f:
        f.truncate(2**40)  # 1 TiB sparse: refused from its size, never read
    with pytest.raises(InputFileError, match=r"1099511627776 bytes, more than"):
        read_input(tmp_path / "sparse.json", "camera file")
    (tmp_path / "ok.json").write_text('{"a": 1}')
    assert read_input(tmp_path / "ok.json") == b'{"a": 1}'
    with pytest.raises(InputFileError, match="more than a x can be"):
        read_input(tmp_path / "ok.json", "x", max_bytes=3)
    os.symlink(tmp_path / "ok.json", tmp_path / "link.json")
    assert read_input(tmp_path / "link.json") == b'{"a": 1}'  # links are followed by default
    with pytest.raises(InputFileError, match="symbolic link"):
        read_input(tmp_path / "link.json", follow_symlinks=False)


def test_every_settings_reader_is_bounded(tmp_path, alarm):
    """The camera, batch, suite, stereo-config and mosaic readers all go through read_data_file."""
    os.symlink("/dev/zero", tmp_path / "zero.json")
    with pytest.raises(cameras.CameraFileError, match="character device"):
        cameras.load_camera(tmp_path / "zero.json")
    from renderer.plugins.sensors.mosaic import Mosaic

    with pytest.raises(cameras.CameraError, match="character device"):
        Mosaic.load(tmp_path / "zero.json")


def test_camera_file_numbers_are_numbers(tmp_path):
    d = cameras.look_at("pinhole", (0, 1, 3), (0, 1, 0), (0, 1, 0), fov=40, width=8, height=6).to_dict()
    cases = {"strings": dict(d, map=[[str(x) for x in r] for r in d["map"]]),  # were converted silently
             "bool": dict(d, width=True),  # was width 1
             "wide": dict(d, width=2**70),  # exit 70 (isfinite on an object array)
             "far": dict(d, retina=dict(d["retina"], origin=[1e300, 0, 0])),  # SVD overflow, exit 70
             "fov": {"type": "pinhole", "centre": [0, 1, 3], "target": [0, 1, 0], "fov": "40", "width": 8,
                     "height": 6}}  # exit 70
    for name, dd in cases.items():
        (tmp_path / f"{name}.json").write_text(json.dumps(dd))
        with pytest.raises(cameras.CameraFileError, match=r"must be"):
            cameras.load_camera(tmp_path / f"{name}.json")
    (tmp_path / "dup.json").write_text('{"width": 8, "width": 9}')  # was accepted (the last one won)
    with pytest.raises(cameras.CameraFileError, match="duplicate key 'width'"):
        cameras.load_camera(tmp_path / "dup.json")


# ------------------------------------------------------------------ the atomic writer


def test_writer_never_replaces_a_link_or_a_special_file(tmp_path, alarm):
    target = tmp_path / "target.json"
    target.write_text("keep\n")
    os.symlink(target, tmp_path / "link.json")
    os.symlink("/proc/self/fd/1", tmp_path / "mystdout.json")
    os.mkfifo(tmp_path / "fifo.json")
    for name, why in (("link.json", "symbolic link"), ("mystdout.json", "symbolic link"),
                      ("fifo.json", "named pipe")):
        with pytest.raises(OSError, match=f"cannot write .*{name}: it is .*{why}"):
            write_text_atomic(tmp_path / name, "new\n")
    assert os.readlink(tmp_path / "link.json") == str(target) and target.read_text() == "keep\n"
    assert os.readlink(tmp_path / "mystdout.json") == "/proc/self/fd/1"
    assert stat.S_ISFIFO(os.lstat(tmp_path / "fifo.json").st_mode)
    if _can_mknod(tmp_path):  # root: a copy of /dev/null, which the rename turned into a regular file
        os.mknod(tmp_path / "null.json", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        with pytest.raises(OSError, match="character device, not a regular file"):
            write_text_atomic(tmp_path / "null.json", "x")
        assert stat.S_ISCHR(os.lstat(tmp_path / "null.json").st_mode)
    with pytest.raises(OSError, match="empty file name"):
        check_output("")
    assert not [p for p in tmp_path.iterdir() if ".lincam-tmp" in p.name]


def test_writer_takes_names_up_to_255_bytes(tmp_path):
    for n in (200, 240, 250, 255 - len(".json")):  # the temporary's ~30 extra characters made 240+ fail
        p = tmp_path / ("a" * n + ".json")
        write_text_atomic(p, "x")
        assert p.read_text() == "x"
    worst = f".{tmp_stem('a' * 250, '.json')}.lincam-tmp-{host_tag()}-1234567890-01234567.json"  # a 10-digit pid
    assert len(worst.encode()) <= 255
    assert tmp_stem("short", ".json") == "short"
    assert not [p for p in tmp_path.iterdir() if ".lincam-tmp" in p.name]


# ------------------------------------------------------------------ zip bombs


def test_npz_arrays_are_bounded_before_allocation(tmp_path, campaign):
    campaign.write_zip_bomb(tmp_path / "bomb.npz", 2**28)  # 256 MiB of zeros in a ~1.2 MB file
    assert (tmp_path / "bomb.npz").stat().st_size < 2**21
    tracemalloc.start()
    with pytest.raises(InputFileError, match="inflates to 268435"):
        load_npz(tmp_path / "bomb.npz", "matches file", max_array_bytes=2**20)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 16 * 2**20, peak  # refused from the zip directory, nothing inflated
    # a header that claims more than the member holds
    for shape, why in (((9, 3), "has 96 bytes of data, its header says 216"), ((2**30, 3), r"claims shape")):
        lying = tmp_path / "lying.npz"
        with zipfile.ZipFile(lying, "w") as z, z.open("px0.npy", "w") as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": shape})
            f.write(np.zeros((4, 3)).tobytes())  # 4 rows whatever the header says: np.load allocated them all
        with pytest.raises(InputFileError, match=why):
            load_npz(lying)
    np.savez(tmp_path / "obj.npz", a=np.array([{}, 1], dtype=object))
    with pytest.raises(InputFileError, match="Python objects"):
        load_npz(tmp_path / "obj.npz")
    np.savez(tmp_path / "ok.npz", a=np.arange(6.0).reshape(2, 3), b=np.asfortranarray(np.eye(3)))
    z = load_npz(tmp_path / "ok.npz")
    assert np.array_equal(z["a"], np.arange(6.0).reshape(2, 3)) and np.array_equal(z["b"], np.eye(3))


# ------------------------------------------------------------------ the stereo loader


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """A real one-pair dataset (8x6 pinholes), made once; tests work on copies."""
    import renderer
    from renderer.products.stereo import dataset as sd

    renderer.set_variant("llvm_ad_rgb")
    out = tmp_path_factory.mktemp("ds") / "ds"
    sd.generate(out, pairs=1, kinds=["pinhole"], scene_names=["cornell-box"], width=8, height=6, spp=1,
                stream=io.StringIO())
    return out


def _copy(dataset, tmp_path):
    d = tmp_path / "ds"
    shutil.copytree(dataset, d, symlinks=True)
    (tmp_path / "outside").mkdir()
    return d


def test_loader_refuses_ids_outside_the_dataset(dataset, tmp_path):
    from renderer.errors import RendererError
    from renderer.products.stereo.dataset import StereoDataset, load

    d = _copy(dataset, tmp_path)
    assert len(StereoDataset(d)) == 1
    shutil.copytree(d / "pair_0000", tmp_path / "outside_pair")
    m = json.loads((d / "dataset.json").read_text())
    for bad in ("../outside_pair", str(tmp_path / "outside_pair"), "pair_0000/../../outside_pair", 5, None):
        (d / "dataset.json").write_text(json.dumps(dict(m, pairs=[dict(m["pairs"][0], id=bad)])))
        with pytest.raises(RendererError, match="`id` must be a pair folder name"):
            load(d)


def test_loader_malformed_manifests_are_one_error(dataset, tmp_path):
    from renderer.errors import RendererError
    from renderer.products.stereo.dataset import load

    d = _copy(dataset, tmp_path)
    for text in ("{not json", "[" * 100000, "[1, 2]", '{"format": "lincam-stereo", "version": "2", "pairs": []}',
                 '{"format": "lincam-stereo", "version": 2, "pairs": 5}',
                 '{"format": "lincam-stereo", "version": 2, "pairs": [5]}', '{"format": "lincam-stereo", '
                 '"version": 2, "pairs": [], "pairs": []}'):  # were JSONDecodeError, RecursionError, TypeError
        (d / "dataset.json").write_text(text)
        with pytest.raises(RendererError):
            load(d)
    (d / "dataset.json").unlink()
    os.symlink("/dev/zero", d / "dataset.json")
    with pytest.raises(RendererError, match="symbolic link"):
        load(d)


def test_loader_never_follows_links_in_a_pair(dataset, tmp_path, alarm):
    from renderer.errors import RendererError
    from renderer.products.stereo.dataset import Pair, StereoDataset, pair_state

    d = _copy(dataset, tmp_path)
    p = d / "pair_0000"
    (p / "epipolar.json").unlink()
    os.symlink("/etc/passwd", p / "epipolar.json")  # was opened and parsed
    with pytest.raises(RendererError, match="symbolic link"):
        _ = Pair(p, {}).epipolar
    assert pair_state(p)[0] == "incomplete"  # a link is not one of its files
    assert len(StereoDataset(d)) == 0
    # a pair folder that is a link to a folder outside
    d2 = _copy(dataset, tmp_path / "b")
    shutil.move(d2 / "pair_0000", tmp_path / "b" / "outside" / "pair_0000")
    os.symlink(tmp_path / "b" / "outside" / "pair_0000", d2 / "pair_0000")
    assert pair_state(d2 / "pair_0000") == ("incomplete", "a symbolic link, not a pair folder")
    assert len(StereoDataset(d2)) == 0


def test_loader_bounds_matches(dataset, tmp_path, campaign):
    from renderer.errors import RendererError
    from renderer.products.stereo.dataset import Pair

    d = _copy(dataset, tmp_path)
    p = d / "pair_0000"
    good = Pair(p, {}).matches
    assert good["px0"].shape[1] == 2
    (p / "matches.npz").unlink()
    campaign.write_zip_bomb(p / "matches.npz", 2**24)  # 16 MiB in ~16 KiB (4 GiB at 4 MB in the issue)
    tracemalloc.start()
    with pytest.raises(RendererError, match="inflates to"):
        _ = Pair(p, {}).matches
    assert tracemalloc.get_traced_memory()[1] < 16 * 2**20
    tracemalloc.stop()


def test_resume_takes_ids_from_folders_not_markers(dataset, tmp_path):
    from renderer.products.stereo.dataset import COMPLETE_NAME, _entry, pair_state

    d = _copy(dataset, tmp_path)
    marker = d / "pair_0000" / COMPLETE_NAME
    rec = json.loads(marker.read_text())
    marker.write_text(json.dumps(dict(rec, entry=dict(rec["entry"], id="../../etc/evil"))))
    assert pair_state(d / "pair_0000") == ("incomplete", f"unreadable {COMPLETE_NAME}")
    rec["files"]["../../etc/passwd"] = 1
    marker.write_text(json.dumps(rec))
    assert pair_state(d / "pair_0000")[0] == "incomplete"
    assert _entry({"id": "../x", "scene": "s", "junk": "y" * 100}, "pair_0003") == {"id": "pair_0003", "scene": "s"}


def test_dataset_lock_never_follows_a_link(tmp_path):
    from renderer.products.stereo.dataset import LOCK_NAME, DatasetLock

    (tmp_path / "victim").write_text("precious\n")
    os.symlink(tmp_path / "victim", tmp_path / LOCK_NAME)
    with pytest.raises(OSError, match="symbolic link"):
        with DatasetLock(tmp_path):
            pass
    assert (tmp_path / "victim").read_text() == "precious\n"  # was overwritten with the owner's record


# ------------------------------------------------------------------ the CLI in process (cases that cannot hang)


_main = run_cli  # lincam in this process, in a folder (conftest)


SMALL = ["--width", "8", "--height", "6", "--spp", "1"]
XML = ('<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="40"/><transform '
       'name="to_world"><lookat origin="0,0,4" target="0,0,0" up="0,1,0"/></transform><film type="hdrfilm">'
       '<integer name="width" value="8"/><integer name="height" value="6"/></film></sensor><shape type="sphere"/>'
       '<emitter type="constant"/></scene>\n')

CLI_CASES = [  # (argv, exit status, fragment of the one error line); each was an exit 0/70 or wrong 1 before
    (["camera", "pinhole", "--out", ""], 2, "--out: expected a file or folder name"),
    (["render", "cornell-box", "--camera", "pinhole", "--out", ""] + SMALL, 2, "--out: expected a file"),
    (["camera", "pinhole", "--scene", "scene.xml", "--out", "scene.xml"], 2, "is also the input --scene"),
    (["mosaic", "cubist", "--save-mosaic", "m.png", "--out", "m.png"], 2, "--save-mosaic: expected a file name"),
    (["mosaic", "mine.json", "--out", "o.png", "--save-mosaic", "mine.json"], 2, "is also the input"),
    (["render", "cornell-box", "--camera", "x.png", "--out", "x.exr"] + SMALL, 2, "is also the input --camera"),
    (["panorama", "--out", "x.xyz"] + SMALL, 2, "--out: expected a file name ending in .exr"),
    (["mosaic", "cubist", "--out", "x.xyz"], 2, "--out: expected a file name ending in .png"),
    (["stereo", "--baseline", ",", "--out", "ds"], 2, "--baseline: expected comma-separated finite numbers"),
    (["render", "cornell-box", "--camera", "pinhole", "--integrator", "bogus", "--out", "a.png"] + SMALL, 2,
     "Mitsuba cannot build the scene"),
    (["render", "cornell-box", "--camera", "pinhole", "--integrator", "aov", "--out", "a.png"] + SMALL, 2,
     "--integrator: 'aov' needs"),
    (["render", "cornell-box", "--camera", "pinhole", "--aov", "depth,depth", "--out", "a.exr"] + SMALL, 2,
     "`aov`: 'depth' given twice"),
    (["compare", "/dev/null", "a.exr"], 2, "image '/dev/null': a character device, not a regular file"),
    (["stereo", "--baseline", "-1,1", "--out", "ds"], 2, "`baseline`: expected MIN,MAX with 0 < MIN <= MAX"),
    (["stereo", "--address", "auto", "--out", "ds"], 2, "--address: only used with --executor ray"),
    (["batch", "jobs.toml", "--gpus", "1"], 2, "--gpus: only used with --executor ray"),
    (["stereo", "--split", "-1,1,1", "--out", "ds"], 2, "`split`: expected three fractions"),
    (["demo", "--out", "/dev/null"], 2, "`--out`: /dev/null is a character device, not a folder"),
    (["gallery", "--out", "/dev/null"], 2, "`--out`: /dev/null is a character device, not a folder"),
    (["compare", ".", "a.exr"], 2, "image '.': a folder, not a regular file"),
    (["render", "cornell-box", "--camera", "pinhole", "--integrator", "path", "--max-depth", "-5", "--out",
      "a.png"] + SMALL, 2, "--max-depth: expected -1"),
    (["render", "cornell-box", "--camera", "pinhole", "--integrator", "path", "--max-depth", "99999999999",
      "--out", "a.png"] + SMALL, 2, "--max-depth: expected -1"),
    (["render", "random:-1", "--camera", "pinhole", "--out", "a.png"] + SMALL, 2,
     "unknown scene 'random:-1': expected `random:SEED` with an integer seed"),
    (["camera", "pinhole", "--out", "a.json", "--width", str(2**70)], 2, "--width: expected a positive integer"),
    (["render", "cornell-box", "--camera", "fov.json", "--out", "a.png"], 2, "`fov` must be numbers"),
    (["panorama", "--stereo", "--radius", "1e300", "--width", "16", "--height", "8", "--spp", "1", "--out",
      "p.png"], 2, "--radius: expected a finite number"),
    (["panorama", "--stereo", "--radius", "1e6", "--width", "16", "--height", "8", "--spp", "1", "--out",
      "p.png"], 2, "`radius` 1e+06: no pixel centre"),  # a circle larger than the scene: nanmax of nothing
    (["compare", "t.exr", "refR.exr"], 2, "needs var.R, var.G and var.B"),
    (["compare", "t50.exr", "ref.exr"], 2, "spp -5 (from its header)"),  # was SAME, exit 0
    (["compare", "s12.exr", "ref.exr"], 2, "samples per pixel are unknown"),  # settings [1,2]: exit 70
    (["compare", "s400.exr", "ref.exr"], 2, "samples per pixel are unknown"),  # "spp": 1e400: exit 70
    (["render", "cornell-box", "--camera", "pinhole", "--width", "1", "--height", "1", "--spp", str(2**32), "--out",
      "a.png"], 2, "not below Mitsuba's limit of 2^32"),  # was Dr.Jit's "Could not initialize element"
    (["mosaic", "cubist", "--strength", "1e300", "--out", "m.png"], 2, "--strength: expected a finite number"),
    (["panorama", "--start", "1e300,0,0", "--out", "p.png"] + SMALL, 2, "--start: expected three"),
    (["classify", "1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "-1e-3"], 0, ""),
    (["render", "cornell-box", "--camera", "pinhole", "--tile", "65536", "--out", "tiled.exr"] + SMALL, 0, ""),
    (["camera", "pinhole", "--out", "b" * 245 + ".json"], 0, ""),
    (["camera", "pinhole", "--out", "mystdout.json"], 1, "mystdout.json: it is a symbolic link"),
    (["camera", "pinhole", "--out", "fifo.json"], 1, "fifo.json: it is a named pipe"),
]


@pytest.fixture(scope="module")
def cli_dir(tmp_path_factory):
    import OpenImageIO as oiio

    import renderer
    from renderer.pipeline.imageio import write_exr

    renderer.set_variant("llvm_ad_rgb")
    d = tmp_path_factory.mktemp("cli")
    (d / "scene.xml").write_text(XML)
    (d / "fov.json").write_text('{"type": "pinhole", "centre": [0, 1, 3], "target": [0, 1, 0], "fov": "40", '
                                '"width": 8, "height": 6}')
    rng = np.random.default_rng(0)
    img = rng.uniform(0.1, 0.9, (6, 8, 3)).astype(np.float32)
    write_exr(d / "ref.exr", {"mean": img, "var": np.full_like(img, 0.01)}, {"space": "rgb"})
    write_exr(d / "t50.exr", {"rgb": img * 50 + 3}, {"settings": json.dumps({"spp": -5})})
    write_exr(d / "t.exr", {"rgb": img}, {"settings": json.dumps({"spp": 4})})
    write_exr(d / "s12.exr", {"rgb": img}, {"settings": "[1,2]"})
    write_exr(d / "s400.exr", {"rgb": img}, {"settings": '{"spp": 1e400}'})
    spec = oiio.ImageSpec(8, 6, 4, "float")
    spec.channelnames = ("mean.R", "mean.G", "mean.B", "var.R")
    o = oiio.ImageOutput.create(str(d / "refR.exr"))
    assert o.open(str(d / "refR.exr"), spec)
    o.write_image(np.concatenate([img, np.full_like(img[..., :1], 0.01)], axis=2))
    o.close()
    (d / "x.png").write_bytes(b"\x89PNG not really")
    (d / "mine.json").write_text("{}")
    os.symlink("/proc/self/fd/1", d / "mystdout.json")
    os.mkfifo(d / "fifo.json")
    return d


@pytest.mark.parametrize("argv, code, fragment", CLI_CASES, ids=[" ".join(c[0])[:60] for c in CLI_CASES])
def test_cli_case(cli_dir, alarm, argv, code, fragment):
    before = {p.name: (os.lstat(p).st_mode, p.read_bytes() if p.is_file() and not p.is_symlink() else None)
              for p in cli_dir.iterdir() if not stat.S_ISFIFO(os.lstat(p).st_mode)}
    signal.alarm(60)  # renders of 8x6 pixels: seconds
    rc, out, err = _main(argv, cli_dir)
    lines = [x for x in err.splitlines() if x.strip() and not x.startswith("tiles ")]
    assert rc == code, (argv, rc, err)
    assert "Traceback" not in err and "internal error" not in err
    if code:
        assert len(lines) == 1 and lines[0].startswith("lincam: error:") and fragment in lines[0], err
        assert ".lincam-tmp" not in lines[0]
    for name, (mode, body) in before.items():  # inputs, links and pipes are as they were
        p = cli_dir / name
        assert os.lstat(p).st_mode == mode, name
        if body is not None:
            assert p.read_bytes() == body, name
    assert not [p for p in cli_dir.iterdir() if ".lincam-tmp" in p.name]


# ------------------------------------------------------------------ the CLI out of process (cases that could hang)


@pytest.fixture(scope="module")
def ws(campaign, tmp_path_factory):
    return campaign.make_workspace(tmp_path_factory.mktemp("hostile"))


# (argv with {h}: the hostile folder, fragment). Before: the camera/batch/regress/mosaic reads of /dev/zero and
# /dev/urandom ran out of memory, the FIFO camera and stereo config hung, the outputs through links wrote
# through them; the FIFO and sparse XML scenes, the FIFO compare input and the sparse MATRIX file were refused
# already (other words), and stay here as guards.
OOP_CASES = [
    (["render", "cornell-box", "--camera", "{h}/zero.json", "--out", "x.png"], "character device"),
    (["render", "cornell-box", "--camera", "{h}/fifo.json", "--out", "x.png"], "named pipe"),
    (["render", "cornell-box", "--camera", "{h}/urandom.json", "--out", "x.png"], "character device"),
    (["batch", "{h}/zero.json"], "character device"),
    (["regress", "{h}/zero.toml"], "character device"),
    (["stereo", "{h}/fifo.toml", "--out", "ds"], "named pipe"),
    (["mosaic", "{h}/zero.json", "--out", "m.png"], "character device"),
    (["render", "{h}/fifo.xml", "--camera", "pinhole", "--out", "x.png"], "as a Mitsuba XML file: not a regular file"),
    (["compare", "{h}/fifo.exr", "@ref.exr"], "fifo.exr"),
    (["classify", "{h}/sparse.json"], "1099511627776 bytes"),
    (["render", "{h}/sparse.xml", "--camera", "pinhole", "--out", "x.png"], "1099511627776 bytes"),
    (["camera", "pinhole", "--out", "{h}/to_stdout.json"], "symbolic link"),
    (["camera", "pinhole", "--out", "{h}/to_secret.json"], "symbolic link"),
]


@pytest.mark.parametrize("argv, fragment", OOP_CASES, ids=[" ".join(c[0])[:50] for c in OOP_CASES])
def test_cli_special_files_out_of_process(campaign, ws, argv, fragment):
    argv = [a.replace("{h}", str(ws.hostile)) for a in argv]
    r = campaign.run_one(ws, argv, next(RUN_IDS), timeout=60, memory_mib=4096)
    assert r.outcome == "ok", (r.outcome, r.detail, r.stderr)
    assert r.rc in (1, 2) and fragment in r.stderr.strip().splitlines()[-1], r.stderr


@pytest.mark.parametrize("cmd", ["stereo", "batch"])
def test_ray_gpus_without_a_gpu_is_refused_at_once(campaign, ws, cmd):
    from renderer.pipeline.executor import local_gpus

    if local_gpus():
        pytest.skip("this machine has a GPU")
    argv = [cmd, "@stereo.toml" if cmd == "stereo" else "@batch.json", "--executor", "ray", "--gpus", "0.5"]
    r = campaign.run_one(ws, argv + (["--out", "ds"] if cmd == "stereo" else []), next(RUN_IDS),
                         timeout=60)
    assert r.outcome == "ok" and r.rc == 2 and "no CUDA GPU" in r.stderr, r  # waited for ever, silently
    assert r.seconds < 30


def test_huge_pair_count_starts_at_once_in_flat_memory(campaign, ws, tmp_path):
    """--pairs 10^11 built the whole plan first (1.1 GB at 108 s, nothing rendered)."""
    import subprocess

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-c", "import sys, lincam; sys.exit(lincam.main(sys.argv[1:]))", "stereo", "--pairs",
           "100000000000", "--kinds", "pinhole", "--scenes", "cornell-box", "--width", "8", "--height", "6",
           "--spp", "1", "--out", str(tmp_path / "ds")]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            preexec_fn=campaign._limits(3072, 1024))
    try:
        t0, line = time.time(), b""
        while time.time() - t0 < 60 and b"pair_0000" not in line:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
        assert b"pair_0000" in line, "no pair made within 60 s"
        time.sleep(3)  # a few more pairs: memory must not grow with the plan
        rss = int(Path(f"/proc/{proc.pid}/status").read_text().split("VmRSS:")[1].split()[0]) * 1024
        assert proc.poll() is None and rss < 2**30, rss
    finally:
        proc.kill()
        proc.wait()


def test_ctrl_c_during_start_up_is_one_line(tmp_path):
    """A Ctrl-C while the renderer imports (3 of 3 tracebacks at 0.3 s before). The child says when lincam is
    loaded, so the interrupt lands in the import of renderer.cli, not in Python's own start-up (which no code of
    lincam can reach), whatever the machine's load."""
    import subprocess

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    code = "import sys, lincam; print('ready', flush=True); sys.exit(lincam.main())"
    for delay in (0.05, 0.1):  # the import of Mitsuba and Dr.Jit takes 0.3 s or more
        proc = subprocess.Popen([sys.executable, "-c", code, "scenes"], env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        assert "Traceback" not in err, err
        assert (proc.returncode, err.strip()) == (130, "lincam: interrupted"), (proc.returncode, err)


# ------------------------------------------------------------------ the campaign


def _campaign(campaign, tmp_path, runs, seed):
    counts, results = campaign.campaign(tmp_path, runs, seed=seed, jobs=2, timeout=60, memory_mib=4096)
    print(f"\nhostile campaign: {runs} runs (seed {seed}): "
          + ", ".join(f"{k} {counts.get(k, 0)}" for k in ("ok",) + campaign.FAILURES + ("noisy",)))
    bad = [(r.outcome, r.argv, r.detail, r.stderr[-300:]) for r in results if r.outcome in campaign.FAILURES]
    assert not bad, bad
    assert counts["runs"] == runs


def test_campaign_bounded_share(campaign, tmp_path):
    _campaign(campaign, tmp_path, CAMPAIGN_RUNS, seed=int(os.environ.get("LINCAM_HOSTILE_SEED", 0)))


@pytest.mark.slow
def test_campaign_slow(campaign, tmp_path):
    _campaign(campaign, tmp_path, CAMPAIGN_RUNS_SLOW, seed=1)
