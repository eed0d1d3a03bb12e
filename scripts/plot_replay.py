#!/usr/bin/env python3
"""Plots of rtwin replay and rtwin ports outputs (docs/replay.md).

    plot_replay.py replay DIR   # DIR/report.json, DIR/joints_<arm>.csv ->
                                #   DIR/hist_<arm>.png, DIR/joints_<arm>.png
    plot_replay.py ports DIR    # DIR/coverage_<arm>.csv -> DIR/coverage_<arm>.png

Run by rtwin with the project's .venv/bin/python. Exit status 3 when
matplotlib is missing (rtwin then warns and skips the plots), 2 on bad input.
Messages go to stderr. Every PNG is written to a temporary file and renamed.
"""

import csv
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as e:  # pragma: no cover - depends on the environment
    print(f"plot_replay.py: matplotlib is not available: {e}", file=sys.stderr)
    sys.exit(3)

# Report order of thesis Table 3.2 / Figs. 3.4-3.5, then the insertion.
JOINTS = ["m6", "m5", "t6", "l3", "l2", "l1", "m4"]
TITLES = {
    "m6": "roll θm6",
    "m5": "yaw θm5",
    "t6": "gross rotation θt6",
    "l1": "leg l1",
    "l2": "leg l2",
    "l3": "leg l3",
    "m4": "insertion θm4",
}


def is_length(joint):
    return joint.startswith("l") or joint == "m4"


def scale(joint):
    """SI value -> plotted unit (mm or deg)."""
    return 1e3 if is_length(joint) else 180.0 / math.pi


def unit(joint):
    return "mm" if is_length(joint) else "deg"


def save(fig, path):
    tmp = f"{path}.tmp-{os.getpid()}.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    print(f"plot_replay.py: wrote {path}", file=sys.stderr)


def draw_limits(ax, limits, joint, vertical):
    lim = limits.get(joint)
    if lim is None:
        return
    for v in lim:
        v *= scale(joint)
        if vertical:
            ax.axvline(v, color="tab:red", linestyle="--", linewidth=1.2)
        else:
            ax.axhline(v, color="tab:red", linestyle="--", linewidth=1.0)


def histograms(report, arm, out_dir):
    a = report["arms"][arm]
    limits = report["joint_limits"]
    fig, axes = plt.subplots(len(JOINTS), 1, figsize=(7.5, 12))
    fig.suptitle(
        f"{arm} arm: joint distributions over {a['trials']} trial(s), {a['samples']} samples\n"
        f"within limits {100 * a['reachable_fraction']:.1f}% ({report['limits']} limits, dashed)",
        fontsize=10,
    )
    for ax, joint in zip(axes, JOINTS):
        h = a["histograms"][joint]
        counts = h["counts"]
        s = scale(joint)
        if counts:
            w = h["bin_width"] * s
            left = [(h["first_bin"] + k) * w for k in range(len(counts))]
            total = sum(counts)
            ax.bar(left, [c / total for c in counts], width=w, align="edge", color="tab:blue")
        draw_limits(ax, limits, joint, vertical=True)
        ax.set_ylabel("fraction", fontsize=8)
        r = a["ranges"][joint]
        rng = "" if r["min"] is None else (
            f"  [{r['min'] * s:.0f}, {r['max'] * s:.0f}] {unit(joint)}, range {r['range'] * s:.0f}")
        ax.set_title(f"{TITLES[joint]}{rng}", fontsize=9)
        ax.tick_params(labelsize=8)
    axes[-1].set_xlabel("joint value (deg or mm)", fontsize=8)
    fig.tight_layout()
    save(fig, os.path.join(out_dir, f"hist_{arm}.png"))


def read_joints(path):
    """{trial: {column: [values]}} from a joints_<arm>.csv."""
    trials = {}
    current = None
    header = None
    with open(path, newline="") as f:
        for line in f:
            line = line.rstrip("\n")
            if not line:
                continue
            if line.startswith("#"):
                if line.startswith("# trial:"):
                    current = line[len("# trial:"):].strip()
                    trials[current] = None
                continue
            fields = line.split(",")
            if header is None:
                header = fields
                continue
            if current is None:
                current = "(trial)"
                trials[current] = None
            if trials[current] is None:
                trials[current] = {name: [] for name in header}
            for name, value in zip(header, fields):
                trials[current][name].append(value if name == "status" else float(value))
    return {k: v for k, v in trials.items() if v is not None}


