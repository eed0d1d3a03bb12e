"""rtwin.render: `rtwin render` through the same library call (media/render.h):
a short clip is a real H.264 file with the frames asked for, and a bad option
raises ValueError naming the argument, writing nothing."""

import json
import os
import shutil
import subprocess

import pytest

import rtwin

SCENE = os.path.join(rtwin.MJCF_DIR, "scene_bimanual.xml")


def test_render_writes_a_short_clip(tmp_path):
    out = tmp_path / "clip.mp4"
    r = rtwin.render(out, scene=SCENE, width=64, height=48, fps=10, duration=0.3)
    assert isinstance(r, rtwin.RenderResult)
    assert r.path == str(out)
    assert (r.frames, r.width, r.height) == (3, 64 + 320, 48)  # the view, the side panel
    assert r.title == "home pose"
    assert r.total_seconds > 0
    assert out.stat().st_size > 0
    if shutil.which("ffprobe") is None:
        pytest.skip("no ffprobe to count the frames")
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries",
         "stream=codec_name,nb_read_frames,width,height", "-of", "json", str(out)],
        capture_output=True, text=True, check=True)
    stream = json.loads(probe.stdout)["streams"][0]
    assert stream["codec_name"] == "h264"
    assert int(stream["nb_read_frames"]) == r.frames
    assert (stream["width"], stream["height"]) == (64 + 320, 48)


def test_render_still_of_a_joint_trajectory(tmp_path):
    joints = tmp_path / "joints.csv"
    joints.write_text("t,arm,l1,l2,l3,t6,m5,m6,grip\n"
                      "0,left,0.40,0.40,0.40,0,0.2,0,0\n"
                      "0.2,left,0.41,0.39,0.40,0.3,0.5,0.2,0.006\n")
    out = tmp_path / "still.png"
    r = rtwin.render(out, scene=SCENE, joints=joints, camera="overview", width=48, height=32)
    assert (r.frames, r.width, r.height) == (1, 48 + 320, 32)
    assert r.title == "simulation joints"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("call, message", [
    (dict(width=8), r"^width: must be in \[16, 4096\] \(got 8\)$"),
    (dict(fps=500.0), r"^fps: must be in \[1, 240\]"),
    (dict(quality="best"), r"^quality 'best': expected fast or full$"),
    (dict(joints="j.csv", replay="folder"), r"^joints: not with a replay folder"),
])
def test_render_bad_option_names_the_argument(call, message, tmp_path):
    out = tmp_path / "bad.mp4"
    with pytest.raises(ValueError, match=message):
        rtwin.render(out, scene=SCENE, **call)
    assert not out.exists()
    with pytest.raises(ValueError, match=r"^out: give a .mp4 or .png file"):
        rtwin.render(tmp_path / "bad.avi", scene=SCENE)


def test_render_threads_and_trial_are_keywords(tmp_path):
    out = tmp_path / "one.png"
    r = rtwin.render(out, scene=SCENE, width=48, height=32, threads=1, quality="full")
    assert r.threads == 1
    with pytest.raises(ValueError, match=r"^threads: must be in \[0, 64\]"):
        rtwin.render(out, scene=SCENE, threads=65)
    with pytest.raises(ValueError, match=r"^trial: picks a trial of a replay folder"):
        rtwin.render(out, scene=SCENE, trial="a")


def test_workspace_still(tmp_path):
    out = tmp_path / "ws.png"
    r = rtwin.workspace(out, scene=SCENE, samples=5, width=96, height=72)
    assert r.points > 10 and r.frames == 1 and out.exists()
    with pytest.raises(ValueError, match=r"^samples: must be in \[4, 60\]"):
        rtwin.workspace(out, scene=SCENE, samples=3)
