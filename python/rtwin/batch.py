"""Batch runs of rtwin on Dask (docs/python.md).

One Dask task per trial (replay), per port-grid elevation (ports), per gain
point (teleop-sweep), per seed (calibration-mc) or per palpation run
(subject, sample, trial) of every controller (teleop-compare); every
finished task's result is stored on disk under a key of its inputs (the file
contents, the settings, the rtwin version), so a batch that was interrupted
resumes where it stopped, and a repeated batch recomputes nothing. Each cache
entry carries a manifest of its files (sizes, sha256), checked before the entry
is reused: a damaged entry is recomputed, with a line on stderr. The results
are merged by rtwin's own merge code (``rtwin replay-merge``), so the output
folder holds what ``rtwin replay TRIAL... --out DIR`` writes.

Command line::

    python -m rtwin.batch replay TRIAL... --out DIR [--placement P]
        [--scheduler local|tcp://HOST:PORT|inline] [--scheduler-timeout S]
        [--workers N] [--cache DIR] [--ship-inputs]
    python -m rtwin.batch ports TRIAL... --out DIR [grid options]
    python -m rtwin.batch teleop-sweep --arch perr,kff,pff --kp 0.1,0.3,1 \
        --kd 0.001,0.01 --kf 0.1,0.5,1 [--alpha 0.25,0.5] --out DIR
    python -m rtwin.batch calibration-mc --seeds 1:100 --out DIR
    python -m rtwin.batch teleop-compare --subjects 3 --trials 20 [--task tap] --out DIR

``--scheduler local`` (the default) starts a ``distributed.LocalCluster`` with
one single-threaded worker process per core; an address connects to a running
scheduler (``dask scheduler``, dask-jobqueue, ...), which must answer within
``--scheduler-timeout`` seconds (20; exit 1 otherwise); ``inline`` runs the tasks
one after the other in this process, without Dask (the single-process run).

Paths are made absolute on the client. By default the workers read the
inputs and the cache at those paths (a shared file system), each task
checking its inputs' SHA-256 on its worker first (WorkerInputError naming
the worker and the path); ``--ship-inputs`` sends the inputs by content and
brings the results back into the client's cache (no shared file system),
under the same keys (see run_task).
"""

import argparse
import asyncio
import concurrent.futures
import contextlib
import hashlib
import json
import logging
import math
import os
import re
import shutil
import socket
import stat
import sys
import tempfile
import threading
import time
import urllib.parse

import rtwin

#: Bumped when the meaning or the layout of a cached result changes (2: every
#: entry has a manifest of its files, checked before the entry is reused; 3:
#: replay shards hold needed_ranges and winding, which the merge reads; 4:
#: replay shards and calibration trials hold their units maps).
CACHE_FORMAT = 4

#: The manifest inside a folder entry; a file entry's is the file's path + FILE_MANIFEST.
ENTRY_MANIFEST = ".rtwin-entry.json"
FILE_MANIFEST = ".manifest.json"

# Bounds of what verify_entry reads: the manifests we write are a few hundred
# bytes and an entry holds a handful of files.
_MANIFEST_MAX_BYTES = 1 << 20
_ENTRY_MAX_FILES = 10000
_ENTRY_MAX_FILE_BYTES = 1 << 50
_SHA256_HEX = re.compile(r"[0-9a-f]{64}")

_REPLAY_DEFAULTS = dict(geometry=None, placement=None, limits="", format="auto", rate=0.0,
                        exact_legs=False, singular_deg=10.0, idle_speed=0.0, idle_angular=0.2,
                        idle_min_time=1.0)


