"""Shared fixtures of the Python tests (run by CTest: tests/CMakeLists.txt).

RTWIN_BINARY_DIR names the build folder (build/rtwin, build/python); the
tests compare the Python package with the rtwin executable on the same files.
"""

import json
import os
import signal
import subprocess
import sys

import pytest

SOURCE_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BINARY_DIR = os.environ.get("RTWIN_BINARY_DIR", os.path.join(SOURCE_DIR, "build"))
RTWIN = os.environ.get("RTWIN_EXE", os.path.join(BINARY_DIR, "rtwin"))
TRIAL = os.path.join(SOURCE_DIR, "data", "trials", "synth_target1_seed1.csv")
DLFD_DIR = os.path.join(SOURCE_DIR, "data", "trials", "dlfd")


def run_rtwin(*args, check=True, timeout=300):
    """Runs build/rtwin; returns the CompletedProcess (text)."""
    r = subprocess.run([RTWIN, *map(str, args)], capture_output=True, text=True,
                       stdin=subprocess.DEVNULL, timeout=timeout)
    if check and r.returncode != 0:
        raise AssertionError(f"rtwin {' '.join(map(str, args))} exited {r.returncode}:\n{r.stderr}")
    return r


def load_report(path):
    """A JSON report file as a dict, less its "provenance" (the command and
    time that made it): what compares with the report a call returns."""
    with open(path) as f:
        report = json.load(f)
    report.pop("provenance", None)
    return report


def without_compare_timings(report):
    """A compare report (dict) less its provenance and every wall_s / cpu_s
    (the study's and each run's): what two runs of one study share."""
    r = json.loads(json.dumps(report))
    r.pop("provenance", None)
    for key in ("wall_s", "cpu_s"):
        r.pop(key)
    for c in r["controllers"].values():
        for run in c["runs"]:
            run.pop("wall_s")
            run.pop("cpu_s")
    return r


def stop_processes(procs, timeout=15):
    """SIGTERM to each of `procs` (subprocess.Popen, newest first), then a
    wait for each, SIGKILL for those that outlast `timeout` s."""
    for p in reversed(procs):
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=timeout)


def python_env():
    """Environment for child Python processes that import rtwin."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.path.join(BINARY_DIR, "python") + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.fixture(scope="session")
def rtwin_exe():
    if not os.access(RTWIN, os.X_OK):
        pytest.fail(f"{RTWIN} is missing: build the project first")
    return RTWIN


@pytest.fixture(scope="session")
def synth_trials(tmp_path_factory, rtwin_exe):
    """Four short seeded synthetic trials (two targets) written by rtwin synth-trial."""
    d = tmp_path_factory.mktemp("trials")
    paths = []
    for seed, target in ((1, 1), (2, 3), (3, 5), (4, 2)):
        p = d / f"synth_t{target}_s{seed}.csv"
        run_rtwin("synth-trial", "--seed", seed, "--target", target, "--duration", 45,
                  "--rate", 50, "--out", p)
        paths.append(str(p))
    return paths


PYTHON = sys.executable
