"""Every JSON report rtwin writes against its schema (docs/schemas/), the
provenance block of each and the units of its numbers (docs/formats.md,
"Provenance, units and schemas"; the rule: report_units.py): small real
runs of the CLI, the Python module and the batch. The runs are the
smallest the other tests use; each writes its set once."""

import datetime
import hashlib
import json
import os
import re
import subprocess
import sys
import threading
import time

import jsonschema
import pytest
import referencing

import rtwin
import rtwin.batch
from conftest import RTWIN, SOURCE_DIR, TRIAL, load_report, python_env, run_rtwin
from report_units import ambiguous, unitless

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
    "synth-recording-dynamics": (["synth-recording", "--dynamics", "--seed", "2", "--duration", "0.4"],
                                 {"truth.json": "synth-truth-dynamics"}),
    "calibrate-dynamics": (["calibrate", "dynamics", "--data", "@synth-recording-dynamics/recording.csv"],
                           {"report.json": "calibrate-dynamics"}),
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
    # The MuJoCo flex pad's report: `tissue`, `pad` and `reduced_model` instead of the slab's blocks.
    "haptics-multirate-flex": (["haptics", "multirate", "--tissue", "flex", "--cells", "4", "--model-rate", "20",
                                "--duration", "0.2", "--no-plots"],
                               {"report.json": "haptics-multirate", "trace.json": "haptics-multirate-trace"}),
}

# The batch (python -m rtwin.batch), run inline: name -> (arguments after
# `-m rtwin.batch`, {file in --out: schema kind}).
BATCH_CASES = {
    "batch-ports": (["ports", TRIAL, "--elevation-deg", "9", "--azimuth-deg", "0", "--tilt-deg", "0"],
                    {"ports.json": "ports", "placement_best.json": "placement"}),
    # PERR's optimum (SI, teleop design): a feasible point, so best_feasible has one.
    "batch-teleop-sweep": (["teleop-sweep", "--arch", "perr,pff", "--kp", "201.26864783967497", "--kd",
                            "3.4604932319618693", "--kf", "0.7373535597495791", "--alpha", "0.5"],
                           {"sweep.json": "teleop-sweep"}),
    "batch-calibration-mc": (["calibration-mc", "--seeds", "1:2", "--samples", "150"],
                             {"summary.json": "batch-calibration-mc-summary"}),
}

# The served session (`teleop serve` against `teleop master`, both ways
# between the CLI and Python): {file: schema kind}.
SERVE_FILES = {"serve-cli/report.json": "teleop-serve", "master-py/master.json": "teleop-master",
               "serve-py/report.json": "teleop-serve", "master-cli/master.json": "teleop-master"}

# Report kinds whose numbers do not all state their units yet (the rule:
# report_units.py): their unit check is expected to fail (strict: a kind
# that passes must leave this list). Every kind passes now; a new kind that
# cannot yet would be listed here with what is missing. A kind reaches the
# check by being written by a case above.
UNITS_PENDING: dict[str, str] = {}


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
    kinds |= {k for _, files in BATCH_CASES.values() for k in files.values()}
    kinds |= set(SERVE_FILES.values()) | {"render-stats", "provenance", "units"}
    names = {n[:-len(".schema.json")] for n in os.listdir(SCHEMAS) if n.endswith(".schema.json")}
    assert kinds <= names, kinds - names
    for n in names:
        with open(os.path.join(SCHEMAS, f"{n}.schema.json")) as f:
            schema = json.load(f)
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$id"] == f"https://rtwin.invalid/schemas/{n}.schema.json"
        if n not in ("provenance", "units"):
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
    assert not unitless(json.loads((tmp_path / "m" / "report.json").read_text()))  # shard.merged_from too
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


