"""rtwin: digital twin of the UC Berkeley/UCSF RTW slave robot, from Python.

Thin bindings over rtwin's C++ libraries (docs/python.md). Units are SI
(m, rad, s). Poses are rows ``x, y, z, qw, qx, qy, qz``; X_FE is the wrist
centre E in the port (fulcrum) frame F. Joint arrays follow the joints CSV of
``rtwin ik``: ``l1, l2, l3, t1..t6, m4, m5, m6`` (JOINT_COLUMNS).

- Kinematics: :class:`Geometry`, :func:`ik`, :func:`fk`, :func:`branches`.
- Replay: :func:`read_trial`, :func:`replay` (a :class:`ReplayRun`),
  :func:`search_ports`, :func:`merge_shards`.
- Twin: :class:`Twin` (a MuJoCo scene stepped with rtwin's servo).
- Calibration: :func:`calibration_trial` (one Monte Carlo seed).
- Batch runs on Dask: ``python -m rtwin.batch`` and :mod:`rtwin.batch`.
"""

import os as _os

import numpy as _np

from ._rtwin import (  # noqa: F401
    JOINT_COLUMNS,
    MUJOCO_VERSION,
    POSE_COLUMNS,
    SOURCE_DIR,
    STATUS_WORDS,
    Geometry,
    InputError,
    ReplayRun,
    SimulationError,
    Stream,
    Trial,
    Twin,
    branches,
    calibration_trial,
    fk,
    ik,
    merge_shards,
    read_trial,
    replay,
    run_plot_script,
    search_ports,
    summary_table,
    unique_trial_paths,
)

__version__ = "0.1.0"

#: Folder of the bundled MuJoCo models (mjcf/rtw).
MJCF_DIR = _os.path.join(SOURCE_DIR, "mjcf", "rtw")


def status_words(codes):
    """Status words (``"ok"``, ``"out_of_reach"``, ...) of an array of status codes."""
    return [STATUS_WORDS[int(c)] for c in _np.asarray(codes).ravel()]


def status_code(word):
    """The code of a status word (inverse of :func:`status_words`)."""
    try:
        return STATUS_WORDS.index(word)
    except ValueError:
        raise ValueError(f"unknown status '{word}'; expected one of {', '.join(STATUS_WORDS)}") from None
