"""Every bad argument of the public API raises ValueError or TypeError naming
the argument (issue 28, point 5; docs/python.md, "Errors"): a table of cases,
each cheap (options fail before any work; sizes are small)."""

import inspect
import json
import math
import os
import re

import numpy as np
import pytest

import rtwin

from conftest import SOURCE_DIR, TRIAL

SCENE = os.path.join(rtwin.MJCF_DIR, "scene.xml")
ARM = os.path.join(rtwin.MJCF_DIR, "rtw_arm.xml")
MISSING = os.path.join(SOURCE_DIR, "no", "such", "file.csv")
FOLDER = SOURCE_DIR  # a folder where a file belongs

# Required arguments of each function (valid), and its numeric keyword
# arguments with their types; every numeric argument gets the bad values of
# NUMERIC_BAD below. Arguments the table leaves out are the ones where a bad
# number is a valid one (a seed) or that have their own cases further down.
POSE = np.array([[0.0, 0.0, -0.15, 1.0, 0.0, 0.0, 0.0]])


def _out(tmp):
    return os.path.join(tmp, "out")


FUNCTIONS = {
    "ik": (lambda t: {"poses": POSE}, {"jobs": int}),
    "fk": (lambda t: {"joints": np.zeros((1, 12))}, {}),
    "read_trial": (lambda t: {"path": TRIAL}, {"rate": float}),
    "replay": (lambda t: {"trials": [TRIAL], "out": _out(t)},
               {"rate": float, "singular_deg": float, "idle_speed": float, "idle_angular": float,
                "idle_min_time": float, "jobs": int}),
    "search_ports": (lambda t: {"trials": [TRIAL]}, {"tilt_directions": int, "stride": int, "top": int,
                                                     "jobs": int}),
    "indent": (lambda t: {"scene": SCENE}, {"radius": float, "max_depth": float, "speed": float}),
    "render": (lambda t: {"out": os.path.join(t, "v.mp4")},
               {"width": int, "height": int, "fps": float, "duration": float, "threads": int}),
    "workspace": (lambda t: {"out": os.path.join(t, "ws.mp4")},
                  {"samples": int, "cone": float, "width": int, "height": int, "fps": float,
                   "duration": float, "crf": int, "threads": int}),
    "synth_recording": (lambda t: {"out": _out(t), "seed": 1},
                        {"samples": int, "sigma_position": float, "sigma_orientation": float,
                         "outliers": float, "duration": float}),
    "teleop_evaluate": (lambda t: {"arch": "perr", "kp": 300.0, "kd": 4.0, "kf": 0.5},
                        {"kp": float, "kd": float, "kf": float}),
    "teleop_design": (lambda t: {"arch": "pff"},
                      {"alpha": float, "kp_points": int, "kd_points": int, "starts": int,
                       "local_iterations": int}),
    "teleop_alpha_curve": (lambda t: {}, {"points": int, "threads": int}),
    "teleop_run": (lambda t: {"controller": "perr"},
                   {"delay_ms": float, "jitter_ms": float, "loss": float, "k_hop": float,
                    "target_force": float, "weber": float, "scale": float, "duration": float}),
    "teleop_compare": (lambda t: {"trials": 1},
                       {"trials": int, "jobs": int, "delay_ms": float, "jitter_ms": float, "loss": float,
                        "k_hop": float, "target_force": float, "weber": float, "scale": float,
                        "duration": float, "subjects": int, "position_weber": float,
                        "ideal_noise": float}),
    # The study in parts: the same options, checked the same way before any work.
    **{name: (lambda t: {"trials": 1}, {"trials": int, "jobs": int, "delay_ms": float, "duration": float,
                                        "subjects": int, "ideal_noise": float})
       for name in ("teleop_compare_check", "teleop_compare_part")},
    "teleop_compare_merge": (lambda t: {"parts": [], "trials": 1},
                             {"trials": int, "loss": float, "weber": float, "position_weber": float}),
    "haptics_paradigms": (lambda t: {}, {"model_rate": float, "haptic_rate": float, "lpf_cutoff": float,
                                         "offset": float, "amplitude": float, "frequency": float,
                                         "duration": float, "position_quantum": float,
                                         "force_quantum": float}),
    "haptics_reduce": (lambda t: {}, {"order": int, "tol": float, "young": float, "poisson": float,
                                      "width": float, "thickness": float, "density": float,
                                      "damping_time": float}),
    "haptics_local": (lambda t: {}, {"layers": int, "young": float, "poisson": float, "width": float,
                                     "thickness": float, "density": float, "damping_time": float}),
    "haptics_multirate": (lambda t: {}, {"model_rate": float, "layers": int, "rel_tol": float,
                                         "relinearize_every": int, "duration": float, "depth": float,
                                         "amplitude": float, "frequency": float, "tangential": float,
                                         "young": float, "poisson": float}),
    "haptics_teleop": (lambda t: {"controller": "perr"},
                       {"model_rate": float, "duration": float, "target_force": float, "k_hop": float,
                        "delay_ms": float, "stroke": float, "cells": int}),
    "lem_from_fem": (lambda t: {"young": 2e4, "poisson": 0.3}, {"young": float, "poisson": float}),
    "skin_force": (lambda t: {"x": 0.001}, {"x": float}),
    "calibrate_tissue": (lambda t: {}, {"max_strain": float, "max_depth": float, "law_depth": float,
                                        "poisson": float}),
}

