"""rtwin.batch on a real cluster: a `dask scheduler` and two `dask worker`
processes started here, whose working directory is not the client's. Relative
trial paths are resolved on the client; a worker that cannot read an input
fails the batch with a message naming the worker and the path; --ship-inputs
sends the inputs by content and brings the results back, with the cache keys
of a shared-file-system run. Also: the dask-jobqueue Slurm example builds its
job script (no Slurm needed, nothing submitted)."""

import json
import os
import shutil
import subprocess
import sys
import time

import pytest

import rtwin
import rtwin.batch
from conftest import DLFD_DIR, SOURCE_DIR, TRIAL, load_report, python_env, stop_processes

DASK = [sys.executable, "-m", "dask"]  # not the .venv's script (its shebang may not move)
START_TIMEOUT = 60  # s, for the scheduler and the workers to come up
DLFD = "Arm1_Test_10_CPose.csv"


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, request):
    """(address, worker folder): a scheduler on a free port of 127.0.0.1 and
    two single-threaded workers (names w0, w1) running in a folder of their
    own; always stopped by the finalizer."""
    root = tmp_path_factory.mktemp("cluster")
    wdir = root / "worker-cwd"
    wdir.mkdir()
    procs, logs = [], []
    request.addfinalizer(lambda: (stop_processes(procs), [log.close() for log in logs]))

    def start(args, name):
        log = open(root / f"{name}.log", "w")
        logs.append(log)
        procs.append(subprocess.Popen([*DASK, *args], stdout=log, stderr=subprocess.STDOUT,
                                      env=python_env(), cwd=wdir, stdin=subprocess.DEVNULL,
                                      start_new_session=True))

    sfile = root / "scheduler.json"
    start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
           "--scheduler-file", str(sfile)], "scheduler")
    deadline = time.monotonic() + START_TIMEOUT
    address = None
    while address is None:
        assert time.monotonic() < deadline, "dask scheduler did not start"
        assert procs[0].poll() is None, (root / "scheduler.log").read_text()
        try:
            address = json.loads(sfile.read_text())["address"]
        except (OSError, ValueError, KeyError):
            time.sleep(0.2)
    for k in range(2):
        start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
               "--host", "127.0.0.1", "--memory-limit", "0", "--name", f"w{k}"], f"worker{k}")
    from distributed import Client
    with Client(address, timeout="30s") as c:
        c.wait_for_workers(2, timeout=START_TIMEOUT)
    return address, wdir


@pytest.fixture
def client_dir(tmp_path, monkeypatch):
    """The client's working folder: trials/a.csv (the bundled trial) and a
    d-lfd pair under trials/, given by relative paths."""
    d = tmp_path / "client"
    (d / "trials").mkdir(parents=True)
    shutil.copy(TRIAL, d / "trials" / "a.csv")
    for arm in ("Arm1_", "Arm2_"):
        shutil.copy(os.path.join(DLFD_DIR, arm + DLFD[5:]), d / "trials" / (arm + DLFD[5:]))
    monkeypatch.chdir(d)
    return d


def batch(*args, cwd, timeout=240):
    return subprocess.run([sys.executable, "-m", "rtwin.batch", *args, "--no-progress"],
                          capture_output=True, text=True, env=python_env(), cwd=cwd,
                          stdin=subprocess.DEVNULL, timeout=timeout)


def inline(trials, out, cache):
    """The reference: the same replay in this process (the client's folder)."""
    return rtwin.batch.replay(trials, out, scheduler="inline", cache=cache, progress=False)


def same_set(a, b):
    """Two replay output sets alike: report.json less its provenance, the
    joints files byte for byte."""
    assert load_report(os.path.join(a, "report.json")) == load_report(os.path.join(b, "report.json"))
    for name in ("joints_left.csv", "joints_right.csv"):
        with open(os.path.join(a, name)) as fa, open(os.path.join(b, name)) as fb:
            assert fa.read() == fb.read(), name


