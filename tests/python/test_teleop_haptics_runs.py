"""rtwin.teleop_run / teleop_compare and haptics_local / haptics_multirate against
`rtwin teleop run | compare` and `rtwin haptics local | multirate` on
the same inputs: the same report (apart from timings), the same files, the
same error messages, and nothing written on bad input. Short trials (1-1.5 s
of the 10 s experiment) keep the file fast."""

import csv
import json
import os

import numpy as np
import pytest

import rtwin
from conftest import load_report, run_rtwin, without_compare_timings

RUN_TIMINGS = ("wall_s", "cpu_s", "real_time_factor")


def without_run_timings(report):
    return {k: v for k, v in report.items() if k not in RUN_TIMINGS}


def cli_message(*args):
    r = run_rtwin(*args, check=False)
    assert r.returncode == 2, r.stderr
    return r.stderr.strip().splitlines()[-1].removeprefix("rtwin: error: ")


def assert_raises_the_cli_message(function, command, call, cli, tmp_path, names_the_argument=False):
    """function(**call) raises ValueError with the message `rtwin COMMAND CLI`
    exits 2 with, and neither writes anything under tmp_path. With
    names_the_argument, the message names the keyword argument where the CLI
    names its flag (the CLI's "--delay-ms: ..." is "delay_ms: ..."; the
    haptics libraries' fields, model_rate_hz say, are printed as the flag
    --model-rate by the CLI and the keyword model_rate by Python)."""
    out = tmp_path / "out"
    message = cli_message(*command, *cli, "--no-plots", "--out", out)
    if names_the_argument:
        flag = message.split(":", 1)[0]
        argument = flag[2:].replace("-", "_")
        assert flag.startswith("--") and argument in call, message
        message = argument + message[len(flag):]
    with pytest.raises(ValueError) as e:
        function(**call, out=out)
    assert str(e.value) == message
    assert os.listdir(tmp_path) == []


