"""rtwin.Twin: a real MuJoCo scene stepped with the servo; the same model in
the official mujoco Python package."""

import os

import mujoco
import numpy as np
import pytest

import rtwin

SCENE = os.path.join(rtwin.MJCF_DIR, "scene_bimanual.xml")


def test_servo_reaches_a_target():
    twin = rtwin.Twin(SCENE)
    assert twin.arms == ["left", "right"]
    start = twin.actuated("right")
    left = twin.actuated("left")
    target = start.copy()
    target[3] += 0.2   # gross rotation t6 (rad)
    target[4] += 0.3   # yaw m5 (rad)
    twin.set_target("right", target)
    twin.step(1500)    # 1.5 s at 1 kHz
    assert twin.time == pytest.approx(1500 * twin.timestep)
    reached = twin.actuated("right")
    np.testing.assert_allclose(reached[3:5], target[3:5], atol=2e-3)
    # The left arm held still.
    np.testing.assert_allclose(twin.actuated("left")[:6], left[:6], atol=1e-3)
    assert np.all(np.abs(twin.tracking_error("right")[3:]) < 5e-3)


def test_reset_puts_the_arm_on_the_joints():
    twin = rtwin.Twin(SCENE)
    q = twin.actuated("left")
    q[0:3] += 0.01
    q[4] = 0.6
    twin.reset("left", q)
    np.testing.assert_allclose(twin.actuated("left")[:6], q[:6], atol=1e-9)
    with pytest.raises(ValueError, match="not reachable"):
        twin.reset("left", np.array([2.0, 2.0, 2.0, 0, 0.5, 0, 0]))
    with pytest.raises(ValueError, match="arm 'middle': the model has left, right"):
        twin.actuated("middle")


def test_model_path_loads_in_mujoco_with_the_same_state():
    twin = rtwin.Twin(SCENE)
    twin.step(50)
    model = mujoco.MjModel.from_xml_path(twin.model_path)
    assert (model.nq, model.nv) == (twin.nq, twin.nv)
    data = mujoco.MjData(model)
    data.qpos[:] = twin.qpos
    mujoco.mj_forward(model, data)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "right_wrist_center")
    assert site >= 0
    np.testing.assert_allclose(data.site_xpos[site], twin.wrist_pose("right")[:3], atol=1e-12)


def test_bad_model_raises_with_mujoco_message(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><geom type='sphere' size='-1'/></body></worldbody>")
    with pytest.raises(ValueError) as e:
        rtwin.Twin(str(bad))
    assert str(bad) in str(e.value) or "XML" in str(e.value)


def test_state_arrays_are_views_into_mjdata():
    twin = rtwin.Twin(SCENE)
    qpos = twin.qpos
    assert qpos.shape == (twin.nq,) and not qpos.flags.owndata
    twin.step(5)
    np.testing.assert_array_equal(qpos, twin.qpos)  # the same memory, updated in place
    ctrl = twin.ctrl
    assert np.any(ctrl != 0)  # the servo wrote its commands


def test_python_controller_callback_drives_the_stepping_loop():
    twin = rtwin.Twin(SCENE)
    start = twin.actuated("right")
    calls, seen = [], []

    def controller(t, tw):
        calls.append(t)
        seen.append(tw.actuated("right")[4])  # the state at t, read in the callback
        q = start.copy()
        q[4] = start[4] + 0.3 * min(1.0, t / 0.5)  # yaw ramp over 0.5 s
        return {"right": q}

    twin.step(1200, controller=controller)
    assert len(calls) == 1200 and calls[0] == 0.0
    np.testing.assert_allclose(np.diff(calls), twin.timestep, rtol=1e-9)
    assert twin.target("right")[4] == pytest.approx(start[4] + 0.3)
    assert twin.actuated("right")[4] == pytest.approx(start[4] + 0.3, abs=3e-3)
    assert seen[-1] > seen[0] + 0.25  # the arm followed during the run
    # Without a callback the last targets hold.
    twin.step(100)
    assert twin.actuated("right")[4] == pytest.approx(start[4] + 0.3, abs=3e-3)


def test_controller_errors_surface():
    twin = rtwin.Twin(SCENE)

    def boom(t, tw):
        raise KeyError("boom")

    with pytest.raises(KeyError, match="boom"):
        twin.step(5, controller=boom)
    with pytest.raises(TypeError, match="expected None or a dict"):
        twin.step(1, controller=lambda t, tw: 3)
    with pytest.raises(ValueError, match="arm 'middle'"):
        twin.step(1, controller=lambda t, tw: {"middle": np.zeros(7)})
    with pytest.raises(RuntimeError, match="inside a controller callback"):
        twin.step(1, controller=lambda t, tw: tw.step(1))
    inf = np.zeros(7)
    inf[2] = np.inf
    with pytest.raises(ValueError, match=r"^controller: arm 'left' position: entry 2 is not finite \(inf\)$"):
        twin.step(1, controller=lambda t, tw: {"left": inf})
    with pytest.raises(ValueError, match=r"^controller: arm 'left' velocity: entry 2 is not finite"):
        twin.step(1, controller=lambda t, tw: {"left": (np.zeros(7), inf)})
    with pytest.raises(TypeError, match=r"^controller: arm 'left' position: expected a float array of shape \(7,\)"):
        twin.step(1, controller=lambda t, tw: {"left": np.zeros(6)})
    twin.step(10)  # still usable


def test_targets_must_be_finite():
    twin = rtwin.Twin(SCENE)
    before = twin.target("right")
    bad = before.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError, match=r"^position: entry 0 is not finite \(nan\)$"):
        twin.set_target("right", bad)
    with pytest.raises(ValueError, match=r"^velocity: entry 0 is not finite"):
        twin.set_target("right", before, bad)
    with pytest.raises(ValueError, match=r"^joints: entry 0 is not finite"):
        twin.reset("right", bad)
    np.testing.assert_array_equal(twin.target("right"), before)  # unchanged
