#!/usr/bin/env python3
"""Which parameterisation of the design problem orders the controllers as the
thesis's Table 4.1 does? Runs `rtwin teleop design --arch all` on the spec's
model and on variants of it (the force sensor's delay, the fidelity set, the
fidelity weight W_s, the P+FF blend) and prints each variant's worst-case and
nominal fidelities with their ratios to PERR (docs/teleop.md, "Table 4.1").

    .venv/bin/python scripts/teleop_table41.py [--rtwin build/rtwin] [--out DIR]

Writes DIR/table41.json (every design, with the variant's model file) and
prints a Markdown table. Fidelities are dimensionless (spec section 3), gains
SI. Deterministic: the design search has no random element.
"""
import argparse
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile


def low_pass(hz):
    """W_s = 1 / (s / (2 pi hz) + 1) as a model file's weight (descending coefficients)."""
    return {"gain": 1.0, "factors": [{"num": [1.0], "den": [1.0 / (2.0 * math.pi * hz), 1.0]}]}


# (name, what it changes, model-file fields, P+FF blend). The fidelity set and
# the nominal environment are N/m (SI files).
VARIANTS = [
    ("spec", "the spec's model (ideal force sensor, K_e in [0.2, 0.5] N/mm, W_s 40 Hz)", {}, 0.5),
    ("sensor_delay", "force sensor seen 6.93 ms late (6 ms + half a 540 Hz period), Pade order 4",
     {"force_sensor": {"delay": 0.006 + 0.5 / 540.0, "pade_order": 4}}, 0.5),
    ("sensor_delay_20ms", "force sensor 20 ms late",
     {"force_sensor": {"delay": 0.02, "pade_order": 6}}, 0.5),
    ("nominal_only", "fidelity at the nominal environment only (K_e = 0.35 N/mm)",
     {"environment": {"fidelity_set": {"K_min": 350.0, "K_max": 350.0, "samples": 1}}}, 0.5),
    ("wide_set", "fidelity set K_e in [0.05, 2] N/mm",
     {"environment": {"fidelity_set": {"K_min": 50.0, "K_max": 2000.0}}}, 0.5),
    ("ws_10hz", "W_s a 10 Hz low-pass", {"weights": {"Ws": low_pass(10.0)}}, 0.5),
    ("ws_100hz", "W_s a 100 Hz low-pass", {"weights": {"Ws": low_pass(100.0)}}, 0.5),
    ("pff_alpha_0.2", "P+FF blend a = 0.2", {}, 0.2),
    ("pff_alpha_0.8", "P+FF blend a = 0.8", {}, 0.8),
]


def run_variant(rtwin, name, fields, alpha, work):
    model = dict({"name": f"Phantom 1.5, variant {name}", "units": "SI"}, **fields)
    model_path = os.path.join(work, f"{name}.json")
    with open(model_path, "w") as f:
        json.dump(model, f, indent=1)
    out = os.path.join(work, name)
    cmd = [rtwin, "teleop", "design", "--arch", "all", "--alpha", str(alpha), "--model", model_path,
           "--out", out, "--no-plots"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    with open(os.path.join(out, "design.json")) as f:
        design = json.load(f)
    return model, design["designs"]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtwin", default=os.path.join(here, "..", "build", "rtwin"))
    ap.add_argument("--out", help="folder for table41.json (must not exist)")
    ap.add_argument("--only", nargs="*", help="variant names (default: all)")
    args = ap.parse_args()
    if args.out and os.path.exists(args.out):
        sys.exit(f"--out {args.out}: exists; give a new folder")
    known = [v[0] for v in VARIANTS]
    for n in args.only or []:
        if n not in known:
            sys.exit(f"--only: unknown variant '{n}' (one of {', '.join(known)})")
    rtwin = os.path.abspath(args.rtwin)
    version = subprocess.run([rtwin, "--version"], capture_output=True, text=True).stdout.strip()
    rows, results = [], {}
    with tempfile.TemporaryDirectory(prefix="rtw_table41_") as work:
        for name, what, fields, alpha in VARIANTS:
            if args.only and name not in args.only:
                continue
            print(f"[table41] {name} ...", file=sys.stderr, flush=True)
            model, designs = run_variant(rtwin, name, fields, alpha, work)
            results[name] = {"what": what, "model": model, "pff_alpha": alpha, "designs": designs}
            fw = {a: designs[a]["fidelity_worst"] for a in ("perr", "kff", "pff")}
            fn = {a: designs[a]["fidelity_nominal"] for a in ("perr", "kff", "pff")}
            order = " > ".join(a.upper().replace("PFF", "P+FF") for a in sorted(fw, key=fw.get, reverse=True))
            rows.append(f"| {name} | {fw['perr']:.4f} | {fw['kff']:.4f} | {fw['pff']:.4f} | "
                        f"{fw['kff'] / fw['perr']:.3f} | {fw['pff'] / fw['perr']:.3f} | "
                        f"{fn['kff'] / fn['perr']:.3f} | {fn['pff'] / fn['perr']:.3f} | {order} |")
    print("| variant | PERR | KFF | P+FF | KFF/PERR | P+FF/PERR | KFF/PERR nominal | P+FF/PERR nominal | order |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    print("\n".join(rows))
    if args.out:
        tmp = args.out + ".partial"
        shutil.rmtree(tmp, ignore_errors=True)
        os.makedirs(tmp)
        digest = hashlib.sha256(open(rtwin, "rb").read()).hexdigest()
        with open(os.path.join(tmp, "table41.json"), "w") as f:
            json.dump({"command": sys.argv, "rtwin": version, "rtwin_sha256": digest,
                       "units": "fidelity dimensionless, gains SI", "variants": results}, f, indent=1)
        os.rename(tmp, args.out)


if __name__ == "__main__":
    main()
