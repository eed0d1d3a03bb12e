"""Teleop and haptics bindings against the CLI on the same inputs: the same
numbers (the C++ JSON, parsed), the same error messages, numpy arrays that
satisfy the physics they model."""

import json
import pickle

import numpy as np
import pytest

import rtwin
from conftest import load_report, run_rtwin

# Gains SI: kp N/m, kd N s/m.
POINTS = [("perr", 1000.0, 10.0, 0.5, None), ("kff", 300.0, 1.0, 1.0, None),
          ("pff", 500.0, 5.0, 0.8, 0.25)]


def cli_evaluate(arch, kp, kd, kf, alpha, *extra):
    args = ["teleop", "evaluate", "--arch", arch, "--kp", repr(kp), "--kd", repr(kd), "--kf",
            repr(kf), "--json", *extra]
    if alpha is not None:
        args += ["--alpha", repr(alpha)]
    return json.loads(run_rtwin(*args).stdout)


def test_teleop_kalman_equals_cli(tmp_path, rtwin_exe):
    run_rtwin("teleop", "kalman", "--no-plots", "--out", str(tmp_path / "k"))
    cli = load_report(tmp_path / "k" / "kalman.json")
    got = rtwin.teleop_kalman()
    assert got == cli
    assert sorted(got["ranking"]) == sorted(got["order"]) and len(got["order"]) == 8
    norms = [got["configs"][n]["norm_mm"] for n in got["ranking"]]
    assert norms == sorted(norms)
    # diag is SI: the encoder quantum 0.03 mm bounds the position variance.
    assert 0 < got["configs"]["pos/pos"]["diag"][0] < (3e-5) ** 2 / 12
    # A stiffer slave: other covariances, equal to the CLI with --model.
    j2 = rtwin.TeleopModel.phantom().to_json()
    j2["name"] = "stiff slave"
    j2["slave"]["K"] = 2 * j2["slave"]["K"] + 0.01
    path = tmp_path / "model.json"
    path.write_text(json.dumps(j2))
    run_rtwin("teleop", "kalman", "--no-plots", "--model", str(path), "--out", str(tmp_path / "k2"))
    cli2 = load_report(tmp_path / "k2" / "kalman.json")
    got2 = rtwin.teleop_kalman(model=j2)
    assert got2 != got
    assert {k: v for k, v in got2.items() if k != "model"} == \
        {k: v for k, v in cli2.items() if k != "model"}
    missing = tmp_path / "missing.json"
    with pytest.raises(rtwin.InputError, match="missing.json"):
        rtwin.teleop_kalman(model=str(missing))


@pytest.mark.parametrize("arch,kp,kd,kf,alpha", POINTS)
def test_teleop_evaluate_equals_cli(arch, kp, kd, kf, alpha, rtwin_exe):
    got = rtwin.teleop_evaluate(arch, kp, kd, kf, alpha=alpha)
    assert got == cli_evaluate(arch, kp, kd, kf, alpha)
    assert got["alpha"] == {"perr": 0.0, "kff": 1.0}.get(arch, alpha)


def test_teleop_model_round_trip_and_files(tmp_path, rtwin_exe):
    m = rtwin.TeleopModel.phantom()
    j = m.to_json()
    assert j["units"] == "SI" and j["slave"]["M"] == 0.09641
    assert rtwin.TeleopModel.from_json(j).to_json() == j
    # The thesis's "N, mm, s" (and a dict without "units") is converted to SI.
    old = rtwin.TeleopModel.from_json({"units": "N, mm, s", "slave": {"K": 0.05}}).to_json()
    assert old["slave"]["K"] == pytest.approx(50.0, rel=1e-15)
    assert rtwin.TeleopModel.from_json({"slave": {"K": 0.05}}).to_json() == old
    assert pickle.loads(pickle.dumps(m)).to_json() == j
    # A model file with a stiffer slave: the same result through a path, a
    # TeleopModel and a dict, and equal to the CLI with --model.
    j2 = json.loads(json.dumps(j))
    j2["name"] = "stiff slave"
    j2["slave"]["K"] = 2 * j["slave"]["K"] + 0.01
    path = tmp_path / "model.json"
    path.write_text(json.dumps(j2))
    a = rtwin.teleop_evaluate("perr", 1.0, 0.01, 0.5, model=str(path))
    assert a == rtwin.teleop_evaluate("perr", 1.0, 0.01, 0.5, model=rtwin.TeleopModel.load(path))
    assert a == rtwin.teleop_evaluate("perr", 1.0, 0.01, 0.5, model=j2)
    assert a == cli_evaluate("perr", 1.0, 0.01, 0.5, None, "--model", str(path))
    assert a != rtwin.teleop_evaluate("perr", 1.0, 0.01, 0.5)


