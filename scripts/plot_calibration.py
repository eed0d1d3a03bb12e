#!/usr/bin/env python3
"""Plots measured against simulated force-displacement curves for
`rtwin calibrate tissue` (which writes the JSON input and runs this script).

Usage: plot_calibration.py CURVES.json OUT.png

CURVES.json: {"title", "xlabel", "ylabel", "fit_range_mm",
              "measured": [{"name", "x_mm": [...], "force": [...]}, ...],
              "simulated": {"name", "x_mm": [...], "force": [...]}}
"""

import json
import sys

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
  if len(argv) != 3:
    print(__doc__, file=sys.stderr)
    return 2
  with open(argv[1], encoding="utf-8") as f:
    data = json.load(f)
  fig, (ax, zoom) = plt.subplots(1, 2, figsize=(11, 4.5))
  fit = data.get("fit_range_mm", 0)
  for axis in (ax, zoom):
    for i, m in enumerate(data["measured"]):
      axis.plot(m["x_mm"], m["force"], color="0.55", lw=1,
                label="measured" if i == 0 else None)
    s = data["simulated"]
    axis.plot(s["x_mm"], s["force"], color="C3", lw=2, label=s["name"])
    if fit > 0:
      axis.axvspan(0, fit, color="C0", alpha=0.08, label="fit range")
    axis.set_xlabel(data.get("xlabel", "displacement (mm)"))
    axis.set_ylabel(data.get("ylabel", "force (N)"))
    axis.grid(True, alpha=0.3)
  if fit > 0:
    zoom.set_xlim(0, 1.5 * fit)
    ymax = max(max((f for x, f in zip(m["x_mm"], m["force"]) if x <= 1.5 * fit),
                   default=0) for m in data["measured"])
    zoom.set_ylim(0, 1.1 * ymax if ymax > 0 else 1)
  zoom.set_title("fit range")
  ax.set_title(data.get("title", "tissue calibration"))
  ax.legend(loc="upper left", fontsize=8)
  fig.tight_layout()
  fig.savefig(argv[2], dpi=120)
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv))
