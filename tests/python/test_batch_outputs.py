"""The batch follows rtwin's output policy (docs/formats.md, "Outputs"):
written beside, swapped in at the end, a folder that is neither empty nor
marked .rtwin-output refused; nothing left after an error, a signal or a
second run with other options (regressions: the batch wrote into any
folder, file by file, and left stale files of an earlier run)."""

import os
import signal
import subprocess
import sys
import time

import pytest

import rtwin
import rtwin.batch
from conftest import python_env


def listing(root):
    out = []
    for d, dirs, files in os.walk(root):
        for n in dirs + files:
            out.append(os.path.relpath(os.path.join(d, n), root))
    return sorted(out)


def user_folder(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.json").write_text('{"mine": true}\n')
    (mine / "thesis.tex").write_text("precious")
    return mine


def test_batch_refuses_a_users_folder_before_any_work(tmp_path):
    mine = user_folder(tmp_path)
    for run in (lambda: rtwin.batch.calibration_mc([1], mine, samples=150, scheduler="inline",
                                                   cache=tmp_path / "cache", progress=False),
                lambda: rtwin.batch.teleop_sweep(mine, arch=["perr"], kp=[0.3], kd=[0.01],
                                                 kf=[0.5], scheduler="inline",
                                                 cache=tmp_path / "cache", progress=False)):
        with pytest.raises(rtwin.InputError, match="not an rtwin output set"):
            run()
    assert listing(tmp_path) == ["mine", "mine/report.json", "mine/thesis.tex"]
    assert (mine / "thesis.tex").read_text() == "precious"


def test_batch_error_leaves_nothing_and_the_previous_set(tmp_path, monkeypatch):
    out = tmp_path / "out"
    rtwin.batch.teleop_sweep(out, arch=["perr"], kp=[0.3], kd=[0.01], kf=[0.5],
                             scheduler="inline", cache=tmp_path / "cache", progress=False)
    assert sorted(os.listdir(out)) == [".rtwin-output", "sweep.csv", "sweep.json"]
    before = (out / "sweep.json").read_bytes()

    # The second file fails (a full disk): before, a new sweep.json stood
    # beside the old sweep.csv.
    write, calls = rtwin.batch._write_text, []

    def fail_second(text, path):
        calls.append(path)
        if len(calls) == 2:
            raise OSError("disk full")
        write(text, path)
    monkeypatch.setattr(rtwin.batch, "_write_text", fail_second)
    with pytest.raises(OSError, match="disk full"):
        rtwin.batch.teleop_sweep(out, arch=["perr", "kff"], kp=[0.3], kd=[0.01], kf=[0.5],
                                 scheduler="inline", cache=tmp_path / "cache", progress=False)
    assert listing(tmp_path / "out") == [".rtwin-output", "sweep.csv", "sweep.json"]
    assert [n for n in os.listdir(tmp_path) if ".tmp-" in n] == []
    assert (out / "sweep.json").read_bytes() == before


def test_second_run_with_other_options_is_one_set(tmp_path):
    out = tmp_path / "out"
    rtwin.batch.calibration_mc([1], out, samples=150, scheduler="inline",
                               cache=tmp_path / "cache", progress=False)
    (out / "coverage_left.csv").write_text("a file of an earlier run")
    rtwin.batch.teleop_sweep(out, arch=["perr"], kp=[0.3], kd=[0.01], kf=[0.5],
                             scheduler="inline", cache=tmp_path / "cache", progress=False)
    assert sorted(os.listdir(out)) == [".rtwin-output", "sweep.csv", "sweep.json"]
    assert (out / ".rtwin-output").read_text() == (
        "rtwin output set written by: rtwin.batch teleop-sweep\nfiles: sweep.json sweep.csv\n")


def test_sigterm_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "rtwin.batch", "calibration-mc", "--seeds",
                          "1:400", "--samples", "150", "--scheduler", "inline", "--cache",
                          str(tmp_path / "cache"), "--no-progress", "--out", str(out)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=python_env())
    tmp = tmp_path / f"out.tmp-{p.pid}"
    deadline = time.monotonic() + 120
    while not tmp.exists() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert tmp.exists(), p.stderr.read() if p.poll() is not None else "timeout"
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=60)
    assert p.returncode == -signal.SIGTERM
    assert [n for n in os.listdir(tmp_path) if n != "cache"] == []


# The plot phase: a child drawing into the output set's temporary folder (as
# rtwin.plot runs scripts/plot_replay.py) is killed before that folder is
# removed, on SIGTERM as on SIGINT (regression: the plot subprocess outlived
# the batch and went on writing PNGs beside or after the removed set).
PLOTTING_BATCH = r"""
import sys
import rtwin, rtwin.batch
out, marker = sys.argv[1], sys.argv[2]
writer = r'''
import os, sys, time
folder, marker = sys.argv[1], sys.argv[2]
open(marker + ".part", "w").write(str(os.getpid()))
os.rename(marker + ".part", marker)
k = 0
while True:
    with open(os.path.join(folder, f"plot_{k % 50}.png"), "wb") as f:
        f.write(b"x" * 100000)
    k += 1
    time.sleep(0.002)
'''
with rtwin.batch.output_set(out, "rtwin.batch test") as folder:
    open(folder.file("report.json"), "w").write("{}\n")
    rtwin._rtwin._run_output_child([sys.executable, "-c", writer, folder.temporary_path, marker])
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_in_the_plot_phase_leaves_nothing(tmp_path, sig):
    out, marker = tmp_path / "out", tmp_path / "plotting"
    p = subprocess.Popen([sys.executable, "-c", PLOTTING_BATCH, str(out), str(marker)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=python_env())
    deadline = time.monotonic() + 60
    while not marker.exists() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert marker.exists(), p.stderr.read() if p.poll() is not None else "timeout"
    child = int(marker.read_text())
    time.sleep(0.05)  # the child is writing
    p.send_signal(sig)
    p.wait(timeout=30)
    assert p.returncode != 0
    with pytest.raises(ProcessLookupError):  # killed and reaped, not left writing
        os.kill(child, 0)
    assert sorted(os.listdir(tmp_path)) == ["plotting"], os.listdir(tmp_path)


def test_plot_reports_why_it_did_not_plot(tmp_path):
    why = rtwin.plot("no-such-kind", tmp_path)
    assert isinstance(why, str) and why
    assert os.listdir(tmp_path) == []