def test_relative_paths_through_a_scheduler_equal_the_inline_run(cluster, client_dir):
    address, wdir = cluster
    trials = ["trials/a.csv", f"trials/{DLFD}"]
    r = batch("replay", *trials, "--scheduler", address, "--cache", "cache", "--out", "dask",
              "--no-plots", cwd=client_dir)
    assert r.returncode == 0, r.stderr
    assert "batch: 2 tasks computed, 0 from the cache" in r.stdout
    inline(trials, "inline", "cache-inline")
    same_set(client_dir / "dask", client_dir / "inline")
    report = load_report(client_dir / "dask" / "report.json")
    assert [t["path"] for t in report["trials"]] == [str(client_dir / t) for t in trials]
    # The workers wrote nothing into their own folder.
    assert not os.listdir(wdir)


def test_a_worker_that_cannot_see_an_input_is_named(cluster, client_dir):
    """/proc/self/cwd is each process's own working folder: the client sees
    its file there, the workers do not (as machines without a shared file
    system); exit 1, the worker and the path named, nothing written."""
    address, wdir = cluster
    path = "/proc/self/cwd/trials/a.csv"
    r = batch("replay", path, "--scheduler", address, "--cache", str(client_dir / "cache"),
              "--out", "out", "--no-plots", cwd=client_dir)
    assert r.returncode == 1, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("rtwin.batch: error: worker tcp://127.0.0.1:"), line
    assert "(name w0)" in line or "(name w1)" in line, line
    assert f"cannot read the input {path}: No such file or directory" in line, line
    assert "--ship-inputs" in line
    assert not (client_dir / "out").exists()
    # Another file at that path on the worker: found by its sha256.
    (wdir / "trials").mkdir()
    try:
        (wdir / "trials" / "a.csv").write_text("t,arm,x,y,z,qw,qx,qy,qz\n")
        r = batch("replay", path, "--scheduler", address, "--cache", str(client_dir / "cache"),
                  "--out", "out", "--no-plots", cwd=client_dir)
        assert r.returncode == 1, r.stderr
        assert f"the input {path} differs from the client's (sha256" in r.stderr, r.stderr
    finally:
        shutil.rmtree(wdir / "trials")


def test_a_cache_the_workers_do_not_share_is_named(cluster, client_dir):
    address, wdir = cluster
    try:
        r = batch("replay", "trials/a.csv", "--scheduler", address, "--cache",
                  "/proc/self/cwd/cache", "--out", "out", "--no-plots", cwd=client_dir)
        assert r.returncode == 1, r.stderr
        line = r.stderr.strip().splitlines()[-1]
        assert line.startswith("rtwin.batch: error: worker tcp://127.0.0.1:"), line
        assert "stored its result at /proc/self/cwd/cache/replay/" in line, line
        assert "which this machine does not see" in line and "--ship-inputs" in line, line
        assert not (client_dir / "out").exists()
    finally:
        shutil.rmtree(wdir / "cache", ignore_errors=True)


def test_a_task_error_names_its_worker(cluster, client_dir):
    (client_dir / "bad.csv").write_text("t,arm,x,y,z,qw,qx,qy,qz\n0,left,0,0,0,1,0,zero,0\n")
    address, _ = cluster
    for ship in ([], ["--ship-inputs"]):
        r = batch("replay", "bad.csv", "--scheduler", address, *ship, "--cache", "cache",
                  "--out", "out", "--no-plots", cwd=client_dir)
        assert r.returncode == 2, r.stderr
        line = r.stderr.strip().splitlines()[-1]
        assert line.startswith(f"rtwin.batch: error: {client_dir}/bad.csv:2:"), line
        assert "column 'qy'" in line and "(on worker tcp://127.0.0.1:" in line, line
        assert not (client_dir / "out").exists()


def test_ship_inputs_by_content_with_the_same_cache_keys(cluster, client_dir):
    """Inputs and cache at paths only the client sees: shipped, the batch
    equals the inline run, the cache (on the client only) holds the entries
    under the keys an inline run uses, and the reports name the client's paths."""
    address, wdir = cluster
    trials = ["/proc/self/cwd/trials/a.csv", f"/proc/self/cwd/trials/{DLFD}"]
    cache = "/proc/self/cwd/cache"
    r = batch("replay", *trials, "--scheduler", address, "--ship-inputs", "--cache", cache,
              "--out", "shipped", "--no-plots", cwd=client_dir)
    assert r.returncode == 0, r.stderr
    assert "batch: 2 tasks computed, 0 from the cache" in r.stdout
    assert not os.listdir(wdir)
    inline(trials, "inline", "cache-inline")
    same_set(client_dir / "shipped", client_dir / "inline")
    assert sorted(os.listdir(client_dir / "cache" / "replay")) == \
        sorted(os.listdir(client_dir / "cache-inline" / "replay"))
    report = load_report(client_dir / "shipped" / "report.json")
    assert [t["path"] for t in report["trials"]] == trials
    # The same batch in this process on the shipped cache: nothing to compute.
    again = inline(trials, "again", cache)
    assert (again["computed"], again["cached"]) == (0, 2)