def default_cache_dir():
    """$RTWIN_CACHE, else ~/.cache/rtwin/batch."""
    return os.environ.get("RTWIN_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "rtwin", "batch")


def cache_dir(cache=None):
    """The cache folder of a batch, absolute (resolved on the client): `cache`,
    else default_cache_dir()."""
    return os.path.abspath(os.fspath(cache or default_cache_dir()))


# ---------------------------------------------------------------------------
# Keys of inputs


def _file_digest(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _file_digests(paths):
    """{path: sha256} of many files, hashed on a few threads (hashlib releases
    the GIL): the digests are the serial start of every batch."""
    paths = sorted(set(paths))
    if len(paths) < 2:
        return {p: _file_digest(p) for p in paths}
    with concurrent.futures.ThreadPoolExecutor(min(len(paths), os.cpu_count() or 1)) as pool:
        return dict(zip(paths, pool.map(_file_digest, paths)))


def _trial_files(path, fmt):
    """The files one trial reads: a d-lfd pair is two."""
    files = [path]
    name = os.path.basename(path)
    if (fmt == "dlfd" or (fmt == "auto" and name.startswith(("Arm1_", "Arm2_")))):
        other = ("Arm2_" if name.startswith("Arm1_") else "Arm1_") + name[5:]
        partner = os.path.join(os.path.dirname(path), other)
        if os.path.exists(partner):
            files.append(partner)
    return files


def _settings_key(settings):
    """The settings as JSON-able values, file arguments by their contents."""
    out = {}
    for k, v in sorted(settings.items()):
        if k == "sim_scene" and v:
            v = {"path": str(v), "sha256": _file_digest(str(v))}
        elif k in ("geometry", "placement") and v is not None:
            if isinstance(v, rtwin.Geometry):
                v = {"geometry": v.to_json()}
            elif isinstance(v, dict):
                v = {"json": v}
            else:
                v = {"path": str(v), "sha256": _file_digest(str(v))}
        out[k] = v
    return out


def _absolute_settings(settings):
    """Replay settings with their file arguments (placement, geometry,
    sim_scene given as paths) made absolute on the client."""
    out = dict(settings)
    for k in ("geometry", "placement", "sim_scene"):
        if isinstance(out.get(k), (str, os.PathLike)) and out[k] != "":
            out[k] = _absolute(out[k])
    return out


def _settings_inputs(settings, ship=False):
    """InputFile of the files the replay settings name: placement and
    geometry JSON (shipped with `ship`), the --sim scene (an MJCF includes
    other files: checked on the worker, never shipped)."""
    out = []
    for k in ("geometry", "placement", "sim_scene"):
        v = settings.get(k)
        if isinstance(v, str) and v:
            out += input_files([v], {v: _file_digest(v)}, ship and k != "sim_scene")
    return out


def task_key(kind, payload):
    """sha256 of a task's inputs: kind, rtwin and cache versions, payload."""
    text = json.dumps({"kind": kind, "rtwin": rtwin.__version__, "cache": CACHE_FORMAT,
                       "payload": payload}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


# ---------------------------------------------------------------------------
# Cache entries: each one carries a manifest of its files (relative path, size,
# sha256) written last, so that a truncated, edited, missing or extra file, or
# an entry of another format, is found before the entry is reused.


def _manifest_path(path):
    """The manifest of the entry at `path` (a folder or a file)."""
    if os.path.isdir(path) and not os.path.islink(path):
        return os.path.join(path, ENTRY_MANIFEST)
    return path + FILE_MANIFEST


def _entry_key(path):
    """The task key an entry is stored under: its name without '.json'."""
    name = os.path.basename(os.path.normpath(path))
    return name[:-5] if name.endswith(".json") else name


def _entry_files(root):
    """{relative POSIX path: size} of the regular files under the folder `root`
    (its manifest left out); ValueError naming anything else found there."""
    files = {}
    for d, dirs, names in os.walk(root):
        for n in dirs + names:
            full = os.path.join(d, n)
            rel = os.path.relpath(full, root).replace(os.sep, "/")
            st = os.lstat(full)
            if stat.S_ISDIR(st.st_mode):
                continue
            if not stat.S_ISREG(st.st_mode):
                raise ValueError(f"{rel}: not a regular file")
            if rel != ENTRY_MANIFEST:
                files[rel] = st.st_size
            if len(files) > _ENTRY_MAX_FILES:
                raise ValueError(f"more than {_ENTRY_MAX_FILES} files")
    return files


def _write_manifest(path, key):
    """Writes the manifest of the entry at `path` (a folder, or a file): every
    file's relative path, size and sha256, the cache format and the task key;
    through a temporary file and a rename."""
    if os.path.isdir(path):
        root, sizes = path, _entry_files(path)
    else:
        root, sizes = os.path.dirname(path), {os.path.basename(path): os.path.getsize(path)}
    files = [{"path": rel, "size": size, "sha256": _file_digest(os.path.join(root, rel))}
             for rel, size in sorted(sizes.items())]
    _write_json({"cache_format": CACHE_FORMAT, "key": key, "files": files},
                _manifest_path(path))


def _safe_relpath(p):
    """Whether `p` is a plain relative path inside an entry (no '..', not
    absolute, no empty or '.' part): a manifest never leads outside it."""
    if not isinstance(p, str) or not p or len(p) > 4096 or "\\" in p or "\0" in p:
        return False
    return all(part not in ("", ".", "..") for part in p.split("/"))


def _read_manifest(mpath, key):
    """The manifest's file list [(path, size, sha256)], or (None, why)."""
    try:
        st = os.lstat(mpath)
    except FileNotFoundError:
        return None, "no manifest (an entry of an older rtwin, or cut short)"
    except OSError as e:
        return None, f"manifest: {e.strerror or e}"
    if not stat.S_ISREG(st.st_mode):
        return None, "manifest: not a regular file"
    if st.st_size > _MANIFEST_MAX_BYTES:
        return None, f"manifest: {st.st_size} bytes, more than {_MANIFEST_MAX_BYTES}"
    try:
        with open(mpath, "rb") as f:
            m = json.loads(f.read(_MANIFEST_MAX_BYTES + 1).decode("utf-8"))
    except OSError as e:
        return None, f"manifest: {e.strerror or e}"
    except (ValueError, RecursionError):  # bad JSON or UTF-8, too deep, too many digits
        return None, "manifest: not valid JSON"
    if not isinstance(m, dict):
        return None, "manifest: not a JSON object"
    fmt = m.get("cache_format")
    if type(fmt) is not int or fmt != CACHE_FORMAT:
        return None, f"manifest: cache format {fmt!r:.40}, expected {CACHE_FORMAT}"
    if m.get("key") != key:
        return None, "manifest: of another task key"
    files = m.get("files")
    if not isinstance(files, list) or len(files) > _ENTRY_MAX_FILES:
        return None, "manifest: 'files' is not a list of files"
    out, seen = [], set()
    for item in files:
        if not isinstance(item, dict):
            return None, "manifest: a file record is not an object"
        p, size, digest = item.get("path"), item.get("size"), item.get("sha256")
        if not _safe_relpath(p) or p == ENTRY_MANIFEST or p in seen:
            return None, f"manifest: bad file path {p!r:.80}"
        if type(size) is not int or not 0 <= size <= _ENTRY_MAX_FILE_BYTES:
            return None, f"manifest: {p}: bad size {size!r:.40}"
        if not isinstance(digest, str) or not _SHA256_HEX.fullmatch(digest):
            return None, f"manifest: {p}: bad sha256"
        seen.add(p)
        out.append((p, size, digest))
    return out, ""


def verify_entry(path):
    """Checks the cache entry at `path` (a folder, or a file with its manifest
    beside it) against its manifest: the same files, no others, the sizes,
    then the sha256 of each. Returns (ok, why); why names the first problem
    found ('' when ok). Never raises: a malformed manifest or an unreadable
    file is a bad entry, and paths in the manifest are only compared with the
    entry's own listing, never opened outside it."""
    path = os.fspath(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False, f"{os.path.basename(path)}: missing"
    except OSError as e:
        return False, f"{os.path.basename(path)}: {e.strerror or e}"
    try:
        if stat.S_ISDIR(st.st_mode):
            root, sizes = path, _entry_files(path)
        elif stat.S_ISREG(st.st_mode):
            root, sizes = os.path.dirname(path), {os.path.basename(path): st.st_size}
        else:
            return False, "not a regular file or folder"
    except (OSError, ValueError) as e:
        return False, str(e)
    files, why = _read_manifest(_manifest_path(path), _entry_key(path))
    if files is None:
        return False, why
    for p, _, _ in files:
        if p not in sizes:
            return False, f"{p}: missing"
    listed = {p for p, _, _ in files}
    for p in sorted(sizes):
        if p not in listed:
            return False, f"{p}: not in the manifest"
    for p, size, _ in files:
        if sizes[p] != size:
            return False, f"{p}: size {sizes[p]}, manifest says {size}"
    for p, _, digest in files:
        try:
            if _file_digest(os.path.join(root, p)) != digest:
                return False, f"{p}: contents differ from the manifest (sha256)"
        except OSError as e:
            return False, f"{p}: {e.strerror or e}"
    return True, ""


def _remove_entry(path):
    """Removes a bad entry and its manifest: a folder is renamed aside first,
    so that no reader sees it half removed."""
    if os.path.isdir(path) and not os.path.islink(path):
        aside = os.path.join(os.path.dirname(path), f".bad-{os.getpid()}-{os.path.basename(path)}")
        try:
            os.rename(path, aside)
        except OSError:
            aside = path
        shutil.rmtree(aside, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)
    with contextlib.suppress(FileNotFoundError, IsADirectoryError):
        os.unlink(path + FILE_MANIFEST)


def _entry_ok(path):
    """For the tasks: whether a good entry is already at `path` (another
    worker's); a bad one is removed."""
    if not os.path.lexists(path) and not os.path.lexists(path + FILE_MANIFEST):
        return False
    if verify_entry(path)[0]:
        return True
    _remove_entry(path)
    return False


# ---------------------------------------------------------------------------
# Tasks (run on the workers; module-level so that they pickle by name)


#: The command line of ``python -m rtwin.batch`` (main sets it), for the
#: reports' provenance; None under the API (the command label stands in).
_COMMAND_LINE = None


@contextlib.contextmanager
def output_set(out, command, inputs=(), seeds=None):
    """The output policy of every rtwin command (docs/formats.md, "Outputs"),
    through rtwin's own code (``rtwin._rtwin.OutputFolder``): yields the
    folder; its files go into ``<out>.tmp-<pid>`` (``folder.file(name)``,
    ``folder.temporary_path``), swapped into place when the block ends. An
    existing ``out`` is replaced only when empty or marked ``.rtwin-output``
    (InputError otherwise, before any work); an error, KeyboardInterrupt or
    SIGTERM/SIGHUP leaves nothing and the previous set untouched. Its JSON
    reports carry the provenance (docs/formats.md): the command line (or
    `command`), the SHA-256 of `inputs` (files or folders), the `seeds` dict."""
    provenance = rtwin._rtwin.Provenance(_COMMAND_LINE or [command],
                                         [os.fspath(p) for p in inputs], seeds or {})
    folder = rtwin._rtwin.OutputFolder(os.fspath(out), command, provenance)
    try:
        yield folder
    except BaseException:
        folder.abort()
        raise
    folder.commit()


def _atomic_dir(final, fill):
    """Calls fill(tmp), writes tmp's manifest last and renames tmp to `final`
    (a crash leaves no entry)."""
    if _entry_ok(final):
        return final
    parent = os.path.dirname(final)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".tmp-", dir=parent)
    try:
        fill(tmp)
        _relabel_json_files(tmp)
        _write_manifest(tmp, _entry_key(final))
        try:
            os.rename(tmp, final)
        except OSError:
            if not verify_entry(final)[0]:  # not another worker's identical result
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def replay_shard_task(trials, shard, settings, out_dir):
    """Replays shard `shard` ('I/N') of `trials` into out_dir (report.json,
    joints_*.csv, as ``rtwin replay --shard I/N``). Returns out_dir."""
    def fill(tmp):
        run = rtwin.replay(trials, shard=shard, jobs=1, **settings)
        run.write(tmp)
    return _atomic_dir(out_dir, fill)


def ports_task(trials, elevation_deg, grid, settings, out_file):
    """Scores the port candidates of one elevation; stores the dict as JSON."""
    if not _entry_ok(out_file):
        _store_json(rtwin.search_ports(trials, elevation_deg=[elevation_deg], jobs=1, **grid,
                                       **settings), out_file)
    return out_file


def _write_text(text, path):
    """Writes through a temporary file and a rename (no half-written file)."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def _write_json(obj, path):
    _write_text(json.dumps(obj, indent=1) + "\n", path)


def _store_json(obj, path):
    """A file entry of the cache: the JSON file (the client's paths: _relabel),
    then its manifest."""
    _write_json(_relabel(obj), path)
    _write_manifest(path, _entry_key(path))


def teleop_point_task(arch, kp, kd, kf, alpha, model, out_file):
    """One gain point of a teleop sweep (rtwin.teleop_evaluate); stores its dict
    as JSON. model: the model's JSON dict (None: the Phantom 1.5 model)."""
    if not _entry_ok(out_file):
        _store_json(rtwin.teleop_evaluate(arch, kp, kd, kf, alpha=alpha, model=model), out_file)
    return out_file


def calibration_task(seed, samples, model, out_file):
    """One seed of the calibration Monte Carlo; stores its dict as JSON."""
    if not _entry_ok(out_file):
        _store_json(rtwin.calibration_trial(seed, samples, model), out_file)
    return out_file


# ---------------------------------------------------------------------------
# Inputs and results between the client and the workers. Paths are made
# absolute on the client; a task is sent as run_task(fn, args, inputs, ship):
# `inputs` names the files it reads (the client's path and sha256). Without
# shipping the worker checks that it reads the same bytes at the same path (a
# shared file system) and runs fn on the paths as they are; with shipping
# each file travels by content, is written under the worker's local folder
# and verified, fn runs on those copies, its outputs are relabelled with the
# client's paths, and the cache entry comes back by content too (no shared
# cache folder needed). Task keys are computed on the client from the
# client's paths and contents, so shipping never changes them.


class WorkerInputError(OSError):
    """A worker cannot read a task's input as the client sees it (missing,
    unreadable, or other contents): the message names the worker and the path."""


class CacheNotSharedError(WorkerInputError):
    """A worker stored a result in the cache where the client does not find
    it (the cache folder is not shared, and the inputs were not shipped)."""


def absolute_paths(paths):
    """`paths` (str or PathLike) as absolute strings, resolved on the client
    against its working directory (a worker's is elsewhere)."""
    return [os.path.abspath(os.fspath(p)) for p in paths]


def _absolute(p):
    """One path argument made absolute (None and '' stay as they are)."""
    return os.path.abspath(os.fspath(p)) if p not in (None, "") else p


class InputFile:
    """A file a task reads: the client's absolute `path` and `sha256`; with
    `data` (its bytes) it is shipped, into the worker's folder `group` (the
    files of one client folder travel together, so a d-lfd pair stays a pair).
    A file of rtwin's bundled models (group 'mjcf:<relative path>') is found in
    the worker's own rtwin.MJCF_DIR, wherever that is installed."""

    __slots__ = ("path", "sha256", "data", "group")

    def __init__(self, path, sha256, data=None, group=""):
        self.path, self.sha256, self.data, self.group = path, sha256, data, group

    def __getstate__(self):
        return (self.path, self.sha256, self.data, self.group)

    def __setstate__(self, state):
        self.path, self.sha256, self.data, self.group = state


def _bundled(path):
    """The path of `path` inside rtwin.MJCF_DIR ('' if it is not there)."""
    root = os.path.abspath(rtwin.MJCF_DIR)
    rel = os.path.relpath(os.path.abspath(path), root)
    outside = rel == os.pardir or rel.startswith(os.pardir + os.sep) or os.path.isabs(rel)
    return "" if outside else rel.replace(os.sep, "/")


def input_files(paths, digests, ship=False):
    """InputFile of each of `paths` (absolute, in `digests` {path: sha256});
    with `ship`, each carries its bytes (read now, checked against the
    digest: a file changed since it was hashed is an InputError). Files of
    rtwin's bundled models travel by name (see InputFile)."""
    out = []
    by_dir = {}
    for p in sorted(set(paths)):
        if _bundled(p):
            out.append(InputFile(p, digests[p], None, "mjcf:" + _bundled(p)))
            continue
        by_dir.setdefault(os.path.dirname(p), []).append(p)
    for d, ps in by_dir.items():
        # The folder a group lands in on the worker: the client's folder and
        # the contents, so that other contents at the same path never mix.
        group = hashlib.sha256(json.dumps([d] + [[os.path.basename(p), digests[p]]
                                                 for p in ps]).encode()).hexdigest()[:24]
        for p in ps:
            data = None
            if ship:
                with open(p, "rb") as f:
                    data = f.read()
                if hashlib.sha256(data).hexdigest() != digests[p]:
                    raise rtwin.InputError(f"{p}: changed while the batch started (sha256)")
            out.append(InputFile(p, digests[p], data, group))
    return out


def worker_label():
    """Who runs this task, in words: 'worker tcp://HOST:PORT (name w0)', or
    'this process' outside a Dask worker."""
    try:
        from distributed import get_worker
        w = get_worker()
    except (ImportError, ValueError):
        return "this process"
    name = f" (name {w.name})" if w.name is not None and str(w.name) != w.address else ""
    return f"worker {w.address}{name}"


def _worker_folder():
    """The running worker's own scratch folder (removed with the worker), or
    None outside a worker."""
    try:
        from distributed import get_worker
        return get_worker().local_directory
    except (ImportError, ValueError):
        return None


def _check_input(f):
    """On the worker: the file at f.path (a bundled model file: in the
    worker's rtwin.MJCF_DIR) is readable and has f.sha256; returns the
    worker's path; WorkerInputError naming the worker and the path otherwise."""
    path, hint = f.path, ("the workers must see the inputs at the client's paths (a shared "
                          "file system), or use --ship-inputs (ship_inputs=True) to send them")
    if f.group.startswith("mjcf:"):
        path = os.path.join(rtwin.MJCF_DIR, *f.group[5:].split("/"))
        hint = (f"a bundled model file ({f.group[5:]}), looked for in this worker's "
                f"rtwin.MJCF_DIR ({rtwin.MJCF_DIR}): the workers need the client's rtwin")
    try:
        digest = _file_digest(path)
    except OSError as e:
        raise WorkerInputError(f"{worker_label()}: cannot read the input {path}: "
                               f"{e.strerror or e}; {hint}") from None
    if digest != f.sha256:
        raise WorkerInputError(f"{worker_label()}: the input {path} differs from the "
                               f"client's (sha256 {digest[:12]}..., expected {f.sha256[:12]}...): "
                               f"it changed after the batch started, or this worker sees "
                               f"another file at that path; {hint}")
    return path


def _place_input(f, root):
    """On the worker: writes a shipped file under root/<group>/<name> (through
    a temporary file and a rename; an existing copy with the right sha256 is
    kept) and verifies it; returns the worker's path."""
    d = os.path.join(root, f.group)
    dest = os.path.join(d, os.path.basename(f.path))
    if hashlib.sha256(f.data).hexdigest() != f.sha256:
        raise WorkerInputError(f"{worker_label()}: the shipped input {f.path} arrived damaged "
                               f"(sha256 differs from the client's)")
    try:
        if os.path.isfile(dest) and _file_digest(dest) == f.sha256:
            return dest
        os.makedirs(d, exist_ok=True)
        tmp = f"{dest}.tmp-{os.getpid()}-{threading.get_ident()}"
        with open(tmp, "wb") as out:
            out.write(f.data)
        os.replace(tmp, dest)
        ok = _file_digest(dest) == f.sha256
    except OSError as e:
        raise WorkerInputError(f"{worker_label()}: cannot write the shipped input {f.path} "
                               f"to {dest}: {e.strerror or e}") from None
    if not ok:
        raise WorkerInputError(f"{worker_label()}: the shipped input {f.path} does not verify "
                               f"at {dest} (sha256)")
    return dest


def map_paths(obj, mapping):
    """`obj` with every string equal to a key of `mapping` replaced by its
    value, through lists, tuples and dicts (values only)."""
    if not mapping:
        return obj
    if isinstance(obj, str):
        return mapping.get(obj, obj)
    if isinstance(obj, (list, tuple)):
        return type(obj)(map_paths(x, mapping) for x in obj)
    if isinstance(obj, dict):
        return {k: map_paths(v, mapping) for k, v in obj.items()}
    return obj


# The worker's paths of this thread's task -> the client's: applied to what the
# task stores (_store_json, the JSON files of _atomic_dir), so that a shipped
# run records the client's paths, as a run on a shared file system does.
_LABELS = threading.local()


def _relabel(obj):
    return map_paths(obj, getattr(_LABELS, "mapping", None))


def _relabel_json_files(root):
    """Rewrites the JSON files under `root` that name a worker path (shipped
    runs only) with the client's paths."""
    mapping = getattr(_LABELS, "mapping", None)
    if not mapping:
        return
    for d, _, names in os.walk(root):
        for n in names:
            if not n.endswith(".json"):
                continue
            p = os.path.join(d, n)
            with open(p) as f:
                text = f.read()
            if any(json.dumps(k) in text for k in mapping):
                _write_json(_relabel(json.loads(text)), p)


def _pack_entry(path):
    """A cache entry (folder, or file and its manifest) as {relative path: bytes}."""
    if os.path.isdir(path):
        files = {}
        for d, _, names in os.walk(path):
            for n in names:
                full = os.path.join(d, n)
                with open(full, "rb") as f:
                    files[os.path.relpath(full, path).replace(os.sep, "/")] = f.read()
        return {"folder": True, "files": files}
    out = {}
    for p in (path, path + FILE_MANIFEST):
        with open(p, "rb") as f:
            out[os.path.basename(p)] = f.read()
    return {"folder": False, "files": out}


def unpack_entry(path, packed, who="a worker"):
    """Writes an entry that came back by content at the client's cache `path`
    (a folder through a temporary folder and a rename; a file, then its
    manifest) and verifies it; RuntimeError naming `who` if it does not."""
    if verify_entry(path)[0]:
        return path
    _remove_entry(path)
    parent = os.path.dirname(path)
    os.makedirs(parent, exist_ok=True)
    files = packed["files"]
    if not all(_safe_relpath(p) for p in files):
        raise RuntimeError(f"{who}: a result with a bad file path")
    if packed["folder"]:
        tmp = tempfile.mkdtemp(prefix=".tmp-", dir=parent)
        try:
            for rel, data in files.items():
                os.makedirs(os.path.dirname(os.path.join(tmp, rel)), exist_ok=True)
                with open(os.path.join(tmp, rel), "wb") as f:
                    f.write(data)
            os.rename(tmp, path)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    else:
        name = os.path.basename(path)
        for n in (name, name + FILE_MANIFEST):  # the manifest last
            if n not in files:
                raise RuntimeError(f"{who}: the result {name} came back without {n}")
            tmp = os.path.join(parent, f"{n}.tmp-{os.getpid()}")
            with open(tmp, "wb") as f:
                f.write(files[n])
            os.replace(tmp, os.path.join(parent, n))
    ok, why = verify_entry(path)
    if not ok:
        _remove_entry(path)
        raise RuntimeError(f"{who}: its result {os.path.basename(path)} came back damaged ({why})")
    return path


def run_task(fn, args, inputs=(), entry=None, ship=False):
    """Runs fn(*args) where the task lands (a Dask worker, or this process).
    inputs: the InputFile of every file fn reads. Without `ship`, each is
    checked (readable, the client's sha256; WorkerInputError otherwise) and
    fn sees the client's paths. With `ship`, each is written under the
    worker's folder and fn sees those paths (in args, mapped by map_paths);
    `entry`, the client's cache path that fn fills, becomes a path of the
    worker too, and the entry comes back by content: returns (who, packed
    entry) then, else (who, entry). An error of fn gets a note naming the worker."""
    who = worker_label()
    # A worker keeps the shipped inputs for its next tasks (its folder goes
    # with it); this process keeps nothing.
    scratch = _worker_folder()
    own = scratch is None and ship
    if own:
        scratch = tempfile.mkdtemp(prefix="rtwin-task-")
    try:
        return who, _run_mapped(fn, args, inputs, entry, ship, scratch, who)
    finally:
        if own:
            shutil.rmtree(scratch, ignore_errors=True)


def _run_mapped(fn, args, inputs, entry, ship, scratch, who):
    """run_task's work: the inputs checked or placed under `scratch`, fn run
    on the mapped args; the entry (packed when shipped)."""
    mapping = {}
    for f in inputs:
        local = (_place_input(f, os.path.join(scratch, "rtwin-inputs"))
                 if ship and f.data is not None else _check_input(f))
        if local != f.path:
            mapping[f.path] = local
    if ship and entry is not None:
        local = tempfile.mkdtemp(prefix="rtwin-entry-", dir=scratch)
        mapping[entry] = os.path.join(local, os.path.basename(entry))
    _LABELS.mapping = {v: k for k, v in mapping.items() if k != entry}
    try:
        fn(*map_paths(args, mapping))
    except Exception as e:
        # The client's paths in the message, not the worker's copies.
        for local, client in _LABELS.mapping.items():
            e.args = tuple(a.replace(local, client) if isinstance(a, str) else a for a in e.args)
        e.add_note(f"(on {who})")
        raise
    finally:
        _LABELS.mapping = None
    if not ship or entry is None:
        return entry
    try:
        return _pack_entry(mapping[entry])
    finally:
        shutil.rmtree(os.path.dirname(mapping[entry]), ignore_errors=True)


# ---------------------------------------------------------------------------
# Cluster, progress


MAX_WORKERS = 256


def _check_workers(workers):
    """`workers` of the API: None (one per core) or an int in [1, MAX_WORKERS];
    raises TypeError/ValueError naming the argument."""
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int):
        raise TypeError(f"workers: must be an int or None (got {workers!r})")
    if not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers: must be in [1, {MAX_WORKERS}] (got {workers})")


def _workers_arg(text):
    """argparse type of --workers: an int in [1, MAX_WORKERS] (exit 2 otherwise)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer in [1, {MAX_WORKERS}] (got {text!r})")
    if not 1 <= n <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f"must be in [1, {MAX_WORKERS}] (got {n})")
    return n


def _finite_arg(text):
    """argparse type of a float option: a finite number (not '', nan or inf)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})")
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number (got {text!r})")
    return v


#: Seconds a scheduler address has to answer (--scheduler-timeout), and its bounds.
SCHEDULER_TIMEOUT = 20.0
MIN_SCHEDULER_TIMEOUT, MAX_SCHEDULER_TIMEOUT = 1.0, 600.0


class SchedulerError(ConnectionError):
    """No Dask scheduler answered at the address (nothing listens there, it
    does not speak Dask, or it did not answer within the timeout)."""


def _scheduler_address(scheduler):
    """'tcp://HOST:PORT' of a --scheduler value ('HOST:PORT' is tcp too);
    None for 'local' and 'inline'. ValueError naming the argument otherwise."""
    if scheduler in (None, "", "local", "inline"):
        return None
    text = str(scheduler)
    try:
        u = urllib.parse.urlsplit(text if "://" in text else "tcp://" + text)
        ok = (u.scheme == "tcp" and u.hostname and u.port is not None and 0 < u.port
              and not (u.path or u.query or u.fragment or u.username))
    except ValueError:  # a port out of range or not a number
        ok = False
    if not ok:
        raise ValueError(f"scheduler: expected 'local', 'inline' or tcp://HOST:PORT "
                         f"(got {text!r:.100})")
    return text if "://" in text else "tcp://" + text


def _check_timeout(timeout):
    """`scheduler_timeout` of the API: seconds in [MIN, MAX]_SCHEDULER_TIMEOUT."""
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)):
        raise TypeError(f"scheduler_timeout: must be a number of seconds (got {timeout!r:.40})")
    if not MIN_SCHEDULER_TIMEOUT <= timeout <= MAX_SCHEDULER_TIMEOUT:
        raise ValueError(f"scheduler_timeout: must be in [{MIN_SCHEDULER_TIMEOUT:g}, "
                         f"{MAX_SCHEDULER_TIMEOUT:g}] s (got {timeout!r:.40})")


