"""Batch runs of rtwin on Dask (docs/python.md).

One Dask task per trial (replay), per port-grid elevation (ports), per gain
point (teleop-sweep) or per seed (calibration-mc); every
finished task's result is stored on disk under a key of its inputs (the file
contents, the settings, the rtwin version), so a batch that was interrupted
resumes where it stopped, and a repeated batch recomputes nothing. The results
are merged by rtwin's own merge code (``rtwin replay-merge``), so the output
folder holds what ``rtwin replay TRIAL... --out DIR`` writes.

Command line::

    python -m rtwin.batch replay TRIAL... --out DIR [--placement P]
        [--scheduler local|tcp://HOST:PORT] [--workers N] [--cache DIR]
    python -m rtwin.batch ports TRIAL... --out DIR [grid options]
    python -m rtwin.batch teleop-sweep --arch perr,kff,pff --kp 0.1,0.3,1 \
        --kd 0.001,0.01 --kf 0.1,0.5,1 [--alpha 0.25,0.5] --out DIR
    python -m rtwin.batch calibration-mc --seeds 1:100 --out DIR

``--scheduler local`` (the default) starts a ``distributed.LocalCluster`` with
one single-threaded worker process per core; an address connects to a running
scheduler (``dask scheduler``, dask-jobqueue, ...); ``inline`` runs the tasks
one after the other in this process, without Dask (the single-process run). Workers must see the input
files and the cache folder (a shared file system on a cluster).
"""

import argparse
import concurrent.futures
import contextlib
import hashlib
import json
import logging
import math
import os
import shutil
import sys
import tempfile
import time

import rtwin

#: Bumped when the meaning of a cached result changes.
CACHE_FORMAT = 1

_REPLAY_DEFAULTS = dict(geometry=None, placement=None, limits="", format="auto", rate=0.0,
                        exact_legs=False, singular_deg=10.0, idle_speed=0.0, idle_angular=0.2,
                        idle_min_time=1.0)