def test_calibration_units_agree(cli_runs):
    """truth.json and the calibration report give each parameter one unit,
    the physical one (a leg offset m, a motor offset rad, a coupling 1)."""
    truth = json.loads((cli_runs["synth-recording"][1] / "truth.json").read_text())
    report = json.loads((cli_runs["calibrate-kinematics"][1] / "report.json").read_text())
    tu, ru = truth["units"], report["units"]
    for name in truth["parameters"]:
        if name != "registration.rotation":
            assert ru[f"parameters.{name}.*"] == tu[f"parameters.{name}"], name
    for name in truth["perturbation_sigma"]:
        assert tu[f"perturbation_sigma.{name}"] in ("m", "rad", "1"), name
    expected = {"offset.leg1": "m", "offset.gross_rotation": "rad", "offset.motor2": "rad",
                "coupling.yaw.motor1": "1", "tool.rx": "rad", "fulcrum.y": "m", "registration.z": "m"}
    for name, unit in expected.items():
        assert tu[f"parameters.{name}"] == unit, name
    assert ru["parameters.registration.rotation.sigma"] == "rad"
    assert tu["perturbation_sigma.registration.rx"] == "rad"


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


def test_batch_provenance(batch_runs):
    """python -m rtwin.batch: its command line and the seeds."""
    cmd, out = batch_runs["batch-calibration-mc"]
    prov = validate(out / "summary.json", "batch-calibration-mc-summary")["provenance"]
    assert prov["command"] == cmd
    assert prov["seeds"] == {"seeds": [1, 2]}
    assert [i["path"] for i in prov["inputs"]] == [os.path.join(rtwin.MJCF_DIR, "rtw_arm.xml")]


