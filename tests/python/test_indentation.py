"""rtwin.indent: `rtwin model indent` through the same library call
(experiments/indentation.h): the report and the curve, the CLI's files with
out=, and bad options naming the argument."""

import json
import os

import numpy as np
import pytest

import rtwin
from conftest import load_report, run_rtwin

SCENE = os.path.join(rtwin.MJCF_DIR, "scene.xml")
FAST = dict(max_depth=0.001, speed=0.01)


def test_indent_gives_the_cli_files_and_the_curve(tmp_path, rtwin_exe):
    r = rtwin.indent(scene=SCENE, out=tmp_path / "py", **FAST)
    assert r["young_modulus"] == pytest.approx(6.0e4)
    assert r["thickness"] == pytest.approx(0.010, abs=1e-4)
    assert [row["depth"] for row in r["table"]] == pytest.approx([0.0005, 0.001])
    curve = r["curve"]
    assert set(curve) == {"depth", "force", "bonded_layer", "hertz"}
    assert len(curve["depth"]) > 50
    assert np.all(curve["depth"] > 0) and curve["depth"].max() == pytest.approx(0.001, abs=2e-5)
    assert curve["force"][-1] > 0
    run_rtwin("model", "indent", "--scene", SCENE, "--max-depth", 0.001, "--speed", 0.01,
              "--no-plot", "--out", tmp_path / "cli")
    # The same computation: the CSV byte for byte, the report but for its timing.
    assert ((tmp_path / "py" / "indentation.csv").read_bytes()
            == (tmp_path / "cli" / "indentation.csv").read_bytes())
    py = load_report(tmp_path / "py" / "indentation.json")
    cli = load_report(tmp_path / "cli" / "indentation.json")
    assert py.pop("seconds") > 0 and cli.pop("seconds") > 0
    assert py == cli
    assert {k: v for k, v in r.items() if k not in ("curve", "seconds")} == py


@pytest.mark.parametrize("call, message", [
    (dict(radius=0.5), r"^radius: must be in \(0, 0.05\] m \(got 0.5\)$"),
    (dict(speed=0.0), r"^speed: must be in \(0, 0.1\] m/s"),
    (dict(max_depth=0.02), r"^max_depth: must be in \(0, 0\.0\d+\) m, the tissue's thickness \(got 0.02\)$"),
    (dict(at=[0.07, 0.0]), r"^at: must be within \[-0.06, 0.06\] m"),
    (dict(at=[0.01]), r"^at: expected two values"),
    (dict(radius=1e-4), r"^radius: 0.1 mm is below the tissue's vertex spacing"),
    (dict(radius=0.05, max_depth=0.003), r"^radius: 50 mm with max_depth 3 mm: .*reaches past the tissue's edge"),
])
def test_indent_bad_option_names_the_argument(call, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        rtwin.indent(scene=SCENE, out=tmp_path / "bad", **{**FAST, **call})
    assert not (tmp_path / "bad").exists()
