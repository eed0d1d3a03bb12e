"""rtwin.replay / read_trial / search_ports against `rtwin replay` / `rtwin ports`."""

import json
import os

import numpy as np
import pytest

import rtwin
import rtwin.batch
from conftest import DLFD_DIR, TRIAL, load_report, run_rtwin


def read(path):
    with open(path) as f:
        return f.read()


def test_read_trial_formats():
    t = rtwin.read_trial(TRIAL)
    assert t.format == "rtwin" and [s.name for s in t.streams] == ["left", "right"]
    s = t.streams[0]
    assert s.t.shape == (s.poses.shape[0],) and s.poses.shape[1] == 7
    assert np.all(np.diff(s.t) > 0)
    np.testing.assert_allclose(np.linalg.norm(s.poses[:, 3:], axis=1), 1.0, atol=1e-12)
    d = rtwin.read_trial(os.path.join(DLFD_DIR, "Arm1_Test_10_CPose.csv"))
    assert d.format == "dlfd" and sorted(x.name for x in d.streams) == ["arm1", "arm2"]
    assert rtwin.unique_trial_paths(
        [os.path.join(DLFD_DIR, "Arm1_Test_10_CPose.csv"),
         os.path.join(DLFD_DIR, "Arm2_Test_10_CPose.csv")]) == \
        [os.path.join(DLFD_DIR, "Arm1_Test_10_CPose.csv")]


