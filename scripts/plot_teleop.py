#!/usr/bin/env python3
"""Plots of `rtwin teleop` (docs/teleop.md), with matplotlib from .venv.

  plot_teleop.py design DATA.json OUTDIR  -> fidelity_surface_<arch>.png, bode_<arch>.png
  plot_teleop.py alpha alpha_curve.json OUTDIR -> alpha_curve.png
  plot_teleop.py kalman kalman.json OUTDIR  -> kalman.png
Each PNG is written to a temporary name and renamed.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker as mticker  # noqa: E402
import numpy as np  # noqa: E402


def log_ticks(ax):
    """Enough labelled ticks on a log y axis that spans less than two decades
    (matplotlib labels decades only, which can leave one label or none)."""
    lo, hi = ax.get_ylim()
    if not (lo > 0 and hi / lo < 100):
        return
    subs = np.arange(1, 10) if hi / lo < 10 else (1.0, 2.0, 5.0)
    ax.yaxis.set_major_locator(mticker.LogLocator(base=10, subs=subs))
    ax.yaxis.set_major_formatter(mticker.FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(mticker.NullFormatter())


def save(fig, path):
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def design(data, out):
    for arch, d in data.items():
        s = d["surface"]
        # design data in SI (N/m, N s/m); shown in the thesis's N/mm
        kp, kf = np.array(s["kp"]) / 1e3, np.array(s["kf"])
        fid = np.array(s["fidelity"], dtype=float)
        st = np.array([[np.nan if v is None else v for v in row] for row in s["stability"]], dtype=float)
        fig, ax = plt.subplots(figsize=(7, 5.5))
        from matplotlib.colors import LogNorm
        pos = fid[fid > 0]
        norm = LogNorm(vmin=pos.min(), vmax=pos.max()) if pos.size else None
        pc = ax.pcolormesh(kp, kf, np.where(fid > 0, fid, np.nan), shading="auto", cmap="viridis", norm=norm)
        fig.colorbar(pc, ax=ax, label="worst-case fidelity ||W_s dZt/dZe||_2 (K_d optimal per point)")
        st_plot = np.where(np.isfinite(st), st, 1e3)
        levels = [0.25, 0.5, 1.0, 2.0, 4.0]
        cs = ax.contour(kp, kf, st_plot, levels=levels, colors="w", linewidths=[0.8, 0.8, 2.2, 0.8, 0.8])
        ax.clabel(cs, fmt=lambda v: f"||WuT||={v:g}", fontsize=7)
        g = d["gains"]
        ax.plot([g["kp"] / 1e3], [g["kf"]], "r*", ms=14, label="design")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("K_p [N/mm]")
        ax.set_ylabel("K_f [-]")
        ax.set_title(f"{arch.upper()} (alpha={d['alpha']:.2f}): fidelity with isostability contours "
                     "(thick: ||W_u T||inf = 1)", fontsize=9)
        ax.legend(loc="lower left")
        save(fig, os.path.join(out, f"fidelity_surface_{arch}.png"))

        b = d["bode"]
        w = np.array(b["w"])
        fig, axs = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
        axs[0].loglog(w, np.array(b["Zt"]) / 1e3, label="|Z_t| at Z_e^")
        axs[0].loglog(w, np.array(b["Ze"]) / 1e3, "--", label="|Z_e^|")
        axs[0].set_ylabel("impedance magnitude [N/mm]")
        axs[0].legend()
        axs[0].set_title(f"{arch.upper()} design: kp={g['kp'] / 1e3:.4g} N/mm kd={g['kd'] / 1e3:.4g} N s/mm "
                         f"kf={g['kf']:.4g}", fontsize=9)
        axs[1].loglog(w, b["S"], label="|S| = |1 - h21|")
        axs[1].loglog(w, b["b"], "--", label="|b| (tracking bound)")
        axs[1].set_ylabel("tracking: |S|, |b| [-]")
        axs[1].legend()
        axs[2].loglog(w, b["WuT"], label="|W_u T|")
        axs[2].loglog(w, b["T"], label="|T|")
        axs[2].loglog(w, b["inv_Wu"], "--", label="1/|W_u|")
        axs[2].axhline(1.0, color="k", lw=0.6)
        axs[2].set_ylabel("robustness: |W_u T|, |T|, 1/|W_u| [-]")
        axs[2].legend()
        axs[2].set_xlabel("frequency [rad/s]")
        for ax in axs:
            log_ticks(ax)
            ax.grid(True, which="both", alpha=0.3)
        save(fig, os.path.join(out, f"bode_{arch}.png"))


def alpha(data, out):
    pts = data["points"]
    a = [p["alpha"] for p in pts]
    f = [p["fidelity_worst"] if p["feasible"] else np.nan for p in pts]
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(a, f, "o-")
    m = data["maximum"]
    ax.plot([m["alpha"]], [m["fidelity_worst"]], "r*", ms=14, label=f"maximum ({data['case']})")
    ax.set_xlabel("alpha (0: PERR, 1: KFF)")
    ax.set_ylabel("best worst-case fidelity")
    ax.set_title("alpha-curve (thesis 4.20)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    save(fig, os.path.join(out, "alpha_curve.png"))


def kalman(data, out):
    names = data["order"]
    cfg = data["configs"]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(9, 4.8))
    for k, (key, lab) in enumerate([("norm_mm", "||P+|| (6x6)"), ("slave_norm_mm", "slave 3x3"),
                                    ("master_norm_mm", "master 3x3")]):
        ax.bar(x + (k - 1) * 0.27, [cfg[n][key] for n in names], 0.27, label=lab)
    ax.set_yscale("log")
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=30, ha="right")
    ax.set_ylabel("spectral norm of P+ (mm^2, (mm/s)^2, N^2)")
    ax.set_title("Kalman-filter comparison of sensor schemes (master/slave)")
    ax.legend()
    save(fig, os.path.join(out, "kalman.png"))


def main():
    kind, path, out = sys.argv[1], sys.argv[2], sys.argv[3]
    with open(path) as f:
        data = json.load(f)
    {"design": design, "alpha": alpha, "kalman": kalman}[kind](data, out)


if __name__ == "__main__":
    main()
