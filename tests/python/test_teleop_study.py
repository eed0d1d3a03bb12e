"""The statistics of `rtwin teleop compare` (scripts/plot_teleop_study.py):
the binomial GLM recovers known effects from synthetic answers, the paired
differences recover a known shift, and the script writes its set."""

import importlib.util
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import SOURCE_DIR

SCRIPT = os.path.join(SOURCE_DIR, "scripts", "plot_teleop_study.py")
spec = importlib.util.spec_from_file_location("plot_teleop_study", SCRIPT)
study = importlib.util.module_from_spec(spec)
spec.loader.exec_module(study)

CONTROLLERS = ("perr", "kff", "pff", "probe")
SUBJECTS = ("s1", "s2", "s3")
DEPTHS = (8, 10, 12, 14)


def synthetic_report(trials, logit, expected_shift, seed=1):
    """A report.json of the compare format whose answers are Bernoulli draws
    of logit(controller, depth, subject) and whose expected percent correct of
    every observer is 60 + expected_shift[controller] + subject-trial noise
    shared by the controllers (the paired design)."""
    rng = np.random.default_rng(seed)
    shared = {(s, d, t): rng.normal(0.0, 3.0) for s in SUBJECTS for d in DEPTHS for t in range(trials)}
    rep = {"controllers": {}, "trials": trials, "task": "scan"}
    for c in CONTROLLERS:
        runs = []
        for s in SUBJECTS:
            for d in DEPTHS:
                for t in range(trials):
                    p = 1.0 / (1.0 + math.exp(-logit(c, d, s)))
                    e = 60.0 + expected_shift[c] + shared[(s, d, t)] + rng.normal(0.0, 0.5)
                    obs = {o: {"answer": 1, "correct": bool(rng.random() < p), "expected_percent_correct": e}
                           for o in study.OBSERVERS}
                    runs.append({"subject": s, "sample_depth_mm": d, "trial": t, "stable": True,
                                 "contrast": {"felt": 1.1}, "observers": obs})
        rep["controllers"][c] = {"runs": runs}
    return rep


def test_glm_recovers_known_effects():
    ctrl = {"perr": 0.0, "kff": 0.8, "pff": 0.4, "probe": 1.5}
    subj = {"s1": 0.0, "s2": 0.5, "s3": -0.5}
    dep = {8: 1.0, 10: 0.6, 12: 0.2, 14: -0.2}
    rep = synthetic_report(150, lambda c, d, s: dep[d] + ctrl[c] + subj[s], {c: 0.0 for c in CONTROLLERS})
    df, out = study.analyse(rep)
    g = out["observers"]["half_mean"]["glm"]
    assert [t["term"] for t in g["deviance_table"]] == ["C(depth)", "C(controller)", "C(subject)"]
    for t in g["deviance_table"]:
        assert t["p_chi2"] < 1e-6, t
    # Treatment coding with the first level (sorted: kff, perr, pff, probe; s1; 8 mm) as the base.
    params = g["params"]
    for c in ("perr", "pff", "probe"):
        est = params["C(controller)[T.%s]" % c]
        assert abs(est - (ctrl[c] - ctrl["kff"])) < 0.25, (c, est)
    assert abs(params["C(subject)[T.s2]"] - 0.5) < 0.25
    assert abs(params["C(depth)[T.14]"] - (-1.2)) < 0.25
    # Pairwise contrasts: perr vs probe separates, Holm-adjusted.
    names = {c["contrast"]: c for c in g["contrasts"]}
    assert any("probe" in k and "perr" in k and v["p_holm"] < 1e-6 for k, v in names.items())
    json.dumps(out, allow_nan=False)


def test_glm_without_controller_effect_finds_none():
    rep = synthetic_report(40, lambda c, d, s: 0.3, {c: 0.0 for c in CONTROLLERS}, seed=4)
    _, out = study.analyse(rep)
    terms = {t["term"]: t for t in out["observers"]["ideal"]["glm"]["deviance_table"]}
    assert terms["C(controller)"]["p_chi2"] > 0.001


def test_paired_differences_recover_a_shift():
    shift = {"perr": 0.0, "kff": 1.0, "pff": 0.5, "probe": 0.0}
    rep = synthetic_report(5, lambda c, d, s: 0.0, shift, seed=2)
    _, out = study.analyse(rep)
    pairs = {(p["a"], p["b"]): p for p in out["observers"]["local_peak"]["paired"]}
    p = pairs[("perr", "kff")]
    assert p["pairs"] == len(SUBJECTS) * len(DEPTHS) * 5
    assert p["ci95"][0] < -1.0 < p["ci95"][1]
    assert p["p_paired_t"] < 1e-6  # the shared noise cancels in the pair
    assert pairs[("perr", "probe")]["p_paired_t"] > 0.001
    # MDD of the paired test: (t_0.975 + t_0.8) sd / sqrt(n), about 2.8 sd / sqrt(n).
    mdd = p["minimum_detectable_difference_pp"]
    assert mdd == pytest.approx(2.85 * p["sd_difference_pp"] / math.sqrt(p["pairs"]), rel=0.05)


def test_script_writes_its_set(tmp_path):
    rep = synthetic_report(3, lambda c, d, s: 0.5 if c != "perr" else 0.0, {c: 0.0 for c in CONTROLLERS})
    (tmp_path / "report.json").write_text(json.dumps(rep))
    subprocess.run([sys.executable, SCRIPT, str(tmp_path / "report.json"), str(tmp_path)], check=True,
                   capture_output=True)
    out = json.loads((tmp_path / "study.json").read_text())
    assert out["runs"] == 4 * 3 * 4 * 3
    assert "observer half_mean" in out["table"]
    for f in ("psychometric.png", "paired.png"):
        assert (tmp_path / f).stat().st_size > 10000
