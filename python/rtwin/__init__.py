"""rtwin: digital twin of the UC Berkeley/UCSF RTW slave robot, from Python.

Thin bindings over rtwin's C++ libraries (docs/python.md). Units are SI
(m, rad, s). Poses are rows ``x, y, z, qw, qx, qy, qz``; X_FE is the wrist
centre E in the port (fulcrum) frame F. Joint arrays follow the joints CSV of
``rtwin ik``: ``l1, l2, l3, t1..t6, m4, m5, m6`` (JOINT_COLUMNS).

- Kinematics: :class:`Geometry`, :func:`ik`, :func:`fk`, :func:`branches`.
- Replay: :func:`read_trial`, :func:`replay` (a :class:`ReplayRun`),
  :func:`search_ports`, :func:`merge_shards`.
- Twin: :class:`Twin` (a MuJoCo scene stepped with rtwin's servo);
  :func:`indent` (``rtwin model indent``: the sphere indentation of the
  tissue; ``out=`` writes the CLI's files).
- Media: :func:`render` (``rtwin render``: a video or still of the twin, a
  :class:`RenderResult`), :func:`workspace` (``rtwin workspace``, a
  :class:`WorkspaceResult`).
- Calibration (the commands ``rtwin synth-recording`` and ``rtwin calibrate
  kinematics | dynamics | tissue``): :func:`synth_recording`,
  :func:`calibrate_kinematics`, :func:`calibrate_dynamics`,
  :func:`calibrate_tissue` (report dicts; ``out=`` writes the CLI's files);
  :func:`calibration_trial` (one Monte Carlo seed).
- Teleoperation design (thesis ch. 4; N, mm, s): :class:`TeleopModel`,
  :func:`teleop_evaluate`, :func:`teleop_design`, :func:`teleop_alpha_curve`,
  :func:`teleop_kalman` (the sensor-scheme comparison of 4.4.2);
  the palpation experiment in the twin (``rtwin teleop run | compare``):
  :func:`teleop_run` (report dict and trial time series as numpy),
  :func:`teleop_compare` (report dict); ``out=`` writes the CLI's files.
- Haptics and tissue (thesis ch. 5-6): :func:`haptics_paradigms`,
  :func:`haptics_reduce` (A, B, C, D, E as numpy), :func:`lem_from_fem`,
  :func:`skin_force`; :func:`haptics_local`, :func:`haptics_multirate` (the
  report dicts of ``rtwin haptics local | multirate``; ``out=`` writes their files),
  :func:`haptics_teleop` (``rtwin haptics multirate --teleop``).
- Batch runs on Dask: ``python -m rtwin.batch`` and :mod:`rtwin.batch`.
"""

import functools as _functools
import numbers as _numbers
import os as _os

import numpy as _np



def _preload_mujoco(error):
    """Loads the libmujoco of the `mujoco` package wherever it is installed
    (another site-packages than rtwin's), so that the extension, which finds
    it next to itself when both are in one environment, finds it loaded."""
    import ctypes
    import glob
    import importlib.util
    spec = importlib.util.find_spec("mujoco")
    libs = []
    for d in (spec.submodule_search_locations or []) if spec else []:
        libs += sorted(glob.glob(_os.path.join(d, "libmujoco.so.*")))
    if not libs:
        raise ImportError(f"rtwin needs the mujoco package (pip install mujoco): {error}") from error
    ctypes.CDLL(libs[-1], mode=ctypes.RTLD_GLOBAL)


try:
    from . import _rtwin
except ImportError as _e:
    if "libmujoco" not in str(_e):
        raise
    _preload_mujoco(_e)
    from . import _rtwin
from ._rtwin import (  # noqa: F401
    JOINT_COLUMNS,
    MUJOCO_VERSION,
    POSE_COLUMNS,
    STATUS_WORDS,
    Geometry,
    InputError,
    RenderResult,
    ReplayRun,
    SimulationError,
    Stream,
    TeleopModel,
    Trial,
    Twin,
    WorkspaceResult,
    branches,
    calibrate_dynamics,
    calibrate_kinematics,
    calibrate_tissue,
    fk,
    haptics_local,
    haptics_multirate,
    haptics_paradigms,
    haptics_reduce,
    haptics_teleop,
    ik,
    indent,
    lem_from_fem,
    merge_shards,
    per_trial_table,
    read_trial,
    render,
    replay,
    search_ports,
    skin_force,
    summary_table,
    synth_recording,
    teleop_alpha_curve,
    teleop_compare,
    teleop_compare_check,
    teleop_compare_merge,
    teleop_compare_part,
    teleop_design,
    teleop_evaluate,
    teleop_kalman,
    teleop_master,
    teleop_run,
    teleop_serve,
    unique_trial_paths,
    workspace,
)

__version__ = "0.1.0"