def test_jigsaws_through_python_equals_cli(tmp_path, rtwin_exe):
    # A JIGSAWS-format file (76 columns) made from the bundled trial's poses.
    t = rtwin.read_trial(TRIAL)
    rows = []
    n = min(len(s.t) for s in t.streams) // 4
    poses = [t.streams[0].poses, t.streams[1].poses]
    for k in range(n):
        row = [0.0] * 76
        for p, base in ((poses[0], 38), (poses[1], 57)):
            x, y, z, qw, qx, qy, qz = p[4 * k]
            R = [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                 [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                 [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]]
            row[base:base + 3] = [x, y, z]
            row[base + 3:base + 12] = [round(v, 6) for r in R for v in r]
        rows.append(row)
    path = tmp_path / "Suturing_X001.txt"
    path.write_text("\n".join(" ".join(f"{v:.6f}" for v in r) for r in rows) + "\n")
    run_rtwin("replay", path, "--no-plots", "--out", tmp_path / "cli")
    run = rtwin.replay([str(path)])
    assert run.report == load_report(tmp_path / "cli" / "report.json")
    assert run.report["trials"][0]["format"] == "jigsaws"
    # Without a placement, the JIGSAWS one (as in the CLI); a dict replaces it.
    assert run.report["placement"] == "(JIGSAWS default)"
    assert rtwin.replay([str(path)], placement={}).report["placement"] == "(python placement)"


@pytest.mark.parametrize("case", ["default", "dlfd"])
def test_replay_equals_cli(tmp_path, rtwin_exe, case):
    if case == "default":
        args, kwargs = [TRIAL], {}
    else:
        args = [os.path.join(DLFD_DIR, "Arm1_Test_10_CPose.csv")]
        kwargs = {"placement": os.path.join(DLFD_DIR, "placement.json"), "limits": "next_generation"}
    cli_args = list(args)
    if "placement" in kwargs:
        cli_args += ["--placement", kwargs["placement"], "--limits", kwargs["limits"]]
    run_rtwin("replay", *cli_args, "--no-plots", "--out", tmp_path / "cli")
    run = rtwin.replay(args, **kwargs)
    cli_report = load_report(tmp_path / "cli" / "report.json")
    assert run.report == cli_report
    run.write(tmp_path / "py")
    for name in sorted(os.listdir(tmp_path / "cli")):
        if name.endswith(".json"):  # their provenance apart
            assert load_report(tmp_path / "py" / name) == load_report(tmp_path / "cli" / name), name
        else:
            assert read(tmp_path / "py" / name) == read(tmp_path / "cli" / name), name
    # The arrays are the joints CSV's numbers.
    arm = "right"
    data = run.arm(0, arm)
    assert data is not None
    rows = [line.split(",") for line in read(tmp_path / "cli" / f"joints_{arm}.csv").splitlines()
            if line and not line.startswith("#")][1:]
    assert len(rows) == len(data["t"])
    np.testing.assert_array_equal(data["t"], [float(r[0]) for r in rows])
    assert rtwin.status_words(data["status"]) == [r[1] for r in rows]
    # joints_*.csv has 9 significant digits.
    np.testing.assert_allclose(data["joints"], np.array([[float(x) for x in r[2:]] for r in rows]),
                               rtol=1e-8, atol=0)
    assert not data["joints"].flags.owndata  # a view into the run, no copy
    assert run.summary() == rtwin.summary_table(cli_report)
    # The per-trial rows: in the report always, as a table with --per-trial.
    rows = run.report["per_trial"]
    assert [(r["trial"], r["arm"]) for r in rows] == [
        (t["name"], arm) for t in cli_report["trials"] for arm in ("left", "right")
        if t["arms"][arm]["active"]]
    assert run.per_trial_table() == rtwin.per_trial_table(cli_report)
    printed = run_rtwin("replay", *cli_args, "--per-trial", "--no-plots", "--out", tmp_path / "cli2")
    assert run.per_trial_table() in printed.stdout
    for row in rows:
        assert row["needed_ranges"]["m6"] <= row["ranges"]["m6"] + 1e-12
        assert row["units"]["min_yaw"] == "rad"


def test_shards_merge_to_the_whole(tmp_path, synth_trials):
    whole = rtwin.replay(synth_trials)
    dirs = []
    for i in range(3):
        r = rtwin.replay(synth_trials, shard=f"{i}/3")
        r.write(tmp_path / f"s{i}")
        dirs.append(str(tmp_path / f"s{i}"))
    merged = rtwin.merge_shards(dirs, tmp_path / "merged")
    # Every trial's row survives the merge as it is in one run.
    assert merged["per_trial"] == whole.report["per_trial"]
    assert len(merged["per_trial"]) == 2 * len(synth_trials)
    a, b = dict(merged), dict(whole.report)
    assert a.pop("shard")["merged_from"] == 3
    b.pop("shard")
    assert a == b


def test_ports_equal_cli(tmp_path, rtwin_exe):
    grid = ["--elevation-deg", "20:40:10", "--azimuth-deg=-15,0,15", "--tilt-deg", "0,10",
            "--tilt-directions", "2", "--stride", "10"]
    run_rtwin("ports", TRIAL, *grid, "--no-plots", "--out", tmp_path / "cli")
    cli = json.loads(read(tmp_path / "cli" / "ports.json"))
    r = rtwin.search_ports([TRIAL], elevation_deg=[20, 30, 40], azimuth_deg=[-15, 0, 15],
                           tilt_deg=[0, 10], tilt_directions=2, stride=10)
    for arm in ("left", "right"):
        scores = r["arms"][arm]["scores"]
        assert scores[:5] == cli["arms"][arm]["best"]
        assert [s for s in scores if s["default"]] == [cli["arms"][arm]["default"]]
    assert r["placement_best"] == {k: v for k, v in
                                   load_report(tmp_path / "cli" / "placement_best.json").items()
                                   if k != "comment"}


def test_bad_trial_raises_with_the_cpp_message(tmp_path, rtwin_exe):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,arm,x,y,z,qw,qx,qy,qz\n0,left,0,0,0,1,0,0,0\n0.1,left,0,0,0,1,0,zero,0\n")
    r = run_rtwin("replay", bad, "--no-plots", "--out", tmp_path / "out", check=False)
    assert r.returncode == 2 and not (tmp_path / "out").exists()
    message = r.stderr.strip().removeprefix("rtwin: error: ")
    with pytest.raises(rtwin.InputError) as e:
        rtwin.replay([str(bad)])
    assert str(e.value) == message
    assert str(bad) in message
    with pytest.raises(rtwin.InputError) as e:
        rtwin.read_trial(str(bad))
    assert str(e.value) == message
    with pytest.raises(ValueError, match="limits 'sideways'"):
        rtwin.replay([TRIAL], limits="sideways")
    with pytest.raises(ValueError, match="expected left or right"):
        rtwin.replay([TRIAL]).arm(0, "middle")


def test_replay_sim_equals_cli(tmp_path, rtwin_exe):
    """`rtwin replay --sim` through Python: the same report, the twin's
    tracking errors included; and through the batch (inline: the sim is the slow part)."""
    trial = tmp_path / "t.csv"
    run_rtwin("synth-trial", "--seed", 3, "--duration", 26, "--rate", 50, "--out", trial)
    run_rtwin("replay", trial, "--sim", "--no-plots", "--out", tmp_path / "cli")
    cli = load_report(tmp_path / "cli" / "report.json")
    run = rtwin.replay([str(trial)], sim=True)
    assert run.report == cli
    sim = run.report["trials"][0]["sim"]
    assert sim["steps"] == 26000 and sim["arms"]["right"]["active"]
    r = rtwin.batch.replay([trial], tmp_path / "batch", scheduler="inline", cache=tmp_path / "cache",
                           progress=False, sim=True)
    got = load_report(tmp_path / "batch" / "report.json")
    assert got.pop("shard")["count"] == 1 and cli.pop("shard") == {"index": 0, "count": 1}
    assert got == cli and r["computed"] == 1
    # A scene whose ports are not the placement's: the C++ message.
    moved = {"arms": {"left": {"X_SF": {"p": [-0.12, 0, 0.17], "q": [1, 0, 0, 0]}}}}
    with pytest.raises(ValueError, match="the left port of the placement is not the scene's"):
        rtwin.replay([str(trial)], sim=True, placement=moved)