def default_cache_dir():
    """$RTWIN_CACHE, else ~/.cache/rtwin/batch."""
    return os.environ.get("RTWIN_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "rtwin", "batch")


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


def task_key(kind, payload):
    """sha256 of a task's inputs: kind, rtwin and cache versions, payload."""
    text = json.dumps({"kind": kind, "rtwin": rtwin.__version__, "cache": CACHE_FORMAT,
                       "payload": payload}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


# ---------------------------------------------------------------------------
# Tasks (run on the workers; module-level so that they pickle by name)


@contextlib.contextmanager
def output_set(out, command):
    """The output policy of every rtwin command (docs/formats.md, "Outputs"),
    through rtwin's own code (``rtwin._rtwin.OutputFolder``): yields the
    folder; its files go into ``<out>.tmp-<pid>`` (``folder.file(name)``,
    ``folder.temporary_path``), swapped into place when the block ends. An
    existing ``out`` is replaced only when empty or marked ``.rtwin-output``
    (InputError otherwise, before any work); an error, KeyboardInterrupt or
    SIGTERM/SIGHUP leaves nothing and the previous set untouched."""
    folder = rtwin._rtwin.OutputFolder(os.fspath(out), command)
    try:
        yield folder
    except BaseException:
        folder.abort()
        raise
    folder.commit()


def _atomic_dir(final, fill):
    """Calls fill(tmp) and renames tmp to `final` (a crash leaves no entry)."""
    if os.path.isdir(final):
        return final
    parent = os.path.dirname(final)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".tmp-", dir=parent)
    try:
        fill(tmp)
        try:
            os.rename(tmp, final)
        except OSError:
            if not os.path.isdir(final):  # not another worker's identical result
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
    if os.path.exists(out_file):
        return out_file
    _write_json(rtwin.search_ports(trials, elevation_deg=[elevation_deg], jobs=1, **grid,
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


def teleop_point_task(arch, kp, kd, kf, alpha, model, out_file):
    """One gain point of a teleop sweep (rtwin.teleop_evaluate); stores its dict
    as JSON. model: the model's JSON dict (None: the Phantom 1.5 model)."""
    if not os.path.exists(out_file):
        _write_json(rtwin.teleop_evaluate(arch, kp, kd, kf, alpha=alpha, model=model), out_file)
    return out_file


def calibration_task(seed, samples, model, out_file):
    """One seed of the calibration Monte Carlo; stores its dict as JSON."""
    if not os.path.exists(out_file):
        _write_json(rtwin.calibration_trial(seed, samples, model), out_file)
    return out_file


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


@contextlib.contextmanager
def connect(scheduler="local", workers=None, quiet=False):
    """A distributed.Client: a LocalCluster (one single-threaded worker process
    per core, or `workers`) for 'local', else the scheduler at the address."""
    _check_workers(workers)
    from distributed import Client, LocalCluster

    if scheduler in (None, "", "local"):
        n = workers or os.cpu_count() or 1
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                          dashboard_address="127.0.0.1:0", host="127.0.0.1",
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            if not quiet:
                print(f"[batch] local cluster: {n} workers; dashboard {client.dashboard_link}",
                      file=sys.stderr)
            yield client
    else:
        with Client(scheduler, timeout="20s") as client:
            if not quiet:
                link = client.dashboard_link or "(none)"
                print(f"[batch] scheduler {scheduler}; dashboard {link}", file=sys.stderr)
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


def _run_tasks(client, label, todo, total, progress=True):
    """Submits `todo`, (key, function, args) of the tasks not in the cache,
    and waits, drawing the progress; returns the number computed."""
    from distributed import as_completed

    bar = Progress(label, total, total - len(todo), progress)
    futures = [client.submit(fn, *args, key=f"rtwin-{label}-{key}", pure=False)
               for key, fn, args in todo]
    for future in as_completed(futures):
        future.result()  # re-raises the task's exception with its message
        bar.step()
    bar.finish()
    return len(futures)


def _run_cached(label, entries, client, scheduler, workers, progress):
    """entries: (key, cache path, function, args) of every task; runs those
    whose cache entry (file or folder) is missing, on `client` or a cluster
    from connect(). Returns the number computed."""
    _check_workers(workers)
    todo = [(key, fn, args) for key, path, fn, args in entries if not os.path.exists(path)]
    if not todo:
        Progress(label, len(entries), len(entries), progress).finish()
        return 0
    if client is None and scheduler == "inline":
        bar = Progress(label, len(entries), len(entries) - len(todo), progress)
        for _, fn, args in todo:
            fn(*args)
            bar.step()
        bar.finish()
        return len(todo)
    with (contextlib.nullcontext(client) if client is not None
          else connect(scheduler, workers, quiet=not progress)) as c:
        return _run_tasks(c, label, todo, len(entries), progress)


def _load_json(paths):
    out = []
    for path in paths:
        with open(path) as f:
            out.append(json.load(f))
    return out


# ---------------------------------------------------------------------------
# replay


def replay(trials, out, scheduler="local", workers=None, cache=None, client=None,
           progress=True, plots=False, sim=False, sim_scene="", **settings):
    """``rtwin replay TRIAL... --out OUT`` on Dask: one task per trial, merged
    by rtwin's shard merge. Settings as :func:`rtwin.replay`; sim (and
    sim_scene) as ``rtwin replay --sim``: each task also drives the twin.
    Returns a dict: report (the merged report.json), computed and cached task
    counts."""
    _check_workers(workers)
    unknown = set(settings) - set(_REPLAY_DEFAULTS)
    if unknown:
        raise TypeError(f"replay: unknown settings {sorted(unknown)}")
    settings = {**_REPLAY_DEFAULTS, **settings}
    if sim:
        sim_scene = str(sim_scene or os.path.join(rtwin.MJCF_DIR, "scene_bimanual.xml"))
        if not os.path.isfile(sim_scene):
            raise rtwin.InputError(f"{sim_scene}: cannot open the scene file")
        settings.update(sim=True, sim_scene=sim_scene)
    trials = [str(t) for t in trials]
    cache = cache or default_cache_dir()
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
    entries = []
    for i, path in enumerate(unique):
        shard = f"{i}/{n}"
        key = task_key("replay", {"trials": unique, "shard": shard, "settings": skey,
                                  "files": [digest[f] for f in files[path]]})
        d = os.path.join(cache, "replay", key)
        entries.append((key, d, replay_shard_task, (unique, shard, settings, d)))
    with output_set(out, "rtwin.batch replay") as folder:
        computed = _run_cached("replay", entries, client, scheduler, workers, progress)
        dirs = [e[1] for e in entries]
        # Merged into the (empty) temporary folder, plots drawn there: one set.
        report = rtwin.merge_shards(dirs, folder.temporary_path)
        if plots:
            why = rtwin.plot("replay", folder.temporary_path)
            if why:
                print(f"rtwin.batch: warning: plots skipped: {why}", file=sys.stderr)
    return {"report": report, "computed": computed, "cached": n - computed, "shards": dirs}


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
          workers=None, cache=None, client=None, progress=True, **settings):
    """``rtwin ports`` on Dask: one task per elevation of the grid; the
    candidates are ranked together as one search does. Writes out/ports.json
    (every candidate of each arm, best first, and the `top` best),
    out/placement_best.json and the coverage maps out/coverage_<arm>.csv, as
    ``rtwin ports``. Returns a dict with the result and task counts."""
    settings = {**_REPLAY_DEFAULTS, **settings}
    trials = [str(t) for t in trials]
    cache = cache or default_cache_dir()
    grid = dict(azimuth_deg=list(azimuth_deg), distance=list(distance), tilt_deg=list(tilt_deg),
                tilt_directions=tilt_directions, stride=stride, top=top)
    # Every file of every trial (a d-lfd pair is two).
    paths = {t: _trial_files(t, settings["format"]) for t in trials}
    digest = _file_digests([f for fs in paths.values() for f in fs])
    files = {t: [digest[f] for f in fs] for t, fs in paths.items()}
    skey = _settings_key(settings)
    elevations = list(elevation_deg)
    entries = []
    for e in elevations:
        key = task_key("ports", {"trials": trials, "files": files, "elevation_deg": e,
                                 "grid": grid, "settings": skey})
        f = os.path.join(cache, "ports", key + ".json")
        entries.append((key, f, ports_task, (trials, e, grid, settings, f)))
    with output_set(out, "rtwin.batch ports") as folder:
        computed = _run_cached("ports", entries, client, scheduler, workers, progress)
        parts = _load_json(e[1] for e in entries)
        result = {"schema": "rtwin.ports/1", "trials": trials, "arms": {}}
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
    return {"result": result, "computed": computed, "cached": len(elevations) - computed}


# ---------------------------------------------------------------------------
# teleop-sweep

#: Columns of sweep.csv (units: kp N/mm, kd N s/mm, fidelity_worst_K N/mm).
SWEEP_COLUMNS = ("arch", "alpha", "kp", "kd", "kf", "nominally_stable", "robust_stability",
                 "tracking", "fidelity_nominal", "fidelity_worst", "fidelity_worst_K",
                 "feasible", "violation")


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
             "units": "kp N/mm, kd N s/mm, kf and alpha -, fidelity_worst_K N/mm",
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


def teleop_sweep(out, arch=("perr", "kff", "pff"), kp=(0.1, 0.3, 1.0), kd=(0.001, 0.01),
                 kf=(0.1, 0.5, 1.0), alpha=(0.5,), model=None, scheduler="local", workers=None,
                 cache=None, client=None, progress=True):
    """A controller-gain sweep on Dask, one task per gain point (``rtwin teleop
    evaluate`` of each; see :func:`sweep_grid` for the order): writes
    out/sweep.json (every point's measures, the best feasible point per
    architecture) and out/sweep.csv (SWEEP_COLUMNS), the same for any scheduler.
    model: None (Phantom 1.5), a TeleopModel, a dict or a model file. Returns a
    dict with the sweep and the task counts."""
    points = sweep_grid(arch, kp, kd, kf, alpha)
    mjson = _model_json(model)
    name = rtwin.TeleopModel.phantom().name if mjson is None else mjson["name"]
    cache = cache or default_cache_dir()
    entries = []
    for a, p, d, f, al in points:
        key = task_key("teleop-sweep", {"arch": a, "kp": p, "kd": d, "kf": f, "alpha": al,
                                        "model": mjson})
        path = os.path.join(cache, "teleop-sweep", key + ".json")
        entries.append((key, path, teleop_point_task, (a, p, d, f, al, mjson, path)))
    with output_set(out, "rtwin.batch teleop-sweep") as folder:
        computed = _run_cached("teleop-sweep", entries, client, scheduler, workers, progress)
        results = _load_json(e[1] for e in entries)
        sweep, csv = merge_sweep(points, results, name)
        _write_json(sweep, folder.file("sweep.json"))
        _write_text(csv, folder.file("sweep.csv"))
    return {"sweep": sweep, "computed": computed, "cached": len(points) - computed}


# ---------------------------------------------------------------------------
# calibration-mc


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
            "flagged": sum(t["flagged"] for t in trials)}


def calibration_mc(seeds, out, samples=300, model=None, scheduler="local", workers=None,
                   cache=None, client=None, progress=True):
    """Kinematic-calibration Monte Carlo on Dask, one task per seed: writes
    out/trials.json (every seed's result, in seed order) and out/summary.json
    (summarize_calibration). Returns a dict with both and the task counts."""
    model = str(model or os.path.join(rtwin.MJCF_DIR, "rtw_arm.xml"))
    if not os.path.isfile(model):
        raise rtwin.InputError(f"{model}: cannot open the model file")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("calibration-mc: give at least one seed")
    cache = cache or default_cache_dir()
    digest = _file_digest(model)
    entries = []
    for seed in seeds:
        key = task_key("calibration-mc", {"seed": seed, "samples": samples, "model": model,
                                          "model_sha256": digest})
        f = os.path.join(cache, "calibration-mc", key + ".json")
        entries.append((key, f, calibration_task, (seed, samples, model, f)))
    with output_set(out, "rtwin.batch calibration-mc") as folder:
        computed = _run_cached("calibration-mc", entries, client, scheduler, workers, progress)
        trials = _load_json(e[1] for e in entries)
        summary = summarize_calibration(trials)
        _write_json(trials, folder.file("trials.json"))
        _write_json(summary, folder.file("summary.json"))
    return {"summary": summary, "trials": trials, "computed": computed,
            "cached": len(seeds) - computed}


# ---------------------------------------------------------------------------
# Command line


def _add_common(p):
    p.add_argument("trials", nargs="+", metavar="TRIAL",
                   help="trial files (rtwin CSV, JIGSAWS .txt, d-lfd Arm1_/Arm2_*.csv)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--scheduler", default="local",
                   help="'local' (a LocalCluster, one worker per core), tcp://HOST:PORT, or "
                        "'inline' (this process, no Dask)")
    p.add_argument("--workers", type=_workers_arg, default=None,
                   help=f"workers of the local cluster, in [1, {MAX_WORKERS}] (default: one per core)")
    p.add_argument("--cache", default=None,
                   help="folder of the cached task results (default $RTWIN_CACHE or "
                        "~/.cache/rtwin/batch); must be shared with the workers")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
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
    t.add_argument("--kp", default="0.1,0.3,1", help="kp values (N/mm): lo:hi:step or a,b,c")
    t.add_argument("--kd", default="0.001,0.01", help="kd values (N s/mm)")
    t.add_argument("--kf", default="0.1,0.5,1", help="kf values (-)")
    t.add_argument("--alpha", default="0.5", help="P+FF blends in [0, 1] (pff only)")
    t.add_argument("--model", default=None,
                   help="teleop model JSON (docs/formats.md; default: the Phantom 1.5 model)")
    t.add_argument("--out", required=True, help="output folder (sweep.json, sweep.csv)")
    t.add_argument("--scheduler", default="local")
    t.add_argument("--workers", type=_workers_arg, default=None)
    t.add_argument("--cache", default=None)
    t.add_argument("--no-progress", action="store_true")
    c = sub.add_parser("calibration-mc", help="kinematic-calibration Monte Carlo, one task per seed")
    c.add_argument("--seeds", default="1:20", help="seeds: lo:hi (inclusive) or a,b,c")
    c.add_argument("--samples", type=int, default=300, help="poses per synthetic recording")
    c.add_argument("--model", default=None, help="arm MJCF (default mjcf/rtw/rtw_arm.xml)")
    c.add_argument("--out", required=True, help="output folder (trials.json, summary.json)")
    c.add_argument("--scheduler", default="local")
    c.add_argument("--workers", type=_workers_arg, default=None)
    c.add_argument("--cache", default=None)
    c.add_argument("--no-progress", action="store_true")
    a = parser.parse_args(argv)
    try:
        if a.command == "calibration-mc":
            if ":" in a.seeds:
                lo, hi = (int(x) for x in a.seeds.split(":"))
                seeds = list(range(lo, hi + 1))
            else:
                seeds = [int(x) for x in a.seeds.split(",")]
            r = calibration_mc(seeds, a.out, samples=a.samples, model=a.model,
                               scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                               progress=not a.no_progress)
            s = r["summary"]
            for name, p in s["parameters"].items():
                print(f"{name:<24} trials {p['trials']:3d}  |z|<3 {100 * p['within_3_sigma']:5.1f}%  "
                      f"95%-coverage {100 * p['coverage_95']:5.1f}%")
            print(f"pooled 95% coverage {100 * s['pooled_coverage_95']:.2f}%; outliers "
                  f"{s['outliers']}, flagged {s['flagged']}")
            print(f"batch: {r['computed']} tasks computed, {r['cached']} from the cache")
            print(f"wrote {os.path.join(a.out, 'summary.json')}")
        elif a.command == "teleop-sweep":
            r = teleop_sweep(a.out, arch=a.arch.split(","), kp=_floats(a.kp, "--kp"),
                             kd=_floats(a.kd, "--kd"), kf=_floats(a.kf, "--kf"),
                             alpha=_floats(a.alpha, "--alpha"), model=a.model,
                             scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                             progress=not a.no_progress)
            sw = r["sweep"]
            print(f"{len(sw['points'])} gain points, "
                  f"{sum(p['feasible'] for p in sw['points'])} feasible")
            for tag, b in sw["best_feasible"].items():
                g = b["gains"]
                print(f"{tag:<10} best feasible: kp {g['kp']:.6g} N/mm, kd {g['kd']:.6g} N s/mm, "
                      f"kf {g['kf']:.6g}: fidelity_worst {b['fidelity_worst']:.6g}")
            print(f"batch: {r['computed']} tasks computed, {r['cached']} from the cache")
            print(f"wrote {os.path.join(a.out, 'sweep.json')}")
        elif a.command == "replay":
            r = replay(a.trials, a.out, scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                       progress=not a.no_progress, plots=not a.no_plots, sim=a.sim,
                       sim_scene=a.sim_scene, **_settings(a))
            print(rtwin.summary_table(r["report"]), end="")
            print(f"batch: {r['computed']} tasks computed, {r['cached']} from the cache")
            print(f"wrote {os.path.join(a.out, 'report.json')}")
        else:
            r = ports(a.trials, a.out, elevation_deg=_floats(a.elevation_deg, "--elevation-deg"),
                      azimuth_deg=_floats(a.azimuth_deg, "--azimuth-deg"),
                      distance=_floats(a.distance, "--distance"),
                      tilt_deg=_floats(a.tilt_deg, "--tilt-deg"),
                      tilt_directions=a.tilt_directions, stride=a.stride, top=a.top,
                      scheduler=a.scheduler, workers=a.workers, cache=a.cache,
                      progress=not a.no_progress, **_settings(a))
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
            print(f"batch: {r['computed']} tasks computed, {r['cached']} from the cache")
            print(f"wrote {os.path.join(a.out, 'ports.json')}")
    except (ValueError, OSError) as e:  # rtwin.InputError is a ValueError
        print(f"rtwin.batch: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