# Bad values of every numeric argument: not a number, not finite, the wrong type.
NUMERIC_BAD = {
    float: [math.nan, math.inf, -math.inf, "1.0", {}, [1.0]],
    int: [math.nan, 1.5, "3", {}, 10 ** 30, -10 ** 30],
}


def _numeric_cases():
    for name, (base, numeric) in FUNCTIONS.items():
        for arg, kind in numeric.items():
            for bad in NUMERIC_BAD[kind]:
                yield pytest.param(name, base, arg, bad, id=f"{name}-{arg}={bad!r}"[:80])


def _names(message, arg):
    """The message names `arg` as a word (not as part of a longer name)."""
    return re.search(rf"(?<![\w-]){re.escape(arg)}(?!\w)", message) is not None


def _expect_named(call, arg, types=(ValueError, TypeError)):
    try:
        call()
    except types as e:
        assert _names(str(e), arg), f"{type(e).__name__} does not name {arg!r}: {e}"
        return
    except Exception as e:  # noqa: BLE001 - the test is that nothing else escapes
        pytest.fail(f"{type(e).__name__} (expected ValueError/TypeError naming {arg!r}): {e}")
    pytest.fail(f"no error for a bad {arg!r}")


@pytest.mark.parametrize("name,base,arg,bad", list(_numeric_cases()))
def test_bad_number_names_the_argument(tmp_path, name, base, arg, bad):
    kwargs = base(str(tmp_path))
    kwargs[arg] = bad
    _expect_named(lambda: getattr(rtwin, name)(**kwargs), arg)
    assert not os.path.exists(_out(str(tmp_path))), "an output was made"


