#!/usr/bin/env python3
"""Benchmark of the Python package (docs/python.md, docs/benchmarks.md).

1. Python ``rtwin.ik`` over 1 M poses (one thread, numpy in and out) against
   the per-pose time of ``build/bench/kinematics_bench``'s batch
   (BM_RtwIkBatchAvx2, SolveIkBatch; the scalar path without AVX2), in
   paired rounds (C++, then Python with new arrays and with out= arrays):
   the geometric mean of the rounds' CPU-time ratios with a 95 % interval.
   Target: within 1.2x.
2. A replay batch on a local cluster with 2 workers against 1 worker, same
   trials, fresh caches, cluster start-up excluded. Target: >= 1.7x on 2
   cores.
3. The batch layer's per-task overhead: many tiny trials through
   ``rtwin.batch.replay`` (1 worker) against the same shards replayed and
   written in this process, divided by the number of tasks.

Not a test: it prints the figures and the machine's load average; a shared,
loaded machine makes the ratios noisy.

    PYTHONPATH=build/python .venv/bin/python bench/python_bench.py [--build build]
"""

import argparse
import json
import logging
import os
import subprocess
import sys
import tempfile
import time

# numpy's OpenBLAS threads spin after a BLAS call and would be counted in this
# process's CPU time; rtwin.ik does not use them.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import rtwin  # noqa: E402
import rtwin.batch  # noqa: E402


def cpp_ik_per_pose(build, min_time=1.0, repetitions=3):
    exe = os.path.join(build, "bench", "kinematics_bench")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "bench.json")
        subprocess.run([exe, "--benchmark_filter=^BM_RtwIkBatchAvx2$|^BM_RtwIkBatchScalar$",
                        f"--benchmark_repetitions={repetitions}",
                        f"--benchmark_min_time={min_time}", f"--benchmark_out={out}",
                        "--benchmark_out_format=json"], capture_output=True, check=True)
        with open(out) as f:
            runs = [b for b in json.load(f)["benchmarks"] if b.get("run_type") == "iteration"
                    and not b.get("error_occurred")]
    # The AVX2 batch where this CPU has it, else the scalar one; per pose.
    avx2 = [b for b in runs if b["name"].startswith("BM_RtwIkBatchAvx2")]
    runs = avx2 or runs
    unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[runs[0]["time_unit"]]
    per = runs[0]["poses_per_iteration"]
    return (min(b["real_time"] for b in runs) * unit / per,
            min(b["cpu_time"] for b in runs) * unit / per)


def ratio_interval(ratios):
    """Geometric mean of paired ratios with its 95 % t interval (on the logs)."""
    from scipy import stats

    logs = np.log(np.asarray(ratios))
    mean = logs.mean()
    half = stats.t.ppf(0.975, len(logs) - 1) * logs.std(ddof=1) / np.sqrt(len(logs))
    return np.exp(mean), np.exp(mean - half), np.exp(mean + half)


def sample_poses(n, seed=42):
    """Reachable X_FE from random joints through the FK (within the ranges)."""
    rng = np.random.default_rng(seed)
    poses = []
    while sum(len(p) for p in poses) < n:
        j = np.zeros((200_000, 6))
        j[:, 0:3] = rng.uniform(0.37, 0.45, (len(j), 3))
        j[:, 3] = rng.uniform(-2.0, 2.0, len(j))
        j[:, 4] = rng.uniform(0.05, 1.5, len(j))
        j[:, 5] = rng.uniform(-2.0, 2.0, len(j))
        s, p = rtwin.fk(j)
        poses.append(p[s == 0])
    return np.ascontiguousarray(np.vstack(poses)[:n])


def python_ik_per_pose(poses, repeats=3, reuse=False):
    """Best wall and CPU time per pose of rtwin.ik (one thread), numpy in and
    out: new output arrays per call, or (reuse) the same arrays passed as out=."""
    wall = cpu = float("inf")
    out = (np.empty(len(poses), np.uint8), np.empty((len(poses), 12))) if reuse else None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        status, joints = rtwin.ik(poses, jobs=1, out=out)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
        del joints  # frees the array before the next call, as a loop over batches would
    ok = float(np.mean(status == 0))
    return wall / len(poses), cpu / len(poses), ok


def synth(folder, count, duration, rate, build):
    paths = []
    for k in range(count):
        p = os.path.join(folder, f"trial_{duration}s_{k}.csv")
        subprocess.run([os.path.join(build, "rtwin"), "synth-trial", "--seed", str(k + 1),
                        "--target", str(1 + k % 6), "--duration", str(duration), "--rate",
                        str(rate), "--out", p], check=True, capture_output=True)
        paths.append(p)
    return paths