def _scheduler_arg(text):
    """argparse type of --scheduler (exit 2 on a malformed address)."""
    try:
        _scheduler_address(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e).split(": ", 1)[1])
    return text


def _timeout_arg(text):
    """argparse type of --scheduler-timeout: seconds in the bounds (exit 2)."""
    v = _finite_arg(text)
    try:
        _check_timeout(v)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e).split(": ", 1)[1])
    return v


def _chain(exc):
    """An exception and its causes, outermost first (cancellations left out)."""
    chain = []
    while exc is not None and len(chain) < 8:
        if not isinstance(exc, asyncio.CancelledError):
            chain.append(exc)
        exc = exc.__cause__ or exc.__context__
    return chain


def _words(e):
    """An error in words: 'connection refused', else 'TypeName: message'."""
    if isinstance(e, OSError) and e.strerror:
        return (e.strerror[:1].lower() + e.strerror[1:])[:200]
    return f"{type(e).__name__}: {e}"[:200]


def _reason(exc):
    """The innermost cause of an error, in words."""
    chain = _chain(exc)
    return _words(chain[-1]) if chain else "no reason given"


def _connect_reason(address, exc):
    """Why nothing answered at `address` (Dask's connect gave up): a name that
    does not resolve, from Dask's error, else one plain TCP connect of half a
    second (Dask's last attempt is often cut short by its deadline, so its
    error says 'timeout' where the port refuses)."""
    for e in _chain(exc):
        if isinstance(e, socket.gaierror):
            return f"cannot resolve the host: {_words(e)}"
    u = urllib.parse.urlsplit(address)
    try:
        with socket.create_connection((u.hostname, u.port), timeout=0.5):
            return "it accepted a connection only after the timeout"
    except socket.timeout:  # before OSError: a subclass of it
        return "the connection is not answered"
    except OSError as e:
        return _words(e)