# Negative or zero where the argument does not allow it, and sizes past
# their bounds (each fails on its options, before any work).
RANGE_CASES = [
    ("ik", {"poses": POSE, "jobs": -1}, "jobs"),
    ("ik", {"poses": POSE, "jobs": 100000}, "jobs"),
    ("read_trial", {"path": TRIAL, "rate": -1.0}, "rate"),
    ("replay", {"trials": [TRIAL], "jobs": 100000}, "jobs"),  # 0 is all cores, valid
    ("replay", {"trials": [TRIAL], "singular_deg": -1.0}, "singular_deg"),
    ("replay", {"trials": [TRIAL], "idle_speed": -1.0}, "idle_speed"),
    ("replay", {"trials": [TRIAL], "shard": "3/2"}, "shard"),
    ("replay", {"trials": [TRIAL], "format": "nope"}, "format"),
    ("replay", {"trials": [TRIAL], "limits": "nope"}, "limits"),
    ("search_ports", {"trials": [TRIAL], "elevation_deg": [-10.0]}, "elevation_deg"),
    ("search_ports", {"trials": [TRIAL], "azimuth_deg": [720.0]}, "azimuth_deg"),
    ("search_ports", {"trials": [TRIAL], "distance": [-1.0]}, "distance"),
    ("search_ports", {"trials": [TRIAL], "tilt_deg": [90.0]}, "tilt_deg"),
    ("search_ports", {"trials": [TRIAL], "tilt_directions": 0}, "tilt_directions"),
    ("search_ports", {"trials": [TRIAL], "top": 0}, "top"),
    ("indent", {"scene": SCENE, "radius": 0.0}, "radius"),
    ("indent", {"scene": SCENE, "max_depth": -1e-3}, "max_depth"),
    ("indent", {"scene": SCENE, "speed": 0.0}, "speed"),
    ("indent", {"scene": SCENE, "at": [1.0, 2.0, 3.0]}, "at"),
    ("render", {"out": "OUT/v.mp4", "width": 0}, "width"),
    ("render", {"out": "OUT/v.mp4", "width": 100000}, "width"),
    ("render", {"out": "OUT/v.mp4", "height": -2}, "height"),
    ("render", {"out": "OUT/v.mp4", "fps": 0.0}, "fps"),
    ("render", {"out": "OUT/v.mp4", "duration": -1.0}, "duration"),
    ("render", {"out": "OUT/v.mp4", "camera": "nope"}, "camera"),
    ("render", {"out": "OUT/v.mp4", "quality": "nope"}, "quality"),
    ("workspace", {"out": "OUT/ws.mp4", "quality": "nope"}, "quality"),
    ("workspace", {"out": "OUT/ws.mp4", "arm": "middle"}, "arm"),
    ("teleop_compare", {"trials": 1, "task": "knead"}, "task"),
    ("teleop_compare", {"trials": 1, "subjects": 4}, "subjects"),
    ("synth_recording", {"out": "OUT/r", "seed": 1, "samples": 3}, "samples"),
    ("synth_recording", {"out": "OUT/r", "seed": 1, "samples": 10 ** 9}, "samples"),
    ("synth_recording", {"out": "OUT/r", "seed": 1, "outliers": 2.0}, "outliers"),
    ("synth_recording", {"out": "OUT/r", "seed": 1, "sigma_position": -1.0}, "sigma_position"),
    ("synth_recording", {"out": "OUT/r", "seed": -1}, "seed"),
    ("teleop_evaluate", {"arch": "nope", "kp": 300.0, "kd": 4.0, "kf": 0.5}, "arch"),
    ("teleop_evaluate", {"arch": "perr", "kp": -1.0, "kd": 4.0, "kf": 0.5}, "kp"),
    ("teleop_evaluate", {"arch": "perr", "kp": 300.0, "kd": -4.0, "kf": 0.5}, "kd"),
    ("teleop_evaluate", {"arch": "pff", "kp": 300.0, "kd": 4.0, "kf": 0.5, "alpha": 2.0}, "alpha"),
    ("teleop_design", {"arch": "pff", "alpha": -0.5}, "alpha"),
    ("teleop_design", {"arch": "nope"}, "arch"),
    ("teleop_design", {"arch": "perr", "kp_points": 0}, "kp_points"),
    ("teleop_design", {"arch": "perr", "starts": 100000}, "starts"),
    ("teleop_alpha_curve", {"points": 1}, "points"),
    ("teleop_alpha_curve", {"points": 10 ** 6}, "points"),
    ("teleop_alpha_curve", {"threads": -1}, "threads"),
    ("teleop_alpha_curve", {"threads": 100000}, "threads"),
    ("teleop_run", {"controller": "nope"}, "controller"),
    ("teleop_run", {"controller": "perr", "sample": 9}, "sample"),
    ("teleop_run", {"controller": "perr", "delay_ms": -1.0}, "delay_ms"),
    ("teleop_run", {"controller": "perr", "delay_ms": 5000.0}, "delay_ms"),
    ("teleop_run", {"controller": "perr", "jitter_ms": 5000.0}, "jitter_ms"),
    ("teleop_run", {"controller": "perr", "loss": 1.0}, "loss"),
    ("teleop_run", {"controller": "perr", "k_hop": 0.0}, "k_hop"),
    ("teleop_run", {"controller": "perr", "target_force": 0.0}, "target_force"),
    ("teleop_run", {"controller": "perr", "weber": -0.1}, "weber"),
    ("teleop_run", {"controller": "perr", "scale": 0.0}, "scale"),
    ("teleop_run", {"controller": "perr", "duration": 0.5}, "duration"),
    ("teleop_run", {"controller": "perr", "gains": MISSING}, "gains"),
    ("teleop_compare", {"trials": 0}, "trials"),
    ("teleop_compare_part", {"trials": 2, "subset_trials": [2]}, "subset.trials"),
    ("teleop_compare_part", {"trials": 2, "subset_samples": "9"}, "subset_samples"),
    ("teleop_compare_part", {"trials": 2, "subset_controllers": "perr,perr"}, "subset_controllers"),
    ("teleop_compare_part", {"subjects": 1, "subset_subjects": [2]}, "subset.subjects"),
    ("teleop_compare", {"trials": 100000}, "trials"),
    ("teleop_compare", {"jobs": -1}, "jobs"),
    ("teleop_compare", {"controllers": "perr,nope"}, "controllers"),
    ("teleop_compare", {"samples": "8,9"}, "samples"),
    ("teleop_compare", {"samples": ""}, "samples"),
    ("haptics_paradigms", {"haptic_rate": 0.0}, "haptic_rate"),
    ("haptics_paradigms", {"haptic_rate": 1e9}, "haptic_rate"),
    ("haptics_paradigms", {"model_rate": -1.0}, "model_rate"),
    ("haptics_paradigms", {"model_rate": 5000.0}, "model_rate"),
    ("haptics_paradigms", {"lpf_cutoff": -1.0}, "lpf_cutoff"),
    ("haptics_paradigms", {"lpf_cutoff": 600.0}, "lpf_cutoff"),
    ("haptics_paradigms", {"amplitude": -0.001}, "amplitude"),
    ("haptics_paradigms", {"amplitude": 0.02}, "amplitude"),
    ("haptics_paradigms", {"offset": 0.04}, "offset"),
    ("haptics_paradigms", {"frequency": 0.0}, "frequency"),
    ("haptics_paradigms", {"duration": 0.0}, "duration"),
    ("haptics_paradigms", {"duration": 1e9}, "duration"),
    ("haptics_paradigms", {"position_quantum": -1.0}, "position_quantum"),
    ("haptics_paradigms", {"position_quantum": 1e300}, "position_quantum"),
    ("haptics_paradigms", {"force_quantum": 11.0}, "force_quantum"),
    ("haptics_paradigms", {"force_quantum": -1.0}, "force_quantum"),
    ("haptics_reduce", {"mesh": (1, 1)}, "mesh"),
    ("haptics_reduce", {"mesh": (1000, 1000)}, "mesh"),
    ("haptics_reduce", {"mesh": (12,)}, "mesh"),
    ("haptics_reduce", {"order": -1}, "order"),
    ("haptics_reduce", {"tol": 0.0}, "tol"),
    ("haptics_reduce", {"tol": 2.0}, "tol"),
    ("haptics_reduce", {"young": -1.0}, "young"),
    ("haptics_reduce", {"poisson": 0.5}, "poisson"),
    ("haptics_reduce", {"width": 0.0}, "width"),
    ("haptics_reduce", {"thickness": -0.01}, "thickness"),
    ("haptics_reduce", {"density": 0.0}, "density"),
    ("haptics_reduce", {"damping_time": -1.0}, "damping_time"),
    ("haptics_reduce", {"plane": "nope"}, "plane"),
    ("haptics_local", {"layers": 0}, "layers"),
    ("haptics_local", {"layers": 1000}, "layers"),
    ("haptics_local", {"young": 0.0}, "young"),
    ("haptics_local", {"width": -1.0}, "width"),
    ("haptics_local", {"mesh": (0, 5)}, "mesh"),
    ("haptics_multirate", {"tissue": "nope"}, "tissue"),
    ("haptics_multirate", {"paradigm": "nope"}, "paradigm"),
    ("haptics_multirate", {"model_rate": 0.0}, "model_rate"),
    ("haptics_multirate", {"model_rate": 1e6}, "model_rate"),
    ("haptics_multirate", {"layers": 0}, "layers"),
    ("haptics_multirate", {"local_kind": "nope"}, "local_kind"),
    ("haptics_multirate", {"order": 0}, "order"),
    ("haptics_multirate", {"rel_tol": 0.0}, "rel_tol"),
    ("haptics_multirate", {"relinearize_every": -1}, "relinearize_every"),
    ("haptics_multirate", {"duration": 1e6}, "duration"),
    ("haptics_multirate", {"duration": 0.0}, "duration"),
    ("haptics_multirate", {"depth": 0.001, "amplitude": 0.002}, "amplitude"),
    ("haptics_multirate", {"frequency": 0.0}, "frequency"),
    ("haptics_multirate", {"tangential": 1.0}, "tangential"),
    ("haptics_teleop", {"controller": "nope"}, "controller"),
    ("haptics_teleop", {"controller": "perr", "model_rate": 0.5}, "model_rate"),
    ("haptics_teleop", {"controller": "perr", "stroke": -1.0}, "stroke"),
    ("haptics_teleop", {"controller": "perr", "stroke": 1.0}, "stroke"),
    ("haptics_teleop", {"controller": "perr", "delay_ms": -1.0}, "delay_ms"),
    ("haptics_teleop", {"controller": "perr", "target_force": 10.0}, "target_force"),
    ("haptics_teleop", {"controller": "perr", "cells": 1}, "cells"),
    ("haptics_teleop", {"controller": "perr", "cells": 10000}, "cells"),
    ("lem_from_fem", {"young": -1.0, "poisson": 0.3}, "young"),
    ("lem_from_fem", {"young": 2e4, "poisson": 0.7}, "poisson"),
    ("lem_from_fem", {"young": 2e4, "poisson": 0.3, "plane": "nope"}, "plane"),
    ("calibrate_tissue", {"max_strain": -0.1}, "max_strain"),
    ("calibrate_tissue", {"max_depth": 0.0}, "max_depth"),
    ("calibrate_tissue", {"poisson": 0.6}, "poisson"),
    ("calibrate_tissue", {"law": "nope"}, "law"),
    ("calibrate_tissue", {"test": "nope"}, "test"),
    ("calibrate_kinematics", {"data": "DATA", "heldout": 1.5}, "heldout"),
    ("calibrate_kinematics", {"data": "DATA", "loss": "nope"}, "loss"),
    ("calibrate_kinematics", {"data": "DATA", "loss_scale": 0.0}, "loss_scale"),
    ("calibrate_kinematics", {"data": "DATA", "rank_tolerance": 1.0}, "rank_tolerance"),
    ("calibrate_kinematics", {"data": "DATA", "freeze": ["nope"]}, "freeze"),
    ("calibrate_dynamics", {"data": "DATA", "segment": 0.0}, "segment"),
    ("calibrate_dynamics", {"data": "DATA", "threads": 0}, "threads"),
    ("calibrate_dynamics", {"data": "DATA", "threads": 100000}, "threads"),
    ("skin_force", {"x": -0.001}, "x"),
    ("skin_force", {"x": 0.05}, "x"),
    ("replay", {"trials": [TRIAL], "jobs": -1}, "jobs"),
    ("search_ports", {"trials": [TRIAL], "jobs": 100000}, "jobs"),
    ("teleop_design", {"arch": "perr", "kd_points": 1000}, "kd_points"),
    ("teleop_design", {"arch": "perr", "local_iterations": 10 ** 6}, "local_iterations"),
    ("render", {"out": "OUT/v.mp4", "duration": True}, "duration"),
    ("haptics_reduce", {"mesh": (0, 4)}, "mesh"),
    ("calibrate_kinematics", {"data": "DATA", "freeze": {}}, "freeze"),
    # Slab sizes and materials bounded (a raw "SchurLyapunov: ..." or
    # "StateSpace: B is not finite" before), a slab the reduction needs damped.
    ("haptics_reduce", {"width": 1e6}, "width"),
    ("haptics_reduce", {"young": 1e300}, "young"),
    ("haptics_reduce", {"density": 1e300}, "density"),
    ("haptics_reduce", {"thickness": 1e300}, "thickness"),
    ("haptics_reduce", {"damping_time": 0.0}, "damping_time"),
    ("haptics_local", {"damping_time": 0.0}, "damping_time"),
    ("haptics_local", {"width": 1e-300}, "width"),
    ("haptics_multirate", {"young": 1e-30}, "young"),
]


