"""Every JSON report rtwin writes against its schema (docs/schemas/), and
the provenance block of each (docs/formats.md, "Provenance, units and
schemas"): small real runs of the CLI, the Python module and the batch.
The runs are the smallest the other tests use; each writes its set once."""

import datetime
import hashlib
import json
import os
import re
import subprocess
import sys

import jsonschema
import pytest
import referencing

import rtwin
import rtwin.batch
from conftest import RTWIN, SOURCE_DIR, TRIAL, python_env, run_rtwin

SCHEMAS = os.path.join(SOURCE_DIR, "docs", "schemas")
PHANTOM = os.path.join(SOURCE_DIR, "data", "phantom", "EF10_50T", "EF10_50T_A1.csv")
SLAB = ["--mesh", "6x6", "--width", "0.05"]

# name: (arguments after `rtwin`, {file in --out: schema kind}); the output
# set goes to <tmp>/<name>; "@NAME" in an argument is the output folder of
# the case NAME run before.
CLI_CASES = {
    "replay": (["replay", TRIAL, "--no-plots"], {"report.json": "replay-report"}),
    "ports": (["ports", TRIAL, "--elevation-deg", "9", "--azimuth-deg", "0", "--tilt-deg", "0",
               "--no-plots"],
              {"ports.json": "ports", "placement_best.json": "placement"}),
    "synth-recording": (["synth-recording", "--seed", "2", "--samples", "40"], {"truth.json": "synth-truth"}),
    "calibrate-kinematics": (["calibrate", "kinematics", "--data", "@synth-recording/recording.csv"],
                             {"report.json": "calibrate-kinematics"}),
    "calibrate-tissue": (["calibrate", "tissue", "--curve", PHANTOM, "--no-plot"],
                         {"report.json": "calibrate-tissue", "curves.json": "tissue-curves"}),
    "indent": (["model", "indent", "--max-depth", "0.002", "--speed", "0.004", "--no-plot"],
               {"indentation.json": "indentation"}),
    "teleop-design": (["teleop", "design", "--no-plots"], {"design.json": "teleop-design"}),
    "teleop-alpha-curve": (["teleop", "alpha-curve", "--points", "2", "--no-plots"], {"alpha_curve.json": "teleop-alpha-curve"}),
    "teleop-kalman": (["teleop", "kalman", "--no-plots"], {"kalman.json": "teleop-kalman"}),
    "haptics-paradigms": (["haptics", "paradigms", "--sweep", "--duration", "2", "--no-plots"],
                          {"report.json": "haptics-paradigms", "trace.json": "haptics-paradigms-trace",
                           "sweep.json": "haptics-sweep"}),
    "haptics-reduce": (["haptics", "reduce", *SLAB, "--order", "12", "--no-plots"],
                       {"report.json": "haptics-reduce", "full.json": "haptics-system",
                        "reduced.json": "haptics-system", "bode.json": "haptics-bode",
                        "states.json": "haptics-states"}),
    "haptics-local": (["haptics", "local", *SLAB, "--no-plots"],
                      {"report.json": "haptics-local", "bode.json": "haptics-bode",
                       "chain_bode.json": "haptics-bode", "scaling.json": "haptics-scaling",
                       "local_fixed.json": "haptics-local-design", "local_scaled.json": "haptics-local-design"}),
    "teleop-run": (["teleop", "run", "--controller", "perr", "--sample", "12", "--seed", "3", "--duration", "1",
                    "--no-plots"], {"report.json": "teleop-run"}),
    # With its statistics block and plots (scripts/plot_teleop_study.py).
    "teleop-compare": (["teleop", "compare", "--controllers", "perr,probe", "--samples", "8", "--trials", "2",
                        "--subjects", "2", "--duration", "1"], {"report.json": "teleop-compare"}),
    "haptics-teleop": (["haptics", "multirate", "--teleop", "probe", "--model-rate", "50", "--paradigm", "zoh",
                        "--duration", "1", "--no-plots"], {"report.json": "haptics-teleop"}),
    "haptics-multirate": (["haptics", "multirate", *SLAB, "--model-rate", "20", "--duration", "0.5",
                           "--no-plots"],
                          {"report.json": "haptics-multirate", "trace.json": "haptics-multirate-trace"}),
}