def _probe_scheduler(address, timeout):
    """Dask's handshake with `address`, within `timeout` s of wall clock:
    distributed's connect retries a refused connection until its timeout, but
    then waits forever for a peer that accepts and never answers (and
    Client(timeout=) with it). Runs on a thread of its own (a caller may be
    inside an event loop), abandoned if even the cancellation hangs.
    SchedulerError naming the address and why."""
    from distributed.comm import connect as dask_connect

    done = concurrent.futures.Future()

    async def handshake():
        # Dask's timeout half a second before ours: a refused or unresolvable
        # address fails there, with its reason.
        comm = await dask_connect(address, timeout=timeout - 0.5)
        await comm.close()

    async def bounded():
        try:
            await asyncio.wait_for(handshake(), timeout)
            done.set_result(None)
        except BaseException as e:  # handed to the caller's thread
            done.set_exception(e)

    threading.Thread(target=asyncio.run, args=(bounded(),), name="rtwin-scheduler-probe",
                     daemon=True).start()
    try:
        done.result(timeout=timeout + 1.0)
    except (asyncio.TimeoutError, concurrent.futures.TimeoutError):
        raise SchedulerError(f"scheduler {address}: accepted the connection but did not answer "
                             f"as a Dask scheduler within {timeout:g} s") from None
    except OSError as e:
        raise SchedulerError(f"scheduler {address}: no Dask scheduler within {timeout:g} s "
                             f"({_connect_reason(address, e)})") from None
    except Exception as e:  # garbage where the handshake should be
        raise SchedulerError(f"scheduler {address}: not a Dask scheduler (the handshake "
                             f"failed: {_reason(e)})") from None


@contextlib.contextmanager
def connect(scheduler="local", workers=None, quiet=False, timeout=SCHEDULER_TIMEOUT):
    """A distributed.Client: a LocalCluster (one single-threaded worker process
    per core, or `workers`) for 'local', else the scheduler at the address
    tcp://HOST:PORT, which must answer within `timeout` s (SchedulerError
    naming the address otherwise)."""
    _check_workers(workers)
    _check_timeout(timeout)
    address = _scheduler_address(scheduler)
    from distributed import Client, LocalCluster

    if address is None:
        n = workers or os.cpu_count() or 1
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                          dashboard_address="127.0.0.1:0", host="127.0.0.1",
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            if not quiet:
                print(f"[batch] local cluster: {n} workers; dashboard {client.dashboard_link}",
                      file=sys.stderr)
            yield client
    else:
        start = time.monotonic()
        _probe_scheduler(address, timeout)
        # It spoke Dask: Client's own timeouts bound the rest of the connection.
        left = max(timeout - (time.monotonic() - start), 1.0)
        try:
            client = Client(address, timeout=f"{left:.3f}s")
        except Exception as e:
            raise SchedulerError(f"scheduler {address}: the Dask client could not connect "
                                 f"within {timeout:g} s ({_reason(e)})") from None
        with client:
            if not quiet:
                link = client.dashboard_link or "(none)"
                print(f"[batch] scheduler {address}; dashboard {link}", file=sys.stderr)
            yield client


class Progress:
    """A one-line progress bar on stderr (redrawn in place on a terminal)."""

    def __init__(self, label, total, cached, enabled=True):
        self.label, self.total, self.done, self.cached = label, total, cached, cached
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.start = time.monotonic()
        self._last = -1.0
        self.draw()

    def step(self):
        self.done += 1
        self.draw()

    def draw(self, final=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not final and not self.tty and now - self._last < 2.0 and self.done < self.total:
            return
        self._last = now
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        line = (f"[batch] {self.label} [{bar}] {self.done}/{self.total} "
                f"({self.cached} cached) {now - self.start:.1f} s")
        end = "\n" if (final or not self.tty) else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)

    def finish(self):
        self.draw(final=True)


def _scatter_inputs(client, todo):
    """Shipping: every task's InputFile with bytes sent to the cluster once
    (client.scatter), the tasks' inputs replaced by the futures."""
    files = {f.path: f for t in todo for f in t[4] if f.data is not None}
    if not files:
        return todo
    paths = sorted(files)
    futures = dict(zip(paths, client.scatter([files[p] for p in paths], hash=False)))
    return [(key, path, fn, args, [futures.get(f.path, f) if f.data is not None else f
                                   for f in inputs])
            for key, path, fn, args, inputs in todo]


def _finish(path, result, ship):
    """The client's side of a task that returned run_task's (who, entry):
    a shipped entry is written into the cache."""
    who, entry = result
    if ship:
        unpack_entry(path, entry, who)
    elif not os.path.lexists(path) and not os.path.lexists(path + FILE_MANIFEST):
        raise CacheNotSharedError(
            f"{who}: stored its result at {path}, which this machine does not see: the cache "
            f"folder (--cache) must be shared with the workers, or use --ship-inputs "
            f"(ship_inputs=True) to bring the results back by content")


def _run_tasks(client, label, todo, total, progress=True, ship=False):
    """Submits `todo`, (key, cache path, function, args, inputs) of the tasks
    not in the cache, through run_task, and waits, drawing the progress;
    returns the number computed."""
    from distributed import as_completed

    bar = Progress(label, total, total - len(todo), progress)
    if ship:
        todo = _scatter_inputs(client, todo)
    futures = {client.submit(run_task, fn, args, inputs, path, ship,
                             key=f"rtwin-{label}-{key}", pure=False): path
               for key, path, fn, args, inputs in todo}
    for future in as_completed(futures):
        # result() re-raises the task's exception with its message.
        _finish(futures[future], future.result(), ship)
        bar.step()
    bar.finish()
    return len(futures)


