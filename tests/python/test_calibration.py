"""rtwin.synth_recording / calibrate_kinematics / calibrate_dynamics /
calibrate_tissue against `rtwin synth-recording` and `rtwin calibrate ...` on
the same inputs: the same reports (apart from timings) and the same files."""

import json
import os
import threading
import time

import pytest

import rtwin
from conftest import SOURCE_DIR, run_rtwin

PHANTOM = os.path.join(SOURCE_DIR, "data", "phantom", "EF10_50T", "EF10_50T_A1.csv")


def read(path):
    with open(path, "rb") as f:
        return f.read()


def load(path):
    with open(path) as f:
        return json.load(f)


def untimed(value):
    """The report without its wall-clock fields ("seconds", at any depth) and
    its provenance (the command and time that made it)."""
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items() if k not in ("seconds", "provenance")}
    if isinstance(value, list):
        return [untimed(v) for v in value]
    return value


def same_files(a, b, timed=("report.json",)):
    """The two folders hold the same files, byte for byte (reports apart from timings)."""
    assert sorted(os.listdir(a)) == sorted(os.listdir(b))
    for name in os.listdir(a):
        if name in timed or name.endswith(".json"):
            assert untimed(load(os.path.join(a, name))) == untimed(load(os.path.join(b, name))), name
        elif name.endswith(".png"):
            assert os.path.getsize(os.path.join(b, name)) > 1000, name
        else:
            assert read(os.path.join(a, name)) == read(os.path.join(b, name)), name


@pytest.fixture(scope="module")
def kinematic_recording(tmp_path_factory, rtwin_exe):
    """A small synthetic recording by the CLI and by Python: the same files."""
    d = tmp_path_factory.mktemp("synth")
    run_rtwin("synth-recording", "--seed", 3, "--samples", 60, "--out", d / "cli")
    truth = rtwin.synth_recording(d / "py", 3, samples=60)
    same_files(d / "cli", d / "py", timed=())
    assert truth == untimed(load(d / "cli" / "truth.json"))
    assert truth["samples"] == 60
    return str(d / "cli" / "recording.csv")


def test_synth_recording_options_equal_cli(tmp_path, rtwin_exe):
    run_rtwin("synth-recording", "--seed", 5, "--samples", 40, "--noise-tracker", 0.5,
              "--outliers", 0.1, "--leg-units", "m", "--no-orientation", "--out", tmp_path / "cli")
    truth = rtwin.synth_recording(str(tmp_path / "py"), 5, samples=40, sigma_position=0.5e-3,
                                  sigma_orientation=0.5 * 3.141592653589793 / 180,
                                  outliers=0.1, leg_units="m", orientation=False)
    same_files(tmp_path / "cli", tmp_path / "py", timed=())
    assert truth == untimed(load(tmp_path / "cli" / "truth.json"))


def test_kinematics_equals_cli(tmp_path, kinematic_recording):
    run_rtwin("calibrate", "kinematics", "--data", kinematic_recording, "--out", tmp_path / "cli")
    messages = []
    report = rtwin.calibrate_kinematics(kinematic_recording, out=tmp_path / "py",
                                        progress=messages.append)
    cli = load(tmp_path / "cli" / "report.json")
    assert untimed(report) == untimed(cli)
    assert report["model"] == os.path.join(rtwin.MJCF_DIR, "rtw_arm.xml")
    assert report["mjcf_check"]["ok"]
    assert any(m.endswith(f"{kinematic_recording}: 60 samples") for m in messages), messages
    same_files(tmp_path / "cli", tmp_path / "py")
    assert sorted(os.listdir(tmp_path / "py")) == [
        ".rtwin-output", "calibrated.urdf", "report.json", "scene_calibrated.xml"]

    # Other options, without out: the same report as the CLI's.
    report = rtwin.calibrate_kinematics(kinematic_recording, freeze=["coupling"], loss="huber",
                                        heldout=0.3, seed=4)
    run_rtwin("calibrate", "kinematics", "--data", kinematic_recording, "--freeze", "coupling",
              "--loss", "huber", "--heldout", 0.3, "--seed", 4, "--out", tmp_path / "cli2")
    assert untimed(report) == untimed(load(tmp_path / "cli2" / "report.json"))
    assert report["parameters"]["coupling.yaw.motor1"]["status"] == "frozen"


