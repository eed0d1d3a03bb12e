#!/usr/bin/env python3
"""Test-time oracle and benchmark peer for rtw::control: python-control 0.10.2
with slycot (SLICOT). Never linked into rtwin; run by tests and bench only.

usage: control_oracle.py REQUEST.json   -> prints one JSON object on stdout

REQUEST: {"op": ..., "A": [[..]], "B": .., "C": .., "D": .., ...}
  hinf   -> {"norm", "peak_frequency"}         (slycot AB13DD via control.linfnorm)
  h2     -> {"norm"}                           (control.norm(p=2))
  bt     -> {"hsv": [..], "A","B","C","D"}     (control.balred, AB09AD) needs "order"
  dare   -> {"X"}                              (control.dare, SB02MD) needs "Q","R"
  lyap   -> {"X"}  A X + X A' + Q = 0          needs "Q"
  dlyap  -> {"X"}  A X A' - X + Q = 0          needs "Q"
  c2d    -> {"A","B"}  zero-order hold         needs "T"
  bench  -> {"hinf_s", "h2_s", "bt_s", "dare_s", ...} wall seconds of the slycot
            routines AB13DD, AB13BD, AB09AD, SB02MD on the given matrices
            (best of "repeats").
"""
import json
import sys
import time

import numpy as np


def m(req, key):
    return np.array(req[key], dtype=float, ndmin=2)


def main():
    with open(sys.argv[1]) as f:
        req = json.load(f)
    import control
    import slycot  # noqa: F401  (python-control uses it when present)

    op = req["op"]
    out = {}
    if op in ("hinf", "h2", "bt", "c2d"):
        A, B, C, D = m(req, "A"), m(req, "B"), m(req, "C"), m(req, "D")
        sys_ = control.ss(A, B, C, D)
    if op == "hinf":
        g, w = control.linfnorm(sys_, tol=1e-12)
        out = {"norm": float(g), "peak_frequency": float(w)}
    elif op == "h2":
        out = {"norm": float(control.norm(sys_, p=2))}
    elif op == "bt":
        red = control.balred(sys_, int(req["order"]), method="truncate")
        hsv = control.hsvd(sys_)
        out = {"hsv": list(map(float, hsv)), "A": red.A.tolist(), "B": red.B.tolist(),
               "C": red.C.tolist(), "D": red.D.tolist()}
    elif op == "dare":
        X, _, _ = control.dare(m(req, "A"), m(req, "B"), m(req, "Q"), m(req, "R"))
        out = {"X": np.asarray(X).tolist()}
    elif op == "lyap":
        out = {"X": np.asarray(control.lyap(m(req, "A"), m(req, "Q"))).tolist()}
    elif op == "dlyap":
        out = {"X": np.asarray(control.dlyap(m(req, "A"), m(req, "Q"))).tolist()}
    elif op == "c2d":
        d = sys_.sample(float(req["T"]), method=req.get("method", "zoh"))
        out = {"A": d.A.tolist(), "B": d.B.tolist(), "C": d.C.tolist(), "D": d.D.tolist()}
    elif op == "bench":
        out = bench(req)
    else:
        raise SystemExit(f"unknown op {op}")
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")


def best(fn, repeats):
    t = float("inf")
    res = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = fn()
        t = min(t, time.perf_counter() - t0)
    return t, res


def bench(req):
    from slycot import ab09ad, ab13bd, ab13dd, sb02md
    A, B, C, D = m(req, "A"), m(req, "B"), m(req, "C"), m(req, "D")
    n, mm, p = A.shape[0], B.shape[1], C.shape[0]
    reps = int(req.get("repeats", 3))
    E = np.eye(n)
    out = {"n": n}
    t, (g, _) = best(lambda: ab13dd("C", "I", "N", "D", n, mm, p, A, E, B, C, D, 1e-10), reps)
    out["hinf_s"], out["hinf"] = t, float(g)
    t, h2 = best(lambda: ab13bd("C", "H", n, mm, p, A, B, C, np.zeros_like(D)), reps)
    out["h2_s"], out["h2"] = t, float(h2)
    order = int(req.get("order", 10))
    t, res = best(lambda: ab09ad("C", "B", "N", n, mm, p, A, B, C, nr=order), reps)
    out["bt_s"], out["bt_hsv0"] = t, float(res[-1][0])
    if "Ad" in req:
        Ad, Bd, Q, R = m(req, "Ad"), m(req, "Bd"), m(req, "Q"), m(req, "R")
        G = Bd @ np.linalg.solve(R, Bd.T)
        t, res = best(lambda: sb02md(n, Ad, G, Q, "D"), reps)
        out["dare_s"], out["dare_trace"] = t, float(np.trace(res[0]))
    return out


if __name__ == "__main__":
    main()