def test_paradigms_shorter_than_the_lag_window_names_duration():
    """It named max_lag_s, a field no keyword sets ("max_lag_s: must be in (0, duration)")."""
    with pytest.raises(ValueError, match=r"^duration: must be longer than the lag search window, 0\.5 s"):
        rtwin.haptics_paradigms(duration=0.2)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A tiny calibration recording (for the calibrate_* option cases)."""
    d = tmp_path_factory.mktemp("rec")
    rtwin.synth_recording(str(d / "r"), 1, samples=12)
    return str(d / "r")


def _fill(kwargs, tmp, recording_dir):
    out = {}
    for k, v in kwargs.items():
        if isinstance(v, str):
            v = v.replace("OUT", str(tmp))
            if v == "DATA":
                v = recording_dir
        out[k] = v
    return out


@pytest.mark.parametrize("name,kwargs,arg", RANGE_CASES,
                         ids=[f"{n}-{a}-{i}" for i, (n, _, a) in enumerate(RANGE_CASES)])
def test_out_of_range_names_the_argument(tmp_path, recording, name, kwargs, arg):
    kw = _fill(kwargs, tmp_path, recording)
    _expect_named(lambda: getattr(rtwin, name)(**kw), arg)


# Arrays of the wrong shape or dtype, non-unit quaternions, NaN in arrays.
def _pose(q):
    return np.array([[0.0, 0.0, -0.15, *q]])


ARRAY_CASES = [
    ("ik", {"poses": np.zeros((2, 6))}, "poses"),
    ("ik", {"poses": np.zeros((2, 7, 1))}, "poses"),
    ("ik", {"poses": np.zeros(7)}, "poses"),
    ("ik", {"poses": np.array([["a"] * 7])}, "poses"),
    ("ik", {"poses": _pose([2.0, 0.0, 0.0, 0.0])}, "poses"),
    ("ik", {"poses": _pose([0.0, 0.0, 0.0, 0.0])}, "poses"),
    ("ik", {"poses": _pose([math.nan, 0.0, 0.0, 0.0])}, "poses"),
    ("ik", {"poses": "poses.csv"}, "poses"),
    ("ik", {"poses": {"x": 1}}, "poses"),
    ("ik", {"poses": POSE, "geometry": {"nope": 1}}, "geometry"),
    ("ik", {"poses": POSE, "geometry": MISSING}, "geometry"),
    ("fk", {"joints": np.zeros((2, 11))}, "joints"),
    ("fk", {"joints": np.zeros(12)}, "joints"),
    ("fk", {"joints": np.zeros((1, 12)), "statuses": np.zeros(3, dtype=np.uint8)}, "statuses"),
    ("fk", {"joints": np.zeros((1, 12)), "statuses": np.zeros(1, dtype=np.float64)}, "statuses"),
    ("branches", {"pose": np.zeros(6)}, "pose"),
    ("branches", {"pose": np.array([0.0, 0.0, -0.15, 3.0, 0.0, 0.0, 0.0])}, "pose"),
    ("branches", {"pose": np.array([0.0, 0.0, -0.15, math.nan, 0.0, 0.0, 0.0])}, "pose"),
    ("branches", {"pose": "pose"}, "pose"),
]


@pytest.mark.parametrize("name,kwargs,arg", ARRAY_CASES,
                         ids=[f"{n}-{a}-{i}" for i, (n, _, a) in enumerate(ARRAY_CASES)])
def test_bad_array_names_the_argument(name, kwargs, arg):
    _expect_named(lambda: getattr(rtwin, name)(**kwargs), arg)


# Files: missing, a folder where a file belongs, bad contents, a dict for a
# path. InputError (a ValueError) names the file; TypeError the argument.
def _bad_text(tmp):
    p = os.path.join(tmp, "bad.csv")
    with open(p, "w") as f:
        f.write("not,a,trial\n1,2\n")
    return p


FILE_CASES = [
    ("read_trial", {"path": "MISSING"}, "MISSING"),
    ("read_trial", {"path": "FOLDER"}, "FOLDER"),
    ("read_trial", {"path": "BAD"}, "BAD"),
    ("read_trial", {"path": {}}, "path"),
    ("replay", {"trials": ["MISSING"]}, "MISSING"),
    ("replay", {"trials": ["FOLDER"]}, "FOLDER"),
    ("replay", {"trials": ["BAD"]}, "BAD"),
    ("replay", {"trials": [{}]}, "trials"),
    ("replay", {"trials": [TRIAL], "placement": "MISSING"}, "MISSING"),
    ("replay", {"trials": [TRIAL], "geometry": "FOLDER"}, "FOLDER"),
    ("search_ports", {"trials": ["MISSING"]}, "MISSING"),
    ("unique_trial_paths", {"paths": [{}]}, "paths"),
    ("merge_shards", {"dirs": ["MISSING"], "out_dir": "OUT/m"}, "MISSING"),
    ("merge_shards", {"dirs": [{}], "out_dir": "OUT/m"}, "dirs"),
    ("indent", {"scene": "MISSING"}, "MISSING"),
    ("indent", {"scene": "FOLDER"}, "FOLDER"),
    ("indent", {"scene": {}}, "scene"),
    ("render", {"out": "OUT/v.mp4", "scene": "MISSING"}, "MISSING"),
    ("render", {"out": "OUT/v.mp4", "joints": "MISSING"}, "MISSING"),
    ("render", {"out": "OUT/v.mp4", "joints": "BAD"}, "BAD"),
    ("render", {"out": {}}, "out"),
    ("synth_recording", {"out": "OUT/r", "seed": 1, "model": "MISSING"}, "MISSING"),
    ("synth_recording", {"out": "OUT/r", "seed": 1, "perturb": "MISSING"}, "MISSING"),
    ("synth_recording", {"out": {}, "seed": 1}, "out"),
    ("calibrate_kinematics", {"data": "MISSING"}, "MISSING"),
    ("calibrate_kinematics", {"data": "FOLDER"}, "FOLDER"),
    ("calibrate_kinematics", {"data": {}}, "data"),
    ("calibrate_dynamics", {"data": "MISSING"}, "MISSING"),
    ("calibrate_tissue", {"curves": "MISSING"}, "MISSING"),
    ("calibrate_tissue", {"curves": "BAD"}, "BAD"),
    ("teleop_evaluate", {"arch": "perr", "kp": 300.0, "kd": 4.0, "kf": 0.5, "model": "MISSING"}, "MISSING"),
    ("teleop_evaluate", {"arch": "perr", "kp": 300.0, "kd": 4.0, "kf": 0.5, "model": "BAD"}, "BAD"),
    ("teleop_kalman", {"model": "FOLDER"}, "FOLDER"),
    ("teleop_run", {"controller": "perr", "gains": "BAD"}, "BAD"),
    ("calibration_trial", {"seed": 1, "samples": 12, "model": "MISSING"}, "MISSING"),
    ("render", {"out": "OUT/v.mp4", "scene": {}}, "scene"),
    ("render", {"out": "OUT/v.mp4", "joints": 3}, "joints"),
    ("search_ports", {"trials": [3]}, "trials"),
    ("replay", {"trials": [TRIAL], "placement": 3}, "placement"),
    ("teleop_run", {"controller": "perr", "gains": {}}, "gains"),
    ("calibrate_dynamics", {"data": 3}, "data"),
]


@pytest.mark.parametrize("name,kwargs,named", FILE_CASES,
                         ids=[f"{n}-{a}-{i}" for i, (n, _, a) in enumerate(FILE_CASES)])
def test_bad_file_names_it(tmp_path, monkeypatch, name, kwargs, named):
    # A dict taken for the path '{}' (synth_recording(out={}) writes it): in tmp_path.
    monkeypatch.chdir(tmp_path)
    subst = {"MISSING": MISSING, "FOLDER": FOLDER, "BAD": _bad_text(str(tmp_path))}

    def fill(v):
        if isinstance(v, list):
            return [fill(x) for x in v]
        if isinstance(v, str):
            return subst.get(v, v.replace("OUT", str(tmp_path)))
        return v

    kw = {k: fill(v) for k, v in kwargs.items()}
    # A file is named by its path (as the message writes it); an argument by its keyword.
    _expect_named(lambda: getattr(rtwin, name)(**kw), subst.get(named, named))


# Twin: its constructor, targets and a Python controller of the wrong shape.
# A fresh twin per case (Twin has no whole-state reset; loading takes ms).
@pytest.fixture
def twin():
    return rtwin.Twin(SCENE)


def test_twin_bad_scene():
    for path in (MISSING, FOLDER):
        _expect_named(lambda: rtwin.Twin(path), path)
    _expect_named(lambda: rtwin.Twin({}), "path")


CONTROLLER_ANSWERS = [
    ("a list", lambda t, tw: [0.0] * 7),
    ("a number", lambda t, tw: 1.0),
    ("an int key", lambda t, tw: {1: np.zeros(7)}),
    ("an unknown arm", lambda t, tw: {"nope": np.zeros(7)}),
    ("a short position", lambda t, tw: {tw.arms[0]: np.zeros(6)}),
    ("a (7, 1) position", lambda t, tw: {tw.arms[0]: np.zeros((7, 1))}),
    ("a str position", lambda t, tw: {tw.arms[0]: "home"}),
    ("a NaN position", lambda t, tw: {tw.arms[0]: np.full(7, math.nan)}),
    ("a 3-tuple", lambda t, tw: {tw.arms[0]: (np.zeros(7), np.zeros(7), np.zeros(7))}),
    ("a short velocity", lambda t, tw: {tw.arms[0]: (np.zeros(7), np.zeros(3))}),
    ("a dict position", lambda t, tw: {tw.arms[0]: {}}),
]


@pytest.mark.parametrize("what,answer", CONTROLLER_ANSWERS, ids=[w for w, _ in CONTROLLER_ANSWERS])
def test_twin_controller_of_the_wrong_shape(twin, what, answer):
    before = twin.target(twin.arms[0])
    try:
        twin.step(2, controller=answer)
    except (ValueError, TypeError) as e:
        message = str(e)
    else:
        pytest.fail(f"no error for a controller returning {what}")
    assert _names(message, "controller"), message
    # A wrong entry names its arm and the shape expected; nothing changed.
    if what not in ("a list", "a number", "an int key"):
        assert "'%s'" % (twin.arms[0] if what != "an unknown arm" else "nope") in message, message
    if what in ("a short position", "a (7, 1) position", "a str position", "a short velocity",
                "a dict position"):
        assert "(7,)" in message, message
    np.testing.assert_array_equal(twin.target(twin.arms[0]), before)


def test_twin_bad_arguments(twin):
    arm = twin.arms[0]
    _expect_named(lambda: twin.step(-1), "n")
    _expect_named(lambda: twin.step("3"), "n")
    _expect_named(lambda: twin.step(1, controller=3), "controller")
    _expect_named(lambda: twin.set_target("nope", np.zeros(7)), "arm")
    _expect_named(lambda: twin.set_target(arm, np.zeros(6)), "position")
    _expect_named(lambda: twin.set_target(arm, np.full(7, math.nan)), "position")
    _expect_named(lambda: twin.set_target(arm, "x"), "position")
    _expect_named(lambda: twin.wrist_pose("nope"), "arm")
    _expect_named(lambda: twin.tracking_error("nope"), "arm")


def test_twin_takes_a_list_for_an_array(twin):
    """A list of 7 numbers is a position, as numpy reads it; a bad one is refused
    before any target changes."""
    arm = twin.arms[0]
    twin.set_target(arm, [0.0] * 7)
    np.testing.assert_array_equal(twin.target(arm), np.zeros(7))
    twin.step(1, controller=lambda t, tw: {arm: [0.01] * 7})
    np.testing.assert_array_equal(twin.target(arm), np.full(7, 0.01))
    _expect_named(lambda: twin.step(1, controller=lambda t, tw: {arm: [0.0] * 7, "nope": [0.0] * 7}),
                  "controller")
    np.testing.assert_array_equal(twin.target(arm), np.full(7, 0.01))


def _signature(name):
    f = getattr(rtwin, name)
    if inspect.isfunction(f):
        return " ".join(f"{p}: " for p in inspect.signature(f).parameters)
    return (f.__doc__ or "").split("\n")[0]


def test_the_tables_name_real_arguments():
    """A misspelt keyword would raise nanobind's TypeError naming it: the
    tables must use the functions' own keywords."""
    used = [(n, a) for n, (_, numeric) in FUNCTIONS.items() for a in numeric]
    used += [(n, a) for n, kw, a in RANGE_CASES + ARRAY_CASES]
    used += [(n, k) for n, kw, _ in RANGE_CASES + ARRAY_CASES + FILE_CASES for k in kw]
    wrong = sorted({(n, a) for n, a in used if not re.search(rf"\b{a}: ", _signature(n))})
    assert not wrong, wrong