def test_teleop_errors_carry_the_cpp_message(tmp_path, rtwin_exe):
    bad = rtwin.TeleopModel.phantom().to_json()
    bad["slave"]["Mass"] = 1.0
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    r = run_rtwin("teleop", "evaluate", "--arch", "perr", "--kp", "1", "--kd", "0.01", "--kf",
                  "1", "--model", path, check=False)
    assert r.returncode == 2
    cli_message = r.stderr.strip().removeprefix("rtwin: error: ")
    with pytest.raises(ValueError) as e:
        rtwin.TeleopModel.load(str(path))
    assert str(e.value) == cli_message and str(path) in cli_message
    with pytest.raises(ValueError, match="kd must be >= 0"):
        rtwin.teleop_evaluate("perr", 1.0, -0.01, 0.5)
    with pytest.raises(ValueError, match="kp must be a finite number"):
        rtwin.teleop_evaluate("perr", float("nan"), 0.01, 0.5)
    with pytest.raises(ValueError, match=r"alpha: required with arch 'pff'"):
        rtwin.teleop_evaluate("pff", 1.0, 0.01, 0.5)
    with pytest.raises(ValueError, match=r"alpha: only with arch 'pff'"):
        rtwin.teleop_evaluate("kff", 1.0, 0.01, 0.5, alpha=0.5)
    with pytest.raises(ValueError, match=r"alpha: must be in \[0, 1\] \(got 1.5\)"):
        rtwin.teleop_evaluate("pff", 1.0, 0.01, 0.5, alpha=1.5)
    with pytest.raises(ValueError, match="arch 'pid': unknown architecture"):
        rtwin.teleop_evaluate("pid", 1.0, 0.01, 0.5)


def test_teleop_design_and_alpha_curve():
    d = rtwin.teleop_design("perr", kp_points=5, kd_points=4, starts=1, local_iterations=10)
    assert d["arch"] == "perr" and d["alpha"] == 0.0
    # The design's measures are those of its gains, evaluated on their own.
    e = rtwin.teleop_evaluate("perr", **d["gains"])
    for k in ("robust_stability", "tracking", "fidelity_worst", "feasible"):
        assert d[k] == e[k], k
    if d["feasible"]:
        assert e["robust_stability"] <= 1 and e["tracking"] <= 1
    c = rtwin.teleop_alpha_curve(points=2, threads=2)
    assert [p["alpha"] for p in c["points"]] == [0.0, 1.0]
    assert c["case"] in ("perr_end", "kff_end", "interior")
    assert c["maximum"]["fidelity_worst"] == max(p["fidelity_worst"] for p in c["points"]
                                                 if p["feasible"])
    with pytest.raises(ValueError, match=r"points: must be in \[2, 1001\]"):
        rtwin.teleop_alpha_curve(points=1)