def schema_registry():
    resources = []
    for name in sorted(os.listdir(SCHEMAS)):
        with open(os.path.join(SCHEMAS, name)) as f:
            schema = json.load(f)
        resources.append((schema["$id"], referencing.Resource.from_contents(schema)))
    return referencing.Registry().with_resources(resources)


REGISTRY = schema_registry()


def validate(path, kind):
    with open(path) as f:
        report = json.load(f)
    schema = REGISTRY.contents(f"https://rtwin.invalid/schemas/{kind}.schema.json")
    jsonschema.Draft202012Validator(schema, registry=REGISTRY).validate(report)
    return report


def sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory):
    """Each CLI case run once: name -> (argv, out folder)."""
    root = tmp_path_factory.mktemp("reports")
    runs = {}
    for name, (args, _) in CLI_CASES.items():
        out = root / name
        args = [re.sub(r"^@([\w-]+)", lambda m: str(root / m.group(1)), str(a)) for a in args]
        r = run_rtwin(*args, "--out", out, check=False)
        # exit 3: the fit is not usable, its report written all the same.
        assert r.returncode in (0, 3) and (out / ".rtwin-output").exists(), (name, r.stderr)
        runs[name] = ([RTWIN, *args, "--out", str(out)], out)
    return runs


def test_schemas_are_valid_and_every_kind_has_one():
    kinds = {k for _, files in CLI_CASES.values() for k in files.values()}
    kinds |= {"render-stats", "batch-calibration-mc-summary", "provenance"}
    names = {n[:-len(".schema.json")] for n in os.listdir(SCHEMAS) if n.endswith(".schema.json")}
    assert kinds <= names, kinds - names
    for n in names:
        with open(os.path.join(SCHEMAS, f"{n}.schema.json")) as f:
            schema = json.load(f)
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$id"] == f"https://rtwin.invalid/schemas/{n}.schema.json"
        if n != "provenance":
            assert "provenance" in schema["required"], n


@pytest.mark.parametrize("name", sorted(CLI_CASES))
def test_cli_reports_validate(cli_runs, name):
    argv, out = cli_runs[name]
    for file, kind in CLI_CASES[name][1].items():
        report = validate(out / file, kind)
        assert report["provenance"]["command"] == argv, file


def check_started(prov, before):
    t = datetime.datetime.strptime(prov["started_utc"], "%Y-%m-%dT%H:%M:%S.%fZ")
    t = t.replace(tzinfo=datetime.timezone.utc)
    assert before - datetime.timedelta(seconds=1) <= t <= datetime.datetime.now(datetime.timezone.utc)


def test_cli_provenance(tmp_path):
    """The inputs' SHA-256 computed here, the seed, the version, git describe
    of this checkout, the start time."""
    before = datetime.datetime.now(datetime.timezone.utc)
    run_rtwin("synth-trial", "--seed", 4, "--duration", 30, "--rate", 20, "--out", tmp_path / "t.csv")
    run_rtwin("replay", tmp_path / "t.csv", "--no-plots", "--out", tmp_path / "r")
    prov = validate(tmp_path / "r" / "report.json", "replay-report")["provenance"]
    assert prov["inputs"] == [{"path": str(tmp_path / "t.csv"), "bytes": os.path.getsize(tmp_path / "t.csv"),
                               "sha256": sha256(tmp_path / "t.csv")}]
    assert prov["seeds"] == {}  # replay has no seed option
    assert prov["rtwin_version"] == rtwin.__version__
    if os.path.exists(os.path.join(SOURCE_DIR, ".git")):
        assert re.fullmatch(r"[0-9A-Za-z._/-]+", prov["git_describe"]), prov["git_describe"]
    check_started(prov, before)
    # A folder input (the shard folder of replay-merge) lists its files, and
    # the merged report its own provenance, not the shard's.
    run_rtwin("replay-merge", tmp_path / "r", "--no-plots", "--out", tmp_path / "m")
    merged = validate(tmp_path / "m" / "report.json", "replay-report")["provenance"]
    assert merged["command"][1] == "replay-merge"
    listed = {i["path"]: i["sha256"] for i in merged["inputs"]}
    for f in ("report.json", "joints_left.csv", "joints_right.csv"):
        p = tmp_path / "r" / f
        if p.exists():
            assert listed[str(p)] == sha256(p), f
    # A seed option not given: its default.
    run_rtwin("synth-recording", "--seed", 3, "--samples", 40, "--out", tmp_path / "s")
    assert validate(tmp_path / "s" / "truth.json", "synth-truth")["provenance"]["seeds"] == {"seed": 3}


