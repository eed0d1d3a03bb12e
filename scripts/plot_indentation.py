#!/usr/bin/env python3
"""Plots the simulated sphere indentation of a scene's tissue against the
analytic bonded elastic layer and Hertz (`rtwin model indent` writes the CSV
and runs this script).

Usage: plot_indentation.py INDENTATION.csv OUT.png TITLE

INDENTATION.csv: depth_m,force_N,bonded_layer_N,hertz_N (comment lines '#').
"""

import csv
import sys

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
  if len(argv) != 4:
    print(__doc__, file=sys.stderr)
    return 2
  rows = []
  with open(argv[1], encoding="utf-8") as f:
    for row in csv.DictReader(line for line in f if not line.startswith("#")):
      rows.append(row)
  depth = [1e3 * float(r["depth_m"]) for r in rows]
  fig, (ax, ratio) = plt.subplots(1, 2, figsize=(11, 4.5))
  ax.plot(depth, [float(r["force_N"]) for r in rows], color="C3", lw=2, label="MuJoCo flex")
  ax.plot(depth, [float(r["bonded_layer_N"]) for r in rows], color="C0", lw=1.5,
          label="bonded elastic layer (Dimitriadis 2002)")
  ax.plot(depth, [float(r["hertz_N"]) for r in rows], color="0.5", lw=1, ls="--",
          label="Hertz half-space")
  ax.set_xlabel("depth (mm)")
  ax.set_ylabel("force (N)")
  ax.set_title(argv[3])
  ax.grid(True, alpha=0.3)
  ax.legend(loc="upper left", fontsize=8)
  r = [(d, float(x["force_N"]) / float(x["bonded_layer_N"]))
       for d, x in zip(depth, rows) if float(x["bonded_layer_N"]) > 0 and d >= 0.25]
  ratio.plot([a for a, _ in r], [b for _, b in r], color="C3", lw=2)
  ratio.axhspan(0.6, 1.6, color="C2", alpha=0.1, label="x0.6-1.6")
  ratio.axhline(1.0, color="0.4", lw=0.8)
  ratio.set_xlabel("depth (mm)")
  ratio.set_ylabel("simulated / bonded layer")
  ratio.set_ylim(0, max(2.5, max((b for _, b in r), default=1) * 1.1))
  ratio.grid(True, alpha=0.3)
  ratio.legend(loc="upper right", fontsize=8)
  fig.tight_layout()
  fig.savefig(argv[2], dpi=120)
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv))