def over_time(report, arm, out_dir):
    path = os.path.join(out_dir, f"joints_{arm}.csv")
    if not os.path.exists(path):
        return
    trials = read_joints(path)
    limits = report["joint_limits"]
    a = report["arms"][arm]
    fig, axes = plt.subplots(len(JOINTS), 1, figsize=(9, 12), sharex=True)
    fig.suptitle(f"{arm} arm: joints over time ({len(trials)} trial(s); limits dashed; "
                 f"shaded: violations red, near-singular yaw orange)", fontsize=10)
    one = len(trials) == 1
    for ax, joint in zip(axes, JOINTS):
        s = scale(joint)
        for name, cols in trials.items():
            ax.plot(cols["t"], [v * s for v in cols[joint]], linewidth=0.8 if one else 0.5,
                    label=name if len(trials) <= 8 else None)
        draw_limits(ax, limits, joint, vertical=False)
        if one:
            for seg in a["violations"]:
                if seg["joint"] == joint:
                    ax.axvspan(seg["t_start"], seg["t_end"], color="tab:red", alpha=0.15)
            for seg in a["singular_segments"]:
                ax.axvspan(seg["t_start"], seg["t_end"], color="tab:orange", alpha=0.2)
        ax.set_ylabel(f"{joint} ({unit(joint)})", fontsize=8)
        ax.tick_params(labelsize=8)
    if 1 < len(trials) <= 8:
        axes[0].legend(fontsize=6, loc="upper right")
    axes[-1].set_xlabel("t (s)", fontsize=8)
    fig.tight_layout()
    save(fig, os.path.join(out_dir, f"joints_{arm}.png"))


def plot_replay(out_dir):
    with open(os.path.join(out_dir, "report.json")) as f:
        report = json.load(f)
    for arm in ("left", "right"):
        if report["arms"][arm]["trials"] == 0:
            continue
        histograms(report, arm, out_dir)
        over_time(report, arm, out_dir)


def plot_ports(out_dir):
    for arm in ("left", "right"):
        path = os.path.join(out_dir, f"coverage_{arm}.csv")
        if not os.path.exists(path):
            continue
        with open(path, newline="") as f:
            rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
        if not rows:
            continue
        # Best candidate per (elevation, azimuth) cell over distances and tilts.
        best = {}
        for r in rows:
            key = (float(r["elevation_deg"]), float(r["azimuth_deg"]))
            score = (float(r["reachable_fraction"]), float(r["min_normalized_margin"] or "nan"))
            if key not in best or score > best[key][0]:
                best[key] = (score, r)
        fig, ax = plt.subplots(figsize=(7.5, 5))
        xs = [k[1] for k in best]
        ys = [k[0] for k in best]
        cs = [100 * v[0][0] for v in best.values()]
        sc = ax.scatter(xs, ys, c=cs, cmap="viridis", vmin=0, vmax=100, s=160, marker="s")
        fig.colorbar(sc, ax=ax, label="samples within limits (%)")
        top = max(rows, key=lambda r: (float(r["reachable_fraction"]),
                                       float(r["min_normalized_margin"] or "-inf")))
        ax.plot(float(top["azimuth_deg"]), float(top["elevation_deg"]), "r*", markersize=16,
                label=f"best {100 * float(top['reachable_fraction']):.1f}%")
        for r in rows:
            if r["default"] == "1":
                ax.plot(float(r["azimuth_deg"]), float(r["elevation_deg"]), "wo",
                        markeredgecolor="k", markersize=9,
                        label=f"training-box port {100 * float(r['reachable_fraction']):.1f}%")
        ax.set_xlabel("port azimuth about the vertical (deg, from x_S)")
        ax.set_ylabel("port elevation from the vertical (deg)")
        ax.set_title(f"{arm} arm: port coverage (best approach per cell)", fontsize=10)
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        save(fig, os.path.join(out_dir, f"coverage_{arm}.png"))


def main(argv):
    if len(argv) != 3 or argv[1] not in ("replay", "ports"):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        if argv[1] == "replay":
            plot_replay(argv[2])
        else:
            plot_ports(argv[2])
    except (OSError, ValueError, KeyError) as e:
        print(f"plot_replay.py: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