def test_units_are_stated(cli_runs, tmp_path):
    """Replay's segments and margins carry units; the sim block a map."""
    report = json.loads((cli_runs["replay"][1] / "report.json").read_text())
    for arm in report["arms"].values():
        if "min_margin" in arm:
            assert arm["min_margin_units"]["l1"] == "m" and arm["min_margin_units"]["t6"] == "rad"
    segments = [s for t in report["trials"] for a in t["arms"].values()
                for key in ("violations", "singular_segments", "unreachable_segments", "discontinuities",
                            "idle_segments") for s in a.get(key, [])]
    assert segments, "the trial has no segment to check"
    for s in segments:
        assert s["units"]["t_start"] == "s" and s["units"]["t_end"] == "s"
        if s["margin"] is not None:
            assert s["units"]["margin"] in ("m", "rad")


def test_render_stats(tmp_path):
    run_rtwin("render", "--width", 64, "--height", 48, "--duration", 0.1, "--stats", tmp_path / "s.json",
              "--out", tmp_path / "v.mp4")
    prov = validate(tmp_path / "s.json", "render-stats")["provenance"]
    assert prov["command"][1] == "render"


def test_batch_teleop_compare_report(tmp_path):
    """python -m rtwin.batch teleop-compare writes the report of teleop compare
    (the same schema), with its own provenance; a report without its
    statistics block does not validate."""
    r = rtwin.batch.teleop_compare(tmp_path / "study", scheduler="inline", cache=tmp_path / "cache",
                                   progress=False, plots=False, controllers="kff", samples="10", trials=1,
                                   duration=1.0)
    report = validate(tmp_path / "study" / "report.json", "teleop-compare")
    assert report["provenance"]["command"] == ["rtwin.batch teleop-compare"]
    assert report["statistics"] == {"skipped": "--no-plots"} == r["report"]["statistics"]
    del report["statistics"]
    schema = REGISTRY.contents("https://rtwin.invalid/schemas/teleop-compare.schema.json")
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.Draft202012Validator(schema, registry=REGISTRY).validate(report)


def test_python_provenance(tmp_path):
    """From Python: the call, its inputs and seeds; the report file validates."""
    before = datetime.datetime.now(datetime.timezone.utc)
    rtwin.synth_recording(tmp_path / "py", 5, samples=40)
    prov = validate(tmp_path / "py" / "truth.json", "synth-truth")["provenance"]
    assert prov["command"] == [f"rtwin.synth_recording({tmp_path / 'py'!r}, 5, samples=40)"]
    assert prov["seeds"] == {"seed": 5}
    check_started(prov, before)
    report = rtwin.calibrate_tissue(PHANTOM, out=tmp_path / "tissue", plot=False)
    prov = validate(tmp_path / "tissue" / "report.json", "calibrate-tissue")["provenance"]
    assert prov["inputs"] == [{"path": PHANTOM, "bytes": os.path.getsize(PHANTOM), "sha256": sha256(PHANTOM)}]
    assert "provenance" not in report
    run = rtwin.replay([TRIAL])
    run.write(tmp_path / "replay")
    prov = validate(tmp_path / "replay" / "report.json", "replay-report")["provenance"]
    assert [i["sha256"] for i in prov["inputs"]] == [sha256(TRIAL)]
    assert prov["command"][0].startswith("rtwin.replay(...).write(")


def test_batch_provenance(tmp_path):
    """python -m rtwin.batch: its command line and the seeds."""
    cmd = [sys.executable, "-m", "rtwin.batch", "calibration-mc", "--seeds", "1:2", "--samples", "150",
           "--scheduler", "inline", "--cache", str(tmp_path / "cache"), "--no-progress", "--out",
           str(tmp_path / "mc")]
    r = subprocess.run(cmd, env=python_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    prov = validate(tmp_path / "mc" / "summary.json", "batch-calibration-mc-summary")["provenance"]
    assert prov["command"] == cmd
    assert prov["seeds"] == {"seeds": [1, 2]}
    assert [i["path"] for i in prov["inputs"]] == [os.path.join(rtwin.MJCF_DIR, "rtw_arm.xml")]
