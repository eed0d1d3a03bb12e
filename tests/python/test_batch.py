"""rtwin.batch on Dask: a local cluster, and a real `dask scheduler` with two
`dask worker` processes on 127.0.0.1 started here (bounded in time, always
stopped); results equal the single-process `rtwin replay`; a killed worker
does not lose the batch; a resumed batch recomputes nothing."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time

import pytest

import rtwin
import rtwin.batch
from conftest import BINARY_DIR, TRIAL, load_report, python_env, run_rtwin, stop_processes

# `python -m dask`, not the .venv's `dask` script: a script's shebang names the
# interpreter path the .venv was made with, which a moved or linked .venv lacks.
DASK = [sys.executable, "-m", "dask"]
START_TIMEOUT = 60  # s, for the scheduler and workers to come up


def read(path):
    with open(path) as f:
        return f.read()


def same_content(a, b):
    """The two files alike: a JSON report less its provenance, else byte for byte."""
    if str(a).endswith(".json"):
        return load_report(a) == load_report(b)
    return read(a) == read(b)


def assert_same_as_cli(batch_dir, cli_dir):
    """report.json equal apart from the shard record; joints files identical."""
    a = load_report(os.path.join(batch_dir, "report.json"))
    b = load_report(os.path.join(cli_dir, "report.json"))
    assert a.pop("shard")["count"] == 1 and b.pop("shard") == {"index": 0, "count": 1}
    assert a == b
    for name in ("joints_left.csv", "joints_right.csv"):
        assert read(os.path.join(batch_dir, name)) == read(os.path.join(cli_dir, name)), name


@pytest.fixture(scope="module")
def cli_replay(tmp_path_factory, synth_trials):
    out = tmp_path_factory.mktemp("cli") / "replay"
    run_rtwin("replay", *synth_trials, "--no-plots", "--out", out)
    return str(out)


def test_local_cluster_equals_cli_and_resumes(tmp_path, synth_trials, cli_replay):
    cache = tmp_path / "cache"
    r = rtwin.batch.replay(synth_trials, tmp_path / "out", workers=2, cache=cache,
                           progress=False)
    assert (r["computed"], r["cached"]) == (4, 0)
    assert_same_as_cli(tmp_path / "out", cli_replay)
    # The per-trial rows of the merged report: one per trial and arm, in order.
    assert [row["trial"] for row in r["report"]["per_trial"]] == [
        t["name"] for t in r["report"]["trials"] for arm in ("left", "right")
        if t["arms"][arm]["active"]]
    stamps = {d: os.stat(os.path.join(d, "report.json")).st_mtime_ns for d in r["shards"]}
    # The same batch again: everything from the cache, nothing recomputed.
    again = rtwin.batch.replay(synth_trials, tmp_path / "out2", workers=2, cache=cache,
                               progress=False)
    assert (again["computed"], again["cached"]) == (0, 4)
    assert {d: os.stat(os.path.join(d, "report.json")).st_mtime_ns for d in again["shards"]} == stamps
    assert_same_as_cli(tmp_path / "out2", cli_replay)
    # Other settings are other keys.
    other = rtwin.batch.replay(synth_trials[:2], tmp_path / "out3", workers=1, cache=cache,
                               progress=False, limits="next_generation")
    assert other["computed"] == 2


def test_bad_input_exits_2_with_the_message(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,arm,x,y,z,qw,qx,qy,qz\n0,left,0,0,0,1,0,zero,0\n")
    r = subprocess.run([sys.executable, "-m", "rtwin.batch", "replay", str(bad), "--workers", "1",
                        "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out"),
                        "--no-plots", "--no-progress"],
                       capture_output=True, text=True, env=python_env(), timeout=120)
    assert r.returncode == 2, r.stderr
    assert f"{bad}:2:" in r.stderr and "column 'qy'" in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("workers", ["-1", "0", "100000", "two", ""])
def test_bad_workers_exit_2_before_any_work(tmp_path, workers):
    r = subprocess.run([sys.executable, "-m", "rtwin.batch", "replay", TRIAL, "--workers", workers,
                        "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out"),
                        "--no-plots", "--no-progress"],
                       capture_output=True, text=True, env=python_env(), timeout=60)
    assert r.returncode == 2, r.stderr
    assert "--workers: must be" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_bad_workers_raise_naming_the_argument(tmp_path):
    with pytest.raises(ValueError, match=r"^workers: must be in \[1, 256\] \(got -1\)$"):
        rtwin.batch.replay([TRIAL], str(tmp_path / "out"), workers=-1, cache=str(tmp_path / "c"))
    with pytest.raises(TypeError, match="^workers: must be an int or None"):
        rtwin.batch.replay([TRIAL], str(tmp_path / "out"), workers=2.5, cache=str(tmp_path / "c"))
    assert not (tmp_path / "out").exists()


@contextlib.contextmanager
def dask_cluster(tmp_path, workers=2):
    """`dask scheduler` and `dask worker`s on 127.0.0.1; yields (address,
    worker processes). Every process is stopped on exit, killed if needed."""
    env = python_env()
    scheduler_file = tmp_path / "scheduler.json"
    procs = []
    logs = []

    def start(args, name):
        log = open(tmp_path / f"{name}.log", "w")
        logs.append(log)
        p = subprocess.Popen([*DASK, *args], stdout=log, stderr=subprocess.STDOUT, env=env,
                             stdin=subprocess.DEVNULL, start_new_session=True)
        procs.append(p)
        return p

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
               "--scheduler-file", str(scheduler_file)], "scheduler")
        deadline = time.monotonic() + START_TIMEOUT
        while not scheduler_file.exists():
            assert time.monotonic() < deadline, "dask scheduler did not start"
            time.sleep(0.2)
        time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        ws = [start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                     "--host", "127.0.0.1", "--memory-limit", "0", "--name", f"w{k}"], f"worker{k}")
              for k in range(workers)]
        from distributed import Client
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(workers, timeout=START_TIMEOUT)
        yield address, ws
    finally:
        stop_processes(procs)
        for log in logs:
            log.close()


def test_scheduler_and_two_workers_equal_cli(tmp_path, synth_trials, cli_replay):
    with dask_cluster(tmp_path) as (address, _):
        r = subprocess.run([sys.executable, "-m", "rtwin.batch", "replay", *synth_trials,
                            "--scheduler", address, "--cache", str(tmp_path / "cache"),
                            "--out", str(tmp_path / "out"), "--no-plots"],
                           capture_output=True, text=True, env=python_env(), timeout=300)
        assert r.returncode == 0, r.stderr
        assert "batch: 4 tasks computed, 0 from the cache" in r.stdout
        assert f"scheduler {address}" in r.stderr and "[batch] replay [" in r.stderr
        assert_same_as_cli(tmp_path / "out", cli_replay)


@pytest.fixture(scope="module")
def long_trials(tmp_path_factory, rtwin_exe):
    """Eight trials long enough (180 s at 100 Hz each) that a batch is still
    running when a worker is killed."""
    d = tmp_path_factory.mktemp("long")
    paths = []
    for seed in range(1, 9):
        p = d / f"long_s{seed}.csv"
        run_rtwin("synth-trial", "--seed", seed, "--target", 1 + seed % 6, "--duration", 180,
                  "--rate", 100, "--out", p)
        paths.append(str(p))
    return paths


def test_killed_worker_and_interrupted_batch(tmp_path, long_trials):
    cache = tmp_path / "cache"
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "rtwin.batch", "replay", *long_trials, "--cache", str(cache),
           "--no-plots", "--no-progress"]
    entries = lambda: [e for e in (os.listdir(cache / "replay") if (cache / "replay").exists()
                                   else []) if not e.startswith(".")]
    with dask_cluster(tmp_path) as (address, workers):
        batch = subprocess.Popen(cmd + ["--scheduler", address, "--out", str(out)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 env=python_env())
        try:
            # Kill one worker as soon as the first task has finished.
            deadline = time.monotonic() + 240
            while not entries():
                assert batch.poll() is None, batch.communicate()
                assert time.monotonic() < deadline, "no task finished in time"
                time.sleep(0.05)
            done_at_kill = len(entries())
            workers[0].kill()
            workers[0].wait(timeout=15)
            stdout, stderr = batch.communicate(timeout=400)
        finally:
            if batch.poll() is None:
                batch.kill()
                batch.wait(timeout=15)
        assert batch.returncode == 0, stderr
        assert done_at_kill < len(long_trials), "the batch had finished before the kill"
        assert "batch: 8 tasks computed, 0 from the cache" in stdout
    # The same batch in one process (local cluster, one worker) from a fresh
    # cache gives the same files.
    ref = rtwin.batch.replay(long_trials, tmp_path / "ref", workers=1, cache=tmp_path / "cache1",
                             progress=False)
    assert ref["computed"] == 8
    assert load_report(out / "report.json") == load_report(tmp_path / "ref" / "report.json")
    for name in ("joints_left.csv", "joints_right.csv"):
        assert read(out / name) == read(tmp_path / "ref" / name), name

    # An interrupted batch: stop it after some tasks, resume, recompute only the rest.
    cache2 = tmp_path / "cache2"
    cmd2 = [sys.executable, "-m", "rtwin.batch", "replay", *long_trials, "--cache", str(cache2),
            "--no-plots", "--no-progress", "--workers", "1", "--out", str(tmp_path / "out2")]
    first = subprocess.Popen(cmd2, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=python_env(), start_new_session=True)
    entries2 = lambda: [e for e in (os.listdir(cache2 / "replay") if (cache2 / "replay").exists()
                                    else []) if not e.startswith(".")]
    try:
        deadline = time.monotonic() + 240
        while len(entries2()) < 2:
            assert first.poll() is None, first.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        os.killpg(first.pid, signal.SIGKILL)  # the batch and its local cluster
        first.wait(timeout=30)
    finished = len(entries2())
    assert 2 <= finished < 8
    resumed = subprocess.run(cmd2, capture_output=True, text=True, env=python_env(), timeout=400)
    assert resumed.returncode == 0, resumed.stderr
    assert f"batch: {8 - finished} tasks computed, {finished} from the cache" in resumed.stdout
    for name in ("report.json", "joints_left.csv", "joints_right.csv"):
        assert same_content(tmp_path / "out2" / name, out / name), name


def test_ports_batch_equals_cli(tmp_path, rtwin_exe):
    grid = ["--elevation-deg", "20:40:10", "--azimuth-deg=-15,0,15", "--tilt-deg", "0,10",
            "--tilt-directions", "2", "--stride", "10"]
    run_rtwin("ports", TRIAL, *grid, "--no-plots", "--out", tmp_path / "cli")
    r = subprocess.run([sys.executable, "-m", "rtwin.batch", "ports", TRIAL, *grid, "--workers", "2",
                        "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out"),
                        "--no-progress"], capture_output=True, text=True, env=python_env(),
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "batch: 3 tasks computed, 0 from the cache" in r.stdout
    cli = json.loads(read(tmp_path / "cli" / "ports.json"))
    got = json.loads(read(tmp_path / "out" / "ports.json"))
    for arm in ("left", "right"):
        assert got["arms"][arm]["best"] == cli["arms"][arm]["best"]
        assert got["arms"][arm]["default"] == cli["arms"][arm]["default"]
    assert load_report(tmp_path / "out" / "placement_best.json") == \
        load_report(tmp_path / "cli" / "placement_best.json")
    # The coverage maps: every candidate, ranked, byte for byte.
    for arm in ("left", "right"):
        name = f"coverage_{arm}.csv"
        assert read(tmp_path / "out" / name) == read(tmp_path / "cli" / name), name


def test_calibration_mc_equals_in_process(tmp_path):
    seeds = [1001, 1002, 1003]
    r = rtwin.batch.calibration_mc(seeds, tmp_path / "out", samples=150, workers=2,
                                   cache=tmp_path / "cache", progress=False)
    assert (r["computed"], r["cached"]) == (3, 0)
    direct = [rtwin.calibration_trial(s, 150) for s in seeds]
    assert r["trials"] == direct
    assert load_report(tmp_path / "out" / "summary.json") == \
        rtwin.batch.summarize_calibration(direct)
    # The calibration recovers the truth: standardised errors are mostly small.
    z = [abs(v) for t in direct for v in t["z"].values()]
    assert len(z) > 30 and sum(x < 3 for x in z) / len(z) > 0.9
    again = rtwin.batch.calibration_mc(seeds, tmp_path / "out2", samples=150, workers=1,
                                       cache=tmp_path / "cache", progress=False)
    assert (again["computed"], again["cached"]) == (0, 3)
    with pytest.raises(ValueError, match="samples"):
        rtwin.calibration_trial(1, 5)


SWEEP = ["--arch", "perr,pff", "--kp", "0.3,1", "--kd", "0.01", "--kf", "0.5,1", "--alpha",
         "0.25"]


def test_teleop_sweep_equals_single_process_and_resumes(tmp_path, rtwin_exe):
    cache = tmp_path / "cache"
    r = subprocess.run([sys.executable, "-m", "rtwin.batch", "teleop-sweep", *SWEEP, "--workers",
                        "2", "--cache", str(cache), "--out", str(tmp_path / "out"),
                        "--no-progress"], capture_output=True, text=True, env=python_env(),
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "batch: 8 tasks computed, 0 from the cache" in r.stdout
    # The same sweep in this process, without Dask, from a fresh cache.
    one = rtwin.batch.teleop_sweep(tmp_path / "inline", arch=["perr", "pff"], kp=[0.3, 1],
                                   kd=[0.01], kf=[0.5, 1], alpha=[0.25], scheduler="inline",
                                   cache=tmp_path / "cache1", progress=False)
    assert one["computed"] == 8
    assert load_report(tmp_path / "out" / "sweep.json") == load_report(tmp_path / "inline" / "sweep.json")
    assert read(tmp_path / "out" / "sweep.csv") == read(tmp_path / "inline" / "sweep.csv")
    points = json.loads(read(tmp_path / "out" / "sweep.json"))["points"]
    grid = rtwin.batch.sweep_grid(["perr", "pff"], [0.3, 1], [0.01], [0.5, 1], [0.25])
    assert [(p["arch"], p["gains"]["kp"], p["gains"]["kd"], p["gains"]["kf"]) for p in points] \
        == [(a, kp, kd, kf) for a, kp, kd, kf, _ in grid]
    # Each point is `rtwin teleop evaluate --json` of its gains.
    cli = json.loads(run_rtwin("teleop", "evaluate", "--arch", "pff", "--kp", "1", "--kd",
                               "0.01", "--kf", "0.5", "--alpha", "0.25", "--json").stdout)
    assert points[6] == cli
    lines = read(tmp_path / "out" / "sweep.csv").splitlines()
    assert lines[0].split(",") == list(rtwin.batch.SWEEP_COLUMNS) and len(lines) == 9
    # Resume: drop three finished tasks' files (their manifests stay: damaged
    # entries); only they run again, same files.
    entries = sorted(e for e in (cache / "teleop-sweep").iterdir()
                     if not e.name.endswith(rtwin.batch.FILE_MANIFEST))
    assert len(entries) == 8
    for e in entries[:3]:
        e.unlink()
    again = rtwin.batch.teleop_sweep(tmp_path / "out2", arch=["perr", "pff"], kp=[0.3, 1],
                                     kd=[0.01], kf=[0.5, 1], alpha=[0.25], workers=1,
                                     cache=cache, progress=False)
    assert (again["computed"], again["cached"], again["recomputed"]) == (3, 5, 3)
    for name in ("sweep.json", "sweep.csv"):
        assert same_content(tmp_path / "out2" / name, tmp_path / "out" / name), name
    # Bad input: the C++ message, exit 2, nothing written.
    bad = subprocess.run([sys.executable, "-m", "rtwin.batch", "teleop-sweep", "--arch", "perr",
                          "--kp", "1", "--kd=-0.01", "--kf", "1", "--scheduler", "inline",
                          "--cache", str(cache), "--out", str(tmp_path / "bad"),
                          "--no-progress"], capture_output=True, text=True, env=python_env(),
                         timeout=120)
    assert bad.returncode == 2 and "kd must be >= 0" in bad.stderr, bad.stderr
    assert not (tmp_path / "bad").exists()
