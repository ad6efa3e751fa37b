"""Stereo datasets: files, exact ground truth, determinism, resumability, the loader."""

import json
import shutil

import numpy as np
import pytest

import renderer
from cameras.epipolar import algebraic_residuals, essential_matrix, fundamental_matrix, sampson_residuals
from renderer.products.stereo import dataset as stereo


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    renderer.set_variant("llvm_ad_rgb")
    out = tmp_path_factory.mktemp("ds") / "ds"
    stereo.generate(out, pairs=3, kinds=["two-slit", "pencil", "oblique", "pushbroom"], width=48, height=36, spp=4,
                    seed=5, stream=open("/dev/null", "w"))
    return out


def test_files_and_manifest(dataset):
    man = json.loads((dataset / "dataset.json").read_text())
    assert man["format"] == "lincam-stereo" and man["version"] == stereo.FORMAT_VERSION == 5 and len(man["pairs"]) == 3
    assert man["settings"]["seed"] == 5
    for p in man["pairs"]:
        d = dataset / p["id"]
        for f in ("im0.png", "im1.png", "im0.exr", "im1.exr", "cam0.json", "cam1.json", "matches.npz",
                  "epipolar.json", "mask0nocc.png", "epipolar.png", "gt0.exr", "gt1.exr", "depth0.pfm",
                  "depth1.pfm", "status0.png", "status1.png"):
            assert (d / f).exists(), f
    assert not list(dataset.glob(".tmp-*"))


def test_ground_truth_satisfies_F_and_E(dataset):
    ds = stereo.load(dataset)
    assert len(ds) == 3
    for pair in ds.pairs:
        c0, c1 = pair.cameras
        m = pair.matches
        assert len(m["px0"]) > 100
        F = fundamental_matrix(c0, c1)
        assert algebraic_residuals(F, m["px0"], m["px1"]).max() < 1e-10
        assert sampson_residuals(F, m["px0"], m["px1"]).max() < 1e-6
        es = essential_matrix(c0, c1)
        a, b = es.lifts(m["px0"], m["px1"])
        r = np.abs(np.einsum("ni,ij,nj->n", a, es.E, b)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
                                                           * np.linalg.norm(es.E))
        assert r.max() < 1e-10
        # the points project to the stored pixels, and view 1's ray through px1 reaches them (no occlusion)
        np.testing.assert_allclose(c0.project(m["points"]), m["px0"], atol=1e-9)
        o, d = c1.rays(m["px1"])
        perp = np.linalg.norm(np.cross(m["points"] - o, d), axis=1)
        assert perp.max() < 1e-6
        # stored F matches
        Fs = pair.epipolar["F"]
        assert isinstance(Fs, np.ndarray) and Fs.shape == (6, 6) and Fs.dtype == np.float64  # not nested lists
        assert min(np.abs(Fs - F / np.linalg.norm(F)).max(), np.abs(Fs + F / np.linalg.norm(F)).max()) < 1e-12
        # depth and position channels
        v = pair.view(0)
        assert v["rgb"].shape == (36, 48, 3) and v["depth"].shape == (36, 48)
        # the mask has as many pixels as there are matches
        from renderer.products.regression.compare import load_image
        mask = load_image(pair.path / "mask0nocc.png").rgb[:, :, 0] > 0.5
        assert mask.sum() == len(m["px0"])


def test_occluded_points_are_left_out(dataset):
    pair = stereo.load(dataset).pairs[0]
    c0, c1 = pair.cameras
    m = pair.matches
    total_hits = np.count_nonzero(np.isfinite(pair.view(0)["depth"]))
    assert len(m["px0"]) < total_hits  # some points leave the image or are hidden


def test_resume_skips_and_regenerates_deterministically(dataset, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(dataset, copy)
    before = np.load(copy / "pair_0001" / "matches.npz")["px1"].copy()
    cam_before = (copy / "pair_0001" / "cam1.json").read_text()
    shutil.rmtree(copy / "pair_0001")
    from cameras.atomic import TMP_TAG, host_tag
    (copy / f".tmp-pair_0002{TMP_TAG}-{host_tag()}-999999999-junk").mkdir()  # what a killed run leaves
    lines = []

    class S:
        def write(self, t):
            lines.append(t)

        def flush(self):
            pass

    stereo.generate(copy, pairs=3, kinds=["two-slit", "pencil", "oblique", "pushbroom"], width=48, height=36,
                    spp=4, seed=5, stream=S())
    text = "".join(lines)
    assert "pair_0000 exists, skipped" in text and "pair_0002 exists, skipped" in text
    assert "[3/3 100%] pair_0001 " in text, text  # counted on from the pairs kept, as the skipped lines are
    np.testing.assert_array_equal(np.load(copy / "pair_0001" / "matches.npz")["px1"], before)
    assert (copy / "pair_0001" / "cam1.json").read_text() == cam_before
    assert not list(copy.glob(".tmp-*"))
    with pytest.raises(renderer.RendererError, match="other settings"):
        stereo.generate(copy, pairs=3, kinds=["two-slit"], width=48, height=36, spp=4, seed=5)


def test_load_rejects_non_datasets(tmp_path):
    with pytest.raises(renderer.RendererError, match="not a lincam stereo dataset"):
        stereo.load(tmp_path)
