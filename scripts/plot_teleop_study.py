#!/usr/bin/env python3
"""Statistics and plots of `rtwin teleop compare` (docs/teleop.md, "The study").

  plot_teleop_study.py report.json FOLDER  -> FOLDER/study.json, psychometric.png, paired.png

Reads the runs of report.json (paired: the runs of one subject, sample and
trial share a seed across the controllers) and, for every observer:
- per controller the mean of the runs' exact expected percent correct with its
  95 % t interval, and the observed percent correct with its Wilson interval;
- for every pair of controllers the paired difference of expected percent
  correct (matched on subject, sample, trial): mean, 95 % interval, paired
  t-test p-value, and McNemar's exact test on the binary answers;
- the binomial GLM correct ~ C(depth) + C(controller) + C(subject) (logit),
  its sequential analysis-of-deviance table and the pairwise controller
  contrasts (Wald, Holm-adjusted), with statsmodels;
- the power of the chosen N: the minimum detectable paired difference at
  alpha 0.05 (two-sided) and power 0.8, on expected percent correct and on
  the binary answers.
Each output is written to a temporary name and renamed. Exit 3 without the
libraries (numpy, pandas, statsmodels, scipy, matplotlib).
"""
import itertools
import json
import math
import os
import sys
import warnings

try:
    import numpy as np
    import pandas as pd
    import scipy.stats as st
    import statsmodels.api as sm
    import statsmodels.formula.api as smf
    from statsmodels.stats.contingency_tables import mcnemar
    from statsmodels.stats.power import NormalIndPower, TTestPower
    from statsmodels.stats.proportion import proportion_confint
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(3)

OBSERVERS = ("half_mean", "local_peak", "compliance", "ideal")
ALPHA, POWER = 0.05, 0.8


def runs_frame(report):
    """One row per run: controller, subject, depth, trial, and per observer
    correct (0/1) and expected (percent)."""
    rows = []
    for name, c in report["controllers"].items():
        for r in c["runs"]:
            row = {"controller": name, "subject": r.get("subject", "s1"), "depth": int(r["sample_depth_mm"]),
                   "trial": int(r["trial"]), "stable": bool(r["stable"]),
                   "felt_contrast": (r.get("contrast") or {}).get("felt")}
            for o in OBSERVERS:
                v = r["observers"][o]
                row["correct_" + o] = int(bool(v["correct"]))
                e = v["expected_percent_correct"]
                row["expected_" + o] = 50.0 if e is None else float(e)
            rows.append(row)
    return pd.DataFrame(rows)


def mean_interval(x):
    x = np.asarray(x, float)
    n = len(x)
    m = float(np.mean(x)) if n else math.nan
    if n < 2:
        return m, math.nan, math.nan
    h = st.t.ppf(0.975, n - 1) * float(np.std(x, ddof=1)) / math.sqrt(n)
    return m, m - h, m + h


def per_controller(df, obs):
    out = {}
    for name, g in df.groupby("controller", sort=False):
        m, lo, hi = mean_interval(g["expected_" + obs])
        k, n = int(g["correct_" + obs].sum()), len(g)
        plo, phi = proportion_confint(k, n, alpha=ALPHA, method="wilson")
        out[name] = {"expected_percent_correct": {"mean": m, "ci95": [lo, hi], "runs": n},
                     "observed_percent_correct": {"value": 100.0 * k / n, "ci95": [100.0 * plo, 100.0 * phi],
                                                  "correct": k, "trials": n}}
    return out


