"""The stereo product's parts (issue 25): typed settings validated in one place, the filelock-based dataset lock,
the memory probe on psutil, and every name still importable from where it was."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import cameras
import renderer
from renderer.errors import DatasetBusyError, RendererError
from renderer.products.stereo import dataset as stereo
from renderer.products.stereo.plan import DEFAULT_BASELINE, DEFAULT_SCENES, StereoSettings, pair_plan
from renderer.products.stereo.transaction import LOCK_NAME, DatasetLock

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module", autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


# ------------------------------------------------------------------ settings
def test_defaults_and_normal_forms_are_generates():
    s = StereoSettings()
    assert s.kinds == tuple(cameras.VIEW_KINDS) and s.scenes == DEFAULT_SCENES and s.baseline == DEFAULT_BASELINE
    assert StereoSettings(rectified=True).kinds == ("pinhole",)
    s = StereoSettings(kinds=["pinhole", "two-slit"], baseline=[1, 2], baseline_in="scene", split=[1, 0, 0],
                       kind_pairs=[["pinhole", "two-slit"]])
    assert s.kinds == ("pinhole", "two-slit") and s.baseline == (1.0, 2.0) and isinstance(s.baseline[0], float)
    assert s.split == (1.0, 0.0, 0.0) and s.kind_pairs == (("pinhole", "two-slit"),)
    # written as generate wrote its dict: lists, None where unset, split_by only with splits
    d = s.to_dict()
    assert d["kinds"] == ["pinhole", "two-slit"] and d["kind_pairs"] == [["pinhole", "two-slit"]]
    assert d["split"] == [1.0, 0.0, 0.0] and d["split_by"] == "pair"
    d = StereoSettings(split_by="pair").to_dict()
    assert d["split"] is None and d["split_by"] is None and d["kind_pairs"] is None
    assert list(d) == ["pairs", "kinds", "scenes", "width", "height", "spp", "seed", "stride", "variant",
                       "rectified", "rays", "flow", "baseline", "baseline_in", "viewpoints", "kind_pairs",
                       "kind_sampling", "split", "split_by"]  # the key order of dataset.json (format 3)


@pytest.mark.parametrize("kw, fragment", [
    ({"kinds": ["fisheye"]}, "`kinds`: unknown kind 'fisheye'"),
    ({"kind_pairs": [("pinhole", "fisheye")]}, "`kind_pairs`: unknown kind 'fisheye'"),
    ({"kinds": ["pinhole"], "kind_pairs": [("pinhole", "pinhole")], "explicit_kinds": True},
     "`kind_pairs` and `kinds`: give one"),
    ({"kind_pairs": []}, "`kind_pairs`: expected ordered pairs"),
    ({"kind_pairs": [("pinhole",)]}, "`kind_pairs`: expected ordered pairs"),
    ({"baseline_in": "m"}, "`baseline_in`: expected 'depth'"),
    ({"baseline": (0.1, 0.2, 0.3)}, "`baseline`: expected MIN,MAX (two numbers), got 0.1,0.2,0.3"),
    ({"baseline": (0.2, 0.1)}, "`baseline`: expected MIN,MAX with 0 < MIN <= MAX"),
    ({"baseline": (0.1, 2.0)}, "must be at most 1"),
    ({"viewpoints": "anywhere"}, "`viewpoints`: expected one of default, random"),
    ({"kind_sampling": "shuffle"}, "`kind_sampling`: expected 'cycle' or 'random'"),
    ({"rectified": True, "kinds": ["oblique", "pinhole"]}, "oblique/pinhole cannot be rectified"),
    ({"split": (0.5, 0.5)}, "`split`: expected three fractions"),
    ({"split": (0.5, 0.6, -0.1)}, "`split`: expected three fractions"),
    ({"split_by": "kind"}, "`split_by`: expected 'pair' or 'scene'"),
    ({"split_by": "scene"}, "`split_by`: 'scene' needs `split`"),
    ({"scenes": ["no-such-scene"]}, "`scenes`: unknown scene 'no-such-scene'"),
    ({"pairs": 0}, "`pairs`: expected a positive number, got 0"),
    ({"seed": -1}, "`seed`: expected an integer"),
    ({"width": 2**16, "height": 2**16, "spp": 2**10}, "stereo view 65536x65536"),
    ({"stride": 0}, "`stride`: expected an integer in [1, 240]"),
    ({"stride": 1.0}, "`stride`: expected an integer in [1, 240]"),
])
def test_each_wrong_setting_is_one_error_naming_it(kw, fragment):
    with pytest.raises(RendererError) as e:
        StereoSettings(**kw)
    assert fragment in str(e.value) and "\n" not in str(e.value)


def test_generate_refuses_the_same_way_before_writing(tmp_path):
    with pytest.raises(RendererError, match="`split_by`: 'scene' needs `split`"):
        stereo.generate(tmp_path / "ds", pairs=1, split_by="scene")
    with pytest.raises(RendererError, match="`kind_pairs` and `kinds`: give one"):
        stereo.generate(tmp_path / "ds", pairs=1, kinds=["pinhole"], kind_pairs=[("pinhole", "pinhole")])
    assert not (tmp_path / "ds").exists()


def test_a_mapping_is_taken_for_the_settings_and_checked():
    d = {"kinds": list(cameras.VIEW_KINDS), "scenes": ["checker-room", "random"], "seed": 3, "split": [0.6, 0.2, 0.2],
         "split_by": None}
    assert [pair_plan(d, i) for i in range(12)] == [pair_plan(StereoSettings.of(d), i) for i in range(12)]
    assert StereoSettings.of(d).split_by == "pair"  # null in a manifest without splits means by pair
    with pytest.raises(RendererError, match=r"`settings`: unknown key\(s\) \['sped'\]"):
        StereoSettings.of({"sped": 4})
    with pytest.raises(RendererError, match="`settings`: expected StereoSettings or a mapping"):
        StereoSettings.of([("spp", 4)])


def test_the_manifest_settings_read_back_are_the_same_settings(tmp_path):
    """dataset.json's settings -> StereoSettings -> to_dict() gives the same object, so a rerun compares equal."""
    ds = tmp_path / "ds"
    stereo.generate(ds, pairs=1, kinds=["pinhole", "pushbroom"], scene_names=["cornell-box"], width=16, height=12,
                    spp=1, split=[0.5, 0.5, 0], flow=True, stream=open(os.devnull, "w"))
    written = json.loads((ds / "dataset.json").read_text())["settings"]
    again = StereoSettings.of(written)
    assert again.to_dict() == written
    assert json.loads((ds / "pair_0000" / "complete.json").read_text())["settings"] == again.same_settings()
    assert (ds / "README.md").read_text() == stereo.dataset_readme(again) == stereo.dataset_readme(written)


