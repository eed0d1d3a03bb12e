"""rtwin.ik / fk / branches against `rtwin ik` / `rtwin fk` on the same files."""

import csv
import threading
import time
import json

import numpy as np
import pytest

import rtwin
from conftest import run_rtwin


def sample_poses(n, seed=7):
    """Poses X_FE from random joint configurations (the FK of the arm), plus
    a few unreachable ones (far away)."""
    rng = np.random.default_rng(seed)
    joints = np.zeros((n, 6))
    joints[:, 0:3] = rng.uniform(0.36, 0.46, (n, 3))   # l1..l3 (m)
    joints[:, 3] = rng.uniform(-2.0, 2.0, n)            # t6
    joints[:, 4] = rng.uniform(0.1, 1.4, n)             # m5
    joints[:, 5] = rng.uniform(-2.0, 2.0, n)            # m6
    status, poses = rtwin.fk(joints)
    poses = poses[status == 0]
    far = np.array([[0.0, 0.0, -3.0, 1.0, 0.0, 0.0, 0.0], [0.5, 0.5, 0.5, 1, 0, 0, 0]])
    return np.vstack([poses, far])


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(float(x)) for x in r])


def read_cli_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    words = [r[0] for r in rows[1:]]
    values = np.array([[float(x) for x in r[1:]] for r in rows[1:]])
    return rows[0], words, values


def test_ik_equals_cli(tmp_path, rtwin_exe):
    poses = sample_poses(400)
    assert len(poses) > 100
    write_csv(tmp_path / "poses.csv", rtwin.POSE_COLUMNS, poses)
    for exact in (False, True):
        out = tmp_path / f"joints_{exact}.csv"
        run_rtwin("ik", "--in", tmp_path / "poses.csv", "--out", out, *(["--exact"] if exact else []))
        header, words, cli = read_cli_csv(out)
        assert header[1:] == list(rtwin.JOINT_COLUMNS)
        status, joints = rtwin.ik(poses, exact=exact)
        assert status.dtype == np.uint8 and joints.shape == (len(poses), 12)
        assert rtwin.status_words(status) == words
        assert "out_of_reach" in words and "ok" in words
        # The CLI prints 17 significant digits: the same doubles.
        np.testing.assert_array_equal(joints, cli)


def test_fk_equals_cli(tmp_path, rtwin_exe):
    poses = sample_poses(200, seed=11)
    write_csv(tmp_path / "poses.csv", rtwin.POSE_COLUMNS, poses)
    run_rtwin("ik", "--in", tmp_path / "poses.csv", "--out", tmp_path / "joints.csv")
    run_rtwin("fk", "--in", tmp_path / "joints.csv", "--out", tmp_path / "fk.csv")
    _, words, cli = read_cli_csv(tmp_path / "fk.csv")
    status, joints = rtwin.ik(poses)
    fstatus, fposes = rtwin.fk(joints, statuses=status)
    assert rtwin.status_words(fstatus) == words
    np.testing.assert_array_equal(fposes, cli)
    ok = fstatus == 0
    # And the FK closes the loop with the IK's input.
    np.testing.assert_allclose(fposes[ok, :3], poses[ok, :3], atol=1e-9)


def test_parallel_ik_is_identical():
    poses = sample_poses(3000, seed=5)
    s1, q1 = rtwin.ik(poses, jobs=1)
    s2, q2 = rtwin.ik(poses, jobs=2)
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(q1, q2)


