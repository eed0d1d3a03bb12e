#!/usr/bin/env python3
"""The real-time link measured on the loopback (docs/teleop_serve.md, "The
loop, measured"; the figures of docs/benchmarks.md).

    .venv/bin/python scripts/teleop_loopback.py [--controller pff] [--duration 10]
        [--rate 1000] [--realtime-priority N] [--inprocess-seeds 8] --out DIR

1. `rtwin teleop serve` (the CLI, a process of its own) with the reference
   master (rtwin.teleop_master, this process) at --rate for --duration s on
   the palpation scene: the link's table (packets, round trip, jitter, lost,
   late, overruns, longest gap).
2. The same with the master falling silent half-way: how long after the last
   packet the slave held.
3. The palpation metrics of the served run against the run-to-run spread of
   the in-process `teleop run` over --inprocess-seeds operator seeds (1..N;
   the served session's operator and sensor have seed 1): mean, sd, range
   and the served value's z-score, per metric.

Writes DIR/serve (the served session's report.json, trial.csv),
DIR/hold, DIR/comparison.json, and prints the tables (markdown). The machine's
load average before and after is in comparison.json: timings on a loaded
machine are not the link's.
"""

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time

import rtwin

HERE = os.path.dirname(os.path.abspath(__file__))
RTWIN = os.environ.get("RTWIN_EXE", os.path.join(HERE, "..", "build", "rtwin"))

METRICS = [  # (name, path in report.json, unit)
    ("felt stiffness, - half", ("stiffness_N_per_mm", "felt", "minus"), "N/mm"),
    ("felt stiffness, + half", ("stiffness_N_per_mm", "felt", "plus"), "N/mm"),
    ("true stiffness, - half", ("stiffness_N_per_mm", "true", "minus"), "N/mm"),
    ("true stiffness, + half", ("stiffness_N_per_mm", "true", "plus"), "N/mm"),
    ("force rms error", ("force_tracking", "rms_error_N"), "N"),
    ("felt / environment", ("force_tracking", "felt_over_environment"), ""),
    ("mean push", ("force_tracking", "mean_push_N"), "N"),
    ("free-space tracking rms", ("free_space_tracking_mm", "rms"), "mm"),
]


def get(d, path):
    for k in path:
        d = d[k]
    return d


def serve_session(args, out, stop_sending_at=-1.0):
    """One served session; returns (server report, master report)."""
    cmd = [RTWIN, "teleop", "serve", "--controller", args.controller, "--duration", str(args.duration),
           "--listen", "127.0.0.1:0", "--wait", "60", "--no-plots", "--out", out,
           "--realtime-priority", str(args.realtime_priority)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    while line.startswith("rtwin: warning"):
        line = p.stderr.readline()
    m = re.search(r"listening on UDP (\S+),", line)
    if not m:
        p.kill()
        sys.exit(f"teleop_loopback: the server did not start: {line}{p.stderr.read()}")
    master = rtwin.teleop_master(args.controller, duration=args.duration, server=m.group(1),
                                 rate_hz=args.rate, stop_sending_at=stop_sending_at,
                                 realtime_priority=args.realtime_priority)
    _, err = p.communicate(timeout=120)
    if p.returncode != 0:
        sys.exit(f"teleop_loopback: teleop serve failed ({p.returncode}): {err}")
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f), master


