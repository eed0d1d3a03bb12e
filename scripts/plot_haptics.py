#!/usr/bin/env python3
"""Plots of the `rtwin haptics` commands (thesis ch. 6), which write the JSON
input and run this script with the project's .venv Python.

Usage: plot_haptics.py KIND DATA.json OUT.png
  KIND: paradigms (Fig. 6.2), sweep (SNR against model rate), bode (Figs. 6.5,
  6.9, 6.11, 6.15: DATA has "w_rad_s" and "systems": [{"name", "style",
  "mag_db": [[ch][w]], "phase_deg": ...}], "channels": [names]), states
  (Fig. 6.6: "nx", "ny", "states": [[node magnitudes]]), scaling (Fig. 6.16),
  multirate (force against time of the multirate loop), teleop (DATA is the
  report.json of `haptics multirate --teleop`; its trial.csv next to it: the
  felt force, the pad's force and the probe depth of each run).
Exit status 3 when matplotlib is missing.
"""

import csv
import json
import math
import os
import sys

try:
  import matplotlib
  matplotlib.use("Agg")  # no display needed
  import matplotlib.pyplot as plt
except ImportError:
  sys.exit(3)


def paradigms(d, out):
  fig, ax = plt.subplots(figsize=(10, 4.5))
  t = d["time_s"]
  styles = {"ideal": ("-", "1 kHz model"), "zoh": ("-.", "%g Hz model (hold)" % d["model_rate_hz"]),
            "lpf": (":", "%g Hz model, low-pass" % d["model_rate_hz"]),
            "local_tangent": ("--", "local tangent")}
  for name, (ls, label) in styles.items():
    ax.plot(t, d["force_n"][name], ls, lw=1.2, label=label)
  ax.plot(t, d["reference_force_n"], color="0.6", lw=0.8, label="noise-free 1 kHz")
  ax.set_xlabel("time (s)")
  ax.set_ylabel("force (N)")
  ax.set_title("Interaction with the nonlinear skin spring (thesis Fig. 6.2)")
  ax.grid(True, alpha=0.3)
  ax.legend(fontsize=8)
  fig.tight_layout()
  fig.savefig(out, dpi=120)