# The resource folder: inside the package when installed by pip
# (site-packages/rtwin/share/rtwin, cmake/rtw_wheel.cmake), else the build's
# (build/share/rtwin: links to mjcf/rtw, scripts/, data/, made by
# cli/CMakeLists.txt), found from this file (build/python/rtwin/).
_HERE = _os.path.dirname(_os.path.abspath(__file__))
_SHARE = _os.path.join(_HERE, "share", "rtwin")
if not _os.path.isdir(_SHARE):
    _SHARE = _os.path.join(_os.path.dirname(_os.path.dirname(_HERE)), "share", "rtwin")

# The names of the output folder (or file) argument of rtwin's functions.
_OUT_NAMES = ("out", "out_dir")


def _call_text(name, args, kwargs):
    """The call as Python source, each argument's repr cut at 200 characters."""
    def r(v):
        t = repr(v)
        return t if len(t) <= 200 else t[:197] + "..."
    parts = [r(a) for a in args] + [f"{k}={r(v)}" for k, v in kwargs.items()]
    return f"rtwin.{name}({', '.join(parts)})"


def _call_inputs(args):
    """Every argument (or item of a list/tuple argument) that names an existing
    file or folder, but for ``out``."""
    found = []
    values = [v for k, v in args.items() if k not in _OUT_NAMES and k != "self"]
    for v in values:
        for x in (v if isinstance(v, (list, tuple)) else [v]):
            if isinstance(x, (str, _os.PathLike)) and _os.path.exists(x):
                found.append(_os.fspath(x))
    return found


def _parameter_names(f):
    """The parameter names of a nanobind function, from its signature text
    ("def f(out: object, seed: int, ...)"); [] when it has none."""
    import re
    sig = getattr(f, "__nb_signature__", None)
    if not sig:
        return []
    text = sig[0][0]
    names = re.findall(r"(?:^|, )(\w+): ", text[text.index("(") + 1:])
    return ["self"] + names if "(self" in text else names


def _with_provenance(name, f, more_inputs=None):
    """`f` (a function of the extension whose keyword `provenance` goes into
    the reports it writes) given, when it writes an output set (an `out`
    argument not None), the call's _rtwin.Provenance: its JSON reports carry
    it (docs/formats.md, "Provenance"). The wrapper's signature leaves
    `provenance` out."""
    names = _parameter_names(f)
    if "provenance" not in names:
        return f
    names = [n for n in names if n != "provenance"]
    out = next((n for n in _OUT_NAMES if n in names), None)
    if out is None:
        return f

    @_functools.wraps(f)
    def call(*args, **kwargs):
        bound = dict(zip(names, args), **kwargs)
        if "provenance" in kwargs or not isinstance(bound.get(out), (str, _os.PathLike)):  # None
            return f(*args, **kwargs)
        seeds = {k: int(v) if isinstance(v, _numbers.Integral) else v
                 for k, v in bound.items() if "seed" in k and v is not None}
        shown = args[1:] if names[:1] == ["self"] else args
        inputs = _call_inputs(bound) + (more_inputs(bound) if more_inputs else [])
        provenance = _rtwin.Provenance([_call_text(name, shown, kwargs)], inputs, seeds)
        return f(*args, provenance=provenance, **kwargs)
    # inspect.signature: the parameter names (nanobind's own functions have none).
    import inspect
    call.__signature__ = inspect.Signature(
        [inspect.Parameter(n, inspect.Parameter.POSITIONAL_OR_KEYWORD) for n in names])
    return call


for _name in [n for n, v in list(globals().items())
              if not n.startswith("_") and callable(v) and not isinstance(v, type)
              and (type(v).__name__ == "nb_func" or getattr(v, "__module__", None) == "rtwin._rtwin")]:
    globals()[_name] = _with_provenance(_name, globals()[_name])
del _name
# A replay's inputs are its trials' files (the run holds them).
ReplayRun.write = _with_provenance(
    "replay(...).write", ReplayRun.write,
    lambda b: [t["path"] for t in b["self"].report.get("trials", []) if _os.path.exists(t["path"])])

#: Folder of the bundled MuJoCo models: $RTWIN_MJCF_DIR, else the build's mjcf/rtw.
MJCF_DIR = _os.environ.get("RTWIN_MJCF_DIR") or _os.path.join(_SHARE, "mjcf", "rtw")
#: Folder of the plotting scripts: $RTWIN_SCRIPTS_DIR, else the build's scripts/.
SCRIPTS_DIR = _os.environ.get("RTWIN_SCRIPTS_DIR") or _os.path.join(_SHARE, "scripts")
#: Folder of the bundled data (trials, phantom curves): the build's or the package's data/.
DATA_DIR = _os.path.join(_SHARE, "data")


def calibration_trial(seed, samples=300, model=None):
    """One Monte Carlo trial of the kinematic calibration (see
    ``rtwin._rtwin.calibration_trial``); model: the arm MJCF, by default
    MJCF_DIR/rtw_arm.xml."""
    return _rtwin.calibration_trial(int(seed), int(samples),
                                    str(model or _os.path.join(MJCF_DIR, "rtw_arm.xml")))


