#!/usr/bin/env python3
"""Adversarial sweep over every `rtwin` command (issue 28, "Done when").

A table of hostile invocations: option values (empty, nan, inf, -1, 1e400,
20-digit integers, huge sizes, wrong units, unknown words), input files
(empty, binary garbage, truncated, a folder, a FIFO, /dev/null, a huge line,
NaN fields, non-unit quaternions, duplicate columns, a wrong header) and
--out targets (a user's folder with a file in it, a file, a path under a
file, /dev/null, a symlink to a user's folder). Every case must end with
exit status 2 (2 or 3 for the fits of `calibrate`), a message on stderr that
matches the case's regex (the flag or the file it names), no raw exception
text, no signal, and the case's folder exactly as it was (no output, no
temporary left behind, the user's files untouched).

    .venv/bin/python tests/adversarial/sweep.py [--rtwin build/rtwin] [-j 2]
        [-k REGEX] [--list] [-v]

CTest runs it as `adversarial.sweep` (label `adversarial`); see
tests/adversarial/README.md.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import hashlib
import os
import random
import re
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# Text that must never reach the user: a library exception's what(), an
# assertion, a crash report.
RAW = re.compile(
    r"std::|vector::|basic_string|bad_alloc|bad_optional|bad_variant|bad_cast|bad_function|"
    r"terminate called|Assertion|Segmentation|core dumped|what\(\)|\[json\.exception|"
    r"AddressSanitizer|runtime error:|stoi|stod|out_of_range")

SLOW_S = 2.0      # a case should fail fast: reported when slower
TIMEOUT_S = 30.0  # a case this slow is a hang


@dataclasses.dataclass
class Case:
    name: str
    args: list[str]
    stderr: str                 # regex the message must match
    rc: tuple[int, ...] = (2,)  # accepted exit statuses
    known: str = ""             # a known failure, not fixed yet: why (reported, not failed)

    def expand(self, fixtures: str, case_dir: str) -> list[str]:
        return [a.replace("{F}", fixtures).replace("{D}", case_dir) for a in self.args]


# ---------------------------------------------------------------- fixtures

def run_ok(rtwin: str, args: list[str], cwd: str) -> None:
    p = subprocess.run([rtwin] + args, cwd=cwd, capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        raise SystemExit(f"sweep: fixture command failed: rtwin {' '.join(args)}\n{p.stderr}")


def write(path: str, text: str | bytes) -> None:
    with open(path, "wb") as f:
        f.write(text.encode() if isinstance(text, str) else text)


POSE = "0.0016903392397807915,-0.014108798951447794,-0.1353697740883813,0.9337055004845253,0.34080054695226825,0.020376248308052344,-0.10786025248842014"
JOINTS6 = "0.41,0.40,0.41,-0.1,0.8,0.2"


def make_fixtures(rtwin: str, f: str) -> None:
    """Valid inputs (from rtwin itself) and hostile variants, in folder f."""
    rng = random.Random(28)
    os.makedirs(f"{f}/folder")
    write(f"{f}/empty.csv", "")
    write(f"{f}/empty.json", "")
    write(f"{f}/garbage.bin", bytes(rng.randrange(256) for _ in range(4096)))
    write(f"{f}/bom_only.csv", b"\xef\xbb\xbf")
    write(f"{f}/nul.csv", b"x,y\x00,z\n1,2,3\n")
    write(f"{f}/huge_line.csv", "x,y,z,qw,qx,qy,qz\n" + "1" * (3 << 20) + "\n")
    write(f"{f}/wide_row.csv", "x,y,z,qw,qx,qy,qz\n" + ",".join(["0"] * 200000) + "\n")
    write(f"{f}/invalid_utf8.csv", b"x,y,z,qw,qx,qy,qz\n\xff\xfe,0,0,1,0,0,0\n")

    # ik poses, fk joints.
    hdr = "x,y,z,qw,qx,qy,qz"
    write(f"{f}/poses.csv", f"{hdr}\n{POSE}\n")
    p = POSE.split(",")
    def pose_with(i: int, v: str) -> str:
        q = list(p)
        q[i] = v
        return ",".join(q)
    write(f"{f}/poses_nan.csv", f"{hdr}\n{pose_with(0, 'nan')}\n")
    write(f"{f}/poses_inf.csv", f"{hdr}\n{pose_with(1, 'inf')}\n")
    write(f"{f}/poses_1e400.csv", f"{hdr}\n{pose_with(2, '1e400')}\n")
    write(f"{f}/poses_hex.csv", f"{hdr}\n{pose_with(2, '0x1p3')}\n")
    write(f"{f}/poses_word.csv", f"{hdr}\n{pose_with(2, 'abc')}\n")
    write(f"{f}/poses_empty_field.csv", f"{hdr}\n{pose_with(2, '')}\n")
    write(f"{f}/poses_nonunit.csv", f"{hdr}\n0,0,-0.13,0.5,0.5,0.5,0.6\n")
    write(f"{f}/poses_zero_quat.csv", f"{hdr}\n0,0,-0.13,0,0,0,0\n")
    write(f"{f}/poses_dup.csv", f"x,y,z,qw,qx,qy,qz,x\n{POSE},0\n")
    write(f"{f}/poses_wrong_header.csv", f"a,b,c,d,e,f,g\n{POSE}\n")
    write(f"{f}/poses_missing_col.csv", "x,y,z,qw,qx,qy\n0,0,0,1,0,0\n")
    write(f"{f}/poses_short_row.csv", f"{hdr}\n0,0,-0.13,1\n")
    write(f"{f}/poses_long_row.csv", f"{hdr}\n{POSE},1,2\n")
    write(f"{f}/poses_truncated.csv", f"{hdr}\n{POSE}\n{POSE[:20]}")
    write(f"{f}/poses_header_only_trunc.csv", "x,y,z,q")
    write(f"{f}/poses_quoted.csv", f'{hdr}\n"0",0,-0.13,1,0,0,0\n')
    jh = "l1,l2,l3,t6,m5,m6"
    write(f"{f}/joints6.csv", f"{jh}\n{JOINTS6}\n")
    write(f"{f}/joints6_nan.csv", f"{jh}\nnan,0.4,0.41,-0.1,0.8,0.2\n")
    write(f"{f}/joints6_1e400.csv", f"{jh}\n0.41,1e400,0.41,-0.1,0.8,0.2\n")
    write(f"{f}/joints6_dup.csv", f"{jh},l1\n{JOINTS6},0.4\n")
    write(f"{f}/joints6_wrong_header.csv", f"L1,L2,L3,T6,M5,M6\n{JOINTS6}\n")
    write(f"{f}/joints6_short_row.csv", f"{jh}\n0.41,0.40\n")
    write(f"{f}/joints6_status_word.csv", f"status,{jh}\nwhatever,{JOINTS6}\n")

    # sim / render --joints trajectories.
    th = "t,arm,l1,l2,l3,t6,m5,m6,grip"
    rows = "0,left,0.40,0.40,0.40,0,0.2,0,0\n0.05,left,0.41,0.39,0.40,0.3,0.5,0.2,0.006\n"
    write(f"{f}/traj.csv", f"{th}\n{rows}")
    write(f"{f}/traj_nan.csv", f"{th}\n0,left,nan,0.40,0.40,0,0.2,0,0\n")
    write(f"{f}/traj_inf_time.csv", f"{th}\ninf,left,0.40,0.40,0.40,0,0.2,0,0\n")
    write(f"{f}/traj_back.csv", f"{th}\n0.5,left,0.40,0.40,0.40,0,0.2,0,0\n0.1,left,0.40,0.40,0.40,0,0.2,0,0\n")
    write(f"{f}/traj_far_time.csv", f"{th}\n0,left,0.40,0.40,0.40,0,0.2,0,0\n1e6,left,0.40,0.40,0.40,0,0.2,0,0\n")
    write(f"{f}/traj_neg_time.csv", f"{th}\n-1,left,0.40,0.40,0.40,0,0.2,0,0\n")
    write(f"{f}/traj_arm.csv", f"{th}\n0,middle,0.40,0.40,0.40,0,0.2,0,0\n")
    write(f"{f}/traj_dup.csv", f"{th},arm\n0,left,0.40,0.40,0.40,0,0.2,0,0,left\n")
    write(f"{f}/traj_wrong_header.csv", f"time,side,a,b,c,d,e,f,g\n{rows}")
    write(f"{f}/traj_truncated.csv", f"{th}\n0,left,0.40,0.4")
    write(f"{f}/traj_unreachable.csv", f"{th}\n0,left,5,5,5,0,0,0,0\n")

    # rtwin trial (replay, ports).
    # The head of the bundled synthetic trial (both arms, 0.2 s).
    with open(os.path.join(ROOT, "data", "trials", "synth_target1_seed1.csv")) as fh:
        trial = "".join(fh.readlines()[:70])
    write(f"{f}/trial.csv", trial)
    lines = trial.splitlines()
    head = [l for l in lines if l.startswith("#")]
    body = [l for l in lines if not l.startswith("#")]
    th2, data = body[0], body[1:]
    def trial_with(fn) -> str:
        return "\n".join(head + fn(th2, data)) + "\n"
    def set_field(row: str, i: int, v: str) -> str:
        c = row.split(",")
        c[i] = v
        return ",".join(c)
    write(f"{f}/trial_nan.csv", trial_with(lambda h, d: [h, set_field(d[0], 2, "nan")] + d[1:]))
    write(f"{f}/trial_1e400.csv", trial_with(lambda h, d: [h, set_field(d[0], 3, "1e400")] + d[1:]))
    write(f"{f}/trial_zero_quat.csv", trial_with(
        lambda h, d: [h, ",".join(d[0].split(",")[:5] + ["0", "0", "0", "0"])] + d[1:]))
    write(f"{f}/trial_dup.csv", trial_with(lambda h, d: [h + ",x"] + [r + ",0" for r in d]))
    write(f"{f}/trial_wrong_header.csv", trial_with(lambda h, d: ["time,side,a,b,c,d,e,f,g"] + d))
    write(f"{f}/trial_arm.csv", trial_with(lambda h, d: [h, set_field(d[0], 1, "middle")] + d[1:]))
    write(f"{f}/trial_truncated.csv", trial[: len(trial) // 2 + 7])
    write(f"{f}/trial_time_nan.csv", trial_with(lambda h, d: [h, set_field(d[0], 0, "nan")] + d[1:]))
    write(f"{f}/trial_comments_only.csv", "\n".join(head) + "\n")
    write(f"{f}/jigsaws_garbage.txt", "1 2 3\n4 5\n")
    write(f"{f}/Arm1_bad_CPose.csv", "0.1,0.2\n")

    # JSON inputs.
    run_ok(rtwin, ["geometry", "--json"], f)
    g = subprocess.run([rtwin, "geometry", "--json"], capture_output=True, text=True, check=True).stdout
    write(f"{f}/geometry.json", g)
    write(f"{f}/geometry_missing.json", "{}")
    write(f"{f}/geometry_unknown.json", g.replace("{", '{"bogus": 1, ', 1))
    write(f"{f}/geometry_dupkey.json", g.replace("{", '{"d1": 0.1, ', 1))
    write(f"{f}/geometry_truncated.json", g[: len(g) // 2])
    write(f"{f}/geometry_deep.json", "[" * 10000 + "]" * 10000)
    write(f"{f}/geometry_1e999.json", re.sub(r'("d1":\s*)[-0-9.e]+', r"\g<1>1e999", g, count=1))
    write(f"{f}/geometry_array.json", "[1, 2, 3]")
    write(f"{f}/geometry_string.json", '"geometry"')
    write(f"{f}/geometry_nan.json", re.sub(r'("d1":\s*)[-0-9.e]+', r"\g<1>NaN", g, count=1))
    write(f"{f}/geometry_negative.json", re.sub(r'("d1":\s*)[-0-9.e]+', r"\g<1>-1", g, count=1))
    write(f"{f}/model.json", '{"units": "SI"}\n')
    write(f"{f}/model_units.json", '{"units": "furlongs"}\n')
    write(f"{f}/model_unknown.json", '{"units": "SI", "mastr": {"M": 1}}\n')
    write(f"{f}/model_negative_mass.json", '{"units": "SI", "master": {"M": -1}}\n')
    write(f"{f}/model_zero_mass.json", '{"units": "SI", "master": {"M": 0}}\n')
    write(f"{f}/model_type.json", '{"units": "SI", "master": {"M": "heavy"}}\n')
    write(f"{f}/model_1e999.json", '{"units": "SI", "slave": {"K": 1e999}}\n')
    write(f"{f}/model_improper.json",
          '{"units": "SI", "weights": {"Ws": {"gain": 1, "factors": [{"num": [1, 0, 0], "den": [1]}]}}}\n')
    write(f"{f}/model_unstable.json",
          '{"units": "SI", "weights": {"Ws": {"gain": 1, "factors": [{"num": [1], "den": [1, -1]}]}}}\n')
    write(f"{f}/model_huge_power.json",
          '{"units": "SI", "weights": {"Ws": {"gain": 1, "factors": [{"num": [1], "den": [0.01, 1], '
          '"power": 1000000000}]}}}\n')
    write(f"{f}/model_samples.json",
          '{"units": "SI", "environment": {"fidelity_set": {"samples": 100000000000}}}\n')
    write(f"{f}/model_dupkey.json", '{"units": "SI", "units": "SI"}\n')
    write(f"{f}/model_deep.json", '{"a":' * 200 + "1" + "}" * 200)
    write(f"{f}/model_truncated.json", '{"units": "SI", "master": {"M": 0.1')
    write(f"{f}/model_range.json", '{"units": "SI", "design": {"kp_range": [10, 1]}}\n')
    # Weights whose every number is in its range, yet singular to the
    # design's numerics (a raw "ContinuousLyapunov: ..." before): a pole at
    # 1e-30 rad/s, one at 1e30 rad/s, a gain of 1e300, a zero at 1e30 rad/s.
    def weight(name: str, gain: str, num: str, den: str, power: int) -> str:
        return ('{"units": "SI", "weights": {"%s": {"gain": %s, "factors": [{"num": %s, "den": %s, "power": %d}]}}}\n'
                % (name, gain, num, den, power))
    write(f"{f}/model_slow_pole.json", weight("Ws", "1", "[1]", "[1e30, 1]", 20))
    write(f"{f}/model_fast_pole.json", weight("Ws", "1", "[1]", "[1, 1e30]", 1))
    write(f"{f}/model_huge_gain.json", weight("Ws", "1e300", "[1]", "[1, 1]", 1))
    write(f"{f}/model_far_zero.json", weight("b", "1", "[1e-30, 1]", "[1, 1]", 3))
    write(f"{f}/model_tiny_gain.json", weight("Delta", "1e-300", "[1]", "[1, 1]", 1))
    # Axes and a sample time each in range whose Kalman discretisation
    # overflows (a raw "SolveDare: non-finite entry", no file named).
    write(f"{f}/model_stiff_kalman.json", '{"units": "SI", "master": {"M": 1e-6, "K": 1e7, "B": 1e5}, '
          '"kalman": {"T": 0.1, "lambda_acc_hz": 1e5}}\n')
    # Scenes: valid MJCF without an RTW arm or camera, and a flexcomp whose
    # spacing is below its radius (MuJoCo's own compile error).
    write(f"{f}/noarm.xml", '<mujoco><worldbody><body><geom type="sphere" size="0.1"/>'
          '<joint type="hinge"/></body></worldbody></mujoco>\n')
    write(f"{f}/flexbad.xml", '<mujoco><worldbody><flexcomp name="pad" type="grid" dim="3" count="3 3 3" '
          'spacing="0.00001 0.00001 0.00001" radius="0.01"><edge equality="true"/></flexcomp>'
          '</worldbody></mujoco>\n')
    run_ok(rtwin, ["teleop", "design", "--arch", "perr", "--surface-points", "2", "--no-plots",
                   "--out", f"{f}/design"], f)
    with open(f"{f}/design/design.json") as fh:
        design = fh.read()
    write(f"{f}/design.json", design)
    write(f"{f}/gains_array.json", "[]")
    write(f"{f}/gains_arch.json", '{"arch": "kff", "gains": {"kp": 1, "kd": 1, "kf": 1}, "units": "SI"}')
    write(f"{f}/gains_negative.json", '{"arch": "perr", "gains": {"kp": -1, "kd": 1, "kf": 1}, "units": "SI"}')
    write(f"{f}/gains_nan.json", '{"arch": "perr", "gains": {"kp": NaN, "kd": 1, "kf": 1}, "units": "SI"}')
    write(f"{f}/gains_huge.json", '{"arch": "perr", "gains": {"kp": 1e308, "kd": 1, "kf": 1}, "units": "SI"}')
    write(f"{f}/gains_missing.json", '{"arch": "perr", "units": "SI"}')
    write(f"{f}/gains_units.json", '{"arch": "perr", "gains": {"kp": 1, "kd": 1, "kf": 1}, "units": "mm"}')
    write(f"{f}/gains_designs.json", '{"designs": []}')
    write(f"{f}/gains_truncated.json", design[: len(design) // 3])
    write(f"{f}/placement.json", '{"limits": "as_built"}\n')
    write(f"{f}/placement_limits.json", '{"limits": "loose"}\n')
    write(f"{f}/placement_unknown.json", '{"limts": "as_built"}\n')
    write(f"{f}/placement_truncated.json", '{"arms": {"left": {"X_SF": {"p": [0, 0')
    write(f"{f}/placement_quat.json", '{"arms": {"left": {"X_SF": {"p": [0, 0, 0], "q": [0, 0, 0, 0]}}}}\n')
    write(f"{f}/placement_nan.json", '{"arms": {"left": {"X_SF": {"p": [NaN, 0, 0]}}}}\n')
    write(f"{f}/placement_deep.json", "[" * 100 + "]" * 100)
    write(f"{f}/perturb.json", '{"tool.x": 0.001}\n')
    write(f"{f}/perturb_unknown.json", '{"nonsense": 0.001}\n')
    write(f"{f}/perturb_negative.json", '{"tool.x": -1}\n')
    write(f"{f}/perturb_string.json", '{"tool.x": "big"}\n')
    write(f"{f}/perturb_array.json", "[0.1]\n")
    write(f"{f}/perturb_huge.json", '{"tool": 1e300}\n')
    write(f"{f}/perturb_truncated.json", '{"tool.x": 0.0')

    # Calibration recording and force curves.
    run_ok(rtwin, ["synth-recording", "--seed", "1", "--samples", "12", "--out", f"{f}/rec"], f)
    with open(f"{f}/rec/recording.csv") as fh:
        rec = fh.read()
    rl = rec.splitlines()
    rhead = [l for l in rl if l.startswith("#")]
    rbody = [l for l in rl if not l.startswith("#")]
    write(f"{f}/recording.csv", rec)
    write(f"{f}/recording_nan.csv", "\n".join(rhead + [rbody[0], set_field(rbody[1], 1, "nan")] + rbody[2:]) + "\n")
    write(f"{f}/recording_dup.csv", "\n".join(rhead + [rbody[0] + ",t"] + [r + ",0" for r in rbody[1:]]) + "\n")
    write(f"{f}/recording_wrong_header.csv", "\n".join(rhead + ["a,b,c"] + rbody[1:]) + "\n")
    write(f"{f}/recording_truncated.csv", rec[: len(rec) * 2 // 3])
    write(f"{f}/recording_one_row.csv", "\n".join(rhead + rbody[:2]) + "\n")
    write(f"{f}/recording_nonunit.csv", "\n".join(
        rhead + [rbody[0]] + [re_quat(rbody[0], r) for r in rbody[1:]]) + "\n")
    write(f"{f}/curve.csv", "# height: 0.02\ndisplacement,force,time\n" +
          "".join(f"{0.0002 * k:.4f},{0.3 * k:.2f},{k}\n" for k in range(1, 16)))
    write(f"{f}/curve_nan.csv", "# height: 0.02\ndisplacement,force,time\n0.001,nan,1\n0.002,1.1,2\n")
    write(f"{f}/curve_dup.csv", "# height: 0.02\ndisplacement,force,force\n0.001,0.5,1\n")
    write(f"{f}/curve_wrong_header.csv", "# height: 0.02\nd,F\n0.001,0.5\n")
    write(f"{f}/curve_height.csv", "# height: -5\ndisplacement,force\n0.001,0.5\n0.002,1.1\n")
    write(f"{f}/curve_height_nan.csv", "# height: nan\ndisplacement,force\n0.001,0.5\n0.002,1.1\n")
    write(f"{f}/curve_one_row.csv", "# height: 0.02\ndisplacement,force\n0.001,0.5\n")
    # A 1 um specimen: its rig's nodes lighter than MuJoCo allows (a raw
    # "mass and inertia of moving bodies" before).
    write(f"{f}/curve_tiny_diameter.csv", "# height: 0.02\n# diameter: 1e-6\ndisplacement,force,time\n" +
          "".join(f"{0.0002 * k:.4f},{0.3 * k:.2f},{k}\n" for k in range(1, 16)))
    write(f"{f}/curve_instron_truncated.csv", "EF10\nCompression test;\nCylinder Diameter: 50mm;\n"
          "Time (s),Compression (mm),Load (N)\n0.0,0.0")

    # A replay folder (replay-merge, render --replay).
    run_ok(rtwin, ["replay", f"{f}/trial.csv", "--no-plots", "--out", f"{f}/replay_ok"], f)
    os.makedirs(f"{f}/replay_bad")
    write(f"{f}/replay_bad/report.json", '{"rtwin": "replay", "trials": [')
    write(f"{f}/replay_bad/.rtwin-output", "replay\n")
    os.makedirs(f"{f}/replay_joints_bad")
    write(f"{f}/replay_joints_bad/joints_left.csv", "t,status,l1\n0,ok,nan\n")


def re_quat(header: str, row: str) -> str:
    """The row with its tracker quaternion scaled off unit (norm 2)."""
    h = header.split(",")
    c = row.split(",")
    for k in ("tracker_qw", "tracker_qx", "tracker_qy", "tracker_qz"):
        if k in h:
            i = h.index(k)
            c[i] = repr(2 * float(c[i]))
    return ",".join(c)


# -------------------------------------------------------------- the table

NUM_BAD = ["", "nan", "inf", "-inf", "1e400", "-1e400", "abc", "5mm", "1,2"]
INT_BAD = ["", "nan", "1.5", "-1", "99999999999999999999", "1e400", "abc", "0x", "99999999999"]
WORD_BAD = ["", "nonsense", "LEFT ", "all,all", "\udcff"]  # \udcff: the raw byte 0xff


def esc(s: str) -> str:
    return re.escape(s)


def build_cases() -> list[Case]:
    cases: list[Case] = []

    def add(name: str, args: list[str], stderr: str, rc: tuple[int, ...] = (2,), known: str = "") -> None:
        cases.append(Case(name, args, stderr, rc, known))

    # Hostile input files common to every reader: (label, path, regex).
    def generic_files(empty_name: str) -> list[tuple[str, str, str]]:
        return [
            ("empty", f"{{F}}/{empty_name}", esc(empty_name)),
            ("garbage", "{F}/garbage.bin", r"garbage\.bin"),
            ("folder", "{F}/folder", r"folder"),
            ("devnull", "/dev/null", r"/dev/null"),
            ("missing", "{F}/no_such_file.csv", r"no_such_file"),
            ("fifo", "{D}/fifo", r"fifo"),
            ("huge_line", "{F}/huge_line.csv", r"huge_line\.csv"),
            ("bom_only", "{F}/bom_only.csv", r"bom_only\.csv"),
            ("nul", "{F}/nul.csv", r"nul\.csv"),
            ("invalid_utf8", "{F}/invalid_utf8.csv", r"invalid_utf8\.csv"),
        ]

    def file_cases(cmd: str, before: list[str], after: list[str], flag: str | None,
                   files: list[tuple[str, str, str]], rc: tuple[int, ...] = (2,)) -> None:
        for label, path, rx in files:
            arg = [flag, path] if flag else [path]
            add(f"{cmd}: {flag or 'input'} {label}", before + arg + after, rx, rc)

    def option_cases(cmd: str, base: list[str], flag: str, values: list[str],
                     rc: tuple[int, ...] = (2,)) -> None:
        # The flag, or the library's field of the same name (model_rate_hz).
        rx = esc(flag.lstrip("-")).replace(r"\-", "[-_]")
        for v in values:
            add(f"{cmd}: {flag}={v!r}", base + [flag, v], rx, rc)

    def out_cases(cmd: str, base: list[str], flag: str, kind: str, rc: tuple[int, ...] = (2,),
                  ext: str = "") -> None:
        """Hostile output targets; kind 'dir' or 'file'."""
        fl = esc(flag.lstrip("-"))
        targets = [
            ("devnull", "/dev/null", rf"/dev/null|{fl}"),
            ("under a file", "{D}/afile" + "/sub" + ext, rf"afile|{fl}"),
            ("fifo", "{D}/fifo" if kind == "dir" else "{D}/fifo", rf"fifo|{fl}"),
        ]
        if kind == "dir":
            targets += [
                ("user folder", "{D}/user", rf"user|{fl}"),
                ("symlink to user folder", "{D}/link", rf"link|user|{fl}"),
                ("a file", "{D}/afile", rf"afile|{fl}"),
                ("the root", "/", rf"{fl}|'/'"),
                ("home-like ~", "{D}/user/", rf"user|{fl}"),
            ]
        else:
            targets += [
                ("missing parent", "{D}/no/such/dir/x" + ext, rf"no/such|{fl}"),
                ("a folder", "{D}/user" + ("" if not ext else ""), rf"user|{fl}"),
                ("symlink to user folder", "{D}/link", rf"link|user|{fl}"),
            ]
        for label, path, rx in targets:
            add(f"{cmd}: {flag} {label}", base + [flag, path], rx, rc)

    # ---- geometry
    geo_files = generic_files("empty.json") + [
        (n, f"{{F}}/geometry_{n}.json", rf"geometry_{n}\.json")
        for n in ("missing", "unknown", "dupkey", "truncated", "deep", "1e999", "array", "string", "nan",
                  "negative")]
    file_cases("geometry", ["geometry"], ["--json"], "--geometry", geo_files)
    out_cases("geometry", ["geometry"], "--urdf", "file", ext=".urdf")
    add("geometry: --urdf empty", ["geometry", "--urdf", ""], r"urdf")
    # Every command with --geometry: one bad file each.
    for cmd in (["ik", "--in", "{F}/poses.csv", "--out", "{D}/o.csv"],
                ["fk", "--in", "{F}/joints6.csv", "--out", "{D}/o.csv"],
                ["demo"],
                ["replay", "{F}/trial.csv", "--no-plots", "--out", "{D}/o"],
                ["ports", "{F}/trial.csv", "--no-plots", "--out", "{D}/o"]):
        for n in ("truncated", "negative", "deep"):
            add(f"{cmd[0]}: --geometry {n}", cmd + ["--geometry", f"{{F}}/geometry_{n}.json"],
                rf"geometry_{n}\.json")

    # ---- ik / fk
    ik_base_out = ["--out", "{D}/o.csv"]
    ik_files = generic_files("empty.csv") + [
        (n, f"{{F}}/poses_{n}.csv", rf"poses_{n}\.csv")
        for n in ("nan", "inf", "1e400", "hex", "word", "empty_field", "nonunit", "zero_quat", "dup",
                  "wrong_header", "missing_col", "short_row", "long_row", "truncated", "header_only_trunc",
                  "quoted")] + [("wide_row", "{F}/wide_row.csv", r"wide_row\.csv")]
    file_cases("ik", ["ik"], ik_base_out, "--in", ik_files)
    add("ik: --normalize zero quaternion", ["ik", "--in", "{F}/poses_zero_quat.csv", "--normalize"] + ik_base_out,
        r"poses_zero_quat\.csv")
    out_cases("ik", ["ik", "--in", "{F}/poses.csv"], "--out", "file", ext=".csv")
    add("ik: --out is --in", ["ik", "--in", "{D}/afile", "--out", "{D}/afile"], r"afile|out")
    fk_files = generic_files("empty.csv") + [
        (n, f"{{F}}/joints6_{n}.csv", rf"joints6_{n}\.csv")
        for n in ("nan", "1e400", "dup", "wrong_header", "short_row", "status_word")]
    file_cases("fk", ["fk"], ["--out", "{D}/o.csv"], "--in", fk_files)
    out_cases("fk", ["fk", "--in", "{F}/joints6.csv"], "--out", "file", ext=".csv")

    # ---- demo
    for flag in ("--duration", "--rate"):
        option_cases("demo", ["demo"], flag, NUM_BAD + ["0", "-1", "1e9"])

    # ---- synth-trial
    st = ["synth-trial", "--out", "{D}/t.csv"]
    option_cases("synth-trial", st, "--seed", ["", "-1", "99999999999999999999", "1.5", "abc", "nan"])
    option_cases("synth-trial", st, "--target", ["0", "7", "", "nan", "1e400", "-1"])
    option_cases("synth-trial", st, "--duration", NUM_BAD + ["-1", "3601"])
    option_cases("synth-trial", st, "--rate", NUM_BAD + ["0", "20000"])
    option_cases("synth-trial", st, "--noise-mm", ["nan", "-1", "1e400", "101"])
    option_cases("synth-trial", st, "--noise-deg", ["nan", "-1", "46"])
    add("synth-trial: --duration x --rate too many samples",
        ["synth-trial", "--duration", "3600", "--rate", "10000", "--out", "{D}/t.csv"], r"rate|duration|samples")
    out_cases("synth-trial", ["synth-trial", "--duration", "0", "--rate", "1"], "--out", "file", ext=".csv")

    # ---- replay / ports
    rp = ["replay", "--no-plots", "--out", "{D}/o"]
    trial_files = generic_files("empty.csv") + [
        (n, f"{{F}}/trial_{n}.csv", rf"trial_{n}\.csv")
        for n in ("nan", "1e400", "zero_quat", "dup", "wrong_header", "arm", "truncated", "time_nan",
                  "comments_only")]
    for cmd in ("replay", "ports"):
        base = [cmd, "--no-plots", "--out", "{D}/o"]
        file_cases(cmd, base, [], None, trial_files)
    file_cases("replay", rp, ["--format", "jigsaws"], None,
               [("jigsaws garbage", "{F}/jigsaws_garbage.txt", r"jigsaws_garbage")])
    file_cases("replay", rp, ["--format", "dlfd"], None,
               [("dlfd short", "{F}/Arm1_bad_CPose.csv", r"Arm1_bad_CPose")])
    add("replay: no trials", ["replay", "--no-plots", "--out", "{D}/o"], r"[Tt]rial|TRIAL|required|input")
    rpt = rp + ["{F}/trial.csv"]
    option_cases("replay", rpt, "--format", WORD_BAD)
    option_cases("replay", rpt, "--rate", NUM_BAD + ["0", "-1"])
    option_cases("replay", rpt, "--limits", WORD_BAD)
    option_cases("replay", rpt, "--jobs", INT_BAD + ["0", "1025"])
    option_cases("replay", rpt, "--singular-deg", NUM_BAD + ["-1", "91"])
    option_cases("replay", rpt, "--idle-speed", NUM_BAD + ["-1", "11"])
    option_cases("replay", rpt, "--idle-angular", ["nan", "-1", "1e400"])
    option_cases("replay", rpt, "--idle-min-time", ["nan", "-1", "1e400"])
    option_cases("replay", rpt, "--shard", ["", "1/1", "2/2", "0/0", "-1/2", "a/b", "1", "0/12345678901234567890",
                                            "1/2/3", "0/2 "])
    add("replay: --sim-scene missing", rpt + ["--sim", "--sim-scene", "{F}/no_scene.xml"], r"no_scene")
    add("replay: --sim-scene garbage", rpt + ["--sim", "--sim-scene", "{F}/garbage.bin"], r"garbage")
    pl_files = [(n, f"{{F}}/placement_{n}.json", rf"placement_{n}\.json")
                for n in ("limits", "unknown", "truncated", "quat", "nan", "deep")] + [
        ("empty", "{F}/empty.json", r"empty\.json"), ("folder", "{F}/folder", r"folder"),
        ("devnull", "/dev/null", r"/dev/null")]
    file_cases("replay", rpt, [], "--placement", pl_files)
    file_cases("ports", ["ports", "--no-plots", "--out", "{D}/o", "{F}/trial.csv"], [], "--placement", pl_files[:3])
    out_cases("replay", ["replay", "--no-plots", "{F}/trial.csv"], "--out", "dir")
    pt = ["ports", "--no-plots", "--out", "{D}/o", "{F}/trial.csv"]
    for flag in ("--elevation-deg", "--azimuth-deg", "--tilt-deg"):
        option_cases("ports", pt, flag, ["", "nan", "0:60:0", "60:0:10", "0:60:-5", "a,b", "0:1e400:1",
                                         "0:360000000:0.000001", ":", "1,,2"])
    option_cases("ports", pt, "--distance", ["", "nan", "-0.2", "0", "inf", "0.2,abc"])
    option_cases("ports", pt, "--tilt-directions", ["0", "73", "nan", ""])
    option_cases("ports", pt, "--stride", ["0", "-1", "1e400", "12345678901234567890"])
    option_cases("ports", pt, "--top", ["0", "1001", "abc"])
    out_cases("ports", ["ports", "--no-plots", "{F}/trial.csv"], "--out", "dir")

    # ---- replay-merge
    rm = ["replay-merge", "--no-plots", "--out", "{D}/o"]
    add("replay-merge: no folders", ["replay-merge", "--no-plots", "--out", "{D}/o"], r"DIR|required|folder")
    for label, path, rx in [("a file", "{F}/trial.csv", r"trial\.csv"), ("missing", "{F}/no_such", r"no_such"),
                            ("empty folder", "{F}/folder", r"folder"), ("bad report", "{F}/replay_bad", r"replay_bad"),
                            ("devnull", "/dev/null", r"/dev/null")]:
        add(f"replay-merge: {label}", rm + [path], rx)
    add("replay-merge: same folder twice", rm + ["{F}/replay_ok", "{F}/replay_ok"], r"replay_ok|shard|twice")
    out_cases("replay-merge", ["replay-merge", "--no-plots", "{F}/replay_ok"], "--out", "dir")

    # ---- sim
    sim = ["sim", "--out", "{D}/o.csv"]
    traj_files = generic_files("empty.csv") + [
        (n, f"{{F}}/traj_{n}.csv", rf"traj_{n}\.csv")
        for n in ("nan", "inf_time", "back", "far_time", "neg_time", "arm", "dup", "wrong_header",
                  "truncated")]
    file_cases("sim", sim, [], "--joints", traj_files)
    add("sim: unreachable start", sim + ["--joints", "{F}/traj_unreachable.csv"], r"reach|traj_unreachable")
    simj = sim + ["--joints", "{F}/traj.csv"]
    option_cases("sim", simj, "--duration", NUM_BAD + ["-1", "3601"])
    option_cases("sim", simj, "--stop-heartbeat", ["nan", "inf", "abc", "1e400", ""])
    option_cases("sim", simj, "--watchdog-timeout", ["0", "nan", "-1", "61", "0.0000001", "0.0015"])
    for label, path, rx in [("missing", "{F}/no_scene.xml", r"no_scene"), ("garbage", "{F}/garbage.bin", r"garbage"),
                            ("empty", "{F}/empty.csv", r"empty"), ("folder", "{F}/folder", r"folder"),
                            ("devnull", "/dev/null", r"/dev/null"), ("a CSV", "{F}/traj.csv", r"traj\.csv")]:
        add(f"sim: --scene {label}", simj + ["--scene", path], rx)
    for label, path, rx in [("without an arm", "{F}/noarm.xml", r"noarm\.xml.*arm"),
                            ("flex spacing", "{F}/flexbad.xml", r"flexbad\.xml.*MuJoCo")]:
        add(f"sim: --scene {label}", simj + ["--scene", path], rx)
        add(f"model check: --scene {label}", ["model", "check", "--scene", path], rx)
        add(f"synth-recording: --model {label}", ["synth-recording", "--seed", "1", "--out", "{D}/o", "--model", path],
            rx.replace("arm", "arm|RTW"))
    out_cases("sim", ["sim", "--joints", "{F}/traj.csv"], "--out", "file", ext=".csv")

    # ---- model
    for label, path, rx in [("missing", "{F}/no_scene.xml", r"no_scene"), ("garbage", "{F}/garbage.bin", r"garbage"),
                            ("folder", "{F}/folder", r"folder"), ("devnull", "/dev/null", r"/dev/null")]:
        add(f"model check: --scene {label}", ["model", "check", "--scene", path], rx)
    mq = ["model", "qpos", "--arm", "left"]
    for v in ["", "nan,0,0,0,0,0", "0.4,0.4,0.4,0,0", "0.4,0.4,0.4,0,0,0,0,0", "a,b,c,d,e,f", "1e400,0.4,0.4,0,0,0",
              "0.4;0.4;0.4;0;0;0", "5,5,5,0,0,0"]:
        add(f"model qpos: --joints {v!r}", mq + ["--joints", v], r"joints|reach")
    option_cases("model qpos", ["model", "qpos", "--joints", JOINTS6], "--arm", WORD_BAD)
    mi = ["model", "indent", "--no-plot", "--out", "{D}/o"]
    for flag in ("--radius", "--max-depth", "--speed"):
        option_cases("model indent", mi, flag, ["nan", "0", "-1", "1e400", "1"])
    for v in ["nan 0", "0.1 0", "0", "a b"]:
        add(f"model indent: --at {v!r}", mi + ["--at"] + v.split(), r"at")
    # A slow, deep ramp: 100 s of simulation (100,000 steps) before the bound.
    add("model indent: --max-depth 0.009 --speed 1e-4", mi + ["--max-depth", "0.009", "--speed", "1e-4"],
        r"--speed: .*steps .*above the limit")
    # A sphere narrower than the vertex spacing (exit 0 with 7.5x the bonded
    # layer) or wider than the pad (past 20 s in the contact solver).
    add("model indent: --radius 1e-4", mi + ["--radius", "1e-4"], r"--radius: .*vertex spacing")
    add("model indent: --radius 0.05", mi + ["--radius", "0.05"], r"--radius: .*past the tissue's edge")
    add("model indent: --at 0.009 0", mi + ["--at", "0.009", "0"], r"--radius: .*past the tissue's edge")
    out_cases("model indent", ["model", "indent", "--no-plot"], "--out", "dir")

    # ---- synth-recording
    sr = ["synth-recording", "--seed", "1", "--out", "{D}/o"]
    option_cases("synth-recording", ["synth-recording", "--out", "{D}/o"], "--seed", ["", "-1", "99999999999999999999", "x"])
    option_cases("synth-recording", sr, "--samples", ["11", "0", "-1", "1000001", "12345678901234567890", "nan"])
    option_cases("synth-recording", sr, "--noise-tracker", ["nan", "-1", "11", "1e400"])
    option_cases("synth-recording", sr, "--outliers", ["nan", "-0.1", "0.6"])
    option_cases("synth-recording", sr, "--arm", WORD_BAD)
    option_cases("synth-recording", sr, "--leg-units", ["", "mm", "inches"])
    option_cases("synth-recording", sr + ["--dynamics"], "--duration", ["nan", "0", "0.1", "61", "1e400"])
    pert_files = generic_files("empty.json") + [
        (n, f"{{F}}/perturb_{n}.json", rf"perturb_{n}\.json")
        for n in ("unknown", "negative", "string", "array", "huge", "truncated")]
    file_cases("synth-recording", sr, [], "--perturb", pert_files)
    for label, path, rx in [("missing", "{F}/no_model.xml", r"no_model"), ("garbage", "{F}/garbage.bin", r"garbage"),
                            ("folder", "{F}/folder", r"folder")]:
        add(f"synth-recording: --model {label}", sr + ["--model", path], rx)
    out_cases("synth-recording", ["synth-recording", "--seed", "1", "--samples", "12"], "--out", "dir")

    # ---- calibrate (fits: exit 2 or 3)
    fit = (2, 3)
    ck = ["calibrate", "kinematics", "--out", "{D}/o"]
    rec_files = generic_files("empty.csv") + [
        (n, f"{{F}}/recording_{n}.csv", rf"recording_{n}\.csv")
        for n in ("nan", "dup", "wrong_header", "truncated", "one_row")]
    file_cases("calibrate kinematics", ck, [], "--data", rec_files, fit)
    ckd = ck + ["--data", "{F}/recording.csv"]
    option_cases("calibrate kinematics", ckd, "--freeze", ["", "nonsense", "A9", "offset.motor7"], fit)
    option_cases("calibrate kinematics", ckd, "--heldout", ["nan", "-0.1", "0.95", "1e400"], fit)
    option_cases("calibrate kinematics", ckd, "--loss", WORD_BAD, fit)
    option_cases("calibrate kinematics", ckd, "--loss-scale", ["0", "-1", "nan", "1001"], fit)
    option_cases("calibrate kinematics", ckd, "--rank-tolerance", ["0", "nan", "1"], fit)
    option_cases("calibrate kinematics", ckd, "--sigma-position", ["0", "-1", "nan", "1"], fit)
    option_cases("calibrate kinematics", ckd, "--sigma-orientation", ["0", "nan", "2"], fit)
    option_cases("calibrate kinematics", ckd, "--threads", ["0", "257", "-1", "nan"], fit)
    option_cases("calibrate kinematics", ckd, "--max-iterations", ["0", "100001", "1e400"], fit)
    option_cases("calibrate kinematics", ckd, "--arm", WORD_BAD, fit)
    add("calibrate kinematics: --model garbage", ckd + ["--model", "{F}/garbage.bin"], r"garbage", fit)
    out_cases("calibrate kinematics", ["calibrate", "kinematics", "--data", "{F}/recording.csv"], "--out", "dir", fit)
    cd = ["calibrate", "dynamics", "--out", "{D}/o"]
    file_cases("calibrate dynamics", cd, [], "--data", rec_files[:6] + [
        ("no cmd columns", "{F}/recording.csv", r"recording\.csv|cmd")], fit)
    cdd = cd + ["--data", "{F}/recording.csv"]
    option_cases("calibrate dynamics", cd + ["--data", "{F}/empty.csv"], "--segment", ["0", "nan", "11", "-1"], fit)
    option_cases("calibrate dynamics", cd + ["--data", "{F}/empty.csv"], "--threads", ["0", "257"], fit)
    ct = ["calibrate", "tissue", "--no-plot", "--out", "{D}/o"]
    curve_files = generic_files("empty.csv") + [
        (n, f"{{F}}/curve_{n}.csv", rf"curve_{n}\.csv")
        for n in ("nan", "dup", "wrong_header", "height", "height_nan", "one_row", "instron_truncated",
                  "tiny_diameter")]
    file_cases("calibrate tissue", ct, [], "--curve", curve_files, fit)
    ctc = ct + ["--curve", "{F}/curve.csv"]
    add("calibrate tissue: no curve and no law", ct, r"curve|law", fit)
    add("calibrate tissue: curve and law", ctc + ["--law", "thigh-skin"], r"curve|law", fit)
    option_cases("calibrate tissue", ctc, "--test", WORD_BAD, fit)
    option_cases("calibrate tissue", ct, "--law", WORD_BAD, fit)
    for flag, vals in [("--max-strain", ["0", "1", "nan"]), ("--max-depth", ["0", "1", "nan"]),
                       ("--poisson", ["0.5", "-0.1", "nan"]), ("--damping", ["-1", "2", "nan"]),
                       ("--young", ["0", "-1", "1e10", "nan"]), ("--height", ["0", "2", "nan", "1e-6"]),
                       ("--diameter", ["0", "-1", "inf", "1e-6"]), ("--rate", ["-1", "2", "nan"]),
                       ("--pad-size", ["0", "2", "1e-5"]), ("--pad-thickness", ["0", "nan", "1e-6"]),
                       ("--punch-size", ["0", "5", "1e-6"]),
                       ("--cells", ["1", "17", "1e400"]), ("--ramp-time", ["0", "21", "nan"]),
                       ("--law-depth", ["0", "1"])]:
        option_cases("calibrate tissue", ctc, flag, vals, fit)
    for v in ("0.06", "0.1"):  # the punch as wide as the pad, wider
        add(f"calibrate tissue: indentation --punch-size={v}", ctc + ["--test", "indentation", "--punch-size", v],
            r"punch[-_]size", fit)
    add("calibrate tissue: indentation --pad-size below the punch", ctc + ["--test", "indentation", "--pad-size",
                                                                          "0.01"], r"punch[-_]size|pad[-_]size", fit)
    # Rigs the model cannot resolve or simulate in bounded work (each ran a
    # minute or more): checked before any simulation.
    for label, extra, rx in [
            ("1 mm specimen", ["--diameter", "1e-3"], r"--diameter: .*vertex-steps per simulation, above the limit"),
            ("pad thinner than the fit range", ["--test", "indentation", "--pad-thickness", "1e-3"],
             r"--max-depth: .*90% of the pad's thickness"),
            ("1 m pad, 16 cells", ["--test", "indentation", "--pad-size", "1", "--pad-thickness", "1", "--cells", "16"],
             r"--punch-size: .*narrower than one cell"),
            ("punch narrower than a cell", ["--test", "indentation", "--punch-size", "1e-3"],
             r"--punch-size: .*narrower than one cell"),
            ("16 cells", ["--test", "indentation", "--cells", "16"], r"--cells: .*vertex-steps per simulation"),
            ("curve deeper than the pad", ["--test", "indentation", "--pad-thickness", "0.003", "--max-depth", "0.001"],
             r"--pad-thickness: .*the curve reaches")]:
        add(f"calibrate tissue: {label}", ctc + extra, rx, fit)
    out_cases("calibrate tissue", ["calibrate", "tissue", "--no-plot", "--curve", "{F}/curve.csv"], "--out", "dir", fit)

    # ---- render / workspace
    rd = ["render", "--out", "{D}/o.png"]
    file_cases("render", rd, [], "--joints", traj_files[:7] + [("nan", "{F}/traj_nan.csv", r"traj_nan")])
    for label, path, rx in [("missing", "{F}/no_such", r"no_such"), ("a file", "{F}/trial.csv", r"trial\.csv"),
                            ("empty folder", "{F}/folder", r"folder|joints"),
                            ("bad report", "{F}/replay_bad", r"replay_bad|report"),
                            ("bad joints", "{F}/replay_joints_bad", r"replay_joints_bad|joints")]:
        add(f"render: --replay {label}", rd + ["--replay", path], rx)
    add("render: --replay and --joints", rd + ["--replay", "{F}/replay_ok", "--joints", "{F}/traj.csv"], r"joints|replay")
    option_cases("render", rd, "--camera", ["", "nonsense_camera", "\xff", "\udcff"])
    option_cases("render", rd, "--width", ["0", "15", "4097", "-1", "12345678901234567890", "nan", "1e400"])
    option_cases("render", rd, "--height", ["0", "4097", "abc"])
    option_cases("render", rd, "--fps", ["0", "241", "nan"])
    option_cases("render", rd, "--duration", ["nan", "-1", "3601", "1e400"])
    option_cases("render", rd, "--quality", WORD_BAD)
    option_cases("render", rd, "--crf", ["-1", "52", "nan"])
    add("render: --scene garbage", rd + ["--scene", "{F}/garbage.bin"], r"garbage")
    add("render: --scene without its cameras", rd + ["--scene", "{F}/noarm.xml"], r"noarm\.xml.*camera")
    add("render: --scene flex spacing", rd + ["--scene", "{F}/flexbad.xml"], r"flexbad\.xml.*MuJoCo")
    for label, path in [("no extension", "{D}/o"), ("wrong extension", "{D}/o.gif"), ("empty", "")]:
        add(f"render: --out {label}", ["render", "--out", path], r"out")
    out_cases("render", ["render"], "--out", "file", ext=".png")
    add("render: --stats under a file", rd + ["--stats", "{D}/afile/s.json"], r"stats|afile")
    add("render: --stats a folder", rd + ["--stats", "{D}/user"], r"stats|user")
    add("render: --stats /dev/null", rd + ["--stats", "/dev/null"], r"stats|/dev/null")
    ws = ["workspace", "--out", "{D}/o.png"]
    option_cases("workspace", ws, "--arm", WORD_BAD)
    option_cases("workspace", ws, "--samples", ["3", "61", "nan", "-1"])
    option_cases("workspace", ws, "--cone", ["-1", "181", "nan"])
    option_cases("workspace", ws, "--width", ["0", "4097"])
    option_cases("workspace", ws, "--fps", ["0", "nan"])
    option_cases("workspace", ws, "--duration", ["0", "601", "nan"])
    add("workspace: --scene garbage", ws + ["--scene", "{F}/garbage.bin"], r"garbage")
    add("workspace: --scene without an arm", ws + ["--scene", "{F}/noarm.xml"], r"noarm\.xml.*arm")
    add("workspace: --out wrong extension", ["workspace", "--out", "{D}/o.txt"], r"out")
    out_cases("workspace", ["workspace"], "--out", "file", ext=".png")

    # ---- teleop
    model_files = generic_files("empty.json") + [
        (n, f"{{F}}/model_{n}.json", rf"model_{n}\.json")
        for n in ("units", "unknown", "negative_mass", "zero_mass", "type", "1e999", "improper", "unstable",
                  "huge_power", "samples", "dupkey", "deep", "truncated", "range", "slow_pole", "fast_pole",
                  "huge_gain", "far_zero", "tiny_gain")]
    ev = ["teleop", "evaluate", "--arch", "perr", "--kp", "100", "--kd", "1", "--kf", "1"]
    file_cases("teleop evaluate", ev, [], "--model", model_files)
    for sub, base in [("design", ["teleop", "design", "--no-plots", "--surface-points", "2", "--out", "{D}/o"]),
                      ("alpha-curve", ["teleop", "alpha-curve", "--no-plots", "--points", "2", "--out", "{D}/o"]),
                      ("kalman", ["teleop", "kalman", "--no-plots", "--out", "{D}/o"])]:
        for n in ("units", "improper", "truncated", "huge_power", "slow_pole", "huge_gain", "far_zero"):
            add(f"teleop {sub}: --model {n}", base + ["--model", f"{{F}}/model_{n}.json"], rf"model_{n}\.json")
        out_cases(f"teleop {sub}", base[:-2], "--out", "dir")
    add("teleop kalman: --model stiff_kalman", ["teleop", "kalman", "--no-plots", "--out", "{D}/o", "--model",
                                                 "{F}/model_stiff_kalman.json"], r"model_stiff_kalman\.json")
    evb = ["teleop", "evaluate", "--kp", "100", "--kd", "1", "--kf", "1"]
    option_cases("teleop evaluate", evb, "--arch", WORD_BAD + ["probe"])
    for flag in ("--kp", "--kd", "--kf"):
        option_cases("teleop evaluate", [a for a in ev if a not in ()] , flag, ["nan", "-1", "1e10", "inf", "abc", ""])
    option_cases("teleop evaluate", ev, "--alpha", ["0.5", "nan"])
    option_cases("teleop evaluate", ["teleop", "evaluate", "--arch", "pff", "--kp", "100", "--kd", "1", "--kf", "1"],
                 "--alpha", ["-0.1", "1.1", "nan"])
    td = ["teleop", "design", "--no-plots", "--out", "{D}/o"]
    option_cases("teleop design", td, "--arch", WORD_BAD + ["probe"])
    option_cases("teleop design", td, "--alpha", ["nan", "-1", "2"])
    option_cases("teleop design", td, "--surface-points", ["1", "201", "-1", "nan", "12345678901234567890"])
    ta = ["teleop", "alpha-curve", "--no-plots", "--out", "{D}/o"]
    option_cases("teleop alpha-curve", ta, "--points", ["1", "1002", "-1", "nan"])
    option_cases("teleop alpha-curve", ta, "--threads", ["-1", "257", "nan"])
    tr = ["teleop", "run", "--controller", "probe", "--no-plots", "--duration", "1", "--out", "{D}/o"]
    trial_opts = [("--delay-ms", ["nan", "-1", "1e400", "100000"]), ("--jitter-ms", ["nan", "-1", "inf"]),
                  ("--loss", ["1", "-0.1", "nan"]), ("--seed", ["-1", "99999999999999999999", ""]),
                  ("--k-hop", ["0.1", "3", "nan"]), ("--target-force", ["0", "-1", "nan", "1e400"]),
                  ("--weber", ["-1", "nan"]), ("--scale", ["0", "-1", "nan", "1e400"]),
                  ("--duration", ["0", "-1", "nan", "1e9"])]
    for flag, vals in trial_opts:
        option_cases("teleop run", tr, flag, vals)
    option_cases("teleop run", tr, "--controller", WORD_BAD)
    option_cases("teleop run", tr, "--sample", ["9", "", "10mm", "nan"])
    option_cases("teleop run", tr + ["--video"], "--width", ["15", "321", "4097"])
    option_cases("teleop run", tr + ["--video"], "--fps", ["0", "nan"])
    option_cases("teleop run", tr + ["--video"], "--arrow-scale", ["0", "1001"])
    gains_files = generic_files("empty.json") + [
        (n, f"{{F}}/gains_{n}.json", rf"gains_{n}\.json")
        for n in ("array", "arch", "negative", "nan", "huge", "missing", "units", "designs", "truncated")]
    trp = ["teleop", "run", "--controller", "perr", "--no-plots", "--duration", "1", "--out", "{D}/o"]
    file_cases("teleop run", trp, [], "--gains", gains_files)
    add("teleop run: --gains of another controller", ["teleop", "run", "--controller", "kff", "--no-plots",
                                                      "--gains", "{F}/design.json", "--out", "{D}/o"], r"design\.json")
    add("teleop run: --gains with probe", tr + ["--gains", "{F}/design.json"], r"gains|probe")
    out_cases("teleop run", tr[:-2], "--out", "dir")
    tc = ["teleop", "compare", "--no-plots", "--trials", "1", "--duration", "1", "--out", "{D}/o"]
    option_cases("teleop compare", tc, "--controllers", ["", "perr,,kff", "nonsense", "perr,perr"])
    option_cases("teleop compare", tc, "--samples", ["", "9", "8,,10", "abc"])
    option_cases("teleop compare", tc, "--trials", ["0", "-1", "12345678901234567890", "nan"])
    option_cases("teleop compare", tc, "--jobs", ["-1", "nan", "100000"])
    for flag, vals in trial_opts[:3]:
        option_cases("teleop compare", tc, flag, vals[:2])
    out_cases("teleop compare", tc[:-2], "--out", "dir")
    sv = ["teleop", "serve", "--controller", "probe", "--no-plots", "--wait", "0", "--duration", "1",
          "--listen", "127.0.0.1:0", "--out", "{D}/o"]
    for flag, vals in [("--listen", ["", "127.0.0.1", "127.0.0.1:65536", "127.0.0.1:-1", "999.1.1.1:1", "host:port",
                                     "127.0.0.1:12345678901234567890", ":"]),
                       ("--reply", ["", "127.0.0.1:0", "nonsense"]),
                       ("--hold-timeout", ["1", "1001", "nan"]), ("--resume-packets", ["0", "1001", "-1"]),
                       ("--wait", ["-1", "3601", "nan"]), ("--max-packet-bytes", ["63", "65001", "-1"]),
                       ("--realtime-priority", ["-1", "100", "nan"]), ("--scene", WORD_BAD[:3]),
("--target-force", ["0", "6"]),
                       ("--weber", ["3"]), ("--scale", ["0.05", "11"]), ("--duration", ["0.5", "1201"]),
                       ("--k-hop", ["0.1", "nan"])]:
        option_cases("teleop serve", sv, flag, vals)
    for v in ["", "left,left", "middle", "left,,right"]:
        add(f"teleop serve: --arms={v!r}", sv + ["--scene", "box", "--arms", v], r"arms")
    for v in ["nan 0 0 0", "0 0 0 0", "2 0 0 0", "1 0 0"]:
        add(f"teleop serve: --master-rotation {v!r}", sv + ["--master-rotation"] + v.split(), r"master-rotation")
    file_cases("teleop serve", ["teleop", "serve", "--controller", "perr", "--no-plots", "--wait", "0",
                                "--listen", "127.0.0.1:0", "--out", "{D}/o"], [], "--gains", gains_files[:6])
    out_cases("teleop serve", sv[:-2], "--out", "dir")
    tm = ["teleop", "master", "--controller", "probe", "--duration", "1", "--server", "127.0.0.1:9"]
    for flag, vals in [("--server", ["", "127.0.0.1", "127.0.0.1:0", "127.0.0.1:70000", "nonsense"]),
                       ("--rate", ["9", "10001", "nan"]), ("--arm", WORD_BAD[:3]),
                       ("--stop-sending-at", ["nan", "inf"]), ("--answer-wait", ["-1", "1", "nan"]),
                       ("--duration", ["0", "1201", "nan"])]:
        option_cases("teleop master", tm, flag, vals)
    rep_files = generic_files("empty.csv") + [
        ("trial without master columns", "{F}/trial.csv", r"trial\.csv"),
        ("traj", "{F}/traj.csv", r"traj\.csv")]
    file_cases("teleop master", tm, [], "--replay", rep_files)
    out_cases("teleop master", tm, "--out", "dir")

    # ---- haptics
    hp = ["haptics", "paradigms", "--no-plots", "--out", "{D}/o"]
    for flag, vals in [("--model-rate", ["0", "-1", "nan", "1e400"]), ("--haptic-rate", ["0", "10001", "nan"]),
                       ("--lpf-cutoff", ["-1", "nan"]), ("--offset", ["nan", "inf"]), ("--amplitude", ["nan", "-1"]),
                       ("--frequency", ["0", "-1", "nan"]), ("--duration", ["0", "-1", "nan", "1e9"]),
                       ("--position-quantum", ["-1", "nan", "1e300", "0.011"]), ("--force-quantum", ["-1", "nan", "1e300", "11"])]:
        option_cases("haptics paradigms", hp, flag, vals)
    # Shorter than the lag search window (it named max_lag_s, no option of any front end).
    add("haptics paradigms: --duration below the lag window", hp + ["--duration", "0.2"], r"error: --duration:")
    out_cases("haptics paradigms", hp[:-2], "--out", "dir")
    slab = [("--mesh", ["", "0x0", "1x1", "12", "12x", "x12", "axb", "1000000x1000000", "12x12x12", "-2x2",
                        "12345678901234567890x2", "3x3"]),
            ("--young", ["0", "-1", "nan", "inf", "1e300", "1e-30"]), ("--poisson", ["0.5", "-1", "nan"]),
            ("--plane", WORD_BAD[:3]), ("--width", ["0", "-1", "nan", "1e6", "1e-300"]),
            ("--thickness", ["0", "nan", "1e300"]), ("--density", ["0", "-1", "nan", "1e300", "1e-300"]),
            ("--damping-time", ["-1", "nan", "1e300", "0"])]
    hr = ["haptics", "reduce", "--no-plots", "--mesh", "4x4", "--out", "{D}/o"]
    for flag, vals in slab:
        option_cases("haptics reduce", hr, flag, vals)
    option_cases("haptics reduce", hr, "--order", ["-1", "10001", "nan"])
    option_cases("haptics reduce", hr, "--tol", ["0", "2", "nan"])
    out_cases("haptics reduce", hr[:-2], "--out", "dir")
    hl = ["haptics", "local", "--no-plots", "--mesh", "4x4", "--out", "{D}/o"]
    for flag, vals in slab[:3]:
        option_cases("haptics local", hl, flag, vals[:4])
    option_cases("haptics local", hl, "--layers", ["0", "21", "nan"])
    option_cases("haptics local", hl, "--damping-time", ["0"])
    option_cases("haptics local", hl, "--width", ["1e-300"])
    option_cases("haptics multirate", ["haptics", "multirate", "--no-plots", "--duration", "0.1", "--paradigm",
                                       "reduced", "--out", "{D}/o"], "--damping-time", ["0"])
    out_cases("haptics local", hl[:-2], "--out", "dir")
    hm = ["haptics", "multirate", "--no-plots", "--duration", "0.1", "--out", "{D}/o"]
    for flag, vals in slab[:2] + [("--tissue", WORD_BAD[:3]), ("--cells", ["1", "65"]),
                                  ("--vertices-per-cell", ["0", "9"]), ("--model-rate", ["0", "-1", "nan"]),
                                  ("--paradigm", WORD_BAD[:3]), ("--layers", ["0", "21"]),
                                  ("--local-kind", WORD_BAD[:2]), ("--order", ["0", "10001"]),
                                  ("--rel-tol", ["0", "-1", "nan"]), ("--relinearize-every", ["-1", "nan"]),
                                  ("--duration", ["0", "601", "nan", "-1"]), ("--depth", ["nan", "-1"]),
                                  ("--amplitude", ["nan", "-1"]), ("--frequency", ["0", "nan"]),
                                  ("--tangential", ["nan", "inf"]), ("--teleop", WORD_BAD[:3]),
                                  ("--target-force", ["nan", "-1"]), ("--k-hop", ["nan", "0"]),
                                  ("--delay-ms", ["nan", "-1"]), ("--stroke", ["nan", "-1"])]:
        option_cases("haptics multirate", hm, flag, vals)
    # The flex pad is the MJCF pad: the slab's options were silently ignored there.
    for flag, val in [("--width", "0.01"), ("--thickness", "0.02"), ("--density", "1000"), ("--young", "1e4"),
                      ("--mesh", "4x4"), ("--damping-time", "0.01")]:
        add(f"haptics multirate --tissue flex {flag} {val}", hm + ["--tissue", "flex", flag, val],
            rf"error: {flag}: an option of the lumped element slab")
        add(f"haptics multirate --teleop pff {flag} {val}", hm + ["--teleop", "pff", flag, val],
            rf"error: {flag}: an option of the lumped element slab")
    # Pads MuJoCo cannot compile and step in bounded work (minutes to hours).
    for extra, rx in [(["--cells", "64", "--vertices-per-cell", "2"], r"--cells"),
                      (["--cells", "16", "--vertices-per-cell", "4"], r"--vertices-per-cell: .*at most 48"),
                      (["--cells", "16", "--vertices-per-cell", "3", "--duration", "600"],
                       r"--duration: .*vertex-steps, above the limit")]:
        if "--duration" not in extra:
            extra = extra + ["--duration", "0.1"]
        add(f"haptics multirate --tissue flex {' '.join(extra)}",
            ["haptics", "multirate", "--no-plots", "--out", "{D}/o", "--tissue", "flex"] + extra, rx)
    add("haptics multirate --teleop pff --cells 16 --vertices-per-cell 3 --duration 60",
        ["haptics", "multirate", "--no-plots", "--out", "{D}/o", "--teleop", "pff", "--cells", "16",
         "--vertices-per-cell", "3", "--duration", "60"], r"--duration: .*vertex-steps, above the limit")
    out_cases("haptics multirate", hm[:-2], "--out", "dir")

    # ---- tissue
    tl = ["tissue", "lem-from-fem", "--json"]
    option_cases("tissue lem-from-fem", tl + ["--poisson", "0.3"], "--young", ["0", "-1", "nan", "inf", "", "1e400"])
    option_cases("tissue lem-from-fem", tl + ["--young", "1e4"], "--poisson", ["0.5", "-1", "nan", "1", ""])
    option_cases("tissue lem-from-fem", tl + ["--young", "1e4", "--poisson", "0.3"], "--plane", WORD_BAD[:3])

    # ---- top level
    for args, rx, known in [(["nonsense"], r"nonsense", ""), (["--nonsense"], r"nonsense", ""),
                            (["ik", "--in"], r"in", ""), (["teleop", "nonsense"], r"nonsense", ""),
                            (["\udcff\x01" + "x" * 500], r"unknown command.*\\x[fF][fF].*\.\.\.", ""),
                            (["haptics"], r"subcommand|haptics|required", ""),
                            (["ik", "--in", "{F}/poses.csv", "--out", "{D}/o.csv", "--in", "{F}/poses.csv"], r"in",
                             "")]:
        add(f"rtwin {' '.join(args)}", args, rx, known=known)
    return cases


# ----------------------------------------------------------------- running

def snapshot(path: str) -> dict[str, tuple]:
    out = {}
    for dirpath, dirnames, filenames in os.walk(path, followlinks=False):
        for n in dirnames + filenames:
            p = os.path.join(dirpath, n)
            st = os.lstat(p)
            # A FIFO's mtime changes whenever the sweep's feeder writes into
            # it (that is, whenever rtwin opened it in time for the feeder:
            # timing, a flaky "folder changed: ['fifo']"): its type is kept.
            if stat.S_ISFIFO(st.st_mode):
                out[os.path.relpath(p, path)] = (stat.S_IFIFO,)
                continue
            entry: tuple = (stat.S_IFMT(st.st_mode), st.st_size, st.st_mtime_ns)
            if stat.S_ISREG(st.st_mode) and st.st_size < (1 << 20):
                with open(p, "rb") as f:
                    entry += (hashlib.sha1(f.read()).hexdigest(),)
            elif stat.S_ISLNK(st.st_mode):
                entry += (os.readlink(p),)
            out[os.path.relpath(p, path)] = entry
    return out


def prepare_case_dir(d: str) -> None:
    os.makedirs(f"{d}/user")
    write(f"{d}/user/notes.txt", "the user's notes\n")
    write(f"{d}/afile", "a user's file\n")
    os.symlink("user", f"{d}/link")
    os.mkfifo(f"{d}/fifo")


def feed_fifo(path: str, proc: subprocess.Popen, stop: threading.Event) -> None:
    """Writes garbage into the FIFO whenever rtwin opens it for reading."""
    while not stop.is_set() and proc.poll() is None:
        try:
            fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        except OSError:
            time.sleep(0.005)
            continue
        try:
            os.write(fd, b"x,y\n\x00\xff garbage \x01\n" * 32)
        except OSError:
            pass
        os.close(fd)
        time.sleep(0.05)


@dataclasses.dataclass
class Result:
    case: Case
    ok: bool
    seconds: float
    why: str = ""
    rc: int | None = None
    stderr: str = ""


def run_case(rtwin: str, fixtures: str, work: str, index: int, case: Case) -> Result:
    d = os.path.join(work, f"c{index:04d}")
    prepare_case_dir(d)
    before = snapshot(d)
    args = case.expand(fixtures, d)
    env = dict(os.environ, MPLBACKEND="Agg", RTWIN_PYTHON="/nonexistent/python")
    t0 = time.monotonic()
    proc = subprocess.Popen([rtwin] + args, cwd=d, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env, start_new_session=True)
    stop = threading.Event()
    feeder = None
    if any(a.endswith("/fifo") for a in args):
        feeder = threading.Thread(target=feed_fifo, args=(f"{d}/fifo", proc, stop), daemon=True)
        feeder.start()
    try:
        out, err = proc.communicate(timeout=TIMEOUT_S)
        timed_out = False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        timed_out = True
    stop.set()
    if feeder:
        feeder.join(1)
    secs = time.monotonic() - t0
    stderr = err.decode("utf-8", "replace")
    stdout = out.decode("utf-8", "replace")
    rc = proc.returncode
    res = Result(case, False, secs, rc=rc, stderr=stderr)
    after = snapshot(d)
    if timed_out:
        res.why = f"hang: no exit within {TIMEOUT_S:.0f} s"
    elif rc < 0:
        res.why = f"killed by signal {-rc} ({signal.Signals(-rc).name})"
    elif RAW.search(stderr) or RAW.search(stdout):
        m = RAW.search(stderr) or RAW.search(stdout)
        res.why = f"raw exception text {m.group(0)!r}"
    elif rc not in case.rc:
        res.why = f"exit {rc}, expected {'/'.join(map(str, case.rc))}"
    elif not re.search(case.stderr, stderr):
        res.why = f"stderr does not match /{case.stderr}/"
    elif after != before:
        added = sorted(set(after) - set(before))
        removed = sorted(set(before) - set(after))
        changed = sorted(k for k in set(before) & set(after) if before[k] != after[k])
        res.why = f"folder changed: added {added[:5]} removed {removed[:5]} changed {changed[:5]}"
    else:
        res.ok = True
    shutil.rmtree(d, ignore_errors=True)
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtwin", default=os.path.join(ROOT, "build", "rtwin"))
    ap.add_argument("-j", "--jobs", type=int, default=2)
    ap.add_argument("-k", "--filter", default="", help="run the cases whose name matches this regex")
    ap.add_argument("--list", action="store_true", help="print the cases and exit")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every case's result")
    opt = ap.parse_args()
    cases = [c for c in build_cases() if re.search(opt.filter, c.name)]
    if opt.list:
        for c in cases:
            print(f"{c.name}\t{' '.join(c.args)}")
        print(f"{len(cases)} cases")
        return 0
    rtwin = os.path.abspath(opt.rtwin)
    if not os.access(rtwin, os.X_OK):
        print(f"sweep: no rtwin at {rtwin} (--rtwin)", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="rtwin_sweep_") as tmp:
        fixtures = os.path.join(tmp, "fixtures")
        os.makedirs(fixtures)
        make_fixtures(rtwin, fixtures)
        fixtures_before = snapshot(fixtures)
        work = os.path.join(tmp, "cases")
        os.makedirs(work)
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, opt.jobs)) as ex:
            results = list(ex.map(lambda ic: run_case(rtwin, fixtures, work, ic[0], ic[1]), enumerate(cases)))
        fixtures_changed = snapshot(fixtures) != fixtures_before
    failed = [r for r in results if not r.ok and not r.case.known]
    known = [r for r in results if not r.ok and r.case.known]
    fixed = [r for r in results if r.ok and r.case.known]
    slow = sorted((r for r in results if r.seconds > SLOW_S), key=lambda r: -r.seconds)
    for r in results:
        if opt.verbose or not r.ok:
            mark = "ok  " if r.ok else ("KNOWN" if r.case.known else "FAIL")
            print(f"{mark} {r.seconds:5.2f}s {r.case.name}" + ("" if r.ok else f": {r.why}"))
            if not r.ok:
                print(f"     rtwin {' '.join(r.case.args)}")
                for line in r.stderr.strip().splitlines()[-3:]:
                    print(f"     | {line[:300]}")
    for r in known:
        print(f"known failure: {r.case.name}: {r.case.known}")
    for r in fixed:
        print(f"known failure now passes (drop its mark): {r.case.name}")
    for r in slow[:10]:
        print(f"slow {r.seconds:5.2f}s {r.case.name}")
    if fixtures_changed:
        print("FAIL the input fixtures changed")
    print(f"{len(results)} cases, {len(failed)} failed, {len(known)} known failures, {len(slow)} over {SLOW_S:.0f} s, "
          f"{time.monotonic() - t0:.0f} s")
    return 1 if failed or fixtures_changed else 0


if __name__ == "__main__":
    sys.exit(main())
