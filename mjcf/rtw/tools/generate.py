#!/usr/bin/env python3
"""The one generator of rtwin's MJCF: writes every model file of mjcf/rtw/
(arm_and_box.py: the arm, the training box and its scenes;
generate_palpation.py: the probe arm and the palpation scenes) and, with
--check, compares a fresh generation with the checked-in files. Run it from
anywhere: `.venv/bin/python mjcf/rtw/tools/generate.py [--check]`. The
modules import each other one way only: generate -> generate_palpation ->
arm_and_box.
"""

import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import arm_and_box  # noqa: E402
import generate_palpation  # noqa: E402

OUT = arm_and_box.MODEL_DIR


def main(out=OUT):
  arm_and_box.write_all(out)
  generate_palpation.write_all(out)


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def same_up_to_rounding(old, fresh, tol=1e-12):
  """The texts are equal except for numbers that differ by at most `tol`
  (absolute, or relative to the larger). The keyframes are printed to 17
  digits from a least-squares solve whose last bits depend on the CPU's
  vector unit (numpy's LAPACK), so a byte compare fails across machines."""
  if old == fresh:
    return True
  a, b = NUMBER.split(old), NUMBER.split(fresh)
  if a != b:
    return False
  for x, y in zip(NUMBER.findall(old), NUMBER.findall(fresh)):
    if x != y and abs(float(x) - float(y)) > tol * max(1.0, abs(float(x)), abs(float(y))):
      return False
  return True


def check():
  """--check: regenerate every model file into a temporary folder and compare
  each with the checked-in one. Exit 1 with a diff when any differs or is
  missing."""
  import contextlib
  import difflib
  import io
  import tempfile
  real = OUT
  bad = 0
  with tempfile.TemporaryDirectory() as tmp:
    with contextlib.redirect_stdout(io.StringIO()):
      main(tmp)
    for name in sorted(os.listdir(tmp)):
      with open(os.path.join(tmp, name)) as f:
        fresh = f.read()
      path = os.path.join(real, name)
      if not os.path.exists(path):
        print(f"mjcf/rtw/{name}: missing (the generator writes it)")
        bad += 1
        continue
      with open(path) as f:
        old = f.read()
      if same_up_to_rounding(old, fresh):
        print(f"mjcf/rtw/{name}: up to date")
        continue
      bad += 1
      diff = list(difflib.unified_diff(old.splitlines(), fresh.splitlines(),
                                       f"mjcf/rtw/{name} (checked in)",
                                       f"mjcf/rtw/{name} (generated)", lineterm="", n=1))
      print("\n".join(diff[:40] + ([f"... {len(diff) - 40} more diff lines"] if len(diff) > 40 else [])))
  if bad:
    print(f"{bad} file(s) differ from the generator's output: run "
          "mjcf/rtw/tools/generate.py and commit the result")
    return 1
  return 0


if __name__ == "__main__":
  if sys.argv[1:] == ["--check"]:
    sys.exit(check())
  if sys.argv[1:]:
    sys.exit("usage: generate.py [--check]")
  sys.exit(main())
