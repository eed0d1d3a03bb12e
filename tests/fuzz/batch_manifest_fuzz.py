"""Fuzz target of rtwin.batch.verify_entry, the reader of the batch cache's
manifests (tests/fuzz/README.md), with atheris (libFuzzer for Python).

Each input is a manifest: its first byte picks a folder entry (a replay
shard, `.rtwin-entry.json` inside) or a file entry (`<key>.json` with
`<key>.json.manifest.json` beside), the rest is the manifest's bytes.
verify_entry must return (bool, str) and never raise, never read a file
outside the entry (a file beside it has the size and sha256 a manifest could
name through '../'), and accept only a manifest that names exactly the
entry's files.

    PYTHONPATH=build/python .venv/bin/python tests/fuzz/batch_manifest_fuzz.py \
        -max_total_time=600 [CORPUS_DIR]

Without a corpus folder, a seed corpus (valid manifests of both entries) is
made in a temporary folder. libFuzzer options (-runs=N, -max_len=N) pass
through.
"""

import hashlib
import json
import os
import shutil
import sys
import tempfile

import atheris

with atheris.instrument_imports(include=["rtwin.batch"]):
    import rtwin.batch

# libFuzzer ends the process without Python's atexit: each run drops the
# folders of runs that are gone, by their pid.
_PREFIX = "rtwin-manifest-fuzz-"
ROOT = os.path.join(os.path.realpath(tempfile.gettempdir()), f"{_PREFIX}{os.getpid()}")


def _drop_stale():
    base = os.path.dirname(ROOT)
    for name in os.listdir(base):
        pid = name[len(_PREFIX):]
        if name.startswith(_PREFIX) and pid.isdigit():
            try:
                os.kill(int(pid), 0)
            except ProcessLookupError:
                shutil.rmtree(os.path.join(base, name), ignore_errors=True)
            except PermissionError:  # another user's live process
                pass
KEY = "0123456789abcdef0123456789abcdef"
FILES = {"report.json": b'{"schema": "rtwin.replay.report/1"}\n',
         "joints_left.csv": b"t,q1\n0,0.5\n", ".rtwin-output": b"marker\n"}
FOLDER = os.path.join(ROOT, "cache", "replay", KEY)
FILE = os.path.join(ROOT, "cache", "ports", KEY + ".json")
OUTSIDE = os.path.join(ROOT, "cache", "replay", "joints_left.csv")  # a '../' target


def _setup():
    _drop_stale()
    shutil.rmtree(ROOT, ignore_errors=True)
    os.makedirs(FOLDER)
    os.makedirs(os.path.dirname(FILE))
    for name, data in FILES.items():
        with open(os.path.join(FOLDER, name), "wb") as f:
            f.write(data)
    with open(OUTSIDE, "wb") as f:
        f.write(FILES["joints_left.csv"])
    with open(FILE, "wb") as f:
        f.write(FILES["report.json"])


def _record(name, data):
    return {"path": name, "size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _seeds():
    folder = {"cache_format": rtwin.batch.CACHE_FORMAT, "key": KEY,
              "files": [_record(n, d) for n, d in sorted(FILES.items())]}
    file = {"cache_format": rtwin.batch.CACHE_FORMAT, "key": KEY,
            "files": [_record(os.path.basename(FILE), FILES["report.json"])]}
    dotdot = json.loads(json.dumps(folder))
    dotdot["files"][1]["path"] = "../joints_left.csv"
    return [b"\0" + json.dumps(folder).encode(), b"\1" + json.dumps(file).encode(),
            b"\0" + json.dumps(dotdot).encode(), b"\1{}", b"\0[]"]


_digest = rtwin.batch._file_digest


def _guarded_digest(path):
    """verify_entry hashes only files of the entry under test."""
    real = os.path.realpath(path)
    assert real == FILE or real.startswith(FOLDER + os.sep), f"read outside the entry: {path}"
    return _digest(path)


rtwin.batch._file_digest = _guarded_digest


def TestOneInput(data):
    if not data:
        return
    folder = data[0] % 2 == 0
    entry = FOLDER if folder else FILE
    manifest = (os.path.join(FOLDER, rtwin.batch.ENTRY_MANIFEST) if folder
                else FILE + rtwin.batch.FILE_MANIFEST)
    with open(manifest, "wb") as f:
        f.write(data[1:])
    ok, why = rtwin.batch.verify_entry(entry)
    assert isinstance(ok, bool) and isinstance(why, str), (ok, why)
    assert ok == (why == ""), (ok, why)
    if ok:  # then the manifest names exactly the entry's files, with their sizes
        names = sorted(FILES) if folder else [os.path.basename(FILE)]
        listed = sorted(r["path"] for r in json.loads(data[1:])["files"])
        assert listed == names, listed


def main():
    _setup()
    argv = list(sys.argv)
    if not any(not a.startswith("-") for a in argv[1:]):
        corpus = os.path.join(ROOT, "corpus")
        os.makedirs(corpus)
        for i, seed in enumerate(_seeds()):
            with open(os.path.join(corpus, f"seed{i}"), "wb") as f:
                f.write(seed)
        argv.append(corpus)
    atheris.Setup(argv, TestOneInput)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