def test_old_import_paths_still_work():
    import renderer.products.stereo as pkg
    from renderer.products.stereo import pictures, plan, reading, transaction

    for name in ("generate", "generate_pair", "pair_plan", "pair_cameras", "scene_split", "load", "Dataset", "Pair",
                 "StereoDataset", "pair_state", "DatasetLock", "epipolar_picture", "ground_truth_matches",
                 "FORMAT", "FORMAT_VERSION", "DEFAULT_SCENES", "LOCK_NAME", "COMPLETE_NAME", "PAIR_FILES",
                 "PAIR_ID", "ENTRY_KEYS", "SPLITS", "_finalize_pair", "_resume", "_entry", "_pair_tmpdir",
                 "_remove_leftovers", "_kind_pairs", "_apportion"):
        assert hasattr(stereo, name), name
    assert stereo.pair_cameras is plan.pair_cameras and stereo.StereoDataset is reading.StereoDataset
    assert stereo.DatasetLock is transaction.DatasetLock and stereo.epipolar_picture is pictures.epipolar_picture
    assert pkg.StereoDataset is reading.StereoDataset and pkg.StereoSettings is StereoSettings


# ------------------------------------------------------------------ the lock
def test_lock_refuses_a_second_writer_in_one_line_and_keeps_the_owner_record(tmp_path):
    with DatasetLock(tmp_path, "lincam stereo --out x"):
        owner = json.loads((tmp_path / LOCK_NAME).read_text())
        assert owner["pid"] == os.getpid() and owner["command"] == "lincam stereo --out x"
        code = (f"from renderer.products.stereo.transaction import DatasetLock\n"
                f"with DatasetLock({str(tmp_path)!r}): pass\n")
        other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert other.returncode != 0 and "DatasetBusyError" in other.stderr
        line = other.stderr.strip().splitlines()[-1]
        assert f"dataset is being written by pid {os.getpid()} on " in line and "(lincam stereo --out x)" in line
        with pytest.raises(DatasetBusyError, match=f"pid {os.getpid()}"):  # a second lock in this process too
            with DatasetLock(tmp_path):
                pass
        assert json.loads((tmp_path / LOCK_NAME).read_text()) == owner  # the refused writers changed nothing
    assert (tmp_path / LOCK_NAME).is_file()  # kept after release (filelock's preserve_lock_file)
    with DatasetLock(tmp_path, "again"):  # free again
        assert json.loads((tmp_path / LOCK_NAME).read_text())["command"] == "again"