def timed_batch(trials, workers, folder, tag):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        client.wait_for_workers(workers)
        client.run(lambda: __import__("rtwin"))  # import on every worker first
        t0 = time.perf_counter()
        r = rtwin.batch.replay(trials, os.path.join(folder, f"out_{tag}"), client=client,
                               cache=os.path.join(folder, f"cache_{tag}"), progress=False)
        elapsed = time.perf_counter() - t0
    assert r["computed"] == len(trials)
    return elapsed


def direct_shards(trials, folder):
    """The batch's work in this process: every shard replayed and written."""
    t0 = time.perf_counter()
    n = len(trials)
    dirs = []
    for i in range(n):
        d = os.path.join(folder, f"direct_{i}")
        rtwin.replay(trials, shard=f"{i}/{n}", jobs=1).write(d)
        dirs.append(d)
    rtwin.merge_shards(dirs, os.path.join(folder, "direct_merged"))
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(os.path.dirname(__file__), "..", "build"))
    ap.add_argument("--poses", type=int, default=1_000_000)
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--duration", type=float, default=300, help="s per batch trial")
    ap.add_argument("--tiny", type=int, default=60, help="tasks of the overhead run")
    ap.add_argument("--rounds", type=int, default=9, help="paired rounds of the ik comparison")
    ap.add_argument("--ik-only", action="store_true", help="only the ik comparison")
    ap.add_argument("--batch-only", action="store_true", help="skip the ik comparison")
    a = ap.parse_args()
    if not 2 <= a.rounds <= 100:
        ap.error(f"--rounds: must be in [2, 100] (got {a.rounds})")
    if not 1000 <= a.poses <= 10_000_000:
        ap.error(f"--poses: must be in [1000, 10000000] (got {a.poses})")
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()} (before)")

    if not a.batch_only:
        # Paired: each round times the C++ batch, then Python with new
        # arrays and with out= arrays, so that a burst of load on a shared
        # machine hits a pair, not one side; the ratio of each pair (CPU
        # time), its geometric mean over the rounds and a 95 % interval.
        poses = sample_poses(a.poses)
        ratios = {False: [], True: []}
        for r in range(a.rounds):
            cpp_wall, cpp_cpu = cpp_ik_per_pose(a.build, min_time=0.3, repetitions=1)
            line = f"ik round {r + 1}: C++ SolveIkBatch {cpp_cpu * 1e9:.0f} ns/pose CPU"
            for reuse, what in ((False, "new arrays"), (True, "out=")):
                py_wall, py_cpu, ok = python_ik_per_pose(poses, repeats=1, reuse=reuse)
                ratios[reuse].append(py_cpu / cpp_cpu)
                line += (f"; Python ({what}) {py_cpu * 1e9:.0f} ns/pose CPU, ok {100 * ok:.1f}%, "
                         f"ratio {py_cpu / cpp_cpu:.2f}")
            print(line)
        for reuse, what in ((False, "new output arrays"), (True, "out= reused arrays")):
            g, lo, hi = ratio_interval(ratios[reuse])
            print(f"ik: Python rtwin.ik over {len(poses)} poses, {what} / C++ SolveIkBatch (CPU "
                  f"time, {a.rounds} paired rounds): {g:.2f} [{lo:.2f}, {hi:.2f}] (target <= 1.2)")

    if a.ik_only:
        return 0
    with tempfile.TemporaryDirectory(prefix="rtwin_bench_") as tmp:
        trials = synth(tmp, a.trials, a.duration, 100, a.build)
        t1 = timed_batch(trials, 1, tmp, "w1")
        t2 = timed_batch(trials, 2, tmp, "w2")
        print(f"batch replay of {len(trials)} trials x {a.duration:.0f} s at 100 Hz: 1 worker "
              f"{t1:.2f} s, 2 workers {t2:.2f} s; speed-up {t1 / t2:.2f}x (target >= 1.7)")

        tiny = synth(tmp, a.tiny, 30, 5, a.build)
        direct = direct_shards(tiny, tmp)
        batch = timed_batch(tiny, 1, tmp, "tiny")
        print(f"per-task overhead: {len(tiny)} tiny tasks, in-process {direct:.2f} s, batch "
              f"(1 worker) {batch:.2f} s: {1e3 * (batch - direct) / len(tiny):.1f} ms per task")
    print(f"machine: load average {os.getloadavg()} (after)")


if __name__ == "__main__":
    sys.exit(main())