# JSON given as Python objects (a model, a geometry, a placement, a report):
# a value JSON cannot hold is named by its path in the argument (it reached
# nlohmann's parser as the text NaN before: "[json.exception.parse_error.101]").
_WEIGHT = {"units": "SI", "weights": {"Ws": {"gain": 1.0, "factors": [{"num": [1.0], "den": [1.0, 1.0]}]}}}


def _weight_with(**change):
    w = {"gain": 1.0, "factors": [{"num": [1.0], "den": [1.0, 1.0]}]}
    w.update(change)
    return {"units": "SI", "weights": {"Ws": w}}


JSON_CASES = [
    (lambda: rtwin.teleop_evaluate("perr", 300.0, 4.0, 0.5, model=_weight_with(
        factors=[{"num": [math.nan], "den": [1.0, 1.0]}])),
     "model['weights']['Ws']['factors'][0]['num'][0]: not finite", ValueError),
    (lambda: rtwin.teleop_evaluate("perr", 300.0, 4.0, 0.5, model=_weight_with(gain=math.inf)),
     "model['weights']['Ws']['gain']: not finite", ValueError),
    (lambda: rtwin.teleop_kalman(model={"units": "SI", "master": {"M": {0.1}}}),
     "model['master']['M']: expected a JSON value", TypeError),
    (lambda: rtwin.teleop_kalman(model={"units": "SI", 3: 1}), "model: keys must be str", TypeError),
    (lambda: rtwin.teleop_kalman(model={"units": "SI", "master": {"M": 10 ** 30}}),
     "model['master']['M']: integer beyond 64 bits", ValueError),
    (lambda: rtwin.TeleopModel.from_json({"kalman": {"T": -math.nan}}), "json['kalman']['T']: not finite",
     ValueError),
    (lambda: rtwin.Geometry.from_json({"d1": math.nan}), "json['d1']: not finite", ValueError),
    (lambda: rtwin.replay([TRIAL], placement={"arms": {"left": {"X_SF": {"p": [math.nan, 0, 0]}}}}),
     "placement['arms']['left']['X_SF']['p'][0]: not finite", ValueError),
    (lambda: rtwin.summary_table({"trials": [math.inf]}), "report['trials'][0]: not finite", ValueError),
]