def _check_entries(label, entries):
    """Which of `entries` (key, path, function, args[, inputs]: the
    InputFile list of the files the task reads) must run: a missing entry,
    or one that fails verify_entry, which is removed with a line on stderr.
    Returns (todo, number of bad entries); todo as entries, inputs always."""
    present = [e for e in entries
               if os.path.lexists(e[1]) or os.path.lexists(e[1] + FILE_MANIFEST)]
    # Hashing is most of it; hashlib releases the GIL.
    with concurrent.futures.ThreadPoolExecutor(min(8, os.cpu_count() or 1)) as pool:
        verdicts = dict(zip((e[1] for e in present), pool.map(verify_entry,
                                                               (e[1] for e in present))))
    todo, bad = [], 0
    for key, path, fn, args, *inputs in entries:
        ok, why = verdicts.get(path, (False, None))
        if not os.path.isabs(path):  # a worker's working folder is elsewhere
            path, args = os.path.abspath(path), map_paths(args, {path: os.path.abspath(path)})
        if ok:
            continue
        if why is not None:
            print(f"rtwin.batch: cache entry {label}/{os.path.basename(path)} is damaged "
                  f"({why}); recomputing", file=sys.stderr)
            _remove_entry(path)
            bad += 1
        todo.append((key, path, fn, args, inputs[0] if inputs else []))
    return todo, bad


def _run_cached(label, entries, client, scheduler, workers, progress,
                timeout=SCHEDULER_TIMEOUT, ship=False):
    """entries: (key, cache path, function, args[, inputs]) of every task;
    runs those whose cache entry (file or folder) is missing or damaged, on
    `client` or a cluster from connect(), through run_task (inputs checked
    on the worker, or shipped with `ship`, see run_task). Returns (computed,
    damaged entries recomputed)."""
    _check_workers(workers)
    _check_timeout(timeout)
    _scheduler_address(scheduler)
    todo, bad = _check_entries(label, entries)
    if not todo:
        Progress(label, len(entries), len(entries), progress).finish()
        return 0, 0
    if client is None and scheduler == "inline":
        bar = Progress(label, len(entries), len(entries) - len(todo), progress)
        for _, path, fn, args, inputs in todo:
            _finish(path, run_task(fn, args, inputs, path, ship), ship)
            bar.step()
        bar.finish()
        return len(todo), bad
    with (contextlib.nullcontext(client) if client is not None
          else connect(scheduler, workers, quiet=not progress, timeout=timeout)) as c:
        return _run_tasks(c, label, todo, len(entries), progress, ship), bad


def _load_json(paths):
    out = []
    for path in paths:
        with open(path) as f:
            out.append(json.load(f))
    return out


# ---------------------------------------------------------------------------
# replay


def replay(trials, out, scheduler="local", workers=None, cache=None, client=None,
           progress=True, plots=False, sim=False, sim_scene="",
           scheduler_timeout=SCHEDULER_TIMEOUT, ship_inputs=False, **settings):
    """``rtwin replay TRIAL... --out OUT`` on Dask: one task per trial, merged
    by rtwin's shard merge. Settings as :func:`rtwin.replay`; sim (and
    sim_scene) as ``rtwin replay --sim``: each task also drives the twin.
    scheduler_timeout: seconds a tcp:// scheduler has to answer (SchedulerError
    otherwise). Paths are made absolute here; each task's files are checked
    on its worker (WorkerInputError), or sent by content with `ship_inputs`
    (no shared file system: see run_task). Returns a dict: report (the merged report.json), computed and
    cached task counts, recomputed (the computed tasks whose cache entry was
    damaged), shards (the cache folders merged)."""
    _check_workers(workers)
    unknown = set(settings) - set(_REPLAY_DEFAULTS)
    if unknown:
        raise TypeError(f"replay: unknown settings {sorted(unknown)}")
    settings = _absolute_settings({**_REPLAY_DEFAULTS, **settings})
    if sim:
        sim_scene = _absolute(str(sim_scene or os.path.join(rtwin.MJCF_DIR, "scene_bimanual.xml")))
        if not os.path.isfile(sim_scene):
            raise rtwin.InputError(f"{sim_scene}: cannot open the scene file")
        settings.update(sim=True, sim_scene=sim_scene)
    trials = absolute_paths(trials)
    cache = cache_dir(cache)
    unique = rtwin.unique_trial_paths(trials, settings["format"])
    if not unique:
        raise ValueError("replay: give at least one trial")
    for p in unique:
        if not os.path.isfile(p):
            raise rtwin.InputError(f"{p}: cannot open the trial file")
    n = len(unique)
    skey = _settings_key(settings)
    files = {p: _trial_files(p, settings["format"]) for p in unique}
    digest = _file_digests([f for fs in files.values() for f in fs])
    shared = _settings_inputs(settings, ship_inputs)  # placement, geometry, scene
    shipped = {f.path: f for f in input_files([f for fs in files.values() for f in fs], digest,
                                              ship_inputs)}
    entries = []
    for i, path in enumerate(unique):
        shard = f"{i}/{n}"
        key = task_key("replay", {"trials": unique, "shard": shard, "settings": skey,
                                  "files": [digest[f] for f in files[path]]})
        d = os.path.join(cache, "replay", key)
        # A shard reads only its own trial's files.
        entries.append((key, d, replay_shard_task, (unique, shard, settings, d),
                        [shipped[f] for f in files[path]] + shared))
    with output_set(out, "rtwin.batch replay", inputs=[f for fs in files.values() for f in fs]) as folder:
        computed, recomputed = _run_cached("replay", entries, client, scheduler, workers,
                                            progress, scheduler_timeout, ship_inputs)
        dirs = [e[1] for e in entries]
        # Merged into the (empty) temporary folder, plots drawn there: one set.
        # The extension's own (not the wrapper): the report carries the
        # provenance of this output set, not of the merge call.
        report = rtwin._rtwin.merge_shards(dirs, folder.temporary_path)
        if plots:
            why = rtwin.plot("replay", folder.temporary_path)
            if why:
                print(f"rtwin.batch: warning: plots skipped: {why}", file=sys.stderr)
    return {"report": report, "computed": computed, "cached": n - computed,
            "recomputed": recomputed, "shards": dirs}


# ---------------------------------------------------------------------------
# ports


def _ranked(scores):
    """Best first, as rtwin's port search: reachable fraction, then the
    smallest normalised margin (null: +inf); stable."""
    def margin(s):
        m = s["min_normalized_margin"]
        return math.inf if m is None else m
    return sorted(scores, key=lambda s: (-s["reachable_fraction"], -margin(s)))


def coverage_csv(arm, scores):
    """coverage_<arm>.csv of ``rtwin ports``: every candidate (ranked), deg and m."""
    def g(x):
        return "nan" if x is None else f"{x:.6g}"
    lines = [f"# rtwin ports: each candidate port of the {arm} arm; deg, m",
             "elevation_deg,azimuth_deg,distance,tilt_deg,tilt_direction_deg,x,y,z,"
             "reachable_fraction,min_normalized_margin,default"]
    for sc in scores:
        p = sc["X_SF"]["p"]
        lines.append(",".join([g(sc["elevation_deg"]), g(sc["azimuth_deg"]), g(sc["distance"]),
                               g(sc["tilt_deg"]), g(sc["tilt_direction_deg"]), g(p[0]), g(p[1]),
                               g(p[2]), g(sc["reachable_fraction"]),
                               g(sc["min_normalized_margin"]), "1" if sc["default"] else "0"]))
    return "\n".join(lines) + "\n"


def ports(trials, out, elevation_deg=(0, 10, 20, 30, 40, 50, 60),
          azimuth_deg=(-60, -45, -30, -15, 0, 15, 30, 45, 60), distance=(0.2,),
          tilt_deg=(0, 10), tilt_directions=4, stride=0, top=5, scheduler="local",
          workers=None, cache=None, client=None, progress=True,
          scheduler_timeout=SCHEDULER_TIMEOUT, ship_inputs=False, **settings):
    """``rtwin ports`` on Dask: one task per elevation of the grid; the
    candidates are ranked together as one search does. Writes out/ports.json
    (every candidate of each arm, best first, and the `top` best),
    out/placement_best.json and the coverage maps out/coverage_<arm>.csv, as
    ``rtwin ports``. Returns a dict with the result and the task counts
    (computed, cached, recomputed: as :func:`replay`; paths and ship_inputs
    too)."""
    settings = _absolute_settings({**_REPLAY_DEFAULTS, **settings})
    trials = absolute_paths(trials)
    cache = cache_dir(cache)
    grid = dict(azimuth_deg=list(azimuth_deg), distance=list(distance), tilt_deg=list(tilt_deg),
                tilt_directions=tilt_directions, stride=stride, top=top)
    # Every file of every trial (a d-lfd pair is two).
    paths = {t: _trial_files(t, settings["format"]) for t in trials}
    digest = _file_digests([f for fs in paths.values() for f in fs])
    files = {t: [digest[f] for f in fs] for t, fs in paths.items()}
    skey = _settings_key(settings)
    inputs = input_files([f for fs in paths.values() for f in fs], digest, ship_inputs)
    inputs += _settings_inputs(settings, ship_inputs)
    elevations = list(elevation_deg)
    entries = []
    for e in elevations:
        key = task_key("ports", {"trials": trials, "files": files, "elevation_deg": e,
                                 "grid": grid, "settings": skey})
        f = os.path.join(cache, "ports", key + ".json")
        entries.append((key, f, ports_task, (trials, e, grid, settings, f), inputs))
    with output_set(out, "rtwin.batch ports", inputs=[f for fs in paths.values() for f in fs]) as folder:
        computed, recomputed = _run_cached("ports", entries, client, scheduler, workers,
                                            progress, scheduler_timeout, ship_inputs)
        parts = _load_json(e[1] for e in entries)
        # The grid as searched (rtwin ports: the options as typed).
        result = {"schema": "rtwin.ports/1", "objective": PORTS_OBJECTIVE, "units": dict(PORTS_UNITS),
                  "trials": trials,
                  "grid": {"elevation_deg": [float(e) for e in elevations],
                           "azimuth_deg": grid["azimuth_deg"], "distance": grid["distance"],
                           "tilt_deg": grid["tilt_deg"], "tilt_directions": tilt_directions},
                  "arms": {}}
        best_placement = parts[0]["placement_best"]
        for arm in ("left", "right"):
            searched = any(p["arms"][arm]["searched"] for p in parts)
            # Candidates in the order of one search (elevations in order, the
            # training-box port last), then the same stable ranking.
            scores = [s for p in parts for s in p["arms"][arm]["scores"] if not s["default"]]
            scores += [s for s in parts[0]["arms"][arm]["scores"] if s["default"]]
            ranked = _ranked(scores)
            entry = {"searched": searched}
            if searched:
                entry["best"] = ranked[:top]
                entry["default"] = next(s for s in ranked if s["default"])
                entry["scores"] = ranked
                best_placement["arms"][arm]["X_SF"] = ranked[0]["X_SF"]
            result["arms"][arm] = entry
        best_placement["comment"] = ("rtwin ports: the best port of each arm; use with rtwin replay "
                                     "--placement")
        for arm in ("left", "right"):
            if result["arms"][arm]["searched"]:
                _write_text(coverage_csv(arm, result["arms"][arm]["scores"]),
                            folder.file(f"coverage_{arm}.csv"))
        _write_json(result, folder.file("ports.json"))
        # Keys sorted as rtwin's JSON writer sorts them: the file `rtwin ports` writes.
        _write_text(json.dumps(best_placement, indent=1, sort_keys=True) + "\n",
                    folder.file("placement_best.json"))
    return {"result": result, "computed": computed, "cached": len(elevations) - computed,
            "recomputed": recomputed}


