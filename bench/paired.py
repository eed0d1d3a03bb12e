#!/usr/bin/env python3
"""Paired A/B timing of two builds (or two commands) on a noisy machine.

Each round runs A and B back to back, in alternating order, and takes the
ratio B / A of their CPU times; the summary is the geometric mean of the
rounds' ratios with its 95 % t interval (< 1: B is faster).

  bench/paired.py --rounds 12 --benchmark 'BM_Replay/1/' OLD/replay_bench NEW/replay_bench
      Google Benchmark binaries: the median CPU time of 3 repetitions of the
      benchmarks the filter selects (their sum when it selects several).
  bench/paired.py --rounds 10 --command 'OLD/rtwin ports T.csv --no-plots --out a' \\
                                        'NEW/rtwin ports T.csv --no-plots --out b'
      Whole commands: user + system CPU seconds of the child.

Prints one line per round, then the summary. Exit 2 on bad arguments, 1
when a run fails or a filter selects nothing.
"""
import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile

from scipy.stats import t as student_t


def benchmark_cpu(binary, flt, out_json):
    if os.path.exists(out_json):
        os.remove(out_json)
    rc = subprocess.run([binary, f"--benchmark_filter={flt}", "--benchmark_repetitions=3",
                         f"--benchmark_out={out_json}", "--benchmark_out_format=json"],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
    if rc != 0:
        raise Failure(f"{binary} exited with {rc}")
    try:
        with open(out_json) as f:
            runs = json.load(f)["benchmarks"]
    except (OSError, ValueError, KeyError):
        runs = []  # no benchmark matched: Google Benchmark writes no JSON
    by_name = {}
    for r in runs:
        if r.get("run_type") == "iteration":
            by_name.setdefault(r["run_name"], []).append(r["cpu_time"])
    if not by_name:
        raise Failure(f"--benchmark {flt!r} selects no benchmark of {binary}")
    return sum(statistics.median(v) for v in by_name.values())


class Failure(Exception):
    pass


def command_cpu(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    rc = subprocess.run(cmd, shell=True, stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL).returncode
    if rc != 0:
        raise Failure(f"{cmd!r} exited with {rc}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rounds", type=int, default=10, help="paired rounds, in [3, 1000]")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--benchmark", metavar="FILTER", help="Google Benchmark filter")
    mode.add_argument("--command", action="store_true", help="A and B are shell commands")
    p.add_argument("a", help="baseline binary or command (A)")
    p.add_argument("b", help="candidate binary or command (B)")
    args = p.parse_args()
    if not 3 <= args.rounds <= 1000:
        p.error(f"--rounds: must be in [3, 1000] (got {args.rounds})")
    if args.benchmark is not None:
        for binary in (args.a, args.b):
            if not os.access(binary, os.X_OK):
                p.error(f"{binary}: not an executable file")
    with tempfile.TemporaryDirectory() as tmp:
        out_json = os.path.join(tmp, "run.json")

        def cpu(x):
            return command_cpu(x) if args.command else benchmark_cpu(x, args.benchmark, out_json)

        logs = []
        for r in range(args.rounds):
            if r % 2 == 0:
                ta = cpu(args.a)
                tb = cpu(args.b)
            else:
                tb = cpu(args.b)
                ta = cpu(args.a)
            if not (ta > 0 and tb > 0):
                raise Failure(f"round {r}: a CPU time of 0 (A {ta}, B {tb}): too short to time")
            logs.append(math.log(tb / ta))
            print(f"round {r}: A {ta:.4g} B {tb:.4g} B/A {tb / ta:.3f}", flush=True)
    mean = statistics.mean(logs)
    half = student_t.ppf(0.975, len(logs) - 1) * statistics.stdev(logs) / math.sqrt(len(logs))
    unit = "CPU s" if args.command else "benchmark CPU time"
    print(f"B/A ({unit}): geometric mean {math.exp(mean):.3f} "
          f"[{math.exp(mean - half):.3f}, {math.exp(mean + half):.3f}] (95 % t interval), "
          f"{len(logs)} rounds")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Failure as e:
        print(f"paired.py: {e}", file=sys.stderr)
        sys.exit(1)