def test_kinematics_errors(tmp_path, kinematic_recording):
    # A missing file: rtwin.InputError with the CLI's message.
    missing = str(tmp_path / "none.csv")
    r = run_rtwin("calibrate", "kinematics", "--data", missing, "--out", tmp_path / "o", check=False)
    assert r.returncode == 2
    with pytest.raises(rtwin.InputError) as e:
        rtwin.calibrate_kinematics(missing, out=tmp_path / "o")
    assert f"rtwin: error: {e.value}\n" in r.stderr and missing in str(e.value)
    # A malformed CSV: file and line.
    lines = open(kinematic_recording).read().splitlines()
    header = next(i for i, line in enumerate(lines) if line and not line.startswith("#"))
    fields = lines[header + 2].split(",")
    fields[1] = "abc"
    lines[header + 2] = ",".join(fields)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    r = run_rtwin("calibrate", "kinematics", "--data", bad, "--out", tmp_path / "o", check=False)
    assert r.returncode == 2
    with pytest.raises(rtwin.InputError) as e:
        rtwin.calibrate_kinematics(bad, out=tmp_path / "o")
    assert f"rtwin: error: {e.value}\n" in r.stderr
    assert str(e.value).startswith(f"{bad}:{header + 3}:"), str(e.value)
    # A two-arm model without arm=.
    scene = os.path.join(rtwin.MJCF_DIR, "scene_bimanual.xml")
    # The messages name the argument (the CLI's name its flag).
    with pytest.raises(ValueError, match=r"^arm: .*the model has two arms; give left or right$"):
        rtwin.calibrate_kinematics(kinematic_recording, model=scene)
    with pytest.raises(ValueError, match=r"^arm: 'middle' is not one of left, right$"):
        rtwin.calibrate_kinematics(kinematic_recording, model=scene, arm="middle")
    # A final stage that does not converge: a report that says so (the CLI
    # exits 3 after writing it), no calibrated model.
    r = run_rtwin("calibrate", "kinematics", "--data", kinematic_recording, "--max-iterations", 1,
                  "--out", tmp_path / "cli_stopped", check=False)
    assert r.returncode == 3
    assert "(raise --max-iterations); see " in r.stderr
    stopped = rtwin.calibrate_kinematics(kinematic_recording, out=tmp_path / "stopped", max_iterations=1)
    assert stopped["status"] == "not_converged"
    assert stopped["reasons"][0]["message"].startswith("the solver ended with NO_CONVERGENCE after ")
    assert stopped["parameters"]["d1"]["status"] == "unusable"
    assert sorted(os.listdir(tmp_path / "stopped")) == [".rtwin-output", "report.json"]
    assert sorted(os.listdir(tmp_path / "cli_stopped")) == [".rtwin-output", "report.json"]
    # Options outside the CLI's ranges; unknown names.
    with pytest.raises(ValueError, match=r"^heldout: 0.95 is out of range \[0, 0.9\]$"):
        rtwin.calibrate_kinematics(kinematic_recording, heldout=0.95)
    with pytest.raises(ValueError, match=r"^loss: 'l1' is not one of cauchy, huber, none$"):
        rtwin.calibrate_kinematics(kinematic_recording, loss="l1")
    with pytest.raises(ValueError, match=r"^freeze: 'no_such_parameter' matches no calibration parameter"):
        rtwin.calibrate_kinematics(kinematic_recording, freeze="no_such_parameter")
    with pytest.raises(ValueError, match=r"^samples: 3 is out of range"):
        rtwin.synth_recording(tmp_path / "s", 1, samples=3)
    assert not os.path.exists(tmp_path / "o") and not os.path.exists(tmp_path / "s")


