"""`lincam batch` skips an existing output only when its recorded settings equal the job's; `--force`."""

import json
import os

import pytest

import cameras
import renderer
from renderer.cli import main
from renderer.pipeline.render import default_camera


@pytest.fixture(autouse=True)
def variant():
    renderer.set_variant("llvm_ad_rgb")


def run(capsys, *args):
    rc = main(["batch", *map(str, args)])
    return rc, capsys.readouterr()


def test_stale_outputs_are_rendered_again(tmp_path, capsys):
    cameras.save_camera(default_camera("cornell-box", "oblique", 16, 12), tmp_path / "cam.json")
    jobs = [{"scene": "cornell-box", "camera": "pinhole", "out": "a.exr", "spp": 4, "width": 16, "height": 12},
            {"scene": "cornell-box", "camera": "cam.json", "out": "b.png", "spp": 4}]
    b = tmp_path / "b.json"
    b.write_text(json.dumps(jobs))
    rc, cap = run(capsys, b)
    assert rc == 0 and cap.out.count(" rendered in ") == 2, cap.out
    mtimes = {n: os.stat(tmp_path / n).st_mtime_ns for n in ("a.exr", "a.png", "b.png")}
    rc, cap = run(capsys, b)
    assert rc == 0 and cap.out.count("up to date, skipped") == 2, cap.out
    assert mtimes == {n: os.stat(tmp_path / n).st_mtime_ns for n in mtimes}  # nothing rewritten
    # the case: spp 4 -> 8 for a.exr; only that one is rendered again
    jobs[0]["spp"] = 8
    b.write_text(json.dumps(jobs))
    rc, cap = run(capsys, b)
    assert "a.exr stale (other settings), re-rendered" in cap.out and "b.png up to date, skipped" in cap.out
    from renderer.pipeline.imageio import read_exr

    assert json.loads(read_exr(tmp_path / "a.exr")[1]["settings"])["spp"] == 8
    # an edited camera file is another job
    cameras.save_camera(default_camera("cornell-box", "pencil", 16, 12), tmp_path / "cam.json")
    rc, cap = run(capsys, b)
    assert "b.png stale (other settings), re-rendered" in cap.out and "a.exr up to date" in cap.out, cap.out
    # --force renders everything
    rc, cap = run(capsys, b, "--force")
    assert rc == 0 and cap.out.count(" rendered in ") == 2 and "skipped" not in cap.out
    # without the state file an EXR's own header still records its job; a PNG has no record: rendered again
    (tmp_path / "b.json.state.json").unlink()
    rc, cap = run(capsys, b)
    assert "a.exr up to date, skipped" in cap.out, cap.out
    assert "b.png existed without a record of its settings, re-rendered" in cap.out, cap.out


def test_foreign_state_file_is_left_alone(tmp_path, capsys):
    (tmp_path / "b.json").write_text(json.dumps([{"scene": "cornell-box", "camera": "pinhole", "out": "a.png",
                                                  "spp": 2, "width": 8, "height": 6}]))
    (tmp_path / "b.json.state.json").write_text("my notes")
    rc, cap = run(capsys, tmp_path / "b.json")
    err = cap.err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "is not a lincam batch state file" in err[0], cap
    assert (tmp_path / "b.json.state.json").read_text() == "my notes" and not (tmp_path / "a.png").exists()
