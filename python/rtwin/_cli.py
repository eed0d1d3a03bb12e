"""The console script `rtwin` of the installed package (pyproject.toml).

Runs the executable installed with the package (rtwin/bin/rtwin) with the
same arguments. Its plots run a Python subprocess (cli/common.h, PlotPython):
unless $RTWIN_PYTHON says otherwise, that is this interpreter, which has
matplotlib as a dependency of the package.
"""

import glob
import importlib.util
import os
import sys


def main():
    exe = os.path.join(os.path.dirname(os.path.abspath(__file__)), "bin", "rtwin")
    if not os.access(exe, os.X_OK):
        sys.stderr.write(f"rtwin: the executable {exe} is missing: this rtwin package was not "
                         "installed by `pip install` (docs/python.md, \"Getting it\")\n")
        return 1
    env = dict(os.environ)
    env.setdefault("RTWIN_PYTHON", sys.executable)
    # libmujoco: the executable looks in site-packages/mujoco next to rtwin;
    # when the mujoco package is installed elsewhere, say where.
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if not glob.glob(os.path.join(here, "mujoco", "libmujoco.so.*")):
        spec = importlib.util.find_spec("mujoco")
        dirs = list(spec.submodule_search_locations or []) if spec else []
        if dirs:
            env["LD_LIBRARY_PATH"] = os.pathsep.join(
                dirs + [p for p in env.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p])
    os.execve(exe, ["rtwin"] + sys.argv[1:], env)
    return 1  # not reached


if __name__ == "__main__":
    sys.exit(main())
