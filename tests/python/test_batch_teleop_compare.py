"""python -m rtwin.batch teleop-compare: the palpation study in cached tasks
(one per run (subject, sample, trial), every controller in it) on a local
Dask cluster and inline; the merged report equals the one-command report
of the same options (apart from provenance and timings), with the same
statistics block and plots; a resumed study recomputes only the missing and
damaged entries; a larger study reuses a smaller one's runs; bad options
fail before any work, writing nothing. 1-s trials keep the file fast."""

import json
import os
import subprocess
import sys

import pytest

import rtwin
import rtwin.batch
from conftest import load_report, python_env, without_compare_timings

STUDY = dict(controllers="perr,kff", samples="12", trials=2, seed=7, duration=1.0)


@pytest.fixture(scope="module")
def one_command(tmp_path_factory):
    """rtwin.teleop_compare of STUDY on one thread (the batch's tasks run on
    one), its set written."""
    out = tmp_path_factory.mktemp("one") / "study"
    report = rtwin.teleop_compare(**STUDY, jobs=1, out=out)
    return report, out


def test_local_cluster_equals_the_one_command(tmp_path, one_command):
    report, one_out = one_command
    r = rtwin.batch.teleop_compare(tmp_path / "out", workers=2, cache=tmp_path / "cache",
                                   progress=False, **STUDY)
    assert (r["computed"], r["cached"], r["recomputed"]) == (2, 0, 0)
    written = load_report(tmp_path / "out" / "report.json")
    assert without_compare_timings(written) == without_compare_timings(r["report"])
    assert without_compare_timings(r["report"]) == without_compare_timings(report)
    # The statistics block is the study's (not skipped), the plots are there.
    assert r["report"]["statistics"]["runs"] == 4
    assert sorted(os.listdir(tmp_path / "out")) == sorted(os.listdir(one_out))
    for name in ("psychometric.png", "paired.png"):
        assert os.path.getsize(tmp_path / "out" / name) > 1000, name
    prov = json.loads((tmp_path / "out" / "report.json").read_text())["provenance"]
    assert prov["command"] == ["rtwin.batch teleop-compare"]
    assert prov["seeds"] == {"seed": 7}
    # The report's cpu_s is its parts'; the runs' own times are kept.
    parts = [json.loads(open(p).read()) for p in r["parts"]]
    assert r["report"]["cpu_s"] == pytest.approx(sum(p["cpu_s"] for p in parts))
    assert all(run["cpu_s"] > 0 for c in r["report"]["controllers"].values() for run in c["runs"])


def test_resume_recomputes_only_missing_and_damaged_entries(tmp_path, one_command, capfd):
    report, _ = one_command
    cache = tmp_path / "cache"
    first = rtwin.batch.teleop_compare(tmp_path / "a", scheduler="inline", cache=cache,
                                       progress=False, **STUDY)
    assert (first["computed"], first["cached"]) == (2, 0)
    # As if interrupted: one entry lost, and a larger study (3 trials) asked
    # for; a run of the first is damaged too.
    os.unlink(first["parts"][0])
    os.unlink(first["parts"][0] + rtwin.batch.FILE_MANIFEST)
    with open(first["parts"][1], "r+") as f:
        f.seek(10)
        f.write("X")
    capfd.readouterr()
    again = rtwin.batch.teleop_compare(tmp_path / "b", scheduler="inline", cache=cache,
                                       progress=False, **dict(STUDY, trials=3))
    assert (again["computed"], again["cached"], again["recomputed"]) == (3, 0, 1)
    assert "is damaged" in capfd.readouterr().err
    assert again["parts"][:2] == first["parts"]
    # The first two trials of the larger study are the smaller study's runs.
    small = without_compare_timings(report)["controllers"]["perr"]["runs"]
    large = without_compare_timings(again["report"])["controllers"]["perr"]["runs"]
    assert large[:2] == small and large[2]["trial"] == 2
    # Nothing left to do: all from the cache, the same report.
    third = rtwin.batch.teleop_compare(tmp_path / "b", scheduler="inline", cache=cache,
                                       progress=False, **dict(STUDY, trials=3))
    assert (third["computed"], third["cached"]) == (0, 3)
    assert without_compare_timings(third["report"]) == without_compare_timings(again["report"])


def test_another_option_is_another_entry(tmp_path):
    cache = tmp_path / "cache"
    a = rtwin.batch.teleop_compare(tmp_path / "a", scheduler="inline", cache=cache, progress=False,
                                   plots=False, **dict(STUDY, trials=1))
    b = rtwin.batch.teleop_compare(tmp_path / "b", scheduler="inline", cache=cache, progress=False,
                                   plots=False, **dict(STUDY, trials=1, seed=8))
    assert (a["computed"], b["computed"]) == (1, 1)
    assert a["parts"] != b["parts"]
    assert a["report"]["statistics"] == {"skipped": "--no-plots"}
    runs_a = a["report"]["controllers"]["kff"]["runs"]
    runs_b = b["report"]["controllers"]["kff"]["runs"]
    assert runs_a[0]["seed"] != runs_b[0]["seed"]


@pytest.mark.parametrize("options, message", [
    (dict(trials=0), "trials: must be in [1, 1000]"),
    (dict(controllers="perr,perr"), "controllers: 'perr' given twice"),
    (dict(samples="9"), "samples: unknown sample '9' (8, 10, 12, 14: rod depth in mm)"),
    (dict(task="poke"), "task: unknown task 'poke' (scan, tap)"),
    (dict(duration=0.5), "duration: must be in [1, 60] s (got 0.5)"),
])
def test_bad_options_fail_before_any_work(tmp_path, options, message):
    with pytest.raises(ValueError) as e:
        rtwin.batch.teleop_compare(tmp_path / "out", scheduler="inline", cache=tmp_path / "cache",
                                   progress=False, **dict(STUDY, **options))
    assert str(e.value) == message
    assert not os.path.exists(tmp_path / "out") and not os.path.exists(tmp_path / "cache")
    with pytest.raises(TypeError, match="unknown options"):
        rtwin.batch.teleop_compare(tmp_path / "out", jobs=2)


def test_command_line(tmp_path):
    cmd = [sys.executable, "-m", "rtwin.batch", "teleop-compare", "--controllers", "probe",
           "--samples", "8", "--trials", "1", "--seed", "3", "--duration", "1", "--no-plots",
           "--scheduler", "inline", "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / "out")]
    r = subprocess.run(cmd, env=python_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "percent correct" in r.stdout and "1 tasks computed, 0 from the cache" in r.stdout
    assert "[batch] teleop-compare [" in r.stderr  # the progress bar
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["provenance"]["command"] == cmd
    assert report["controllers"]["probe"]["samples"]["8"]["trials"] == 1
    bad = subprocess.run(cmd[:-2] + ["--trials", "0", "--out", str(tmp_path / "bad")], env=python_env(),
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines()[-1] == "rtwin.batch: error: trials: must be in [1, 1000]"
    assert not os.path.exists(tmp_path / "bad")
