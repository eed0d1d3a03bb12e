"""The twin as a real-time slave over UDP (docs/teleop_serve.md): the CLI's
`teleop serve` driven by the Python reference master (rtwin.teleop_master),
and rtwin.teleop_serve driven by `python -m rtwin.master`, on the loopback.
Only what a loaded machine cannot change is checked (the stream, the files,
the metrics' presence); the timing figures are scripts/teleop_loopback.py's.
"""

import csv
import json
import re
import subprocess
import threading

import pytest

import rtwin
from conftest import PYTHON, RTWIN, python_env


def _serve(tmp_path, *extra, duration=2):
    """Starts `rtwin teleop serve` on a free port; returns (process, address)."""
    out = tmp_path / "served"
    p = subprocess.Popen([RTWIN, "teleop", "serve", "--controller", "pff", "--duration", str(duration),
                          "--listen", "127.0.0.1:0", "--wait", "30", "--no-plots", "--out", str(out), *extra],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    m = re.search(r"listening on UDP (127\.0\.0\.1:\d+)", line)
    assert m, line
    return p, m.group(1), out


def test_cli_serve_with_python_master(tmp_path, rtwin_exe):
    p, address, out = _serve(tmp_path)
    report = rtwin.teleop_master("pff", duration=2, server=address)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 0, stderr
    assert report["sent"] == 2000
    assert report["replies"] > 500
    assert report["round_trip_ms"]["n"] > 500
    served = json.loads((out / "report.json").read_text())
    assert served["ended_by"] == "duration"
    assert served["link"]["format"] == "rtwin"
    assert served["link"]["accepted"] > 500
    assert served["link"]["periods"] == 2000
    # A loaded machine that starves the master for 20 ms makes holds; each
    # resumed, but for one the session's end may cut short.
    assert all(h["t_end_s"] is not None for h in served["holds"][:-1])
    # The metrics of a teleop run, from the master's phases.
    assert served["stiffness_N_per_mm"]["felt"]["minus"] is not None
    assert "ended by duration" in stdout
    # trial.csv has the columns of teleop run's.
    run_dir = tmp_path / "run"
    rtwin.teleop_run("pff", duration=2, out=str(run_dir))
    def header(path):
        with open(path) as f:
            return next(r for r in csv.reader(f) if r and not r[0].startswith("#"))
    assert header(out / "trial.csv") == header(run_dir / "trial.csv")


def test_python_serve_with_module_master(tmp_path):
    address = "127.0.0.1:29391"  # below Linux's ephemeral range (32768-60999)
    result = {}
    def serve():
        result["report"] = rtwin.teleop_serve("kff", duration=2, listen=address, wait_s=30,
                                              out=str(tmp_path / "s"))
    t = threading.Thread(target=serve)
    t.start()
    r = subprocess.run([PYTHON, "-m", "rtwin.master", "--controller", "kff", "--duration", "2",
                        "--server", address, "--stop-sending-at", "1.5"],
                       capture_output=True, text=True, env=python_env(), timeout=60)
    t.join(timeout=60)
    assert r.returncode == 0, r.stderr
    assert "packets sent" in r.stdout
    rep = result["report"]
    assert rep["ended_by"] == "duration"
    # The session ends in the silent master's hold; none before 20 ms of
    # silence (a loaded machine may starve a thread: how soon is the benchmark's).
    assert rep["holds"][-1]["t_end_s"] is None
    assert all(h["silent_ms"] >= 20 for h in rep["holds"])
    assert (tmp_path / "s" / "report.json").exists()


def test_bad_arguments_name_themselves(tmp_path):
    with pytest.raises(ValueError, match="rate_hz: must be in"):
        rtwin.teleop_master("pff", rate_hz=1)
    with pytest.raises(ValueError, match="listen: expected HOST:PORT"):
        rtwin.teleop_serve("pff", listen="nowhere")
    with pytest.raises(ValueError, match="hold_timeout_s: must be in"):
        rtwin.teleop_serve("pff", hold_timeout_ms=0.5)
    r = subprocess.run([PYTHON, "-m", "rtwin.master", "--controller", "pff", "--rate", "1"],
                       capture_output=True, text=True, env=python_env(), timeout=60)
    assert r.returncode == 2 and "--rate: must be in [10, 10000] Hz" in r.stderr