def paired(df, obs, a, b):
    key = ["subject", "depth", "trial"]
    j = pd.merge(df[df.controller == a], df[df.controller == b], on=key, suffixes=("_a", "_b"), how="inner")
    d = (j["expected_%s_a" % obs] - j["expected_%s_b" % obs]).to_numpy(float)
    n = len(d)
    m, lo, hi = mean_interval(d)
    sd = float(np.std(d, ddof=1)) if n > 1 else math.nan
    p = math.nan
    if n > 1:
        p = 1.0 if sd == 0.0 and m == 0.0 else (0.0 if sd == 0.0 else float(st.ttest_rel(
            j["expected_%s_a" % obs], j["expected_%s_b" % obs]).pvalue))
    # McNemar's exact test on the discordant binary answers.
    ca, cb = j["correct_%s_a" % obs].to_numpy(int), j["correct_%s_b" % obs].to_numpy(int)
    table = [[int(np.sum((ca == 1) & (cb == 1))), int(np.sum((ca == 1) & (cb == 0)))],
             [int(np.sum((ca == 0) & (cb == 1))), int(np.sum((ca == 0) & (cb == 0)))]]
    p_mcnemar = float(mcnemar(table, exact=True).pvalue) if n else math.nan
    # Minimum detectable paired difference (alpha 0.05 two-sided, power 0.8).
    mdd = math.nan
    if n > 2 and sd > 0.0:
        mdd = float(TTestPower().solve_power(nobs=n, alpha=ALPHA, power=POWER, alternative="two-sided")) * sd
    return {"a": a, "b": b, "pairs": n, "mean_difference_pp": m, "ci95": [lo, hi], "p_paired_t": p,
            "binary": {"a_only_correct": table[0][1], "b_only_correct": table[1][0], "p_mcnemar": p_mcnemar},
            "sd_difference_pp": sd, "minimum_detectable_difference_pp": mdd}


def glm(df, obs):
    """Binomial GLM of correct on depth, controller and subject (the factors
    that vary), sequential deviance table and pairwise controller contrasts."""
    y = "correct_" + obs
    terms = [t for t, col in (("C(depth)", "depth"), ("C(controller)", "controller"), ("C(subject)", "subject"))
             if df[col].nunique() > 1]
    out = {"formula": "%s ~ %s" % (y, " + ".join(terms) if terms else "1"), "deviance_table": [], "contrasts": []}
    if df[y].nunique() < 2:
        out["note"] = "every answer is the same: no model"
        return out
    family = sm.families.Binomial()
    fits = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            for i in range(len(terms) + 1):
                f = "%s ~ %s" % (y, " + ".join(terms[:i]) if i else "1")
                fits.append(smf.glm(f, data=df, family=family).fit())
        except Exception as e:  # separation or a singular design: say so
            out["note"] = "GLM failed: %s" % e
            return out
    for i, t in enumerate(terms):
        dd = fits[i].deviance - fits[i + 1].deviance
        ddf = fits[i].df_resid - fits[i + 1].df_resid
        out["deviance_table"].append({"term": t, "df": int(round(ddf)), "deviance": float(dd),
                                      "residual_df": int(round(fits[i + 1].df_resid)),
                                      "residual_deviance": float(fits[i + 1].deviance),
                                      "p_chi2": float(st.chi2.sf(dd, ddf)) if ddf > 0 else math.nan})
    out["null_deviance"] = float(fits[0].deviance)
    full = fits[-1]
    out["params"] = {k: float(v) for k, v in full.params.items()}
    if "C(controller)" in terms:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pw = full.t_test_pairwise("C(controller)", method="holm").result_frame
        for idx, r in pw.iterrows():
            out["contrasts"].append({"contrast": str(idx), "log_odds": float(r["coef"]),
                                     "ci95": [float(r["Conf. Int. Low"]), float(r["Conf. Int. Upp."])],
                                     "p": float(r["P>|z|"]), "p_holm": float(r["pvalue-holm"])})
    return out


def binary_mdd(df, obs):
    """Minimum detectable difference of two proportions with the chosen N per
    controller (alpha 0.05 two-sided, power 0.8), at the observed rate."""
    n = int(df.groupby("controller").size().min())
    p = float(df["correct_" + obs].mean())
    h = float(NormalIndPower().solve_power(nobs1=n, alpha=ALPHA, power=POWER, ratio=1.0))
    # Cohen's h = 2 asin sqrt p2 - 2 asin sqrt p1: the p2 above p at that h.
    p2 = math.sin(min(math.pi / 2, math.asin(math.sqrt(min(max(p, 0.0), 1.0))) + h / 2)) ** 2
    return {"trials_per_controller": n, "rate": 100.0 * p, "minimum_detectable_difference_pp": 100.0 * (p2 - p)}


def finite(x):
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, (np.floating, np.integer)):
        return finite(x.item())
    return x