def test_ship_inputs_ports_with_a_placement_file(cluster, client_dir):
    """ports with the trial and a --placement file only the client sees:
    shipped, the files of the inline run (reports less their provenance)."""
    address, wdir = cluster
    grid = ["--elevation-deg", "0,30", "--azimuth-deg", "0", "--tilt-deg", "0"]
    grid_kw = dict(elevation_deg=[0, 30], azimuth_deg=[0], tilt_deg=[0], scheduler="inline",
                   progress=False)
    rtwin.batch.ports(["trials/a.csv"], "first", cache="c0", **grid_kw)
    shutil.copy(client_dir / "first" / "placement_best.json", client_dir / "place.json")
    args = ["ports", "/proc/self/cwd/trials/a.csv", *grid, "--placement",
            "/proc/self/cwd/place.json"]
    r = batch(*args, "--scheduler", address, "--ship-inputs", "--cache", "/proc/self/cwd/c1",
              "--out", "shipped", cwd=client_dir)
    assert r.returncode == 0, r.stderr
    assert "batch: 2 tasks computed, 0 from the cache" in r.stdout
    rtwin.batch.ports([args[1]], "inline", cache="c2", placement=args[-1], **grid_kw)
    names = sorted(os.listdir(client_dir / "inline"))
    assert names == sorted(os.listdir(client_dir / "shipped"))
    for name in names:
        a, b = client_dir / "shipped" / name, client_dir / "inline" / name
        if name.endswith(".json"):
            assert load_report(a) == load_report(b), name
        else:
            assert a.read_text() == b.read_text(), name
    assert not os.listdir(wdir)


def test_ship_inputs_api_teleop_sweep_and_bundled_model(cluster, tmp_path, monkeypatch):
    """A job without input files (teleop-sweep) and one with a bundled model
    (calibration-mc: the client's rtwin.MJCF_DIR is a copy elsewhere, the
    workers find the model in their own) through the API's client=, shipped
    and not: the same results as inline; a worker that lacks the bundled
    model is named."""
    address, _ = cluster
    from distributed import Client
    kw = dict(arch=("perr",), kp=(0.3, 1.0), kd=(0.01,), kf=(0.5,), progress=False)
    # /proc/self/cwd/mjcf: this process's copy, not there for the workers.
    shutil.copytree(rtwin.MJCF_DIR, tmp_path / "mjcf")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(rtwin, "MJCF_DIR", "/proc/self/cwd/mjcf")
    with Client(address, timeout="30s") as client:
        shipped = rtwin.batch.teleop_sweep(tmp_path / "s", client=client, ship_inputs=True,
                                           cache=tmp_path / "cs", **kw)
        cal = rtwin.batch.calibration_mc([3], tmp_path / "m", samples=60, client=client,
                                         cache=tmp_path / "cm", progress=False)
    inline = rtwin.batch.teleop_sweep(tmp_path / "i", scheduler="inline", cache=tmp_path / "ci",
                                      **kw)
    assert shipped["computed"] == 2 and shipped["sweep"] == inline["sweep"]
    assert sorted(os.listdir(tmp_path / "cs" / "teleop-sweep")) == \
        sorted(os.listdir(tmp_path / "ci" / "teleop-sweep"))
    ref = rtwin.batch.calibration_mc([3], tmp_path / "mi", samples=60, scheduler="inline",
                                     cache=tmp_path / "cmi", progress=False)
    assert cal["trials"] == ref["trials"]
    monkeypatch.setattr(rtwin, "MJCF_DIR", str(tmp_path / "mjcf"))
    with open(tmp_path / "mjcf" / "rtw_arm.xml", "a") as f:
        f.write("<!-- another model -->\n")
    with Client(address, timeout="30s") as client, pytest.raises(
            rtwin.batch.WorkerInputError,
            match=r"^worker tcp://127.0.0.1:\d+ \(name w[01]\): the input .*/rtw_arm.xml differs "
                  r"from the client's .*a bundled model file \(rtw_arm.xml\)"):
        rtwin.batch.calibration_mc([4], tmp_path / "m2", samples=60, client=client,
                                   cache=tmp_path / "cm", progress=False)