def test_ik_into_given_arrays():
    poses = sample_poses(2000, seed=6)
    s0, q0 = rtwin.ik(poses)
    status = np.full(len(poses), 255, np.uint8)
    joints = np.full((len(poses), 12), -7.0)
    s1, q1 = rtwin.ik(poses, jobs=2, out=(status, joints))
    assert s1 is status and q1 is joints
    np.testing.assert_array_equal(status, s0)
    np.testing.assert_array_equal(joints, q0)
    # Wrong shapes or dtypes, read-only or non-contiguous arrays are refused,
    # never silently converted into a copy.
    for out in ((status[:-1], joints), (status.astype(np.int64), joints),
                (status, joints.astype(np.float32)), (status, np.asfortranarray(joints)),
                (status, joints[:, :6]), (status,), [status, joints, joints], "ab"):
        with pytest.raises((ValueError, TypeError)):
            rtwin.ik(poses, out=out)
    ro = joints.copy()
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="writable"):
        rtwin.ik(poses, out=(status, ro))


def test_first_bad_row_is_reported_with_threads():
    poses = sample_poses(20000, seed=8)
    poses[15000, 3] = 3.0
    poses[9000, 1] = np.inf
    for jobs in (1, 2):
        with pytest.raises(ValueError, match=r"poses\[9000, 1\] \(y\): not a finite number"):
            rtwin.ik(poses, jobs=jobs)


def test_branches_contain_the_default():
    pose = sample_poses(5, seed=3)[0]
    status, joints = rtwin.ik(pose[None, :])
    all_branches = rtwin.branches(pose)
    assert 2 <= len(all_branches) <= 16
    hits = [b for b in all_branches if b["status"] == "ok"
            and np.allclose(b["joints"], joints[0], atol=1e-12, equal_nan=True)]
    assert hits, "the default IK solution is one of the enumerated branches"


def test_geometry_json_round_trip(tmp_path, rtwin_exe):
    g = rtwin.Geometry.reference()
    cli = json.loads(run_rtwin("geometry", "--json").stdout)
    assert g.to_json() == cli
    assert rtwin.Geometry.from_json(cli).to_json() == cli
    nxt = g.with_limits("next_generation").to_json()
    assert nxt["limits"] != cli["limits"]


def test_bad_input_errors_carry_the_cpp_message(tmp_path, rtwin_exe):
    with pytest.raises(ValueError, match=r"poses\[1\] \(qw,qx,qy,qz\): quaternion has norm 2"):
        rtwin.ik(np.array([[0, 0, -0.1, 1, 0, 0, 0], [0, 0, -0.1, 2, 0, 0, 0]], float))
    with pytest.raises(ValueError, match=r"poses\[0, 2\] \(z\): not a finite number"):
        rtwin.ik(np.array([[0, 0, np.nan, 1, 0, 0, 0]]))
    with pytest.raises(TypeError):
        rtwin.ik(np.zeros((3, 6)))
    # A geometry with a typo: the same message as the CLI's.
    bad = rtwin.Geometry.reference().to_json()
    bad["d5"] = bad.pop("d4")
    path = tmp_path / "bad_geometry.json"
    path.write_text(json.dumps(bad))
    r = run_rtwin("geometry", "--json", "--geometry", path, check=False)
    assert r.returncode == 2
    cli_message = r.stderr.strip().removeprefix("rtwin: error: ")
    with pytest.raises(ValueError) as e:
        rtwin.Geometry.load(str(path))
    assert str(e.value) == cli_message
    # Non-unit normalised on request.
    s, _ = rtwin.ik(np.array([[0, 0, -0.12, 1.01, 0, 0, 0]]), normalize=True)
    assert rtwin.status_words(s) == ["ok"]


def test_ik_releases_the_gil():
    poses = np.tile(sample_poses(500, seed=9), (1000, 1))  # ~500 k poses
    done = threading.Event()
    start = time.perf_counter()

    def work():
        rtwin.ik(poses)
        done.set()

    worker = threading.Thread(target=work)
    worker.start()
    ticks = 0
    while not done.is_set():  # runs only while ik has released the GIL
        ticks += 1
        time.sleep(0.0005)
    worker.join()
    elapsed = time.perf_counter() - start
    assert elapsed > 0.05, "too fast to tell"
    assert ticks >= 10, f"the main thread ran {ticks} times in {elapsed:.2f} s"
