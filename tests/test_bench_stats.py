"""benchmarks/relpose_stats.py: the verdicts and tests it reports on issue 23's targets."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.join(os.path.dirname(__file__), "..")
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
import relpose_stats  # noqa: E402


def _row(pair, sigma, frac, ok_lc, ok_pl, cpu_lc=0.2, cpu_pl=0.2, **kw):
    return dict(pair=pair, n=100, sigma=sigma, frac=frac, ok_lc=ok_lc, ok_pl=ok_pl, ok_ceil=True, cpu_lc=cpu_lc,
                cpu_pl=cpu_pl, back=kw.get("back", False), msg=kw.get("msg", ""))


def test_wilson_interval_matches_the_closed_form():
    # Wilson's score interval, z = 1.959964: (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)
    k, n, z = 18, 20, 1.959964
    p = k / n
    centre, half = p + z * z / (2 * n), z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = relpose_stats.wilson(k, n)
    assert lo == pytest.approx((centre - half) / (1 + z * z / n), abs=1e-6)
    assert hi == pytest.approx((centre + half) / (1 + z * z / n), abs=1e-6)


@pytest.mark.parametrize("k, n, expected", [
    (20, 20, "met"),    # 100 % >= 95 %, interval [84 %, 100 %]
    (19, 20, "met (few trials: the interval reaches below 80 %)"),    # exactly 95 %, [76 %, 99 %]: "at least"
    (18, 20, "open (few trials: the interval reaches below 80 %)"),   # 90 %, [70 %, 97 %]: not told from 95 %
    (90, 95, "open"),   # 94.7 %, [88 %, 98 %]
    (60, 80, "miss"),   # 75 %, interval [65 %, 83 %]: below 95 % as a whole
])
def test_verdict_reads_a_miss_only_when_the_whole_interval_is_below(k, n, expected):
    rows = [_row("a/b", 1.0, 0.4, i < k, False) for i in range(n)]
    assert relpose_stats.verdict(rows, 0.95) == expected


def test_ratio_interval_resamples_the_trials_in_pairs():
    # lincam exactly half of PoseLib+S's time on every trial, the times themselves spread over 100x: a paired
    # resampling keeps the ratio at 0.5 in every resample, an unpaired one would not
    pl = np.geomspace(0.01, 1.0, 41)
    q, lo, hi = relpose_stats.ratio_ci(0.5 * pl, pl, np.random.default_rng(0))
    assert q == lo == hi == pytest.approx(0.5, rel=1e-12)
    # and an interval that holds the ratio of medians when the trials differ
    rng = np.random.default_rng(1)
    lc, pl = rng.lognormal(0, 0.5, 200), rng.lognormal(0.2, 0.5, 200)
    q, lo, hi = relpose_stats.ratio_ci(lc, pl, np.random.default_rng(0))
    assert lo < q < hi and q == pytest.approx(np.median(lc) / np.median(pl))


def test_bad_row_files_are_refused_with_the_file_named(tmp_path):
    script = os.path.join(ROOT, "benchmarks", "relpose_stats.py")
    empty, other = tmp_path / "empty.json", tmp_path / "other.json"
    empty.write_text("[]")
    other.write_text(json.dumps([{"pair": "a/b"}]))
    fifo = tmp_path / "rows.fifo"
    os.mkfifo(fifo)
    for path, words in ((tmp_path / "missing.json", "cannot read"), (empty, "non-empty JSON list"),
                        (other, "lack n, sigma"), (fifo, "not a regular file"), ("/dev/zero", "not a regular file")):
        run = subprocess.run([sys.executable, script, str(path)], capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and str(path) in run.stderr and words in run.stderr, run.stderr


def test_report_on_pooled_files(tmp_path):
    # pair a/b: lincam alone passes 6 trials, PoseLib+S alone none: exact two-sided binomial p = 2 / 2^6 = 0.03125
    a = [_row("a/b", 0.5, 0.0, True, i >= 6, cpu_lc=0.1, cpu_pl=0.2) for i in range(10)]
    # pair c/d: PoseLib+S alone passes 2, lincam alone none (p = 0.5), and one slow call
    b = [_row("c/d", 2.0, 0.4, i >= 2, True, cpu_lc=2.0 if i == 9 else 0.1, cpu_pl=0.2) for i in range(10)]
    b[3].update(back=True, msg="no motion stands out")
    # a trial of c/d without a PoseLib+S run (NaN): left out of the comparison, not counted as its failure
    b.append(_row("c/d", 2.0, 0.4, True, False, cpu_pl=float("nan")))
    fa, fb = tmp_path / "a.json", tmp_path / "b.json"
    fa.write_text(json.dumps(a))
    fb.write_text(json.dumps(b))
    out = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "relpose_stats.py"), str(fa), str(fb)],
                         capture_output=True, text=True, check=True).stdout
    assert "21 trials from 2 file(s)" in out
    assert "a/b                          6 /   0   p = 0.0312" in out
    assert "c/d                          0 /   2   p = 0.5  PoseLib+S ahead" in out
    # the median time ratio on the 10 trials at 0 % outliers: 0.1 s / 0.2 s
    assert "all pairs              out=0%     10 trials  0.100 s / 0.200 s = 0.50 [0.50, 0.50]" in out
    # b.json's slowest call: 2.0 s over its median of 0.1 s, its backwards pose and falsy result
    assert "b.json: 20.0x (2.00 s, c/d n=100 out=40%), backwards 1, falsy 1" in out
    # 2 px / 40 %: 9 of 11 against 85 %, interval [52 %, 95 %]: open
    assert "2 px / 40 %, all pairs:   9/11   82% [ 52%,  95%] ceiling 100%, 85 %: open" in out
    # the cells: 0.5 px / 0 % (a/b) 10 of 10 against 95 %; 2 px / 40 % (c/d) against 85 %; per pair up to 1 px
    assert "sigma=0.5  out=0%   lincam  10/10  100% [ 72%, 100%]   ceiling 100%   95%: met" in out
    assert "sigma=2.0  out=40%  lincam   9/11   82% [ 52%,  95%]   ceiling 100%   85%: open" in out
    assert "  a/b                         10/10  100% [ 72%, 100%]  ceiling 100%  met" in out


def test_well_posed_trials_and_the_uncertainty_check(tmp_path):
    # the slack is 0.25 deg / 0.05: a bound of (0.2 deg, 0.04) is 0.8x it (well posed), (0.2 deg, 0.1) is 2x
    # (the translation decides), (2 deg, 0.01) 8x
    assert relpose_stats.posedness([0.2, 0.04]) == pytest.approx(0.8)
    assert relpose_stats.posedness([0.2, 0.1]) == pytest.approx(2.0)
    assert relpose_stats.posedness([2.0, 0.01]) == pytest.approx(8.0)
    assert relpose_stats.within([0.3, 0.03], [0.1, 0.01]) and not relpose_stats.within([0.31, 0.03], [0.1, 0.01])
    assert not relpose_stats.within([0.3, 0.031], [0.1, 0.01]) and not relpose_stats.within(None, [0.1, 0.01])
    # 10 well-posed trials, all passed, lincam's error within 3x its prediction in 9; 10 loosely posed (8x), 5
    # passed, a falsy one without a prediction
    rows = []
    for i in range(10):
        rows.append(dict(_row("a/b", 1.0, 0.4, True, False), crlb=[0.1, 0.01], orc=[0.1, 0.01],
                         err_lc=[0.2 if i else 0.5, 0.01], std_lc=[0.1, 0.01]))
    for i in range(10):
        r = dict(_row("a/b", 1.0, 0.4, i < 5, False), crlb=[2.0, 0.01], orc=[7.0, 0.01])
        if i < 9:
            r.update(err_lc=[1.0, 0.01], std_lc=[1.0, 0.01])
        rows.append(r)
    path = tmp_path / "rows.json"
    path.write_text(json.dumps(rows))
    out = subprocess.run([sys.executable, os.path.join(ROOT, "benchmarks", "relpose_stats.py"), str(path)],
                         capture_output=True, text=True, check=True).stdout
    assert "WELL-POSED TRIALS (10 of 20" in out
    well = out[out.index("WELL-POSED"):]
    assert "up to 1 px / 40 %, all pairs: lincam  10/10  100% [ 72%, 100%]   ceiling 100%   95 %: met" in well
    assert "up to 1 px / 40 %, all pairs: lincam  15/20   75% [ 53%,  89%]" in out  # all trials, before it
    assert "(0, 1]x:   10 trials   100% /   0% / 100% of 10" in out
    assert "(4, 16]x:   10 trials    50% /   0% / 100% of 10" in out
    # lincam within 3x its own prediction in 9 of the 10 well-posed trials; the oracle (0.1 / 0.1) in all; loosely
    # posed: lincam in all 9 truthy ones, the oracle (7 deg against a bound of 2) in none
    assert "(0, 1]x:   10 truthy lincam results: lincam within 3x its own predicted rms  90%; the oracle within 3x " \
           "the bound 100%" in out
    assert "(1, inf]x:    9 truthy lincam results: lincam within 3x its own predicted rms 100%; the oracle within 3x " \
           "the bound   0%" in out
    # by lincam's own prediction: (0.1, 0.01) is 0.4x the slack (10 results, all passed), (1.0, 0.01) 4x (9, 5 passed)
    own = out[out.index("by lincam's own predicted rms"):]
    assert "(0, 1]x:  10/10  100% [ 72%, 100%]" in own and "(1, 4]x:   5/9    56% [ 27%,  81%]" in own


def test_the_benchmarks_bound_agrees_with_the_estimators_covariance():
    # two implementations of the first-order covariance at the truth: the benchmark's (its own symmetric Sampson,
    # SciPy rotations, pinned gauge) and lincam's pose_covariance (refine.py's batches): they must agree
    import bench_relpose
    from conftest import random_relpose_problem

    from cameras.epipolar import pose_covariance

    for k0, k1, seed in (("pinhole", "two-slit", 3), ("orthographic", "pencil", 2), ("pushbroom", "oblique", 7)):
        P = random_relpose_problem(k0, k1, np.random.default_rng(seed), 200, sigma=1.0, frac=0.2)
        g = bench_relpose.ortho_gauge(P)
        rot, rel = bench_relpose.crlb(P, 1.0, g)
        R, t = P["T"][:3, :3], P["T"][:3, 3]
        C = pose_covariance(P["c0"].inverse_projection_matrix(), P["c1"].inverse_projection_matrix(),
                            P["px0"][P["good"]], P["px1"][P["good"]], R, t, sigma=1.0, gauge=g)
        tt = t if g is None else t - (t @ g) * g
        assert rot == pytest.approx(np.degrees(np.sqrt(np.trace(C[:3, :3]))), rel=1e-3)
        assert rel == pytest.approx(np.sqrt(np.trace(C[3:, 3:])) / np.linalg.norm(tt), rel=1e-3)