# ---------------------------------------------------------------------------
# teleop-sweep

#: Columns of sweep.csv (units SI, as rtwin.teleop_evaluate: kp N/m, kd N s/m,
#: fidelity_worst_K N/m; the others unitless).
SWEEP_COLUMNS = ("arch", "alpha", "kp", "kd", "kf", "nominally_stable", "robust_stability",
                 "tracking", "fidelity_nominal", "fidelity_worst", "fidelity_worst_K",
                 "feasible", "violation")


#: The "units" map of sweep.json (docs/formats.md, "Units"): the points'
#: and the best feasible points' fields, SI as rtwin.teleop_evaluate.
SWEEP_UNITS = {
    "*.gains.kp": "N/m", "*.gains.kd": "N s/m", "*.gains.kf": "1", "*.alpha": "1",
    "*.robust_stability": "1", "*.tracking": "1", "*.fidelity_nominal": "1",
    "*.fidelity_worst": "1", "*.fidelity_worst_K": "N/m", "*.violation": "1",
    "*.bounds_check.*.K": "N/m", "*.bounds_check.*.frequency": "rad/s",
    "*.bounds_check.*.tau": "s",
}

#: The "units" map of ports.json: rtwin's own (rtw::replay::PortsReportUnits),
#: for the candidates under "arms" and the "grid".
PORTS_UNITS = {
    "arms.*.distance": "m", "arms.*.min_normalized_margin": "1", "arms.*.X_SF.R": "1",
    "arms.*.X_SF.p": "m", "grid.distance": "m", "grid.tilt_directions": "count",
}

#: ports.json's "objective", as rtwin ports writes it.
PORTS_OBJECTIVE = ("maximise reachable_fraction (samples within all limits), then "
                   "min_normalized_margin (smallest limit margin / limit width)")


def sweep_grid(arch=("perr", "kff", "pff"), kp=(), kd=(), kf=(), alpha=(0.5,)):
    """The gain points of a sweep, in the order of sweep.json: per architecture
    (and per alpha for 'pff'; PERR is alpha 0, KFF 1), kp, then kd, then kf.
    Each point is (arch, kp, kd, kf, alpha or None)."""
    arch = [arch] if isinstance(arch, str) else list(arch)
    for name, values in (("arch", arch), ("kp", kp), ("kd", kd), ("kf", kf)):
        if not list(values):
            raise ValueError(f"teleop-sweep: {name}: give at least one value")
    points = []
    for a in arch:
        if a not in ("perr", "kff", "pff"):
            raise ValueError(f"arch '{a}': unknown architecture (perr, kff, pff)")
        alphas = [float(x) for x in alpha] if a == "pff" else [None]
        if not alphas:
            raise ValueError("teleop-sweep: alpha: give at least one value for 'pff'")
        for al in alphas:
            for p in kp:
                for d in kd:
                    for f in kf:
                        points.append((a, float(p), float(d), float(f), al))
    return points


def _model_json(model):
    """The teleop model as its JSON dict (None stays None: the Phantom model)."""
    if model is None:
        return None
    if isinstance(model, rtwin.TeleopModel):
        return model.to_json()
    if isinstance(model, dict):
        return rtwin.TeleopModel.from_json(model).to_json()
    return rtwin.TeleopModel.load(str(model)).to_json()


def merge_sweep(points, results, model_name):
    """sweep.json (dict) and sweep.csv (text) of evaluated points; the best
    feasible point of each architecture (and alpha) by worst-case fidelity."""
    best = {}
    for (a, _, _, _, al), r in zip(points, results):
        tag = a if al is None else f"{a}@{al:g}"
        if r["feasible"] and (tag not in best or r["fidelity_worst"] > best[tag]["fidelity_worst"]):
            best[tag] = r
    sweep = {"schema": "rtwin.teleop-sweep/1", "model": model_name,
             "units": SWEEP_UNITS,
             "points": list(results), "best_feasible": best}

    def cell(v):
        if v is None:
            return ""
        if isinstance(v, bool):
            return "1" if v else "0"
        if isinstance(v, float):
            return repr(v)
        return str(v)
    rows = [",".join(SWEEP_COLUMNS)]
    for r in results:
        flat = dict(r, kp=r["gains"]["kp"], kd=r["gains"]["kd"], kf=r["gains"]["kf"])
        rows.append(",".join(cell(flat[c]) for c in SWEEP_COLUMNS))
    return sweep, "\n".join(rows) + "\n"


def teleop_sweep(out, arch=("perr", "kff", "pff"), kp=(100.0, 300.0, 1000.0), kd=(1.0, 10.0),
                 kf=(0.1, 0.5, 1.0), alpha=(0.5,), model=None, scheduler="local", workers=None,
                 cache=None, client=None, progress=True, scheduler_timeout=SCHEDULER_TIMEOUT,
                 ship_inputs=False):
    """A controller-gain sweep on Dask, one task per gain point (``rtwin teleop
    evaluate`` of each; see :func:`sweep_grid` for the order): writes
    out/sweep.json (every point's measures, the best feasible point per
    architecture) and out/sweep.csv (SWEEP_COLUMNS), the same for any scheduler.
    Gains SI as rtwin.teleop_evaluate: kp N/m, kd N s/m, kf unitless.
    model: None (Phantom 1.5), a TeleopModel, a dict or a model file. Returns a
    dict with the sweep and the task counts (as :func:`replay`; ship_inputs too: the
    results come back by content)."""
    points = sweep_grid(arch, kp, kd, kf, alpha)
    mjson = _model_json(model)
    name = rtwin.TeleopModel.phantom().name if mjson is None else mjson["name"]
    cache = cache_dir(cache)
    entries = []
    for a, p, d, f, al in points:
        key = task_key("teleop-sweep", {"arch": a, "kp": p, "kd": d, "kf": f, "alpha": al,
                                        "model": mjson})
        path = os.path.join(cache, "teleop-sweep", key + ".json")
        entries.append((key, path, teleop_point_task, (a, p, d, f, al, mjson, path)))
    with output_set(out, "rtwin.batch teleop-sweep",
                    inputs=[model] if isinstance(model, (str, os.PathLike)) else []) as folder:
        computed, recomputed = _run_cached("teleop-sweep", entries, client, scheduler, workers,
                                            progress, scheduler_timeout, ship_inputs)
        results = _load_json(e[1] for e in entries)
        sweep, csv = merge_sweep(points, results, name)
        _write_json(sweep, folder.file("sweep.json"))
        _write_text(csv, folder.file("sweep.csv"))
    return {"sweep": sweep, "computed": computed, "cached": len(points) - computed,
            "recomputed": recomputed}


# ---------------------------------------------------------------------------
# calibration-mc


#: The "units" map of calibration-mc's summary.json (docs/formats.md, "Units"):
#: fractions of the trials and moments of the z-scores, all dimensionless.
CALIBRATION_MC_UNITS = {"parameters.*.within_3_sigma": "1", "parameters.*.coverage_95": "1",
                        "parameters.*.z_mean": "1", "parameters.*.z_std": "1",
                        "pooled_coverage_95": "1", "outliers": "count", "flagged": "count"}


