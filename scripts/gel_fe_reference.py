#!/usr/bin/env python3
"""Finite-element reference for the palpation gel (docs/palpation.md, "The
converged reference"): a rigid frictionless sphere pressed into the gel of the
palpation scenes, over the rod and away from it, on a sequence of refined
meshes, with a Richardson extrapolation of the forces.

The geometry is read from the compiled scene (custom numerics gel_size,
rod_top_depth, rod_radius, gel_material; the probe geom's radius; the rod body's
x), never typed in. The model: linear elasticity, small strain; the gel is
bonded to the block's bottom and four walls (zero displacement) and to the
rigid rod (the nodes inside the rod's cylinder held still); its top is free;
the probe is a rigid sphere, frictionless, pressed along -z (the contact is
solved exactly on the top nodes as a linear complementarity problem: the
compliance of the candidate contact nodes by one sparse factorisation, then
non-negative least squares). Half the width is meshed (symmetry about y = 0).
Elements: eight-node hexahedra with selective reduced integration (2x2x2 for
the deviatoric part, one point for the volumetric part), which do not lock at
nu = 0.45; a tensor-product mesh graded from h_f under the probe sites and
around the rod to 4 h_f elsewhere, h_f halved from level to level.

Run: .venv/bin/python scripts/gel_fe_reference.py --mjcf mjcf/rtw --levels 2,1.4,1
(element sizes h_f in mm) --out data/palpation/gel_fe_reference.json
Uses numpy and scipy only.
"""

import argparse
import json
import math
import os
import platform
import sys
import time

import numpy as np
import scipy
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

DEPTHS_MM = (1.0, 2.0, 3.0)


def read_scene(path):
  """Geometry and material of a palpation scene, from the compiled model."""
  import mujoco
  m = mujoco.MjModel.from_xml_path(path)

  def numeric(name):
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
      raise SystemExit(f"{path}: no custom numeric '{name}'")
    a, n = m.numeric_adr[i], m.numeric_size[i]
    return np.array(m.numeric_data[a:a + n])

  size = numeric("gel_size")
  rod = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rod")
  probe = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "right_probe")
  if rod < 0 or probe < 0:
    raise SystemExit(f"{path}: no body 'rod' or geom 'right_probe'")
  young, poisson = numeric("gel_material")
  return dict(length=size[0], width=size[1], depth=size[2],
              rod_top_depth=float(numeric("rod_top_depth")[0]),
              rod_radius=float(numeric("rod_radius")[0]), rod_x=float(m.body_pos[rod][0]),
              young=float(young), poisson=float(poisson),
              probe_radius=float(m.geom_size[probe][0]))


def graded(lo, hi, fine, h_f, h_c, breaks=(), growth=1.25):
  """Node coordinates on [lo, hi] with a node at every point of `breaks`:
  spacing h_f inside the intervals `fine`, growing geometrically by `growth`
  to at most h_c away from them."""
  def spacing(s):
    dist = np.full(s.shape, np.inf)
    for a, b in fine:
      dist = np.minimum(dist, np.maximum(0, np.maximum(a - s, s - b)))
    return np.minimum(h_c, h_f + (growth - 1) * dist)

  cuts = [lo]
  for b in sorted(breaks):
    if lo + 1e-9 < b < hi - 1e-9 and b > cuts[-1] + 1e-9:
      cuts.append(b)
  cuts.append(hi)
  out = [np.array([lo])]
  for a, b in zip(cuts[:-1], cuts[1:]):
    # Number of cells: the integral of 1/h, rounded; coordinates by inverting it.
    s = np.linspace(a, b, 2000)
    inv = 1 / spacing(s)
    cum = np.concatenate([[0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(s))])
    cells = max(1, int(round(cum[-1])))
    out.append(np.interp(np.linspace(0, cum[-1], cells + 1), cum, s)[1:])
  return np.concatenate(out)