def test_lem_from_fem_equals_cli_and_closed_form(rtwin_exe):
    for plane in ("strain", "stress"):
        got = rtwin.lem_from_fem(20000, 0.3, plane)
        cli = json.loads(run_rtwin("tissue", "lem-from-fem", "--young", "20000", "--poisson",
                                   "0.3", "--plane", plane, "--json").stdout)
        for k in ("k_edge", "k_diag", "rel_error_fro", "rel_error_2", "lambda_pa", "mu_pa",
                  "block_fit", "full_matrix_fit", "rigid_body_modes"):
            assert got[k] == cli[k], k
        lam, mu = got["lambda_pa"], got["mu_pa"]
        assert got["k_edge"] == pytest.approx(lam / 3 + mu / 2, rel=1e-12)
        assert got["k_diag"] == pytest.approx(5 * lam / 12 + 3 * mu / 4, rel=1e-12)
        R = got["fem"]
        assert R.shape == (8, 8) and np.allclose(R, R.T)
        # Three rigid-body modes of a plane element: two translations, one rotation.
        assert np.sum(np.abs(np.linalg.eigvalsh(R)) < 1e-9 * np.abs(R).max()) == 3
        K = got["k_edge"] * got["lem_edge"] + got["k_diag"] * got["lem_diag"]
        rel = np.linalg.norm(R - K) / np.linalg.norm(R)
        assert rel == pytest.approx(got["rel_error_fro"], rel=1e-9)
    with pytest.raises(ValueError, match=r"poisson: must be in \(-1, 0.5\) for plane strain"):
        rtwin.lem_from_fem(20000, 0.5)
    with pytest.raises(ValueError, match="plane 'shear': expected strain or stress"):
        rtwin.lem_from_fem(20000, 0.3, "shear")


def test_haptics_paradigms_equal_cli(tmp_path, rtwin_exe):
    got = rtwin.haptics_paradigms(model_rate=20, duration=2.0)
    run_rtwin("haptics", "paradigms", "--model-rate", "20", "--duration", "2", "--no-plots",
              "--out", tmp_path)
    cli = json.loads((tmp_path / "report.json").read_text())["paradigms"]
    assert set(got["paradigms"]) == set(cli) == {"ideal", "zoh", "lpf", "local_tangent"}
    for name, p in got["paradigms"].items():
        for k in ("snr_db", "snr_aligned_db", "lag_ms"):
            assert p[k] == cli[name][k], (name, k)
    t, x, f = got["time_s"], got["position_m"], got["reference_force_n"]
    assert len(t) == len(x) == len(f) == len(got["paradigms"]["zoh"]["force_n"])
    assert np.allclose(np.diff(t), 1e-3)
    # The reference is the skin law of the stimulus.
    assert np.allclose(f, [rtwin.skin_force(v) for v in x], rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="model_rate"):
        rtwin.haptics_paradigms(model_rate=-1)
    # Bounded before any work: 1e9 Hz would hold gigabytes of traces.
    with pytest.raises(ValueError, match=r"haptic_rate: must be in \(0, 10000\] Hz \(got 1e\+09\)"):
        rtwin.haptics_paradigms(haptic_rate=1e9)