def test_dynamics_equals_cli(tmp_path, rtwin_exe):
    run_rtwin("synth-recording", "--dynamics", "--seed", 2, "--duration", 0.4,
              "--out", tmp_path / "syn")
    truth = rtwin.synth_recording(tmp_path / "pysyn", 2, dynamics=True, duration=0.4)
    same_files(tmp_path / "syn", tmp_path / "pysyn", timed=())
    assert truth["command"] == "rtwin synth-recording --dynamics"
    data = str(tmp_path / "syn" / "recording.csv")
    run_rtwin("calibrate", "dynamics", "--data", data, "--out", tmp_path / "cli")
    # In a thread: the GIL is released while it runs (seconds), so this
    # thread keeps running Python meanwhile.
    result, ticks = {}, 0
    worker = threading.Thread(target=lambda: result.update(
        r=rtwin.calibrate_dynamics(data, out=str(tmp_path / "py"))))
    start = time.monotonic()
    worker.start()
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    elapsed = time.monotonic() - start
    assert "r" in result
    report = result["r"]
    assert elapsed < 0.5 or ticks > 50, (ticks, elapsed)
    assert untimed(report) == untimed(load(tmp_path / "cli" / "report.json"))
    same_files(tmp_path / "cli", tmp_path / "py")
    # A recording without commands: the C++ message, as the CLI's.
    rtwin.synth_recording(tmp_path / "kin", 1, samples=12)
    kin = str(tmp_path / "kin" / "recording.csv")
    r = run_rtwin("calibrate", "dynamics", "--data", kin, "--out", tmp_path / "o", check=False)
    assert r.returncode == 2
    with pytest.raises(ValueError) as e:
        rtwin.calibrate_dynamics(kin, out=tmp_path / "o")
    assert f"rtwin: error: {e.value}\n" in r.stderr
    assert not os.path.exists(tmp_path / "o")


def test_tissue_equals_cli(tmp_path, rtwin_exe):
    run_rtwin("calibrate", "tissue", "--curve", PHANTOM, "--no-plot", "--out", tmp_path / "cli")
    report = rtwin.calibrate_tissue(PHANTOM, out=tmp_path / "py", plot=False)
    cli = load(tmp_path / "cli" / "report.json")
    assert untimed(report) == untimed(cli)
    assert report["plot"] is None
    same_files(tmp_path / "cli", tmp_path / "py")
    assert sorted(os.listdir(tmp_path / "py")) == [".rtwin-output", "curves.json", "report.json"]
    # Without out: the same report, and no plot.
    assert untimed(rtwin.calibrate_tissue([PHANTOM])) == untimed(cli)
    # Bad input: the C++ messages.
    with pytest.raises(ValueError, match="^curves: give curve files or the law thigh-skin$"):
        rtwin.calibrate_tissue()
    with pytest.raises(rtwin.InputError, match="nope.csv"):
        rtwin.calibrate_tissue(str(tmp_path / "nope.csv"))
    with pytest.raises(ValueError, match="^test: 'shear' is not one of compression, indentation$"):
        rtwin.calibrate_tissue(PHANTOM, test="shear")


def test_tissue_plot_equals_cli(tmp_path, rtwin_exe):
    run_rtwin("calibrate", "tissue", "--law", "thigh-skin", "--law-depth", 0.004, "--test",
              "compression", "--python", rtwin_python(), "--out", tmp_path / "cli")
    report = rtwin.calibrate_tissue(law="thigh-skin", law_depth=0.004, out=tmp_path / "py")
    cli = load(tmp_path / "cli" / "report.json")
    assert untimed(report) == untimed(cli)
    assert report["plot"] == "fit.png", report.get("plot_skipped")
    same_files(tmp_path / "cli", tmp_path / "py")