def hex_stiffness(a, b, c, lam, mu):
  """24x24 stiffness of an a x b x c box, selective reduced integration.
  Node order: (x, y, z) corners with index i + 2 j + 4 k."""
  corners = np.array([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)], float)
  sgn = 2 * corners - 1
  size = np.array([a, b, c])

  def bmat(xi):
    # dN/dx at natural point xi in [-1, 1]^3.
    dn = np.empty((8, 3))
    for n in range(8):
      f = 1 + sgn[n] * xi
      dn[n, 0] = sgn[n, 0] * f[1] * f[2] / 8
      dn[n, 1] = f[0] * sgn[n, 1] * f[2] / 8
      dn[n, 2] = f[0] * f[1] * sgn[n, 2] / 8
    dn = dn * (2 / size)
    B = np.zeros((6, 24))
    for n in range(8):
      x, y, z = dn[n]
      B[0, 3 * n] = x
      B[1, 3 * n + 1] = y
      B[2, 3 * n + 2] = z
      B[3, 3 * n], B[3, 3 * n + 1] = y, x
      B[4, 3 * n + 1], B[4, 3 * n + 2] = z, y
      B[5, 3 * n], B[5, 3 * n + 2] = z, x
    return B

  vol = a * b * c
  Ddev = mu * np.diag([2, 2, 2, 1, 1, 1]).astype(float)
  Ddev[:3, :3] -= 2 * mu / 3
  Dvol = np.zeros((6, 6))
  Dvol[:3, :3] = lam + 2 * mu / 3
  K = np.zeros((24, 24))
  g = 1 / math.sqrt(3)
  for p in sgn * g:
    B = bmat(p)
    K += B.T @ Ddev @ B * (vol / 8)
  B0 = bmat(np.zeros(3))
  K += B0.T @ Dvol @ B0 * vol
  return K


def mesh(geo, h_f, sites):
  """Half-width tensor-product mesh (y >= 0) graded to h_f under the probe
  sites and around the rod."""
  L, W, H = geo["length"], geo["width"], geo["depth"]
  R, r = geo["probe_radius"], geo["rod_radius"]
  reach = 0.75 * R  # under the probe: beyond the contact radius at 3 mm (0.55 R)
  xf = [(x - reach, x + reach) for x in sites]
  xf.append((geo["rod_x"] - r - h_f, geo["rod_x"] + r + h_f))
  # Nodes on the probe sites' axes, the rod's axis and its top line: the
  # contact is centred on a node and the rod's top is exact at every level.
  zc = -(geo["rod_top_depth"] + r)
  xs = graded(-L / 2, L / 2, xf, h_f, 4 * h_f, breaks=list(sites) + [geo["rod_x"]])
  ys = graded(0, W / 2, [(0, reach)], h_f, 4 * h_f)
  zs = graded(-H, 0, [(-min(H, geo["rod_top_depth"] + 2 * r + h_f), 0)], h_f, 2 * h_f,
              breaks=[-geo["rod_top_depth"], zc])
  return xs, ys, zs


