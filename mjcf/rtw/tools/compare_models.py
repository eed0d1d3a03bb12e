#!/usr/bin/env python3
"""Compares the compiled MuJoCo models of the scenes in two MJCF folders.

For a refactor of the XML (includes, file splits) that must not change the
model: every scene file of OLD_DIR is compiled from OLD_DIR and from NEW_DIR
and the two mjModels compared field by field: every sizes field (nbody,
ngeom, njnt, nv, nflexvert, ...), every array (body_pos, geom_size,
jnt_range, flex_vert, key_qpos, names, ...) bit for bit, and opt, vis and
stat. Prints one line per file and every field that differs; exits 1 when
any does.

  .venv/bin/python mjcf/rtw/tools/compare_models.py OLD_DIR NEW_DIR [FILE...]

(e.g. OLD_DIR from `git worktree add /tmp/old <commit>`, NEW_DIR mjcf/rtw).
"""

import os
import sys

import mujoco
import numpy as np


def struct_fields(obj, prefix):
  out = {}
  for name in dir(obj):
    if name.startswith("_"):
      continue
    try:
      v = getattr(obj, name)
    except Exception:  # noqa: BLE001 (properties that do not apply)
      continue
    if callable(v):
      continue
    if isinstance(v, (int, float, bool, np.ndarray)):
      out[prefix + name] = v
    elif hasattr(v, "__dict__") or type(v).__module__.startswith("mujoco"):
      out.update(struct_fields(v, prefix + name + "."))
  return out


def fields(model):
  out = {}
  for name in dir(model):
    if name.startswith("_") or name in ("opt", "vis", "stat"):
      continue
    v = getattr(model, name)
    if isinstance(v, (int, bytes, np.ndarray)):
      out[name] = v
  for sub in ("opt", "vis", "stat"):
    out.update(struct_fields(getattr(model, sub), sub + "."))
  return out


def same(a, b):
  if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
      return False
    if a.dtype.kind == "f":
      return np.array_equal(a, b, equal_nan=True)
    return np.array_equal(a, b)
  return a == b


def compare(old_path, new_path):
  a = fields(mujoco.MjModel.from_xml_path(old_path))
  b = fields(mujoco.MjModel.from_xml_path(new_path))
  diffs = [k for k in sorted(set(a) | set(b)) if k not in a or k not in b or not same(a[k], b[k])]
  return diffs, a


def main(argv):
  if len(argv) < 2:
    sys.exit(__doc__)
  old_dir, new_dir = argv[0], argv[1]
  names = argv[2:] or sorted(f for f in os.listdir(old_dir)
                             if f.startswith("scene") and f.endswith(".xml"))
  bad = 0
  for name in names:
    diffs, a = compare(os.path.join(old_dir, name), os.path.join(new_dir, name))
    sizes = " ".join(f"{k}={a[k]}" for k in ("nbody", "ngeom", "njnt", "nq", "nv", "nflexvert",
                                            "nsite", "neq", "nkey"))
    if diffs:
      bad += 1
      print(f"{name}: DIFFERS in {len(diffs)} field(s): {', '.join(diffs)}")
    else:
      print(f"{name}: identical ({len(a)} fields compared; {sizes})")
  return 1 if bad else 0


if __name__ == "__main__":
  sys.exit(main(sys.argv[1:]))