@pytest.fixture(scope="module")
def batch_runs(tmp_path_factory):
    """Each batch case run once, inline: name -> (argv, out folder)."""
    root = tmp_path_factory.mktemp("batch")
    runs = {}
    for name, (args, _) in BATCH_CASES.items():
        out = root / name
        cmd = [sys.executable, "-m", "rtwin.batch", *args, "--scheduler", "inline", "--cache",
               str(root / "cache"), "--no-progress", "--out", str(out)]
        r = subprocess.run(cmd, env=python_env(), capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, (name, r.stderr)
        runs[name] = (cmd, out)
    return runs


@pytest.mark.parametrize("name", sorted(BATCH_CASES))
def test_batch_reports_validate(batch_runs, cli_runs, name):
    argv, out = batch_runs[name]
    for file, kind in BATCH_CASES[name][1].items():
        report = validate(out / file, kind)
        assert report["provenance"]["command"] == argv, file
    if name == "batch-ports":
        # The same units as rtwin ports' (one map, rtw::replay::PortsReportUnits).
        cli = json.loads((cli_runs["ports"][1] / "ports.json").read_text())
        assert json.loads((out / "ports.json").read_text())["units"] == cli["units"]
        assert load_report(out / "placement_best.json") == load_report(cli_runs["ports"][1] / "placement_best.json")
    if name == "batch-teleop-sweep":
        # SI gains (kp N/m): PERR's optimum is feasible.
        assert report["units"]["*.gains.kp"] == "N/m"
        assert report["best_feasible"]["perr"]["gains"]["kp"] == 201.26864783967497


def _serve_cli(out):
    p = subprocess.Popen([RTWIN, "teleop", "serve", "--controller", "pff", "--duration", "1", "--listen",
                          "127.0.0.1:0", "--wait", "30", "--no-plots", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stderr.readline()
    m = re.search(r"listening on UDP (127\.0\.0\.1:\d+)", line)
    assert m, line
    return p, m.group(1)


@pytest.fixture(scope="module")
def served(tmp_path_factory, rtwin_exe):
    """`rtwin teleop serve` with rtwin.teleop_master(out=), then
    rtwin.teleop_serve(out=) with `rtwin teleop master --out`, 1 s each:
    (folder, {file: returned dict of the Python call})."""
    root = tmp_path_factory.mktemp("served")
    returned = {}
    p, address = _serve_cli(root / "serve-cli")
    returned["master-py/master.json"] = rtwin.teleop_master("pff", duration=1, server=address,
                                                            out=str(root / "master-py"))
    _, stderr = p.communicate(timeout=60)
    assert p.returncode == 0, stderr
    port = 29395  # below Linux's ephemeral range (32768-60999): no other test's socket gets it
    t = threading.Thread(target=lambda: returned.update({"serve-py/report.json": rtwin.teleop_serve(
        "pff", duration=1, listen=f"127.0.0.1:{port}", wait_s=30, out=str(root / "serve-py"))}))
    t.start()
    # The master starts once the slave listens (its socket in /proc/net/udp:
    # read, not probed, so the test never holds the port itself).
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and t.is_alive():
        with open("/proc/net/udp") as f:
            if any(line.split()[1] == f"0100007F:{port:04X}" for line in f.readlines()[1:]):
                break
        time.sleep(0.05)
    r = run_rtwin("teleop", "master", "--controller", "pff", "--duration", 1, "--server", f"127.0.0.1:{port}",
                  "--out", root / "master-cli", check=False, timeout=60)
    t.join(timeout=60)
    assert r.returncode == 0, r.stderr
    return root, returned


def test_served_reports_validate(served):
    root, returned = served
    for file, kind in SERVE_FILES.items():
        report = validate(root / file, kind)
        if file in returned:  # the Python call returns its file's dict
            assert load_report(root / file) == returned[file], file
    assert validate(root / "serve-cli/report.json", "teleop-serve")["provenance"]["command"][1:3] == \
        ["teleop", "serve"]
    # CLI and Python write the same fields (one C++ function each).
    for a, b in (("serve-cli/report.json", "serve-py/report.json"),
                 ("master-cli/master.json", "master-py/master.json")):
        ra, rb = load_report(root / a), load_report(root / b)
        # stop_reason: only a session that went unstable (a loaded machine).
        assert ra.keys() - {"stop_reason"} == rb.keys() - {"stop_reason"}, (a, b)
        assert ra["units"] == rb["units"], (a, b)


def _unit_cases():
    cases = [(name, file, kind) for name, (_, files) in CLI_CASES.items() for file, kind in files.items()]
    cases += [(name, file, kind) for name, (_, files) in BATCH_CASES.items() for file, kind in files.items()]
    cases += [("served", file, kind) for file, kind in SERVE_FILES.items()]
    return [pytest.param(name, file, kind, id=f"{name}:{file}",
                         marks=[pytest.mark.xfail(strict=True, reason=f"units pending: {UNITS_PENDING[kind]}")]
                         if kind in UNITS_PENDING else [])
            for name, file, kind in cases]


@pytest.mark.parametrize("name,file,kind", _unit_cases())
def test_numbers_state_units(request, name, file, kind):
    """Every number's unit in its key or a units map (report_units.py);
    no value given two units."""
    if name == "served":
        root = request.getfixturevalue("served")[0]
    elif name in BATCH_CASES:
        root = request.getfixturevalue("batch_runs")[name][1]
    else:
        root = request.getfixturevalue("cli_runs")[name][1]
    report = json.loads((root / file).read_text())
    missing = unitless(report)
    assert not missing, f"{kind}: {len(missing)} numbers without a unit, e.g. {missing[:8]}"
    assert not ambiguous(report), ambiguous(report)[:8]


def test_unit_rule():
    """The rule itself on a hand-made report: names, maps, K_units, prose."""
    report = {"t_s": 1.0, "n_trials": 2, "rtt_ms": {"p50": 1.0, "n": 3},
              "units": {"arms.*.d": "m", "x": "1"}, "x": 0.5,
              "arms": {"left": {"d": 0.2, "bad": 1.0}},
              "seg": [{"t0": 1.0, "units": {"t0": "s"}}, {"t0": 2.0}],
              "margin": {"l1": 0.1}, "margin_units": {"l1": "m"},
              "diag": [1.0, 2.0], "diag_units": ["m^2", "N^2"], "short": [1.0, 2.0], "short_units": ["m"],
              "prose": {"k": 3.0, "units": "SI"}, "twice": {"v": 1.0, "units": {"v": "m", "*": "s"}},
              "provenance": {"bytes": 10}, "flag": True,
              "A": [[0.0, 1.0], [-4.0, -0.1]], "A_units": {"rows": ["m/s", "m/s^2"], "columns": ["m", "m/s"]},
              "B": [[1.0], [2.0]], "B_units": {"rows": ["m/s"], "columns": ["m"]}}
    assert unitless(report) == ["/arms/left/bad", "/seg/1/t0", "/short/0", "/short/1", "/prose/k", "/B/0/0",
                                "/B/1/0"]
    assert ambiguous(report) == [("/twice/v", ["m", "s"])]