def test_haptics_reduce_equals_cli(tmp_path, rtwin_exe):
    got = rtwin.haptics_reduce(mesh=(4, 4), order=6)
    run_rtwin("haptics", "reduce", "--mesh", "4x4", "--order", "6", "--no-plots", "--out",
              tmp_path)
    report = json.loads((tmp_path / "report.json").read_text())
    reduced = json.loads((tmp_path / "reduced.json").read_text())
    full = json.loads((tmp_path / "full.json").read_text())
    assert got["full_order"] == report["full_order"] == full["states"]
    assert got["reduced_order"] == report["reduced_order"] == 6
    np.testing.assert_array_equal(got["hsv"], report["hsv"])
    assert got["hinf_error"] == report["hinf_error"] and got["hinf_full"] == report["hinf_full"]
    for k in "ABCDE":
        np.testing.assert_array_equal(got["reduced"][k], np.array(reduced[k], float), k)
        np.testing.assert_array_equal(got["full"][k], np.array(full[k], float), k)
    # Physics: a stable reduced model whose static stiffness is close to the
    # full model's (G(0) = D - C A^-1 B), within the error bound.
    r, f = got["reduced"], got["full"]
    assert np.all(np.linalg.eigvals(r["A"]).real < 0)
    g0 = lambda s: s["D"] - s["C"] @ np.linalg.solve(s["A"], s["B"])  # noqa: E731
    assert np.abs(g0(r) - g0(f)).max() <= got["error_bound"] + 1e-9
    assert got["hinf_error"] <= got["error_bound"] * (1 + 1e-9)
    # Units (docs/formats.md, "Haptics outputs"): the full model's states
    # are displacements then velocities, A = [0 I; . .] (entries 1/s, 1 by
    # block); the reduced model's are balanced, P = Q = diag(hsv) (N/m), so
    # every state is sqrt(N m s).
    nq = full["states"] // 2
    assert full["A_units"] == {"rows": ["m/s"] * nq + ["m/s^2"] * nq, "columns": ["m"] * nq + ["m/s"] * nq}
    np.testing.assert_array_equal(f["A"][:nq, :nq], 0)
    np.testing.assert_array_equal(f["A"][:nq, nq:], np.eye(nq))
    assert full["E_units"] == reduced["E_units"] == {"rows": ["N", "N"], "columns": ["m/s", "m/s"]}
    assert reduced["A_units"] == {"rows": ["sqrt(N m/s)"] * 6, "columns": ["sqrt(N m s)"] * 6}
    assert reduced["C_units"] == {"rows": ["N", "N"], "columns": ["sqrt(N m s)"] * 6}

    def gramian(a, bb):  # a X + X a' + bb = 0
        n = a.shape[0]
        return np.linalg.solve(np.kron(np.eye(n), a) + np.kron(a, np.eye(n)), -bb.reshape(-1)).reshape(n, n)
    sv = np.diag(got["hsv"][:6])
    P, Q = gramian(r["A"], r["B"] @ r["B"].T), gramian(r["A"].T, r["C"].T @ r["C"])
    np.testing.assert_allclose(P, sv, atol=1e-6 * sv.max())
    np.testing.assert_allclose(Q, sv, atol=1e-6 * sv.max())
    with pytest.raises(ValueError, match="nx must be even"):
        rtwin.haptics_reduce(mesh=(5, 4))
    with pytest.raises(ValueError, match=r"^order: 999 is above the full order [0-9]+$"):
        rtwin.haptics_reduce(mesh=(4, 4), order=999)


def _script(name):
    """A plot script of scripts/ as a module (its functions, not its main)."""
    import importlib.util
    import os

    from conftest import SOURCE_DIR
    spec = importlib.util.spec_from_file_location(name, os.path.join(SOURCE_DIR, "scripts", f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_trial_plot_title_is_the_trials_not_its_folders(tmp_path, rtwin_exe):
    # The set is written in a temporary folder (out.tmp-<pid>) and the plot
    # drawn there: the title comes from the trial's description in trial.csv.
    out = tmp_path / "run_out"
    run_rtwin("teleop", "run", "--controller", "perr", "--sample", "12", "--seed", "3",
              "--duration", "1", "--no-plots", "--out", out)
    with open(out / "trial.csv") as f:
        title = _script("plot_teleop_trial").trial_title(f.readlines())
    assert title == "palpation trial: controller perr, sample 12 mm, seed 3"
    assert "run_out" not in title and ".tmp" not in title


def test_short_log_axes_get_labelled_ticks():
    # The Bode plot's middle panel (|S|, |b| within a factor of two) had one
    # tick label: log_ticks labels enough ticks on any axis under two decades.
    plot = _script("plot_teleop")
    plt = plot.plt
    for lo, hi in ((0.6, 1.1), (0.05, 2.0), (1e-3, 10.0)):
        fig, ax = plt.subplots()
        ax.loglog([1, 10], [lo, hi])
        plot.log_ticks(ax)
        fig.canvas.draw()
        y0, y1 = ax.get_ylim()
        labels = [t.get_text() for t in ax.get_yticklabels()
                  if t.get_text() and y0 <= t.get_position()[1] <= y1]
        plt.close(fig)
        assert len(labels) >= 2, (lo, hi, labels)