def sweep(d, out):
  fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
  r = d["model_rate_hz"]
  for name in ("ideal", "zoh", "lpf", "local_tangent"):
    a.semilogx(r, d["snr_db"][name], "o-", label=name)
    b.semilogx(r, d["lag_ms"][name], "o-", label=name)
  a.set_ylabel("SNR (dB)")
  b.set_ylabel("lag (ms)")
  for ax in (a, b):
    ax.set_xlabel("model update rate (Hz)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
  fig.suptitle("Haptic paradigms against model update rate (1 kHz haptic loop)")
  fig.tight_layout()
  fig.savefig(out, dpi=120)


def bode(d, out):
  chans = d["channels"]
  n = len(chans)
  cols = 2 if n > 1 else 1
  rows = math.ceil(n / cols)
  fig, axes = plt.subplots(2 * rows, cols, figsize=(6 * cols, 4.2 * rows), squeeze=False)
  w = d["w_rad_s"]
  for c, name in enumerate(chans):
    r, k = divmod(c, cols)
    mag, ph = axes[2 * r][k], axes[2 * r + 1][k]
    for s in d["systems"]:
      mag.semilogx(w, s["mag_db"][c], s.get("style", "-"), label=s["name"])
      ph.semilogx(w, s["phase_deg"][c], s.get("style", "-"), label=s["name"])
    mag.set_title(name)
    mag.set_ylabel("magnitude (dB, N/m)")
    ph.set_ylabel("phase (deg)")
    ph.set_xlabel("frequency (rad/s)")
    for ax in (mag, ph):
      ax.grid(True, which="both", alpha=0.3)
    mag.legend(fontsize=7)
  fig.suptitle(d.get("title", ""))
  fig.tight_layout()
  fig.savefig(out, dpi=110)


def states(d, out):
  st = d["states"][:12]  # the dominant ones
  n = len(st)
  cols = min(n, 4)
  rows = math.ceil(n / cols)
  fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
  nx, ny = d["nx"], d["ny"]
  for i, s in enumerate(st):
    ax = axes[i // cols][i % cols]
    grid = [[s[ix + (nx + 1) * iy] for ix in range(nx + 1)] for iy in range(ny + 1)]
    ax.imshow(grid, origin="lower", cmap="viridis", extent=(0, d["width_mm"], 0, d["height_mm"]))
    ax.set_title("state %d" % (i + 1), fontsize=9)
    ax.tick_params(labelsize=7)
  for j in range(n, rows * cols):
    axes[j // cols][j % cols].axis("off")
  fig.suptitle("Spatial dependence of the reduced states (thesis Fig. 6.6; x, y in mm, contact top middle)")
  fig.tight_layout(rect=(0, 0, 1, 0.95))
  fig.savefig(out, dpi=110)


def scaling(d, out):
  fig, ax = plt.subplots(figsize=(6, 4.2))
  for name, style in (("3d", "-o"), ("2d", "--s"), ("1d", ":^")):
    if name in d:
      ax.plot(d["layers"], d[name], style, label=name.upper())
  ax.set_xlabel("interior mesh density (elements per side)")
  ax.set_ylabel("largest singular value, relative to one element")
  ax.set_title("Block stiffness against mesh density (thesis Fig. 6.16)")
  ax.grid(True, alpha=0.3)
  ax.legend()
  fig.tight_layout()
  fig.savefig(out, dpi=120)


def multirate(d, out):
  fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
  t = d["time_s"]
  for ax, comp, label in ((axes[0], "normal", "normal force (N)"), (axes[1], "tangential", "tangential force (N)")):
    ax.plot(t, d["reference_n"][comp], color="0.4", lw=2.0, label="full model at %g Hz" % d["haptic_rate_hz"])
    for run in d["runs"]:
      ax.plot(t, run["force_n"][comp], lw=1.0, label="%s (model %g Hz)" % (run["paradigm"], d["model_rate_hz"]))
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
  axes[0].legend(fontsize=8)
  axes[1].set_xlabel("time (s)")
  fig.suptitle("Multirate haptic loop against the full model at the haptic rate (thesis 6.5)")
  fig.tight_layout()
  fig.savefig(out, dpi=120)


def teleop(d, out):
  runs = {}
  with open(os.path.join(os.path.dirname(os.path.abspath(out)), "trial.csv"), encoding="utf-8") as f:
    rows = csv.reader(line for line in f if not line.startswith("#"))
    header = next(rows)
    col = {name: i for i, name in enumerate(header)}
    for r in rows:
      run = runs.setdefault(r[0], {"t": [], "push": [], "env": [], "depth": []})
      run["t"].append(float(r[col["t"]]))
      run["push"].append(-float(r[col["hand_fz"]]))
      run["env"].append(float(r[col["env_fz"]]))
      run["depth"].append(1e3 * (d["pad"]["surface_centre_W_m"][2] - float(r[col["tip_z"]])))
  fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
  panels = (("push", "felt push -F_h,z (N)"), ("env", "pad force F_e,z (N)"), ("depth", "probe tip depth (mm)"))
  for ax, (key, label) in zip(axes, panels):
    for name, run in runs.items():
      ref = name == "reference"
      tag = "pad at %g Hz (reference)" % d["haptic_rate_hz"] if ref else "%s, pad at %g Hz" % (name, d["model_rate_hz"])
      ax.plot(run["t"], run[key], color="0.4" if ref else None, lw=2.0 if ref else 1.0, label=tag)
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    for t in d["window_s"]:
      ax.axvline(t, color="0.7", ls=":", lw=0.8)
  axes[0].legend(fontsize=8)
  axes[2].set_xlabel("time (s)")
  fig.suptitle("Teleoperation (%s) on the flex pad: multirate model against the pad at the haptic rate" % d["controller"])
  fig.tight_layout()
  fig.savefig(out, dpi=120)


def main(argv):
  if len(argv) != 4 or argv[1] not in ("paradigms", "sweep", "bode", "states", "scaling", "multirate", "teleop"):
    print(__doc__, file=sys.stderr)
    return 2
  with open(argv[2], encoding="utf-8") as f:
    d = json.load(f)
  globals()[argv[1]](d, argv[3])
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv))