def rtwin_python():
    import sys
    return sys.executable


def test_solver_progress_gives_a_line_per_ceres_iteration(tmp_path):
    """solver_progress (the CLI's --solver-progress, no environment variable):
    Ceres' iterations through the progress callback, none without it."""
    rtwin.synth_recording(str(tmp_path / "r"), 1, samples=60)
    data = str(tmp_path / "r" / "recording.csv")
    lines, quiet = [], []
    rtwin.calibrate_kinematics(data, progress=lines.append, solver_progress=True)
    rtwin.calibrate_kinematics(data, progress=quiet.append)
    assert sum(line.startswith("ceres: iteration") for line in lines) >= 3
    assert not any("ceres:" in line for line in quiet)
    with pytest.raises(ValueError, match="^solver_progress: "):
        rtwin.calibrate_kinematics(data, solver_progress=True)


def _fake_plot_script(folder, body):
    """A scripts/ folder whose plot_calibration.py is `body` (after a
    half-written PNG: the script's second argument)."""
    os.makedirs(folder)
    with open(os.path.join(folder, "plot_calibration.py"), "w") as f:
        f.write("import os, signal, sys, time\n"
                "open(sys.argv[2], 'wb').write(b'\\x89PNG half')\n" + body)
    return str(folder)


def test_tissue_plot_failure_says_why_and_leaves_no_png(tmp_path, monkeypatch):
    """The plot child follows the output policy (as rtwin.plot's): a failing
    script's last line is in the warning and its half-written PNG is gone."""
    monkeypatch.setattr(rtwin, "SCRIPTS_DIR", _fake_plot_script(
        tmp_path / "scripts", "print('plot: the axes are gone', file=sys.stderr)\nsys.exit(1)\n"))
    with pytest.warns(RuntimeWarning, match=r"plot skipped: the plot script failed \(exit 1\): "
                                            r"plot: the axes are gone"):
        report = rtwin.calibrate_tissue(law="thigh-skin", law_depth=0.004, out=tmp_path / "o")
    assert report["plot"] is None
    assert "plot: the axes are gone" in report["plot_skipped"]
    assert sorted(os.listdir(tmp_path / "o")) == [".rtwin-output", "curves.json", "report.json"]


def test_tissue_plot_interrupted_leaves_nothing(tmp_path, monkeypatch):
    """SIGINT while the plot draws (the script signals its parent, then
    hangs): KeyboardInterrupt, the child killed, no output set, no
    temporary beside it."""
    monkeypatch.setattr(rtwin, "SCRIPTS_DIR", _fake_plot_script(
        tmp_path / "scripts", "os.kill(os.getppid(), signal.SIGINT)\ntime.sleep(60)\n"))
    os.makedirs(tmp_path / "work")
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        rtwin.calibrate_tissue(law="thigh-skin", law_depth=0.004, out=tmp_path / "work" / "o")
    assert time.monotonic() - t0 < 50, "the plot child was waited for, not killed"
    assert os.listdir(tmp_path / "work") == []


def test_tissue_plot_terminated_leaves_nothing(tmp_path):
    """SIGTERM while the plot draws (in a child Python, as a user's script
    would be killed): the output policy kills the plot child and removes the
    temporaries; nothing is left in the folder of --out."""
    import subprocess
    import sys
    scripts = _fake_plot_script(tmp_path / "scripts", "os.kill(os.getppid(), signal.SIGTERM)\ntime.sleep(60)\n")
    os.makedirs(tmp_path / "work")
    code = ("import rtwin; rtwin.SCRIPTS_DIR = %r; "
            "rtwin.calibrate_tissue(law='thigh-skin', law_depth=0.004, out=%r)" % (scripts, str(tmp_path / "work" / "o")))
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == -15, r.stderr
    assert time.monotonic() - t0 < 50
    assert os.listdir(tmp_path / "work") == []
