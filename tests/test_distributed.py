"""Ray executor: a local two-worker cluster, one task's worker killed mid-render and retried."""

import json
import os

import numpy as np
import pytest

ray = pytest.importorskip("ray")

import renderer  # noqa: E402
from cameras.epipolar import algebraic_residuals, fundamental_matrix  # noqa: E402
from renderer.pipeline.executor import FAULT_ENV  # noqa: E402
from renderer.products.stereo import dataset as stereo  # noqa: E402

SETTINGS = dict(kinds=["two-slit", "pencil"], width=48, height=36, spp=4, seed=3)


def test_ray_dataset_survives_a_killed_worker_and_matches_in_process(tmp_path, monkeypatch):
    marker = tmp_path / "kill-once"
    marker.write_text("")
    monkeypatch.setenv(FAULT_ENV, str(marker))
    out = tmp_path / "ray"
    log = []

    class S:
        def write(self, t):
            log.append(t)

        def flush(self):
            pass

    stereo.generate(out, pairs=3, executor="ray", workers=2, stream=S(), **SETTINGS)
    assert not marker.exists() and (tmp_path / "kill-once.claimed").exists()  # a worker was killed
    ds = stereo.load(out)
    assert len(ds) == 3 and not list(out.glob(".tmp-*"))
    man = json.loads((out / "dataset.json").read_text())
    assert [p["id"] for p in man["pairs"]] == ["pair_0000", "pair_0001", "pair_0002"]
    for pair in ds.pairs:
        c0, c1 = pair.cameras
        m = pair.matches
        assert algebraic_residuals(fundamental_matrix(c0, c1), m["px0"], m["px1"]).max() < 1e-10
    # the same pairs made in this process: identical cameras and matches (results do not depend on the worker)
    monkeypatch.delenv(FAULT_ENV)
    renderer.set_variant("llvm_ad_rgb")
    local = tmp_path / "local"
    stereo.generate(local, pairs=3, stream=S(), **SETTINGS)
    for pid in ("pair_0000", "pair_0001", "pair_0002"):
        assert (out / pid / "cam1.json").read_text() == (local / pid / "cam1.json").read_text()
        a, b = np.load(out / pid / "matches.npz"), np.load(local / pid / "matches.npz")
        np.testing.assert_array_equal(a["px1"], b["px1"])


def test_ray_batch(tmp_path):
    jobs = [{"scene": "cornell-box", "camera": k, "out": f"{k}.png", "spp": 2, "width": 32, "height": 24}
            for k in ("two-slit", "oblique", "pencil")]
    (tmp_path / "batch.json").write_text(json.dumps(jobs))
    from renderer.cli import main
    assert main(["batch", str(tmp_path / "batch.json"), "--executor", "ray", "--workers", "2"]) == 0
    assert all((tmp_path / f"{k}.png").exists() for k in ("two-slit", "oblique", "pencil"))
    # rerun: everything is skipped, nothing rewritten
    mtime = os.path.getmtime(tmp_path / "pencil.png")
    assert main(["batch", str(tmp_path / "batch.json")]) == 0
    assert os.path.getmtime(tmp_path / "pencil.png") == mtime