def summarize_calibration(trials):
    """Recovery statistics over Monte Carlo trials (as the long calibration
    test): per parameter the fraction of |z| < 3 and the 95% coverage
    (|z| < 1.959964), pooled coverage, planted and flagged outliers."""
    z = {}
    for t in trials:
        for name, v in t["z"].items():
            z.setdefault(name, []).append(v)
    params = {}
    pairs = covered = 0
    for name in sorted(z):
        v = z[name]
        w3 = sum(abs(x) < 3.0 for x in v)
        w95 = sum(abs(x) < 1.959964 for x in v)
        pairs += len(v)
        covered += w95
        mean = sum(v) / len(v)
        sd = math.sqrt(sum((x - mean) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
        params[name] = {"trials": len(v), "within_3_sigma": w3 / len(v),
                        "coverage_95": w95 / len(v), "z_mean": mean, "z_std": sd}
    return {"schema": "rtwin.calibration-mc/1", "seeds": [t["seed"] for t in trials],
            "parameters": params, "pooled_coverage_95": covered / pairs if pairs else None,
            "outliers": sum(t["outliers"] for t in trials),
            "flagged": sum(t["flagged"] for t in trials),
            "units": dict(CALIBRATION_MC_UNITS)}



def calibration_mc(seeds, out, samples=300, model=None, scheduler="local", workers=None,
                   cache=None, client=None, progress=True,
                   scheduler_timeout=SCHEDULER_TIMEOUT, ship_inputs=False):
    """Kinematic-calibration Monte Carlo on Dask, one task per seed: writes
    out/trials.json (every seed's result, in seed order) and out/summary.json
    (summarize_calibration). Returns a dict with both and the task counts (as
    :func:`replay`; ship_inputs too: the model is checked on the workers)."""
    model = _absolute(str(model or os.path.join(rtwin.MJCF_DIR, "rtw_arm.xml")))
    if not os.path.isfile(model):
        raise rtwin.InputError(f"{model}: cannot open the model file")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("calibration-mc: give at least one seed")
    cache = cache_dir(cache)
    digest = _file_digest(model)
    # An MJCF includes other files: checked on the worker, never shipped.
    inputs = input_files([model], {model: digest})
    entries = []
    for seed in seeds:
        key = task_key("calibration-mc", {"seed": seed, "samples": samples, "model": model,
                                          "model_sha256": digest})
        f = os.path.join(cache, "calibration-mc", key + ".json")
        entries.append((key, f, calibration_task, (seed, samples, model, f), inputs))
    with output_set(out, "rtwin.batch calibration-mc", inputs=[model],
                    seeds={"seeds": seeds}) as folder:
        computed, recomputed = _run_cached("calibration-mc", entries, client, scheduler, workers,
                                            progress, scheduler_timeout, ship_inputs)
        trials = _load_json(e[1] for e in entries)
        summary = summarize_calibration(trials)
        _write_json(trials, folder.file("trials.json"))
        _write_json(summary, folder.file("summary.json"))
    return {"summary": summary, "trials": trials, "computed": computed,
            "cached": len(seeds) - computed, "recomputed": recomputed}


# ---------------------------------------------------------------------------
# teleop-compare

#: The study options of :func:`teleop_compare` (those of rtwin.teleop_compare
#: and ``rtwin teleop compare``; jobs is the batch's: one thread per task).
COMPARE_OPTIONS = ("controllers", "samples", "trials", "subjects", "task", "seed", "delay_ms",
                   "jitter_ms", "loss", "k_hop", "target_force", "weber", "scale", "duration",
                   "position_weber", "ideal_noise")


def teleop_compare_task(study, subject, sample, trial, out_file):
    """The runs (subject, sample, trial) of the study, every controller of it
    (the paired runs of one seed): rtwin.teleop_compare_part on one thread;
    stores the part as JSON."""
    if not _entry_ok(out_file):
        # mjcf_dir left out: the worker's own bundled scenes (checked against
        # the client's by sha256 before the task runs, see run_task).
        study = {k: v for k, v in study.items() if k != "mjcf_dir"}
        _store_json(rtwin.teleop_compare_part(**study, jobs=1, subset_subjects=[subject],
                                              subset_samples=[sample], subset_trials=[trial]),
                    out_file)
    return out_file


def _scenes_digest(mjcf_dir):
    """sha256 of the scene folder's MJCF files (the palpation scenes include
    the gel, block and arm files beside them)."""
    names = sorted(n for n in os.listdir(mjcf_dir) if n.endswith(".xml"))
    return _file_digests([os.path.join(mjcf_dir, n) for n in names])


def teleop_compare(out, scheduler="local", workers=None, cache=None, client=None, progress=True,
                   plots=True, scheduler_timeout=SCHEDULER_TIMEOUT, ship_inputs=False, **study):
    """``rtwin teleop compare --out OUT`` on Dask: the study (the options of
    :func:`rtwin.teleop_compare` in `study`: controllers, samples, trials,
    subjects, task, seed, the channel, operator and observer options; jobs
    is not one: each task runs on one thread) split into one task per run
    (subject, sample, trial), each running that run for every controller,
    merged by rtwin's own merge (rtwin.teleop_compare_merge) into the report
    the one command writes, with the same statistics block, psychometric.png
    and paired.png (plots=False: none, as --no-plots). A task's cache key
    holds the run, the controllers, every other study option, the scene
    files' contents and the rtwin version but not trials or subjects, so a
    larger study reuses the runs of a smaller one. wall_s of the report is
    this call's, cpu_s the sum of its parts' (cached ones included).
    The scene files are checked on each worker against the client's sha256
    (in the worker's own rtwin.MJCF_DIR, with or without ship_inputs: an
    MJCF includes other files and is never shipped; ship_inputs brings the
    parts back by content, so the cache needs not be shared).
    Returns a dict: report, and the task counts (as :func:`replay`)."""
    unknown = set(study) - set(COMPARE_OPTIONS)
    if unknown:
        raise TypeError(f"teleop_compare: unknown options {sorted(unknown)}")
    _check_workers(workers)
    _check_timeout(scheduler_timeout)
    _scheduler_address(scheduler)
    # Checked and normalised by the library (the messages of rtwin.teleop_compare).
    options = rtwin.teleop_compare_check(**study)
    options.pop("jobs")
    mjcf_dir = options["mjcf_dir"]
    scene_files = _scenes_digest(mjcf_dir)
    cache = cache_dir(cache)
    inputs = input_files(list(scene_files), scene_files)
    run_options = {k: v for k, v in options.items() if k not in ("trials", "subjects", "mjcf_dir")}
    entries = []
    for subject in range(1, options["subjects"] + 1):
        for sample in options["samples"]:
            for trial in range(options["trials"]):
                key = task_key("teleop-compare", {"options": run_options, "subject": subject,
                                                  "sample": sample, "trial": trial,
                                                  "scenes": {os.path.basename(f): d for f, d
                                                             in scene_files.items()}})
                path = os.path.join(cache, "teleop-compare", key + ".json")
                entries.append((key, path, teleop_compare_task,
                                (options, subject, sample, trial, path), inputs))
    seeds = {"seed": options["seed"]}
    with output_set(out, "rtwin.batch teleop-compare", inputs=list(scene_files), seeds=seeds) as folder:
        start = time.monotonic()
        computed, recomputed = _run_cached("teleop-compare", entries, client, scheduler, workers,
                                            progress, scheduler_timeout, ship_inputs)
        parts = _load_json(e[1] for e in entries)
        # The extension's own merge (not the wrapper: the report carries the
        # provenance of this output set); the statistics and plots as the CLI's.
        report = rtwin._rtwin.teleop_compare_merge(
            parts, **options, jobs=1, plots=False, wall_s=time.monotonic() - start,
            cpu_s=sum(p["cpu_s"] for p in parts))
        report["statistics"] = rtwin._teleop_study(report, folder.temporary_path, plots)
        _write_json(report, folder.file("report.json"))
    return {"report": report, "computed": computed, "cached": len(entries) - computed,
            "recomputed": recomputed, "parts": [e[1] for e in entries]}


# ---------------------------------------------------------------------------
# Command line


def _add_cluster(p):
    """The options of where the tasks run and where their results are kept."""
    p.add_argument("--scheduler", type=_scheduler_arg, default="local",
                   help="'local' (a LocalCluster, one worker per core), tcp://HOST:PORT (a "
                        "running Dask scheduler, which must answer within --scheduler-timeout; "
                        "exit 1 otherwise), or 'inline' (this process, no Dask)")
    p.add_argument("--scheduler-timeout", type=_timeout_arg, default=SCHEDULER_TIMEOUT,
                   metavar="S",
                   help=f"seconds a tcp:// scheduler has to answer, in "
                        f"[{MIN_SCHEDULER_TIMEOUT:g}, {MAX_SCHEDULER_TIMEOUT:g}] "
                        f"(default {SCHEDULER_TIMEOUT:g})")
    p.add_argument("--workers", type=_workers_arg, default=None,
                   help=f"workers of the local cluster, in [1, {MAX_WORKERS}] (default: one per core)")
    p.add_argument("--cache", default=None,
                   help="folder of the cached task results (default $RTWIN_CACHE or "
                        "~/.cache/rtwin/batch); must be shared with the workers")
    p.add_argument("--ship-inputs", action="store_true",
                   help="send the input files to the workers by content (sha256-verified) and "
                        "bring the results back the same way: for workers that share no file "
                        "system with this machine (default: the workers read the inputs at "
                        "their absolute paths, checked on each worker)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_common(p):
    p.add_argument("trials", nargs="+", metavar="TRIAL",
                   help="trial files (rtwin CSV, JIGSAWS .txt, d-lfd Arm1_/Arm2_*.csv)")
    p.add_argument("--out", required=True, help="output folder")
    _add_cluster(p)
    p.add_argument("--format", default="auto", choices=["auto", "rtwin", "jigsaws", "dlfd"])
    p.add_argument("--rate", type=_finite_arg, default=0.0,
                   help="Hz of formats without time stamps (default: jigsaws 30, dlfd 20)")
    p.add_argument("--placement", default=None, help="placement JSON (docs/replay.md)")
    p.add_argument("--limits", default="", choices=["", "as_built", "next_generation"])
    p.add_argument("--geometry", default=None, help="slave geometry JSON (docs/formats.md)")
    p.add_argument("--exact-legs", action="store_true", help="exact leg model")
    p.add_argument("--singular-deg", type=_finite_arg, default=10.0)
    p.add_argument("--idle-speed", type=_finite_arg, default=0.0)
    p.add_argument("--idle-angular", type=_finite_arg, default=0.2)
    p.add_argument("--idle-min-time", type=_finite_arg, default=1.0)


def _settings(a):
    return dict(geometry=a.geometry, placement=a.placement, limits=a.limits, format=a.format,
                rate=a.rate, exact_legs=a.exact_legs, singular_deg=a.singular_deg,
                idle_speed=a.idle_speed, idle_angular=a.idle_angular,
                idle_min_time=a.idle_min_time)


def _floats(text, name):
    """'lo:hi:step' (inclusive) or 'a,b,c', as `rtwin ports`."""
    try:
        if ":" in text:
            lo, hi, step = (float(x) for x in text.split(":"))
            if not step > 0 or hi < lo or (hi - lo) / step > 10000:
                raise ValueError
            out, k = [], 0
            while lo + k * step <= hi + 1e-9 * step:
                out.append(lo + k * step)
                k += 1
            return out
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"{name} '{text}': expected lo:hi:step or a comma-separated list") \
            from None


def _print_counts(r):
    n = r["recomputed"]
    damaged = f" ({n} damaged {'entry' if n == 1 else 'entries'} recomputed)" if n else ""
    print(f"batch: {r['computed']} tasks computed, {r['cached']} from the cache{damaged}")


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m rtwin.batch",
        description="rtwin batch runs on Dask, cached and resumable (docs/python.md)")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("replay", help="rtwin replay, one task per trial")
    _add_common(p)
    p.add_argument("--no-plots", action="store_true", help="do not run scripts/plot_replay.py")
    p.add_argument("--sim", action="store_true",
                   help="also drive the MuJoCo twin with each joint trajectory (rtwin replay --sim)")
    p.add_argument("--sim-scene", default="",
                   help="scene for --sim (default: mjcf/rtw/scene_bimanual.xml)")
    p.add_argument("--per-trial", action="store_true",
                   help="also print one row per trial and arm (rtwin replay --per-trial)")
    q = sub.add_parser("ports", help="rtwin ports, one task per elevation")
    _add_common(q)
    q.add_argument("--elevation-deg", default="0:60:10")
    q.add_argument("--azimuth-deg", default="-60:60:15")
    q.add_argument("--distance", default="0.2")
    q.add_argument("--tilt-deg", default="0,10")
    q.add_argument("--tilt-directions", type=int, default=4)
    q.add_argument("--stride", type=int, default=0)
    q.add_argument("--top", type=int, default=5)
    t = sub.add_parser("teleop-sweep", help="teleop controller gains, one task per gain point")
    t.add_argument("--arch", default="perr,kff,pff", help="architectures: perr,kff,pff")
    t.add_argument("--kp", default="100,300,1000", help="kp values (N/m): lo:hi:step or a,b,c")
    t.add_argument("--kd", default="1,10", help="kd values (N s/m)")
    t.add_argument("--kf", default="0.1,0.5,1", help="kf values (-)")
    t.add_argument("--alpha", default="0.5", help="P+FF blends in [0, 1] (pff only)")
    t.add_argument("--model", default=None,
                   help="teleop model JSON (docs/formats.md; default: the Phantom 1.5 model)")
    t.add_argument("--out", required=True, help="output folder (sweep.json, sweep.csv)")
    _add_cluster(t)
    tc = sub.add_parser("teleop-compare",
                        help="rtwin teleop compare (the palpation study), one task per run "
                             "(subject, sample, trial) with every controller")
    tc.add_argument("--controllers", default=None, help="comma-separated: perr,kff,pff,probe (default all)")
    tc.add_argument("--samples", default=None, help="comma-separated rod depths (mm): 8,10,12,14 (default all)")
    tc.add_argument("--trials", type=int, default=None, help="trials per controller and sample, in [1, 1000] (20)")
    tc.add_argument("--subjects", type=int, default=None, help="operator profiles s1 .. sN, N in [1, 3] (1)")
    tc.add_argument("--task", default=None, help="scan (the thesis's 2 Hz palpation) or tap (20 Hz) (scan)")
    tc.add_argument("--seed", type=int, default=None, help="seed of the study, in [0, 2^64 - 1] (1)")
    for flag, what in (("--delay-ms", "one-way channel delay, ms, in [0, 1000]"),
                       ("--jitter-ms", "channel jitter, ms, in [0, 1000]"),
                       ("--loss", "packet-loss probability in [0, 1)"),
                       ("--k-hop", "operator arm stiffness, N/mm, in [0.2, 2]"),
                       ("--target-force", "operator's push, N, in (0, 5]"),
                       ("--weber", "stiffness Weber fraction, in [0, 2]"),
                       ("--scale", "slave m per master m, in [0.1, 10]"),
                       ("--duration", "trial length, s, in [1, 60]"),
                       ("--position-weber", "compliance observer's depth Weber fraction, in [0.01, 2]"),
                       ("--ideal-noise", "ideal observer's force noise, N per 10 ms, in [0.01, 10]")):
        tc.add_argument(flag, type=_finite_arg, default=None, help=what + " (default: rtwin teleop compare's)")
    tc.add_argument("--no-plots", action="store_true",
                    help="no statistics block or plots (as rtwin teleop compare --no-plots)")
    tc.add_argument("--out", required=True, help="output folder (report.json, psychometric.png, paired.png)")
    _add_cluster(tc)
    c = sub.add_parser("calibration-mc", help="kinematic-calibration Monte Carlo, one task per seed")
    c.add_argument("--seeds", default="1:20", help="seeds: lo:hi (inclusive) or a,b,c")
    c.add_argument("--samples", type=int, default=300, help="poses per synthetic recording")
    c.add_argument("--model", default=None, help="arm MJCF (default mjcf/rtw/rtw_arm.xml)")
    c.add_argument("--out", required=True, help="output folder (trials.json, summary.json)")
    _add_cluster(c)
    a = parser.parse_args(argv)
    global _COMMAND_LINE
    _COMMAND_LINE = [sys.executable, "-m", "rtwin.batch"] + list(sys.argv[1:] if argv is None else argv)
    try:
        if a.command == "calibration-mc":
            if ":" in a.seeds:
                lo, hi = (int(x) for x in a.seeds.split(":"))
                seeds = list(range(lo, hi + 1))
            else:
                seeds = [int(x) for x in a.seeds.split(",")]
            r = calibration_mc(seeds, a.out, samples=a.samples, model=a.model,
                               scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                               progress=not a.no_progress,
                               scheduler_timeout=a.scheduler_timeout, ship_inputs=a.ship_inputs)
            s = r["summary"]
            for name, p in s["parameters"].items():
                print(f"{name:<24} trials {p['trials']:3d}  |z|<3 {100 * p['within_3_sigma']:5.1f}%  "
                      f"95%-coverage {100 * p['coverage_95']:5.1f}%")
            print(f"pooled 95% coverage {100 * s['pooled_coverage_95']:.2f}%; outliers "
                  f"{s['outliers']}, flagged {s['flagged']}")
            _print_counts(r)
            print(f"wrote {os.path.join(a.out, 'summary.json')}")
        elif a.command == "teleop-compare":
            study = {k: getattr(a, k) for k in COMPARE_OPTIONS if getattr(a, k) is not None}
            r = teleop_compare(a.out, scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                               progress=not a.no_progress, plots=not a.no_plots,
                               scheduler_timeout=a.scheduler_timeout, ship_inputs=a.ship_inputs,
                               **study)
            rep = r["report"]
            stats = rep["statistics"]
            print(rep["table"] + (stats["table"] if isinstance(stats.get("table"), str) else ""), end="")
            _print_counts(r)
            print(f"wrote {os.path.join(a.out, 'report.json')}")
        elif a.command == "teleop-sweep":
            r = teleop_sweep(a.out, arch=a.arch.split(","), kp=_floats(a.kp, "--kp"),
                             kd=_floats(a.kd, "--kd"), kf=_floats(a.kf, "--kf"),
                             alpha=_floats(a.alpha, "--alpha"), model=a.model,
                             scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                             progress=not a.no_progress,
                             scheduler_timeout=a.scheduler_timeout, ship_inputs=a.ship_inputs)
            sw = r["sweep"]
            print(f"{len(sw['points'])} gain points, "
                  f"{sum(p['feasible'] for p in sw['points'])} feasible")
            for tag, b in sw["best_feasible"].items():
                g = b["gains"]
                print(f"{tag:<10} best feasible: kp {g['kp']:.6g} N/m, kd {g['kd']:.6g} N s/m, "
                      f"kf {g['kf']:.6g}: fidelity_worst {b['fidelity_worst']:.6g}")
            _print_counts(r)
            print(f"wrote {os.path.join(a.out, 'sweep.json')}")
        elif a.command == "replay":
            r = replay(a.trials, a.out, scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                       progress=not a.no_progress, scheduler_timeout=a.scheduler_timeout,
                       plots=not a.no_plots, sim=a.sim, sim_scene=a.sim_scene,
                       ship_inputs=a.ship_inputs, **_settings(a))
            if a.per_trial:
                print(rtwin.per_trial_table(r["report"]), end="")
            print(rtwin.summary_table(r["report"]), end="")
            _print_counts(r)
            print(f"wrote {os.path.join(a.out, 'report.json')}")
        else:
            r = ports(a.trials, a.out, elevation_deg=_floats(a.elevation_deg, "--elevation-deg"),
                      azimuth_deg=_floats(a.azimuth_deg, "--azimuth-deg"),
                      distance=_floats(a.distance, "--distance"),
                      tilt_deg=_floats(a.tilt_deg, "--tilt-deg"),
                      tilt_directions=a.tilt_directions, stride=a.stride, top=a.top,
                      scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                      progress=not a.no_progress, scheduler_timeout=a.scheduler_timeout,
                      ship_inputs=a.ship_inputs, **_settings(a))
            for arm, e in r["result"]["arms"].items():
                if not e["searched"]:
                    print(f"{arm:<6} no trial has a stream for this arm")
                    continue
                b, d = e["best"][0], e["default"]
                print(f"{arm:<6} best port: elevation {b['elevation_deg']:.0f} deg, azimuth "
                      f"{b['azimuth_deg']:.0f} deg, distance {b['distance']:.3f} m, tilt "
                      f"{b['tilt_deg']:.0f} deg: within limits "
                      f"{100 * b['reachable_fraction']:.1f}% (training-box port "
                      f"{100 * d['reachable_fraction']:.1f}%)")
            _print_counts(r)
            print(f"wrote {os.path.join(a.out, 'ports.json')}")
    except (SchedulerError, WorkerInputError) as e:  # before OSError: the cluster, exit 1
        print(f"rtwin.batch: error: {e}", file=sys.stderr)
        return 1
    except (ValueError, OSError) as e:  # rtwin.InputError is a ValueError
        print(_error_text(e), file=sys.stderr)
        return 2
    return 0


def _error_text(e):
    """The error line of the command line, with the worker that raised it
    (run_task's note) after the message."""
    notes = " ".join(str(n) for n in getattr(e, "__notes__", ()))
    return f"rtwin.batch: error: {e}" + (f" {notes}" if notes else "")


if __name__ == "__main__":
    # Run as rtwin.batch, not as __main__: the tasks then pickle by name (a
    # worker imports rtwin.batch), not by value with this module's state.
    from rtwin import batch as _batch
    sys.exit(_batch.main())
