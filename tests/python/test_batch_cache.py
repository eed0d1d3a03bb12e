"""rtwin.batch trusts no cache entry it has not verified, and no scheduler
address that does not answer (regressions: a truncated, edited or missing
joints file in a cached replay shard was reused and the merged result
differed from a clean run; a damaged report.json made the batch fail; a
server that accepted the connection and never answered hung the batch)."""

import contextlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time

import pytest

import rtwin
import rtwin.batch
from conftest import SOURCE_DIR, load_report, python_env

OUTPUTS = ("report.json", "joints_left.csv", "joints_right.csv")
# The manifests' names (docs/python.md): inside a folder entry, beside a file entry.
MANIFEST = ".rtwin-entry.json"
FILE_MANIFEST = ".manifest.json"
DAMAGED = re.compile(r"^rtwin\.batch: cache entry (\S+) is damaged \((.*)\); recomputing$", re.M)


def outputs(folder):
    """The output files' bytes; a JSON report's content less its provenance
    (the time differs from run to run)."""
    return {n: load_report(folder / n) if n.endswith(".json") else (folder / n).read_bytes()
            for n in OUTPUTS}


@pytest.fixture(scope="module")
def clean(tmp_path_factory, synth_trials):
    """A clean two-trial batch: its trials, cache and merged outputs."""
    d = tmp_path_factory.mktemp("clean")
    trials = synth_trials[:2]
    r = rtwin.batch.replay(trials, d / "out", scheduler="inline", cache=d / "cache",
                           progress=False)
    assert r["computed"] == 2
    return trials, d / "cache", outputs(d / "out"), r["shards"]


def rerun(clean, tmp_path, damage):
    """Copies the clean cache, damages shard 0 with damage(entry folder), runs
    the batch again; returns (result, stderr lines naming damaged entries)."""
    trials, cache, _, shards = clean
    mine = tmp_path / "cache"
    shutil.copytree(cache, mine)
    entry = mine / "replay" / os.path.basename(shards[0])
    damage(entry)
    err = tmp_path / "stderr"
    with open(err, "w") as f, contextlib.redirect_stderr(f):
        r = rtwin.batch.replay(trials, tmp_path / "out", scheduler="inline", cache=mine,
                               progress=False)
    return r, entry, DAMAGED.findall(err.read_text())


def truncate(name, size=1000):
    def damage(entry):
        with open(entry / name, "r+b") as f:
            f.truncate(size)
    return damage