def solve(geo, h_f, sites, depths_m):
  """Forces (N, full width) at each site and depth on the mesh of size h_f."""
  t0 = time.process_time()
  E, nu = geo["young"], geo["poisson"]
  lam = E * nu / ((1 + nu) * (1 - 2 * nu))
  mu = E / (2 * (1 + nu))
  xs, ys, zs = mesh(geo, h_f, sites)
  nx, ny, nz = len(xs), len(ys), len(zs)
  nid = lambda i, j, k: i + nx * (j + ny * k)  # noqa: E731
  I, J, Kk = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), np.arange(nz - 1), indexing="ij")
  I, J, Kk = I.ravel(), J.ravel(), Kk.ravel()
  conn = np.stack([nid(I + di, J + dj, Kk + dk) for dk in (0, 1) for dj in (0, 1) for di in (0, 1)],
                  axis=1)
  dx, dy, dz = np.diff(xs)[I], np.diff(ys)[J], np.diff(zs)[Kk]
  # One element matrix per distinct box (sizes rounded to 1e-9 m).
  keys = np.round(np.stack([dx, dy, dz], 1) * 1e9).astype(np.int64)
  uniq, inv = np.unique(keys, axis=0, return_inverse=True)
  inv = inv.ravel()
  Ke = np.stack([hex_stiffness(*(u * 1e-9), lam, mu) for u in uniq])
  dofs = (3 * conn[:, :, None] + np.arange(3)).reshape(-1, 24)
  rows = np.repeat(dofs, 24, axis=1).ravel()
  cols = np.tile(dofs, (1, 24)).ravel()
  vals = Ke[inv].reshape(-1)
  n = 3 * nx * ny * nz
  K = scipy.sparse.csr_matrix((vals, (rows, cols)), shape=(n, n))
  del rows, cols, vals
  # Boundary: bottom, walls x = +-L/2, y = W/2: bonded; y = 0: symmetry (u_y = 0);
  # the rod's nodes held still.
  X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
  X, Y, Z = (a.transpose(2, 1, 0).ravel() for a in (X, Y, Z))  # node order i + nx (j + ny k)
  L, W, H = geo["length"], geo["width"], geo["depth"]
  tol = 1e-9
  fixed = (np.abs(Z + H) < tol) | (np.abs(np.abs(X) - L / 2) < tol) | (np.abs(Y - W / 2) < tol)
  zc = -(geo["rod_top_depth"] + geo["rod_radius"])
  in_rod = np.hypot(X - geo["rod_x"], Z - zc) <= geo["rod_radius"] + tol
  fixed |= in_rod
  mask = np.ones(n, bool)
  mask[3 * np.flatnonzero(fixed)[:, None] + np.arange(3)] = False
  mask[3 * np.flatnonzero(np.abs(Y) < tol) + 1] = False
  free = np.flatnonzero(mask)
  Kff = K[free][:, free].tocsc()
  pos = -np.ones(n, int)
  pos[free] = np.arange(len(free))
  lu = scipy.sparse.linalg.splu(Kff, permc_spec="COLAMD")
  R = geo["probe_radius"]
  out = {}
  top = np.flatnonzero(np.abs(Z) < tol)
  for x0 in sites:
    r = np.hypot(X[top] - x0, Y[top])
    cand = top[(r < 0.8 * R) & ~fixed[top]]
    rc = np.hypot(X[cand] - x0, Y[cand])
    # Compliance of the candidates' downward displacement to downward forces.
    rhs = np.zeros((len(free), len(cand)))
    rhs[pos[3 * cand + 2], np.arange(len(cand))] = 1.0
    U = lu.solve(rhs)
    C = U[pos[3 * cand + 2], :]
    C = 0.5 * (C + C.T)
    Lc = np.linalg.cholesky(C)
    s = R - np.sqrt(R * R - rc * rc)
    forces = []
    for d in depths_m:
      b = d - s
      f, _ = scipy.optimize.nnls(Lc.T, scipy.linalg.solve_triangular(Lc, b, lower=True),
                                 maxiter=50 * len(cand))
      w = C @ f
      assert np.all(w >= b - 1e-9 * d), "nnls: a node penetrates the sphere"
      reach = np.max(rc[f > 0])
      assert reach < 0.75 * R, f"contact reaches the candidates' edge ({reach} m)"
      forces.append(2 * float(f.sum()))  # full width: twice the half model
    out[x0] = forces
  return dict(h_f_mm=h_f * 1e3, nodes=int(nx * ny * nz), elements=int(len(conn)),
              free_dofs=int(len(free)), mesh=[nx - 1, ny - 1, nz - 1],
              cpu_s=round(time.process_time() - t0, 2)), out


def richardson(h, f):
  """Extrapolation to h = 0 from the three finest levels: f = f0 + c h^p
  (p fitted, clamped to [1, 3]: contact converges at about first order
  before the asymptotic range); also the order p and the finest level's
  estimated error."""
  h, f = np.asarray(h[-3:]), np.asarray(f[-3:])
  # Solve for p from the ratio of differences (refinement ratios may differ).
  def g(p):
    return (f[0] - f[1]) / (h[0] ** p - h[1] ** p) - (f[1] - f[2]) / (h[1] ** p - h[2] ** p)
  ps = np.linspace(1, 3, 201)
  vals = [abs(g(p)) for p in ps]
  p = float(ps[int(np.argmin(vals))])
  c = (f[1] - f[2]) / (h[1] ** p - h[2] ** p)
  f0 = float(f[2] - c * h[2] ** p)
  return f0, p, float(abs(f[2] - f0) / abs(f0))