@pytest.mark.parametrize("call,message,kind", JSON_CASES, ids=[m.split(":")[0] for _, m, _ in JSON_CASES])
def test_json_argument_names_the_path(call, message, kind):
    with pytest.raises(kind) as e:
        call()
    assert message in str(e.value), str(e.value)


def test_json_argument_nested_in_itself():
    d = {"units": "SI"}
    d["name"] = d
    with pytest.raises(ValueError, match=r"^model\['name'\]\['name'\].*: nested more than 256 levels deep"):
        rtwin.teleop_kalman(model=d)


def test_json_argument_numpy_scalars_are_numbers():
    m = rtwin.TeleopModel.from_json({"units": "SI", "master": {"M": np.float64(0.2), "K": np.int64(30)}})
    assert m.to_json()["master"]["M"] == 0.2 and m.to_json()["master"]["K"] == 30.0


# Inputs each in range whose combination only the numerics or MuJoCo can
# refuse: named by the argument (a raw "ContinuousLyapunov: ..." or MuJoCo's
# "mass and inertia of moving bodies ..." before).
def _noarm(tmp):
    p = os.path.join(tmp, "noarm.xml")
    with open(p, "w") as f:
        f.write('<mujoco><worldbody><body><geom type="sphere" size="0.1"/><joint type="hinge"/></body>'
                '</worldbody></mujoco>\n')
    return p