def fmt(v, spec=".2f"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


# The "units" map of the statistics block (docs/formats.md, "Units"). The
# percent correct is in percent, differences of it in percentage points;
# the GLM's coefficients and contrasts are natural log odds.
STUDY_UNITS = {
    "alpha": "1", "power": "1", "runs": "count",
    "observers.*.per_controller.*.expected_percent_correct.mean": "percent",
    "observers.*.per_controller.*.expected_percent_correct.ci95": "percent",
    "observers.*.per_controller.*.expected_percent_correct.runs": "count",
    "observers.*.per_controller.*.observed_percent_correct.value": "percent",
    "observers.*.per_controller.*.observed_percent_correct.ci95": "percent",
    "observers.*.per_controller.*.observed_percent_correct.correct": "count",
    "observers.*.per_controller.*.observed_percent_correct.trials": "count",
    "observers.*.paired.pairs": "count",
    "observers.*.paired.mean_difference_pp": "percentage points",
    "observers.*.paired.ci95": "percentage points",
    "observers.*.paired.sd_difference_pp": "percentage points",
    "observers.*.paired.minimum_detectable_difference_pp": "percentage points",
    "observers.*.paired.p_paired_t": "1",
    "observers.*.paired.binary.a_only_correct": "count",
    "observers.*.paired.binary.b_only_correct": "count",
    "observers.*.paired.binary.p_mcnemar": "1",
    "observers.*.glm.deviance_table.df": "count",
    "observers.*.glm.deviance_table.residual_df": "count",
    "observers.*.glm.deviance_table.deviance": "1",
    "observers.*.glm.deviance_table.residual_deviance": "1",
    "observers.*.glm.deviance_table.p_chi2": "1",
    "observers.*.glm.null_deviance": "1",
    "observers.*.glm.params.*": "log odds",
    "observers.*.glm.contrasts.log_odds": "log odds",
    "observers.*.glm.contrasts.ci95": "log odds",
    "observers.*.glm.contrasts.p": "1",
    "observers.*.glm.contrasts.p_holm": "1",
    "observers.*.binary_power.trials_per_controller": "count",
    "observers.*.binary_power.rate": "percent",
    "observers.*.binary_power.minimum_detectable_difference_pp": "percentage points",
}


def analyse(report):
    df = runs_frame(report)
    names = list(dict.fromkeys(df["controller"]))
    study = {"runs": len(df), "controllers": names, "subjects": sorted(df["subject"].unique().tolist()),
             "depths_mm": sorted(int(d) for d in df["depth"].unique()), "task": report.get("task", "scan"),
             "alpha": ALPHA, "power": POWER, "observers": {}, "units": dict(STUDY_UNITS)}
    lines = []
    for obs in OBSERVERS:
        o = {"per_controller": per_controller(df, obs),
             "paired": [paired(df, obs, a, b) for a, b in itertools.combinations(names, 2)],
             "glm": glm(df, obs), "binary_power": binary_mdd(df, obs)}
        study["observers"][obs] = o
        lines.append("observer %s: expected %% correct, mean [95 %% CI]; observed %% [Wilson 95 %%]" % obs)
        for name in names:
            e = o["per_controller"][name]["expected_percent_correct"]
            b = o["per_controller"][name]["observed_percent_correct"]
            lines.append("  %-6s %6s [%s, %s]   observed %5.1f [%s, %s]" % (
                name, fmt(e["mean"]), fmt(e["ci95"][0]), fmt(e["ci95"][1]), b["value"], fmt(b["ci95"][0], ".1f"),
                fmt(b["ci95"][1], ".1f")))
        for p in o["paired"]:
            lines.append("  %s - %s: %s pp [%s, %s], p %s (paired t, n %d), McNemar p %s, MDD %s pp" % (
                p["a"], p["b"], fmt(p["mean_difference_pp"], ".3f"), fmt(p["ci95"][0], ".3f"),
                fmt(p["ci95"][1], ".3f"), fmt(p["p_paired_t"], ".3g"), p["pairs"], fmt(p["binary"]["p_mcnemar"], ".3g"),
                fmt(p["minimum_detectable_difference_pp"], ".3f")))
        g = o["glm"]
        if g["deviance_table"]:
            lines.append("  GLM %s: " % g["formula"] + "; ".join(
                "%s dev %.2f on %d df p %s" % (t["term"], t["deviance"], t["df"], fmt(t["p_chi2"], ".3g"))
                for t in g["deviance_table"]))
        elif "note" in g:
            lines.append("  GLM: " + g["note"])
        bp = o["binary_power"]
        lines.append("  binary answers: MDD %.1f pp at %d trials per controller (rate %.1f %%)" % (
            bp["minimum_detectable_difference_pp"], bp["trials_per_controller"], bp["rate"]))
    study["table"] = "\n".join(lines) + "\n"
    return df, finite(study)


def save(fig, path):
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def plot_psychometric(df, study, path):
    fig, axs = plt.subplots(2, 2, figsize=(11, 8), sharex=True, sharey=True)
    depths = np.array(study["depths_mm"], float)
    grid = np.linspace(depths.min() - 0.5, depths.max() + 0.5, 60)
    for ax, obs in zip(axs.flat, OBSERVERS):
        for i, (name, g) in enumerate(df.groupby("controller", sort=False)):
            col = "C%d" % i
            agg = g.groupby("depth")["correct_" + obs].agg(["sum", "count"])
            lo, hi = proportion_confint(agg["sum"], agg["count"], alpha=ALPHA, method="wilson")
            pc = 100.0 * agg["sum"] / agg["count"]
            off = (i - 1.5) * 0.12
            ax.errorbar(agg.index + off, pc, yerr=[np.clip(pc - 100 * lo, 0, None), np.clip(100 * hi - pc, 0, None)], fmt="o", color=col, ms=4,
                        capsize=2, label=name.upper() if name != "probe" else "probe")
            ax.plot(agg.index, g.groupby("depth")["expected_" + obs].mean(), "x", color=col, ms=5)
            # Fitted curve: a logistic GLM of correct on depth (continuous) for this controller.
            if len(depths) > 1 and g["correct_" + obs].nunique() > 1:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    try:
                        f = smf.glm("correct_%s ~ depth" % obs, data=g, family=sm.families.Binomial()).fit()
                        ax.plot(grid, 100 * f.predict(pd.DataFrame({"depth": grid})), "-", color=col, lw=1)
                    except Exception:
                        pass
        ax.axhline(50, color="gray", lw=0.8, ls=":")
        ax.set_ylim(0, 105)
        ax.set_title("%s observer (o: observed, Wilson 95 %%; x: expected; line: logistic fit)" % obs, fontsize=8)
    for ax in axs[1]:
        ax.set_xlabel("rod depth [mm]")
    for ax in axs[:, 0]:
        ax.set_ylabel("percent correct")
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Palpation 2AFC in the twin, task %s, %d runs (Fig. 4.17)" % (study["task"], study["runs"]),
                 fontsize=10)
    save(fig, path)