def test_map_paths_and_a_damaged_shipment(tmp_path):
    m = {"/c/a.csv": "/w/x/a.csv"}
    assert rtwin.batch.map_paths(["/c/a.csv", ("/c/a.csv", 1), {"k": "/c/a.csv"}, "/c/b"], m) == \
        ["/w/x/a.csv", ("/w/x/a.csv", 1), {"k": "/w/x/a.csv"}, "/c/b"]
    p = tmp_path / "t.csv"
    p.write_bytes(b"abc")
    digest = rtwin.batch._file_digest(str(p))
    (f,) = rtwin.batch.input_files([str(p)], {str(p): digest}, ship=True)
    assert f.data == b"abc"
    f.data = b"abd"  # damaged on the way
    with pytest.raises(rtwin.batch.WorkerInputError,
                       match=f"^this process: the shipped input {p} arrived damaged"):
        rtwin.batch.run_task(print, (), [f], None, True)
    # Changed between the hash and the read on the client: an input error.
    p.write_bytes(b"xyz")
    with pytest.raises(rtwin.InputError, match="changed while the batch started"):
        rtwin.batch.input_files([str(p)], {str(p): digest}, ship=True)


def test_a_relative_input_missing_on_the_client_is_exit_2(tmp_path):
    r = batch("replay", "trials/none.csv", "--scheduler", "inline", "--cache", "c", "--out", "o",
              "--no-plots", cwd=tmp_path)
    assert r.returncode == 2
    assert f"{tmp_path}/trials/none.csv: cannot open the trial file" in r.stderr, r.stderr


# ---------------------------------------------------------------------------
# The dask-jobqueue Slurm example (examples/dask/): no Slurm here, so the
# cluster is built (its scheduler runs in this process) and its job script
# checked; nothing is submitted.

EXAMPLE = os.path.join(SOURCE_DIR, "examples", "dask")


def test_slurm_example_builds_the_job_script():
    pytest.importorskip("dask_jobqueue")
    sys.path.insert(0, EXAMPLE)
    try:
        import slurm_batch
    finally:
        sys.path.remove(EXAMPLE)
    config = os.path.join(EXAMPLE, "slurm.yaml")
    kwargs = slurm_batch.load_config(config)
    assert {"cores", "memory", "walltime", "python", "job_script_prologue"} <= set(kwargs)
    with slurm_batch.make_cluster(config, scheduler_options={"host": "127.0.0.1",
                                                             "dashboard_address": "127.0.0.1:0"}) as c:
        script = c.job_script()
    lines = script.splitlines()
    for directive in ("#SBATCH -J rtwin-worker", "#SBATCH -p normal", "#SBATCH --cpus-per-task=1",
                      "#SBATCH --mem=4G", "#SBATCH -t 02:00:00",
                      "#SBATCH --output=rtwin-worker-%j.log"):
        assert directive in lines, script
    assert "source /shared/rtwin/.venv/bin/activate" in lines
    worker = lines[-1]
    assert worker.startswith("/shared/rtwin/.venv/bin/python -m distributed.cli.dask_worker "
                             "tcp://127.0.0.1:"), worker
    assert "--nthreads 1" in worker and "--local-directory $TMPDIR" in worker


def test_slurm_example_dry_run_prints_it():
    pytest.importorskip("dask_jobqueue")
    r = subprocess.run([sys.executable, os.path.join(EXAMPLE, "slurm_batch.py"), "--dry-run"],
                       capture_output=True, text=True, env=python_env(), timeout=120,
                       stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("#!/usr/bin/env bash\n") and "#SBATCH -t 02:00:00" in r.stdout
    bad = subprocess.run([sys.executable, os.path.join(EXAMPLE, "slurm_batch.py"), "--jobs", "0"],
                         capture_output=True, text=True, env=python_env(), timeout=120,
                         stdin=subprocess.DEVNULL)
    assert bad.returncode == 2 and "--jobs: must be in [1, 1000] (got 0)" in bad.stderr