# Axes and a sample time each in range whose Kalman discretisation
# overflows (a raw "SolveDare: non-finite entry" naming no argument before).
STIFF_KALMAN = {"units": "SI", "master": {"M": 1e-6, "K": 1e7, "B": 1e5}, "kalman": {"T": 0.1, "lambda_acc_hz": 1e5}}

COMBINATION_CASES = [
    ("teleop_evaluate", lambda t: {"arch": "perr", "kp": 300.0, "kd": 4.0, "kf": 0.5,
                                   "model": _weight_with(factors=[{"num": [1.0], "den": [1e30, 1.0], "power": 20}])},
     "weights.Ws.factors[0].den"),
    ("teleop_design", lambda t: {"arch": "perr", "model": _weight_with(gain=1e300)}, "weights.Ws"),
    ("teleop_alpha_curve", lambda t: {"points": 2, "model": _weight_with(
        factors=[{"num": [1.0], "den": [1.0, 1e30]}])}, "weights.Ws.factors[0].den"),
    ("calibrate_tissue", lambda t: {"law": "thigh-skin", "diameter": 1e-6}, "diameter"),
    ("calibrate_tissue", lambda t: {"law": "thigh-skin", "height": 1e-6}, "height"),
    ("calibrate_tissue", lambda t: {"law": "thigh-skin", "pad_thickness": 1e-6}, "pad_thickness"),
    ("calibrate_tissue", lambda t: {"law": "thigh-skin", "test": "indentation", "punch_size": 0.06},
     "punch_size"),
    ("render", lambda t: {"out": os.path.join(t, "v.png"), "scene": _noarm(t)}, "noarm.xml"),
    ("workspace", lambda t: {"out": os.path.join(t, "w.png"), "scene": _noarm(t)}, "noarm.xml"),
]