def plot_paired(study, path):
    fig, axs = plt.subplots(1, 4, figsize=(14, 3.8))
    for ax, obs in zip(axs, OBSERVERS):
        ps = study["observers"][obs]["paired"]
        for i, p in enumerate(ps):
            m, (lo, hi) = p["mean_difference_pp"], p["ci95"]
            if m is None:
                continue
            lo = m if lo is None else lo
            hi = m if hi is None else hi
            ax.errorbar([m], [i], xerr=[[max(0.0, m - lo)], [max(0.0, hi - m)]], fmt="o", color="C0" if lo > 0 or hi < 0 else "gray",
                        capsize=3)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_yticks(range(len(ps)))
        ax.set_yticklabels(["%s - %s" % (p["a"], p["b"]) for p in ps], fontsize=7)
        ax.set_xlabel("paired difference, expected % correct [pp]", fontsize=8)
        ax.set_title(obs, fontsize=9)
    fig.suptitle("Paired differences with 95 % intervals (blue: excludes 0)", fontsize=10)
    fig.tight_layout()
    save(fig, path)


def write_json(obj, path):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=2, allow_nan=False)
        f.write("\n")
    os.replace(tmp, path)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1]) as f:
        report = json.load(f)
    df, study = analyse(report)
    folder = sys.argv[2]
    plot_psychometric(df, study, os.path.join(folder, "psychometric.png"))
    plot_paired(study, os.path.join(folder, "paired.png"))
    write_json(study, os.path.join(folder, "study.json"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