def test_teleop_run_equals_cli(tmp_path, rtwin_exe):
    gains = tmp_path / "gains.json"
    gains.write_text(json.dumps({"arch": "perr", "gains": {"kp": 0.8, "kd": 0.004, "kf": 0.6}}))
    args = dict(controller="perr", sample=12, seed=3, delay_ms=5.0, jitter_ms=1.0, loss=0.05,
                k_hop=0.8, duration=1.5, gains=str(gains))
    report, series = rtwin.teleop_run(**args, out=tmp_path / "py")
    run_rtwin("teleop", "run", "--controller", "perr", "--sample", 12, "--seed", 3, "--delay-ms", 5,
              "--jitter-ms", 1, "--loss", 0.05, "--k-hop", 0.8, "--duration", 1.5, "--gains", gains,
              "--no-plots", "--out", tmp_path / "cli")
    cli = load_report(tmp_path / "cli" / "report.json")
    written = load_report(tmp_path / "py" / "report.json")
    assert written == report
    assert without_run_timings(report) == without_run_timings(cli)
    assert report["gains"] == {"kp_N_per_mm": 0.8, "kd_N_s_per_mm": 0.004, "kf": 0.6, "alpha": 0.0}
    assert report["channel"] == {"delay_ms": 5.0, "jitter_ms": 1.0, "loss": 0.05}
    assert report["wall_s"] > 0
    assert sorted(os.listdir(tmp_path / "py")) == sorted(os.listdir(tmp_path / "cli"))
    assert (tmp_path / "py" / "trial.csv").read_bytes() == (tmp_path / "cli" / "trial.csv").read_bytes()

    # The series are trial.csv's columns, at full precision.
    with open(tmp_path / "cli" / "trial.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert list(series) == list(rows[0])
    n = len(rows)
    assert n > 100 and all(len(v) == n for v in series.values())
    assert list(series["phase"]) == [r["phase"] for r in rows]
    assert series["contact"].dtype == np.bool_
    np.testing.assert_array_equal(series["contact"], [r["contact"] == "1" for r in rows])
    for name, values in series.items():
        if name in ("phase", "contact"):
            continue
        assert values.dtype == np.float64
        # The CSV prints t to 0.1 ms, positions to 7 and forces to 6 digits.
        if name == "t":
            rtol, atol = 0, 5e-5
        else:
            rtol, atol = (5e-6 if "_f" in name else 5e-7), 1e-12
        np.testing.assert_allclose(values, [float(r[name]) for r in rows], rtol=rtol, atol=atol,
                                   err_msg=name)
    assert np.all(np.diff(series["t"]) > 0)
    # Physics: in contact the probe is lower and the gel pushes it up (+z);
    # out of contact the force sensor reads (nearly) nothing.
    c = series["contact"]
    assert c.any() and (~c).any()
    assert np.mean(series["env_fz"][c]) > 0.1
    assert np.max(np.abs(series["env_fz"][~c])) < 0.1
    assert np.mean(series["tip_z"][c]) < np.mean(series["tip_z"][~c])


def test_teleop_run_without_out_writes_nothing(tmp_path):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        report, series = rtwin.teleop_run("probe", sample="8", duration=1.0)
    finally:
        os.chdir(cwd)
    assert os.listdir(tmp_path) == []
    assert report["controller"] == "probe" and report["gains"] is None
    assert report["sample_depth_mm"] == 8
    assert report["scene"].endswith(".xml") and os.path.isfile(report["scene"])
    assert report["simulated_s"] == pytest.approx(1.0, abs=0.01)
    assert len(series["t"]) > 0


def test_teleop_compare_equals_cli(tmp_path, rtwin_exe):
    report = rtwin.teleop_compare(controllers=["kff"], samples=[10], trials=2, jobs=2, seed=5,
                                  duration=1.0, out=tmp_path / "py")
    run_rtwin("teleop", "compare", "--controllers", "kff", "--samples", 10, "--trials", 2, "--jobs",
              2, "--seed", 5, "--duration", 1, "--out", tmp_path / "cli")
    cli = load_report(tmp_path / "cli" / "report.json")
    assert load_report(tmp_path / "py" / "report.json") == report
    # The statistics block too: the same scripts/plot_teleop_study.py analysis.
    assert report["statistics"]["runs"] == 2 and "skipped" not in report["statistics"]
    assert without_compare_timings(report) == without_compare_timings(cli)
    assert sorted(os.listdir(tmp_path / "py")) == sorted(os.listdir(tmp_path / "cli"))
    assert {"psychometric.png", "paired.png", "report.json"} <= set(os.listdir(tmp_path / "py"))
    # plots=False is the CLI's --no-plots.
    quiet = rtwin.teleop_compare(controllers=["kff"], samples=[10], trials=2, jobs=2, seed=5,
                                 duration=1.0, plots=False, out=tmp_path / "py-quiet")
    assert quiet["statistics"] == {"skipped": "--no-plots"}
    assert sorted(os.listdir(tmp_path / "py-quiet")) == [".rtwin-output", "report.json"]
    runs = report["controllers"]["kff"]["runs"]
    assert [r["trial"] for r in runs] == [0, 1] and runs[0]["seed"] != runs[1]["seed"]
    assert report["controllers"]["kff"]["samples"]["10"]["trials"] == 2
    # The same experiment given as the CLI's strings, without files.
    again = rtwin.teleop_compare(controllers="kff", samples="10", trials=2, jobs=1, seed=5,
                                 duration=1.0)
    a, b = without_compare_timings(again), without_compare_timings(report)
    assert a.pop("threads") == 1 and b.pop("threads") == 2
    assert a == b


@pytest.mark.parametrize("call,cli", [
    (dict(controller="foo"), ["--controller", "foo"]),
    (dict(controller="pff", delay_ms=-1.0), ["--controller", "pff", "--delay-ms", "-1"]),
    (dict(controller="pff", sample=11), ["--controller", "pff", "--sample", "11"]),
    (dict(controller="pff", duration=0.5), ["--controller", "pff", "--duration", "0.5"]),
])
def test_teleop_run_bad_input_raises_the_cli_message(call, cli, tmp_path, rtwin_exe):
    assert_raises_the_cli_message(rtwin.teleop_run, ("teleop", "run"), call, cli, tmp_path,
                                  names_the_argument=True)


def test_teleop_run_bad_gains_file_raises_input_error(tmp_path, rtwin_exe):
    gains = tmp_path / "gains.json"
    gains.write_text(json.dumps({"arch": "kff", "gains": {"kp": 1, "kd": 0.01, "kf": 1}}))
    out = tmp_path / "out"
    message = cli_message("teleop", "run", "--controller", "perr", "--gains", gains, "--out", out)
    with pytest.raises(rtwin.InputError) as e:
        rtwin.teleop_run("perr", gains=gains, out=out)
    assert str(e.value) == message and str(gains) in message
    assert not out.exists()


@pytest.mark.parametrize("call,cli", [
    (dict(controllers="perr,foo"), ["--controllers", "perr,foo"]),
    (dict(controllers=["kff"], samples=[8, 11]), ["--controllers", "kff", "--samples", "8,11"]),
    (dict(trials=0), ["--trials", "0"]),
    (dict(delay_ms=-5.0), ["--delay-ms", "-5"]),
])
def test_teleop_compare_bad_input_raises_the_cli_message(call, cli, tmp_path, rtwin_exe):
    assert_raises_the_cli_message(rtwin.teleop_compare, ("teleop", "compare"), call, cli, tmp_path,
                                  names_the_argument=True)


# ---- haptics local / multirate (the same approach: the CLI's library calls) ----

SLAB = dict(mesh=(6, 4), young=2e4, damping_time=0.002)
SLAB_CLI = ["--mesh", "6x4", "--young", "2e4", "--damping-time", "0.002"]


def without_step_timings(report):
    r = json.loads(json.dumps(report))
    for p in r["paradigms"].values():
        for k in [k for k in p if k.startswith("mean_")]:
            p.pop(k)
    return r


def assert_json_close(a, b, rel=1e-9, where="$"):
    """Equal JSON, floats to `rel`: one H-inf norm of `haptics local` (the
    scaled local model's hinf_error) differs in its last digits (4e-12) between
    the rtwin executable and a Python process, each deterministic; the cause
    (which BLAS/LAPACK the process resolves, most likely) is not pinned down."""
    if isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=rel, abs=1e-300), where
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            assert_json_close(a[k], b[k], rel, f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_json_close(x, y, rel, f"{where}[{i}]")
    else:
        assert a == b, where


def test_haptics_local_equals_cli(tmp_path, rtwin_exe):
    report = rtwin.haptics_local(**SLAB, layers=2, out=tmp_path / "py")
    run_rtwin("haptics", "local", *SLAB_CLI, "--layers", 2, "--no-plots", "--out", tmp_path / "cli")
    assert_json_close(report, load_report(tmp_path / "cli" / "report.json"))
    assert report == load_report(tmp_path / "py" / "report.json")
    names = sorted(os.listdir(tmp_path / "cli"))
    # One set with its marker, as the CLI writes it.
    assert names == sorted(os.listdir(tmp_path / "py")) and len(names) == 7 and ".rtwin-output" in names
    assert (tmp_path / "py" / ".rtwin-output").read_bytes() == (tmp_path / "cli" / ".rtwin-output").read_bytes()
    for name in names:
        if name == ".rtwin-output":
            continue
        assert_json_close(load_report(tmp_path / "py" / name),
                          load_report(tmp_path / "cli" / name), where=name)
    assert report["layers"] == 2 and report["slab"]["young_pa"] == 2e4
    # A local model is smaller than the full slab and keeps its static stiffness within 2x.
    assert report["local_fixed"]["states"] < report["full"]["states"]
    assert 0.5 < report["local_scaled"]["dc_gain_ratio"] < 2.0


@pytest.mark.parametrize("tissue,extra,cli_extra", [
    ("lem", dict(**SLAB, paradigm="all", order=6), [*SLAB_CLI, "--order", "6"]),
    ("flex", dict(cells=2, vertices_per_cell=1, paradigm="local"),
     ["--cells", "2", "--vertices-per-cell", "1", "--paradigm", "local"]),
    ("flex", dict(cells=3, vertices_per_cell=1, paradigm="reduced", rel_tol=1e-2, relinearize_every=3),
     ["--cells", "3", "--vertices-per-cell", "1", "--paradigm", "reduced", "--rel-tol", "0.01",
      "--relinearize-every", "3"]),
])
def test_haptics_multirate_equals_cli(tissue, extra, cli_extra, tmp_path, rtwin_exe):
    report = rtwin.haptics_multirate(tissue=tissue, duration=0.5, **extra, out=tmp_path / "py")
    run_rtwin("haptics", "multirate", "--tissue", tissue, "--duration", 0.5, *cli_extra, "--no-plots",
              "--out", tmp_path / "cli")
    cli = load_report(tmp_path / "cli" / "report.json")
    assert load_report(tmp_path / "py" / "report.json") == report
    assert_json_close(without_step_timings(report), without_step_timings(cli))
    assert_json_close(load_report(tmp_path / "py" / "trace.json"),
                      load_report(tmp_path / "cli" / "trace.json"))
    expected = ["zoh", "lpf", "local", "reduced"] if tissue == "lem" else [extra["paradigm"]]
    assert sorted(report["paradigms"]) == sorted(expected)
    assert report["paradigms"][expected[-1]]["intersample_states"] > 0


@pytest.mark.parametrize("call,cli", [
    (dict(duration=-1.0), ["--duration", "-1"]),
    (dict(tissue="flex", paradigm="reduced", relinearize_every=-1),
     ["--tissue", "flex", "--paradigm", "reduced", "--relinearize-every", "-1"]),
    (dict(young=-5.0), ["--young", "-5"]),
])
def test_haptics_multirate_bad_input_raises_the_cli_message(call, cli, tmp_path, rtwin_exe):
    # The library's option errors name the argument where the CLI names its flag.
    assert_raises_the_cli_message(rtwin.haptics_multirate, ("haptics", "multirate"), call, cli, tmp_path,
                                  names_the_argument=True)


def test_haptics_bad_options_the_cli_parser_checks(tmp_path):
    for call, message in ((lambda: rtwin.haptics_local(layers=0, out=tmp_path / "a"),
                           r"^layers: must be in \[1, 20\] \(got 0\)$"),
                          (lambda: rtwin.haptics_multirate(paradigm="foo", out=tmp_path / "b"),
                           r"^paradigm: 'foo' is not one of zoh, lpf, local, reduced, all$"),
                          (lambda: rtwin.haptics_multirate(tissue="fem", out=tmp_path / "c"),
                           r"^tissue: 'fem' is not one of lem, flex$"),
                          (lambda: rtwin.haptics_multirate(local_kind="free", out=tmp_path / "d"),
                           r"^local_kind: 'free' is not one of fixed, scaled$")):
        with pytest.raises(ValueError, match=message):
            call()
    assert os.listdir(tmp_path) == []


def without_cpu(report):
    """The report without its timings (keys with 'cpu' in them, and wall_s)."""
    def strip(o):
        if isinstance(o, dict):
            return {k: strip(v) for k, v in o.items() if "cpu" not in k and k != "wall_s"}
        if isinstance(o, list):
            return [strip(v) for v in o]
        return o
    return strip(json.loads(json.dumps(report)))


def test_haptics_teleop_equals_cli(tmp_path, rtwin_exe):
    report = rtwin.haptics_teleop("probe", model_rate=50, paradigm="zoh", duration=1.0, out=tmp_path / "py")
    run_rtwin("haptics", "multirate", "--teleop", "probe", "--model-rate", 50, "--paradigm", "zoh",
              "--duration", 1, "--no-plots", "--out", tmp_path / "cli")
    cli = load_report(tmp_path / "cli" / "report.json")
    assert load_report(tmp_path / "py" / "report.json") == report
    assert without_cpu(report) == without_cpu(cli)
    # Seeded: the trial is the CLI's, sample for sample.
    assert (tmp_path / "py" / "trial.csv").read_bytes() == (tmp_path / "cli" / "trial.csv").read_bytes()
    assert report["paradigms"]["zoh"]["pad_steps"] == 50
    assert sorted(os.listdir(tmp_path / "py")) == sorted(os.listdir(tmp_path / "cli"))
    assert {"report.json", "trial.csv"} <= set(os.listdir(tmp_path / "py"))


@pytest.mark.parametrize("call,cli", [
    (dict(controller="pff", model_rate=0.5), ["--teleop", "pff", "--model-rate", "0.5"]),
    (dict(controller="pff", paradigm="reduced", relinearize_every=-1),
     ["--teleop", "pff", "--paradigm", "reduced", "--relinearize-every", "-1"]),
])
def test_haptics_teleop_bad_input_raises_the_cli_message(call, cli, tmp_path, rtwin_exe):
    assert_raises_the_cli_message(rtwin.haptics_teleop, ("haptics", "multirate"), call, cli, tmp_path,
                                  names_the_argument=True)


def test_haptics_teleop_bad_words_name_the_argument(tmp_path):
    # The CLI's --teleop is the argument controller.
    with pytest.raises(ValueError, match=r"^controller: unknown controller 'pid' \(perr, kff, pff, probe\)$"):
        rtwin.haptics_teleop("pid", out=tmp_path / "a")
    with pytest.raises(ValueError, match=r"^paradigm: 'fast' is not one of zoh, lpf, local, reduced, all$"):
        rtwin.haptics_teleop("pff", paradigm="fast", out=tmp_path / "b")
    assert os.listdir(tmp_path) == []