def fmt(x, digits=3):
    return "-" if x is None else f"{x:.{digits}f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="pff", choices=["perr", "kff", "pff", "probe"])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--realtime-priority", type=int, default=0)
    ap.add_argument("--inprocess-seeds", type=int, default=8)
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    if not 1 <= a.duration <= 1200 or not 10 <= a.rate <= 10000 or not 2 <= a.inprocess_seeds <= 100:
        ap.error("--duration in [1, 1200], --rate in [10, 10000], --inprocess-seeds in [2, 100]")
    if os.path.exists(a.out):
        ap.error(f"--out: {a.out} exists (give a new folder)")
    os.makedirs(a.out)
    load_before = os.getloadavg()

    served, master = serve_session(a, os.path.join(a.out, "serve"))
    held, _ = serve_session(a, os.path.join(a.out, "hold"), stop_sending_at=a.duration / 2)

    # The in-process spread (the same controller, sample and duration).
    runs = []
    for seed in range(1, a.inprocess_seeds + 1):
        report, _ = rtwin.teleop_run(a.controller, seed=seed, duration=a.duration)
        runs.append(report)
    rows = []
    for name, path, unit in METRICS:
        values = [get(r, path) for r in runs if get(r, path) is not None]
        mean = sum(values) / len(values)
        sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1))
        s = get(served, path)
        same = get(runs[0], path)
        rows.append({"metric": name, "unit": unit, "served": s, "inprocess_seed1": same,
                     "inprocess_mean": mean, "inprocess_sd": sd, "inprocess_min": min(values),
                     "inprocess_max": max(values),
                     "z": None if s is None or sd == 0 else (s - mean) / sd,
                     "relative_to_seed1_percent": None if s is None or not same else 100.0 * (s - same) / abs(same),
                     "within_range": s is not None and min(values) <= s <= max(values)})
    link = served["link"]
    load_after = os.getloadavg()
    sent = master["sent"]
    result = {
        "command": " ".join([os.path.basename(sys.argv[0])] + (argv or sys.argv[1:])),
        "rtwin": rtwin.__version__,
        "controller": a.controller, "duration_s": a.duration, "rate_hz": a.rate,
        "realtime_priority": a.realtime_priority,
        "scheduler": {"server": served["scheduler"], "master": master["scheduler"]},
        "load_average_before": load_before, "load_average_after": load_after, "cpus": os.cpu_count(),
        "link": {
            "sent": sent, "accepted": link["accepted"], "received_percent": 100.0 * link["accepted"] / sent,
            "lost": link["lost"], "late": link["late"], "out_of_order": link["dropped"]["out_of_order"],
            "bad": link["dropped"]["bad_total"],
            "round_trip_ms_server": link["round_trip_ms"], "round_trip_ms_master": master["round_trip_ms"],
            "one_way_ms_estimate_p99": None if link["round_trip_ms"].get("p99") is None
            else link["round_trip_ms"]["p99"] / 2,
            "transit_variation_ms": link["transit_variation_ms"], "interarrival_ms": link["interarrival_ms"],
            "longest_gap_ms": link["longest_gap_ms"], "periods": link["periods"], "overruns": link["overruns"],
            "overrun_percent": 100.0 * link["overrun_fraction"], "max_overrun_ms": link["max_overrun_ms"],
            "period_work_ms": link["period_work_ms"], "master_overruns": master["overruns"],
            "master_answered_in_period": master["answered_in_period"],
        },
        "hold": {"stopped_at_s": a.duration / 2, "holds": held["holds"]},
        "metrics": rows,
        "units": "times ms; metrics as report.json (N/mm, N, mm)",
    }
    tmp = os.path.join(a.out, "comparison.json.tmp")
    with open(tmp, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    os.replace(tmp, os.path.join(a.out, "comparison.json"))

    L = result["link"]
    r_s, r_m = L["round_trip_ms_server"], L["round_trip_ms_master"]
    print(f"loopback, {a.controller}, {a.duration:g} s at {a.rate:g} Hz, scheduler {result['scheduler']}, "
          f"load {load_before[0]:.2f} -> {load_after[0]:.2f} on {os.cpu_count()} CPUs\n")
    print("| figure | value |\n|---|---|")
    print(f"| packets received | {L['accepted']} of {sent} ({L['received_percent']:.2f} %) |")
    print(f"| lost / late / out of order / bad | {L['lost']} / {L['late']} / {L['out_of_order']} / {L['bad']} |")
    print(f"| round trip, server (ms) p50 / p99 / max | {fmt(r_s.get('p50'))} / {fmt(r_s.get('p99'))} / "
          f"{fmt(r_s.get('max'))} |")
    print(f"| round trip, master (ms) p50 / p99 / max | {fmt(r_m.get('p50'))} / {fmt(r_m.get('p99'))} / "
          f"{fmt(r_m.get('max'))} |")
    tv = L["transit_variation_ms"]
    print(f"| jitter: one-way delay variation (ms) p50 / p99 / max | {fmt(tv.get('p50'))} / {fmt(tv.get('p99'))} / "
          f"{fmt(tv.get('max'))} |")
    ia = L["interarrival_ms"]
    print(f"| inter-arrival (ms) mean / sd / max | {fmt(ia.get('mean'))} / {fmt(ia.get('sd'))} / {fmt(ia.get('max'))} |")
    pw = L["period_work_ms"]
    print(f"| period work (ms) p50 / p99 / max | {fmt(pw.get('p50'))} / {fmt(pw.get('p99'))} / {fmt(pw.get('max'))} |")
    print(f"| master packets answered within the period | {L['master_answered_in_period']} of {sent} |")
    print(f"| overrun periods | {L['overruns']} of {L['periods']} ({L['overrun_percent']:.3f} %), "
          f"max {fmt(L['max_overrun_ms'])} ms |")
    for h in held["holds"]:
        print(f"| hold after the master stopped at {a.duration / 2:g} s | at {h['t_start_s']:.3f} s, "
              f"{h['silent_ms']:.1f} ms after its last packet |")
    print("\n| metric | served | in-process seed 1 | in-process mean +- sd (range), "
          f"{a.inprocess_seeds} seeds | z | served - seed 1 |\n|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['metric']} ({r['unit']}) | {fmt(r['served'], 4)} | {fmt(r['inprocess_seed1'], 4)} | "
              f"{fmt(r['inprocess_mean'], 4)} +- {fmt(r['inprocess_sd'], 4)} ({fmt(r['inprocess_min'], 4)} .. "
              f"{fmt(r['inprocess_max'], 4)}) | {fmt(r['z'], 2)} | {fmt(r['relative_to_seed1_percent'], 3)} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