def _plot_calibration(json_path, png_path):
    """Runs scripts/plot_calibration.py JSON PNG with this Python (the plot of
    calibrate_tissue, drawn inside the output set's temporary folder); returns
    "" or why it did not plot, in the words of the CLI's warning and with the
    script's last line on stderr."""
    import sys
    import tempfile
    script = _os.path.join(SCRIPTS_DIR, "plot_calibration.py")
    if not _os.access(script, _os.R_OK):
        return f"plot script {script} not found (set RTWIN_SCRIPTS_DIR)"
    # A child of the output policy, as plot()'s: a signal kills it before the
    # output set's temporary folder, where it draws, is removed (no PNG
    # half-written there or left behind); KeyboardInterrupt kills it the
    # same way and propagates (the set is not committed).
    with tempfile.NamedTemporaryFile(prefix="rtwin-plot-", suffix=".err") as err:
        try:
            code = _rtwin._run_output_child([sys.executable, script, str(json_path), str(png_path)], err.name)
        except RuntimeError as e:  # cannot start
            return str(e)
        lines = _os.fsdecode(open(err.name, "rb").read()).strip().splitlines()
    if code == 0:
        return ""
    said = f": {lines[-1][:300]}" if lines else ""
    if code == 3:
        return f"matplotlib is not available to {sys.executable}{said}"
    if code < 0:
        return f"the plot script was killed by signal {-code}"
    return f"the plot script failed (exit {code}){said}"


_STUDY_MODULE = None


def _study_module():
    """scripts/plot_teleop_study.py as a module (loaded once), or the reason
    it cannot be, in the words of the CLI's warning."""
    global _STUDY_MODULE
    if _STUDY_MODULE is None:
        import importlib.util
        import sys
        script = _os.path.join(SCRIPTS_DIR, "plot_teleop_study.py")
        if not _os.access(script, _os.R_OK):
            return f"plot script {script} not found (set RTWIN_SCRIPTS_DIR)"
        spec = importlib.util.spec_from_file_location("rtwin_plot_teleop_study", script)
        module = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(module)
        except SystemExit as e:  # exit 3: numpy, pandas, statsmodels, scipy or matplotlib missing
            if e.code == 3:
                return f"matplotlib is not available to {sys.executable}"
            return f"the plot script failed (exit {e.code})"
        _STUDY_MODULE = module
    return _STUDY_MODULE


def _teleop_study(report, folder=None, plots=True):
    """The "statistics" block of `rtwin teleop compare`'s report.json: the
    study.json of scripts/plot_teleop_study.py on `report` (the same analysis
    the CLI runs), with `folder` (a str) also its psychometric.png and
    paired.png drawn there. {"skipped": why} when plots is False (the CLI's
    --no-plots) or without the script or its libraries (with a
    RuntimeWarning, as the CLI's warning)."""
    import json
    import warnings
    if not plots:
        return {"skipped": "--no-plots"}
    module = _study_module()
    if isinstance(module, str):
        warnings.warn(f"statistics and plots skipped: {module}", RuntimeWarning, stacklevel=3)
        return {"skipped": module}
    df, study = module.analyse(report)
    if folder is not None:
        module.plot_psychometric(df, study, _os.path.join(folder, "psychometric.png"))
        module.plot_paired(study, _os.path.join(folder, "paired.png"))
    # As the CLI reads it back from study.json (tuples as lists, no NaN).
    return json.loads(json.dumps(study, allow_nan=False))


def plot(kind, folder):
    """Runs scripts/plot_replay.py KIND FOLDER ('replay' or 'ports') with this
    Python, as the CLI does after a run; returns None, or why it did not plot."""
    import sys
    import tempfile
    script = _os.path.join(SCRIPTS_DIR, "plot_replay.py")
    if not _os.path.exists(script):
        return f"{script} is missing"
    # A child of the output policy: a signal kills it before the output set's
    # temporary folder, where it draws, is removed (no PNG half-written there
    # or left behind); KeyboardInterrupt kills it the same way.
    with tempfile.NamedTemporaryFile(prefix="rtwin-plot-", suffix=".err") as err:
        code = _rtwin._run_output_child([sys.executable, script, kind, str(folder)], err.name)
        text = _os.fsdecode(open(err.name, "rb").read()).strip()
    return None if code == 0 else (text or f"exit status {code}")


def status_words(codes):
    """Status words (``"ok"``, ``"out_of_reach"``, ...) of an array of status codes."""
    return [STATUS_WORDS[int(c)] for c in _np.asarray(codes).ravel()]


def status_code(word):
    """The code of a status word (inverse of :func:`status_words`)."""
    try:
        return STATUS_WORDS.index(word)
    except ValueError:
        raise ValueError(f"unknown status '{word}'; expected one of {', '.join(STATUS_WORDS)}") from None
