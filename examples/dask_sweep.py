"""A controller-gain sweep of the teleoperation two-port model on Dask: one
task per gain point on a local cluster of two worker processes (rtwin.batch,
the API of `python -m rtwin.batch teleop-sweep`).

    python dask_sweep.py [--out DIR] [--scheduler local|tcp://HOST:PORT|inline]

Writes DIR/sweep.json and DIR/sweep.csv (default sweep_out) and prints the
best feasible gains. Finished points are cached
($RTWIN_CACHE or ~/.cache/rtwin/batch): a second run recomputes nothing.
"""

import argparse
import sys

import rtwin.batch


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="sweep_out")
    parser.add_argument("--scheduler", default="local")
    args = parser.parse_args()

    # PERR gains around the optimum of `rtwin teleop design perr` (SI: kp N/m,
    # kd N s/m, kf unitless): 4 x 2 x 2 = 16 tasks.
    kp, kd, kf = (200.0, 210.0, 220.0, 230.0), (3.0, 3.2), (0.6, 0.7)
    r = rtwin.batch.teleop_sweep(args.out, arch=("perr",), kp=kp, kd=kd, kf=kf,
                                 scheduler=args.scheduler, workers=2, progress=False)
    points = r["sweep"]["points"]
    feasible = [p for p in points if p["feasible"]]
    print(f"{r['computed']} points computed, {r['cached']} from the cache; "
          f"{len(feasible)} of {len(points)} feasible")
    for tag, p in sorted(r["sweep"]["best_feasible"].items()):
        g = p["gains"]
        print(f"best {tag}: kp {g['kp']:g} N/m, kd {g['kd']:g} N s/m, kf {g['kf']:g}: "
              f"worst-case fidelity {p['fidelity_worst']:.3g}")
    return 0 if len(points) == len(kp) * len(kd) * len(kf) else 1

# The guard is needed: Dask's local cluster starts its workers as new
# processes that import this file.
if __name__ == "__main__":
    sys.exit(main())