@pytest.mark.parametrize("name,kwargs,named", COMBINATION_CASES,
                         ids=[f"{n}-{a}-{i}" for i, (n, _, a) in enumerate(COMBINATION_CASES)])
def test_combination_names_the_input(tmp_path, name, kwargs, named):
    kw = kwargs(str(tmp_path))
    _expect_named(lambda: getattr(rtwin, name)(**kw), kw["scene"] if named == "noarm.xml" else named)
    assert not [n for n in os.listdir(tmp_path) if n != "noarm.xml"], "an output was made"


@pytest.mark.parametrize("model", [
    STIFF_KALMAN, "object",
    {"units": "SI", "slave": {"M": 1e-6, "B": 0.0}, "kalman": {"T": 0.1, "lambda_env_hz": 1e5}}])
def test_kalman_numerics_name_the_model(model):
    # "the model's" in the library's text is not enough: the argument leads.
    model = rtwin.TeleopModel.from_json(STIFF_KALMAN) if model == "object" else model
    with pytest.raises(ValueError, match=r"^model: the teleoperator model cannot be analysed: .*SolveDare"):
        rtwin.teleop_kalman(model=model)


def test_combination_in_a_file_names_the_file(tmp_path):
    path = tmp_path / "stiff_kalman.json"
    path.write_text(json.dumps(STIFF_KALMAN))
    for model in (str(path), path):
        _expect_named(lambda: rtwin.teleop_kalman(model=model), str(path))
    assert os.listdir(tmp_path) == ["stiff_kalman.json"], "an output was made"


# The cases that fail on this tree: strict, so a fixed case must leave the
# list (docs/python.md, "Errors"). Empty: every case conforms.
KNOWN_FAILING = set()


@pytest.fixture(autouse=True)
def _known_failing(request):
    if request.node.name in KNOWN_FAILING:
        request.node.add_marker(pytest.mark.xfail(strict=True, reason="issue 28 point 5: not fixed yet"))
