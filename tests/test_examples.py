"""The scripts in examples/ run (small), so that they never rot."""

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(tmp_path, name, *args):
    r = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=tmp_path, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_cubist_mosaic(tmp_path):
    out = run(tmp_path, "cubist_mosaic.py", "--out", "c.png", "--width", "48", "--height", "36", "--spp", "2")
    assert (tmp_path / "c.png").is_file() and "48 tiles" in out


def test_pushbroom_panorama_of_an_xml_scene(tmp_path):
    out = run(tmp_path, "pushbroom_panorama_xml.py", "--out", "p.png", "--width", "64", "--height", "16",
              "--spp", "2")
    assert (tmp_path / "p.png").is_file() and "1200 scene units" in out


def test_stereo_loader(tmp_path):
    out = run(tmp_path, "stereo_loader.py", "--out", "ds", "--pairs", "2", "--width", "32", "--height", "24")
    assert "'corr0': (2, 24, 32, 2)" in out
    err = float(out.strip().splitlines()[-1].split("max ")[1].split(" px")[0])
    assert err < 1e-3
    assert (tmp_path / "ds" / "README.md").is_file()


def test_image_regression_test(tmp_path):
    """The example test file as a user runs it: missing references fail, --lincam-update-refs creates them
    (skipped, not passed), the next run passes, and a changed camera fails against them."""
    test = tmp_path / "test_looks.py"
    test.write_text((EXAMPLES / "image_regression_test.py").read_text())

    def pytest(*args):
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", str(test), *args],
                           cwd=tmp_path, capture_output=True, text=True, timeout=600)
        return r.returncode, r.stdout + r.stderr

    rc, out = pytest()
    assert rc == 1 and "2 failed" in out and "--lincam-update-refs" in out, out
    rc, out = pytest("--lincam-update-refs")
    assert rc == 0 and "2 skipped" in out and "created" in out, out
    assert (tmp_path / "refs" / "oblique.exr").is_file()
    assert (tmp_path / "test_looks" / "test_the_cornell_box_through_a_two_slit_camera.exr").is_file()
    rc, out = pytest()
    assert rc == 0 and "2 passed" in out, out
    test.write_text(test.read_text().replace("[0.1, 0.0, 3.9]", "[0.3, 0.0, 3.9]"))  # another viewpoint
    rc, out = pytest()
    assert rc == 1 and "1 failed, 1 passed" in out and "DIFFERENT" in out, out


def test_relative_pose_from_dataset(tmp_path):
    out = run(tmp_path, "relative_pose_from_dataset.py", "--out", "ds", "--width", "96", "--height", "72")
    last = out.strip().splitlines()[-1]
    angle = float(last.split("rotation error ")[1].split(" deg")[0])
    t_err = float(last.split("translation error ")[1].split("%")[0]) / 100
    assert angle < 2.0 and t_err < 0.25, out  # 0.5 px in both images, 20 % wrong: measured 0.3 deg, 3 % at 160x120
    own = out.split("own uncertainty")[1]
    sigma = float(own.split("noise sigma ")[1].split(" px")[0])
    rms = float(own.split("rms ")[1].split(" deg")[0])
    assert 0.35 < sigma < 0.7, out  # the noise added: 0.5 px (measured 0.52 at 96x72, 0.60 at 160x120)
    assert angle < 4 * rms, out  # the error within a few predicted rms (measured: 0.35 deg against 0.31 at 96x72)


#: example -> its test here (a new example without a test fails the check below)
TESTED = {"cubist_mosaic.py": test_cubist_mosaic, "pushbroom_panorama_xml.py": test_pushbroom_panorama_of_an_xml_scene,
          "stereo_loader.py": test_stereo_loader, "image_regression_test.py": test_image_regression_test,
          "relative_pose_from_dataset.py": test_relative_pose_from_dataset}


def test_every_example_is_tested_and_documented():
    names = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert names == sorted(TESTED)
    readme = (EXAMPLES / "README.md").read_text()
    assert all(f"`{n}`" in readme for n in names)
