"""Replay a tracked suturing trial through the RTW's inverse kinematics and
see the joint ranges the motion needs (rtwin.replay, the library call of
`rtwin replay`).

    python replay.py [TRIAL] [--out DIR]

TRIAL defaults to the bundled synthetic trial (rtwin.DATA_DIR); DIR (default
replay_out) receives report.json, the joints files and the CLI's plots.
"""

import argparse
import os
import sys

import numpy as np

import rtwin


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trial", nargs="?",
                        default=os.path.join(rtwin.DATA_DIR, "trials", "synth_target1_seed1.csv"))
    parser.add_argument("--out", default="replay_out")
    args = parser.parse_args()

    run = rtwin.replay([args.trial])
    print(run.summary())
    for arm in ("left", "right"):
        a = run.arm(0, arm)
        words = np.asarray(rtwin.status_words(a["status"]))
        solved = ~np.isnan(a["joints"]).any(axis=1)
        deg = np.degrees(a["joints"][solved][:, [8, 10, 11]])  # t6, m5 (yaw), m6 (roll)
        lo, hi = deg.min(axis=0), deg.max(axis=0)
        print(f"{arm}: {solved.sum()} of {len(words)} samples solved, {(words == 'ok').sum()} "
              f"within the limits, over {a['t'][-1]:.1f} s; t6 {lo[0]:.0f}..{hi[0]:.0f} deg, "
              f"yaw {lo[1]:.0f}..{hi[1]:.0f} deg, roll {lo[2]:.0f}..{hi[2]:.0f} deg")
    run.write(args.out)
    why = rtwin.plot("replay", args.out)
    print(f"wrote {args.out}/report.json" + (f" (no plots: {why})" if why else " and its plots"))
    return 0

if __name__ == "__main__":
    sys.exit(main())
