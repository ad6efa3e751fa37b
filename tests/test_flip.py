"""`lincam compare --metric flip`: NVIDIA FLIP (flip-evaluator) beside the statistical verdict."""

import json
import sys

import numpy as np
import pytest

from renderer.cli import main
from renderer.pipeline.imageio import write_exr, write_png

flip_evaluator = pytest.importorskip("flip_evaluator")


def test_flip_hdr_and_ldr(tmp_path, capsys):
    rng = np.random.default_rng(1)
    a = rng.uniform(0.0, 3.0, (12, 16, 3)).astype(np.float32)
    b = a.copy()
    b[2:6, 3:9] *= 1.5
    write_exr(tmp_path / "a.exr", {"rgb": a})
    write_exr(tmp_path / "b.exr", {"rgb": b})
    assert main(["compare", str(tmp_path / "b.exr"), str(tmp_path / "a.exr"), "--metric", "flip"]) == 1
    out = capsys.readouterr().out
    rep = json.loads((tmp_path / "b.compare.json").read_text())
    # the same arrays given to the package directly (reference first, HDR, linear sRGB)
    want = flip_evaluator.evaluate(a, b, "HDR")[1]
    assert rep["flip"]["mode"] == "HDR" and abs(rep["flip"]["mean"] - want) < 1e-6, (rep["flip"], want)
    assert f"FLIP (HDR): mean {want:.4f}" in out and (tmp_path / "b.flip.png").is_file()
    assert rep["flip"]["mean"] > 0.0
    # identical images: FLIP 0 and the verdict SAME
    assert main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "a.exr"), "--metric", "flip",
                 "--out", str(tmp_path / "aa")]) == 0
    assert json.loads((tmp_path / "aa.compare.json").read_text())["flip"]["mean"] == 0.0
    capsys.readouterr()
    # 8-bit inputs: LDR on the stored code values
    write_png(tmp_path / "a.png", a)
    write_png(tmp_path / "b.png", b)
    main(["compare", str(tmp_path / "b.png"), str(tmp_path / "a.png"), "--metric", "flip"])
    rep = json.loads((tmp_path / "b.compare.json").read_text())
    from renderer.pipeline.imageio import read_pixels

    ca = read_pixels(tmp_path / "a.png", "uint8")[0][:, :, :3].astype(np.float32) / 255
    cb = read_pixels(tmp_path / "b.png", "uint8")[0][:, :, :3].astype(np.float32) / 255
    assert rep["flip"]["mode"] == "LDR" and abs(rep["flip"]["mean"] - flip_evaluator.evaluate(ca, cb, "LDR")[1]) < 1e-6


def test_flip_missing_package_is_one_line(tmp_path, capsys, monkeypatch):
    write_exr(tmp_path / "a.exr", {"rgb": np.ones((4, 4, 3))})
    monkeypatch.setitem(sys.modules, "flip_evaluator", None)  # import fails as if not installed
    assert main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "a.exr"), "--metric", "flip"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "flip-evaluator package is not installed" in err[0], err
    assert not (tmp_path / "a.compare.json").exists()
