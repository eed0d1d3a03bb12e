#!/usr/bin/env python3
"""Plots of `rtwin teleop run` and `rtwin teleop compare` (docs/teleop.md).

  plot_teleop_trial.py trial trial.csv OUT.png           -> time series of one trial
  plot_teleop_trial.py psychometric report.json OUT.png  -> percent correct against depth
Each PNG is written to a temporary name and renamed. Exit 3 without matplotlib.
"""
import csv
import json
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(3)


def save(fig, path):
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def trial_title(lines):
    """The trial's own description, from the CSV's first comment
    ("# rtwin teleop run: controller perr, sample 12 mm, seed 3"), never the
    folder it lies in (a temporary one while the set is written)."""
    for line in lines:
        if not line.startswith("#"):
            break
        text = line[1:].strip()
        if text.startswith("rtwin teleop") and ":" in text:
            return "palpation trial: " + text.split(":", 1)[1].strip()
    return "palpation trial"


def trial(csv_path, out):
    cols = {}
    with open(csv_path) as f:
        lines = f.readlines()
    title = trial_title(lines)
    rows = [line for line in lines if not line.startswith("#")]
    reader = csv.DictReader(rows)
    for r in reader:
        for k, v in r.items():
            cols.setdefault(k, []).append(v)
    t = [float(v) for v in cols["t"]]
    num = {k: [float(v) for v in vs] for k, vs in cols.items() if k not in ("t", "phase")}
    mm = lambda k: [1e3 * v for v in num[k]]  # noqa: E731
    fig, axs = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    axs[0].plot(t, mm("master_x"), label="master x")
    axs[0].plot(t, mm("tip_x"), "--", label="tip x")
    axs[0].plot(t, mm("master_y"), label="master y")
    axs[0].plot(t, mm("tip_y"), "--", label="tip y")
    axs[0].set_ylabel("position [mm]")
    axs[0].legend(fontsize=7, ncol=2)
    axs[1].plot(t, mm("master_z"), label="master z")
    axs[1].plot(t, mm("command_z"), label="command z")
    axs[1].plot(t, mm("tip_z"), "--", label="tip z")
    axs[1].set_ylabel("height [mm]")
    axs[1].legend(fontsize=7)
    axs[2].plot(t, [-v for v in num["hand_fz"]], label="push felt (-F_h,z)")
    axs[2].plot(t, num["env_fz"], label="F_e,z (MuJoCo sensor)")
    axs[2].plot(t, num["sensed_fz"], lw=0.7, label="sensor model")
    axs[2].set_ylabel("normal force [N]")
    axs[2].legend(fontsize=7)
    axs[3].plot(t, num["contact"], label="contact")
    axs[3].set_ylabel("contact [0/1]")
    axs[3].set_xlabel("t [s]")
    axs[0].set_title(title, fontsize=9)
    save(fig, out)


def psychometric(report_path, out):
    with open(report_path) as f:
        rep = json.load(f)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for name, c in rep["controllers"].items():
        depths = sorted(int(d) for d in c["samples"])
        pc = [c["samples"][str(d)]["percent_correct"] for d in depths]
        ax.plot(depths, pc, "o-", label=name.upper() if name != "probe" else "hand-held probe")
    ax.axhline(50, color="gray", lw=0.8, ls=":")
    ax.set_ylim(0, 105)
    ax.set_xlabel("rod depth [mm]")
    ax.set_ylabel("percent correct")
    ax.set_title(f"Palpation 2AFC in the twin (model observer, {rep['trials']} trials per point; Fig. 4.17)",
                 fontsize=9)
    ax.legend()
    save(fig, out)


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("trial", "psychometric"):
        print(__doc__, file=sys.stderr)
        return 2
    {"trial": trial, "psychometric": psychometric}[sys.argv[1]](sys.argv[2], sys.argv[3])
    return 0


if __name__ == "__main__":
    sys.exit(main())