def check(a):
  """Recomputes the stored reference's coarsest level (the test's oracle check)."""
  with open(a.check) as fh:
    ref = json.load(fh)
  depths = [d * 1e-3 for d in ref["depths_mm"]]
  bad = 0
  for mm in [int(v) for v in a.samples.split(",")]:
    stored = ref["samples"][str(mm)]
    geo = read_scene(os.path.join(a.mjcf, f"scene_palpation_{mm}.xml"))
    for k in geo:
      if not math.isclose(geo[k], stored["geometry"][k], rel_tol=1e-9):
        print(f"{mm} mm sample: {k} is {geo[k]} in the scene, {stored['geometry'][k]} in {a.check}")
        bad += 1
    level = stored["levels"][0]
    over_x = geo["rod_x"]
    away_x = -over_x
    info, f = solve(geo, level["h_f_mm"] * 1e-3, [away_x, over_x], depths)
    for key, x in (("away_N", away_x), ("over_N", over_x)):
      for got, want in zip(f[x], level[key]):
        ok = math.isclose(got, want, rel_tol=1e-6)
        bad += not ok
        print(f"{mm} mm sample, h_f {level['h_f_mm']} mm, {key}: {got:.6f} (stored {want:.6f})"
              f"{'' if ok else '  DIFFERS'}")
  return 1 if bad else 0


def main():
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
  ap.add_argument("--mjcf", default="mjcf/rtw", help="folder of the scene_palpation_<mm>.xml files")
  ap.add_argument("--samples", default="8,10,12,14", help="rod depths (mm) of the samples")
  ap.add_argument("--levels", default="2,1.4,1", help="element sizes h_f (mm), coarse to fine")
  ap.add_argument("--at", type=float, default=0.03, help="|x| (m) of the away and over sites")
  ap.add_argument("--out", default="", help="JSON file to write (default: print only)")
  ap.add_argument("--check", default="",
                  help="a stored reference (JSON): recompute its coarsest level for --samples and "
                       "compare (relative 1e-6); exit 1 on a difference")
  a = ap.parse_args()
  if a.check:
    return check(a)
  levels = [float(v) * 1e-3 for v in a.levels.split(",")]
  if any(not (0.2e-3 <= h <= 5e-3) for h in levels) or levels != sorted(levels, reverse=True):
    raise SystemExit("--levels: sizes in [0.2, 5] mm, coarse to fine")
  samples = [int(v) for v in a.samples.split(",")]
  depths = [d * 1e-3 for d in DEPTHS_MM]
  report = dict(
      made_by="scripts/gel_fe_reference.py " + " ".join(sys.argv[1:]),
      python=platform.python_version(), numpy=np.__version__, scipy=scipy.__version__,
      method=("linear elastic, small strain, hex8 with selective reduced integration, "
              "half width (symmetry y = 0), bonded bottom/walls/rod, frictionless rigid sphere "
              "along -z, exact contact (LCP by NNLS on the top nodes); Richardson extrapolation "
              "over the three finest levels"),
      depths_mm=list(DEPTHS_MM), samples={})
  for mm in samples:
    geo = read_scene(os.path.join(a.mjcf, f"scene_palpation_{mm}.xml"))
    over_x, away_x = geo["rod_x"], a.at if geo["rod_x"] < 0 else -a.at
    if abs(abs(over_x) - a.at) > 1e-9:
      raise SystemExit(f"rod at x = {over_x} m, not at +-{a.at} m")
    rows = []
    for h in levels:
      info, f = solve(geo, h, [away_x, over_x], depths)
      info["away_N"], info["over_N"] = f[away_x], f[over_x]
      rows.append(info)
      print(f"{mm} mm sample, h_f {h * 1e3:.2f} mm: {info['free_dofs']} dofs, away "
            f"{' '.join(f'{v:.4f}' for v in f[away_x])} N, over "
            f"{' '.join(f'{v:.4f}' for v in f[over_x])} N ({info['cpu_s']} s)", flush=True)
    hs = [r["h_f_mm"] for r in rows]
    ext = {}
    if len(rows) >= 3:
      for key in ("away_N", "over_N"):
        ext[key], ext[key.replace("_N", "_order")], ext[key.replace("_N", "_rel_err")] = (
            list(t) for t in zip(*[richardson(hs, [r[key][k] for r in rows])
                                   for k in range(len(depths))]))
      ext["contrast"] = [o / w for o, w in zip(ext["over_N"], ext["away_N"])]
    report["samples"][str(mm)] = dict(geometry=geo, levels=rows, extrapolated=ext)
    if ext:
      print(f"{mm} mm sample, extrapolated: away {ext['away_N']}, over {ext['over_N']}, "
            f"contrast {ext['contrast']}", flush=True)
    if a.out:  # after every sample (whole file, replaced atomically)
      tmp = a.out + ".tmp"
      with open(tmp, "w") as fh:
        json.dump(report, fh, indent=1)
        fh.write("\n")
      os.replace(tmp, a.out)


if __name__ == "__main__":
  sys.exit(main())