def flip_digit(path):
    """One digit changed in the middle of the file: the same size."""
    data = bytearray(path.read_bytes())
    i = next(i for i in range(len(data) // 2, len(data)) if chr(data[i]).isdigit())
    data[i] = ord("7") if data[i] != ord("7") else ord("3")
    path.write_bytes(bytes(data))


def edit_byte(name):
    return lambda entry: flip_digit(entry / name)


def delete(name):
    return lambda entry: (entry / name).unlink()


def write(name, text):
    return lambda entry: (entry / name).write_text(text)


def manifest_edit(change):
    """The entry's manifest rewritten by change(manifest dict)."""
    def damage(entry):
        path = entry / MANIFEST
        m = json.loads(path.read_text())
        change(m)
        path.write_text(json.dumps(m))
    return damage


def set_file(field, value, index=1):
    return manifest_edit(lambda m: m["files"][index].__setitem__(field, value))


@pytest.mark.parametrize("damage, reason", [
    (truncate("joints_left.csv"), r"joints_left\.csv: size 1000, manifest says \d+"),
    (edit_byte("joints_left.csv"), r"joints_left\.csv: contents differ from the manifest"),
    (delete("joints_right.csv"), r"joints_right\.csv: missing"),
    (write("notes.txt", "a file of someone else"), r"notes\.txt: not in the manifest"),
    (write("report.json", '{"schema": "rtwin.replay.report/1", "arms": '),
     r"report\.json: size \d+, manifest says \d+"),
    (edit_byte("report.json"), r"report\.json: contents differ from the manifest"),
    (delete(MANIFEST), r"no manifest"),
    (write(MANIFEST, '{"cache_format": 2, "files": [{"pa'),
     r"manifest: not valid JSON"),
    (write(MANIFEST, "[" * 100000), r"manifest: not valid JSON"),
    (write(MANIFEST, '{"cache_format": ' + "9" * 5000 + "}"),
     r"manifest: not valid JSON"),
    (write(MANIFEST, "[]"), r"manifest: not a JSON object"),
    (manifest_edit(lambda m: m.__setitem__("cache_format", 1)), r"manifest: cache format 1"),
    (manifest_edit(lambda m: m.__setitem__("key", "0" * 32)), r"manifest: of another task key"),
    (manifest_edit(lambda m: m.__setitem__("files", {})), r"manifest: 'files' is not a list"),
    (set_file("path", "../other/joints_left.csv"), r"manifest: bad file path"),
    (set_file("path", "/etc/passwd"), r"manifest: bad file path"),
    (set_file("path", "./joints_left.csv"), r"manifest: bad file path"),
    (set_file("path", 7), r"manifest: bad file path"),
    (set_file("size", 10 ** 30), r"manifest: joints_left\.csv: bad size"),
    (set_file("size", -1), r"manifest: joints_left\.csv: bad size"),
    (set_file("size", True), r"manifest: joints_left\.csv: bad size"),
    (set_file("size", 1.5), r"manifest: joints_left\.csv: bad size"),
    (set_file("sha256", "xyz"), r"manifest: joints_left\.csv: bad sha256"),
    (set_file("sha256", "0" * 64), r"joints_left\.csv: contents differ from the manifest"),
], ids=["truncated", "edited", "deleted", "extra", "report-cut", "report-edited",
        "no-manifest", "manifest-cut", "manifest-deep", "manifest-digits", "manifest-list",
        "old-format", "other-key", "files-not-list", "dotdot", "absolute", "dot", "path-int",
        "size-huge", "size-negative", "size-bool", "size-float", "sha-bad", "sha-other"])
def test_damaged_replay_entry_is_recomputed(clean, tmp_path, damage, reason):
    r, entry, lines = rerun(clean, tmp_path, damage)
    assert outputs(tmp_path / "out") == clean[2]
    assert len(lines) == 1, lines
    assert lines[0][0] == f"replay/{entry.name}"
    assert re.match(reason, lines[0][1]), lines[0][1]
    assert (r["computed"], r["cached"], r["recomputed"]) == (1, 1, 1)
    assert rtwin.batch.verify_entry(entry) == (True, "")


def test_clean_entries_are_reused_silently(clean, tmp_path):
    r, _, lines = rerun(clean, tmp_path, lambda entry: None)
    assert outputs(tmp_path / "out") == clean[2]
    assert lines == []
    assert (r["computed"], r["cached"], r["recomputed"]) == (0, 2, 0)


def test_manifest_paths_never_lead_outside_the_entry(clean, tmp_path):
    """A manifest naming a file outside its entry, with that file's true size
    and sha256, is still a bad entry."""
    _, cache, _, shards = clean
    mine = tmp_path / "cache"
    shutil.copytree(cache, mine)
    entry = mine / "replay" / os.path.basename(shards[0])
    outside = mine / "replay" / "outside.csv"
    shutil.move(entry / "joints_left.csv", outside)
    m = json.loads((entry / MANIFEST).read_text())
    for f in m["files"]:
        if f["path"] == "joints_left.csv":
            f["path"] = "../outside.csv"
    (entry / MANIFEST).write_text(json.dumps(m))
    ok, why = rtwin.batch.verify_entry(entry)
    assert not ok and why.startswith("manifest: bad file path")


def test_manifest_fuzz_target_runs(tmp_path):
    """tests/fuzz/batch_manifest_fuzz.py, a few thousand inputs (where atheris
    is installed: scripts/install_deps.sh)."""
    pytest.importorskip("atheris")
    target = os.path.join(SOURCE_DIR, "tests", "fuzz", "batch_manifest_fuzz.py")
    r = subprocess.run([sys.executable, target, "-runs=3000", "-max_len=2048"],
                       capture_output=True, text=True, env=python_env(), cwd=tmp_path,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Done 3000 runs" in r.stderr, r.stderr[-3000:]


def test_verify_entry_never_raises(tmp_path):
    assert rtwin.batch.verify_entry(tmp_path / "nothing") == (False, "nothing: missing")
    (tmp_path / "a.json").write_text("{}\n")
    assert rtwin.batch.verify_entry(tmp_path / "a.json")[1].startswith("no manifest")
    fmt = str(rtwin.batch.CACHE_FORMAT).encode()
    for text in (b"", b"\xff\xfe", b"null", b'{"cache_format": ' + fmt + b', "key": "a", "files": [1]}',
                 b'{"cache_format": ' + fmt + b', "key": "a", "files": [{"path": "a.json", "size": 1e400,'
                 b' "sha256": ""}]}', b'{"cache_format": NaN}', b'{"a": ' * 50000):
        (tmp_path / "a.json.manifest.json").write_bytes(text)
        ok, why = rtwin.batch.verify_entry(tmp_path / "a.json")
        assert not ok and why.startswith("manifest"), (text, why)
    os.mkfifo(tmp_path / "a.json.manifest.json.fifo")
    os.replace(tmp_path / "a.json.manifest.json.fifo", tmp_path / "a.json.manifest.json")
    assert rtwin.batch.verify_entry(tmp_path / "a.json") == (
        False, "manifest: not a regular file")


FILE_DAMAGE = {
    "truncated": lambda p: p.write_bytes(p.read_bytes()[:100]),
    "edited": flip_digit,
    "deleted": lambda p: p.unlink(),
    "no-manifest": lambda p: os.unlink(str(p) + FILE_MANIFEST),
}


@pytest.mark.parametrize("how", sorted(FILE_DAMAGE))
def test_damaged_file_entry_is_recomputed(tmp_path, how, capfd):
    """A file entry (calibration-mc, as ports and teleop-sweep) and its manifest."""
    first = rtwin.batch.calibration_mc([1, 2], tmp_path / "a", samples=150, scheduler="inline",
                                       cache=tmp_path / "cache", progress=False)
    entries = sorted((tmp_path / "cache" / "calibration-mc").glob("*.json"))
    entries = [e for e in entries if not e.name.endswith(FILE_MANIFEST)]
    assert len(entries) == 2
    FILE_DAMAGE[how](entries[0])
    capfd.readouterr()
    again = rtwin.batch.calibration_mc([1, 2], tmp_path / "b", samples=150, scheduler="inline",
                                       cache=tmp_path / "cache", progress=False)
    lines = DAMAGED.findall(capfd.readouterr().err)
    assert again["trials"] == first["trials"]
    assert (tmp_path / "b" / "trials.json").read_bytes() == (tmp_path / "a" / "trials.json").read_bytes()
    assert load_report(tmp_path / "b" / "summary.json") == load_report(tmp_path / "a" / "summary.json")
    assert [e for e, _ in lines] == [f"calibration-mc/{entries[0].name}"], lines
    assert (again["computed"], again["cached"], again["recomputed"]) == (1, 1, 1)
    assert rtwin.batch.verify_entry(entries[0]) == (True, "")


def test_damaged_entry_through_a_local_cluster(clean, tmp_path, capfd):
    """The same through Dask (the task on a worker writes the entry)."""
    trials, cache, expected, shards = clean
    mine = tmp_path / "cache"
    shutil.copytree(cache, mine)
    entry = mine / "replay" / os.path.basename(shards[1])
    truncate("joints_right.csv", 10)(entry)
    r = rtwin.batch.replay(trials, tmp_path / "out", workers=1, cache=mine, progress=False)
    assert outputs(tmp_path / "out") == expected
    assert f"cache entry replay/{entry.name} is damaged (joints_right.csv: size 10" in \
        capfd.readouterr().err
    assert (r["computed"], r["cached"], r["recomputed"]) == (1, 1, 1)


# ---------------------------------------------------------------------------
# Schedulers that are not there, or are not Dask

TIMEOUT = 2.0  # s, --scheduler-timeout of these tests
SLACK = 3.0  # s, the probe's own guard (1 s) and a loaded machine


@contextlib.contextmanager
def tcp_server(answer=None):
    """A TCP server on 127.0.0.1 that accepts and keeps every connection,
    sending `answer` (bytes) or nothing; yields its tcp:// address."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(16)
    server.settimeout(0.05)  # accept() wakes to see `stop`
    conns, stop = [], threading.Event()

    def serve():
        while not stop.is_set():
            try:
                c, _ = server.accept()
            except socket.timeout:
                continue
            conns.append(c)
            if answer:
                c.sendall(answer)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(timeout=5)
        server.close()
        for c in conns:
            c.close()


@contextlib.contextmanager
def closed_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    s.close()  # nothing listens there now
    yield address


SCHEDULERS = {
    "closed-port": (closed_port, r"no Dask scheduler within 2 s \(connection refused\)"),
    "silent": (tcp_server, r"accepted the connection but did not answer as a Dask scheduler "
                           r"within 2 s"),
    "garbage": (lambda: tcp_server(b"HTTP/1.1 400 Bad Request\r\n\r\n"),
                r"not a Dask scheduler \(the handshake failed"),
}


@pytest.mark.parametrize("kind", sorted(SCHEDULERS))
def test_dead_or_foreign_scheduler_fails_within_the_timeout(tmp_path, kind):
    server, message = SCHEDULERS[kind]
    with server() as address:
        start = time.monotonic()
        with pytest.raises(rtwin.batch.SchedulerError) as e:
            rtwin.batch.calibration_mc([1], tmp_path / "out", samples=150, scheduler=address,
                                       scheduler_timeout=TIMEOUT, cache=tmp_path / "cache",
                                       progress=False)
        elapsed = time.monotonic() - start
    assert str(e.value).startswith(f"scheduler {address}: "), e.value
    assert re.search(message, str(e.value)), e.value
    assert elapsed < TIMEOUT + SLACK, elapsed
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", sorted(SCHEDULERS))
def test_dead_or_foreign_scheduler_cli_exits_1(tmp_path, kind):
    server, message = SCHEDULERS[kind]
    with server() as address:
        r = subprocess.run([sys.executable, "-m", "rtwin.batch", "teleop-sweep", "--arch", "perr",
                            "--kp", "1", "--kd", "0.01", "--kf", "1", "--scheduler", address,
                            "--scheduler-timeout", str(TIMEOUT), "--cache",
                            str(tmp_path / "cache"), "--out", str(tmp_path / "out"),
                            "--no-progress"], capture_output=True, text=True, env=python_env(),
                           timeout=120)
    assert r.returncode == 1, r.stderr
    assert re.search(f"^rtwin\\.batch: error: scheduler {address}: {message}", r.stderr, re.M), \
        r.stderr
    assert not (tmp_path / "out").exists()


def test_default_timeout_is_stated():
    assert rtwin.batch.SCHEDULER_TIMEOUT == 20.0
    r = subprocess.run([sys.executable, "-m", "rtwin.batch", "replay", "--help"],
                       capture_output=True, text=True, env=python_env(), timeout=60)
    assert "--scheduler-timeout" in r.stdout and "(default 20)" in r.stdout, r.stdout


@pytest.mark.parametrize("args, message", [
    (["--scheduler", "dask-host"], "--scheduler: expected 'local', 'inline' or tcp://HOST:PORT"),
    (["--scheduler", "tcp://127.0.0.1"], "--scheduler: expected"),
    (["--scheduler", "tcp://127.0.0.1:99999"], "--scheduler: expected"),
    (["--scheduler", "tcp://127.0.0.1:port"], "--scheduler: expected"),
    (["--scheduler", "http://127.0.0.1:8786"], "--scheduler: expected"),
    (["--scheduler-timeout", "0"], "--scheduler-timeout: must be in [1, 600] s"),
    (["--scheduler-timeout", "1e9"], "--scheduler-timeout: must be in [1, 600] s"),
    (["--scheduler-timeout", "nan"], "--scheduler-timeout: must be a finite number"),
])
def test_bad_scheduler_options_exit_2(tmp_path, args, message):
    r = subprocess.run([sys.executable, "-m", "rtwin.batch", "calibration-mc", "--seeds", "1",
                        *args, "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out"),
                        "--no-progress"], capture_output=True, text=True, env=python_env(),
                       timeout=60)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