def test_lock_refuses_what_is_not_a_regular_file_in_a_folder(tmp_path):
    os.mkfifo(tmp_path / LOCK_NAME)
    with pytest.raises(FileExistsError, match="it is not a regular file"):
        with DatasetLock(tmp_path):
            pass
    with pytest.raises(FileNotFoundError, match="cannot create .*missing.*No such file or directory"):
        with DatasetLock(tmp_path / "missing"):
            pass
    assert not (tmp_path / "missing").exists()  # filelock would have made the folder; the lock does not


# ------------------------------------------------------------------ memory
@pytest.mark.skipif(not Path("/proc/meminfo").exists(), reason="Linux: /proc/meminfo is the reference")
def test_available_memory_is_memavailable_within_the_cgroup_limit():
    from renderer.pipeline.limits import available_memory

    def meminfo() -> int:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
        pytest.skip("no MemAvailable")

    lo = meminfo()
    got = available_memory()
    hi = meminfo()
    limit = min([int(t) for p in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes")
                 if Path(p).exists() and (t := Path(p).read_text().strip()).isdigit()] or [2**62])
    # the kernel's figure moves between reads: within 64 MiB of the readings around it (or the cgroup limit)
    assert min(min(lo, hi), limit) - 2**26 <= got <= min(max(lo, hi), limit) + 2**26


def test_a_run_that_fails_before_its_first_pair_leaves_nothing(tmp_path, monkeypatch):
    """A review found a failed `--executor ray --address auto` run leaving dataset.json, README.md and the lock
    (then a plain run to that folder was refused as "other settings"): a new dataset that failed before its
    first pair is undone; an existing one keeps its files."""
    from renderer.products.stereo import dataset as stereo

    def no_cluster(*a, **k):
        raise RendererError("`address`: no Ray cluster at 'auto' (test)")

    monkeypatch.setattr(stereo, "run_tasks", no_cluster)
    monkeypatch.setattr(stereo, "check_gpus", lambda *a, **k: None)
    out = tmp_path / "ds"
    with pytest.raises(RendererError, match="no Ray cluster"):
        stereo.generate(out, pairs=1, width=16, height=12, spp=1, executor="ray", address="auto",
                        stream=io.StringIO())
    assert not out.exists()
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(RendererError, match="no Ray cluster"):
        stereo.generate(out, pairs=1, width=16, height=12, spp=1, executor="ray", address="auto",
                        stream=io.StringIO())
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]  # the user's folder and file are kept
