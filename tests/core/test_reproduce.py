"""gt-fdi reproduce: same inputs, same numbers; models/ untouched; the report's content."""

from __future__ import annotations

import hashlib
import json
import shutil

import pytest

from gt_fdi.cli import main
from gt_fdi.paths import models_dir
from gt_fdi.report import (
    PAPER_TABLE4,
    PAPER_TABLE6,
    compare_model_dirs,
    strip_timing,
    suite_paths,
)


def _digest_models() -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(models_dir().iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    before = _digest_models()
    outs = []
    for i in range(2):
        d = tmp_path_factory.mktemp(f"rep{i}")
        rc = main(["reproduce", "--tiny", "--out", str(d / "REPORT.md"), "--json",
                   str(d / "r.json"), "--quiet"])
        assert rc == 0
        outs.append(d)
    return outs, before


#: two tiny reproductions (training, calibration, every suite: the whole pipeline of a full
#: or quick one, on fewer and shorter runs) on two shared cores
TWO_RUNS = pytest.mark.timeout(900)


@TWO_RUNS
def test_rerun_gives_identical_tables_and_json(two_runs):
    (a, b), _ = two_runs
    ja, jb = (json.loads((d / "r.json").read_text()) for d in (a, b))
    assert ja == jb
    ra, rb = ((d / "REPORT.md").read_text() for d in (a, b))
    assert strip_timing(ra) == strip_timing(rb)
    assert "Wall time" in ra and "Wall time" not in strip_timing(ra)


@TWO_RUNS
def test_reproduce_never_touches_the_shipped_models(two_runs):
    _, before = two_runs
    assert _digest_models() == before


@TWO_RUNS
def test_report_holds_every_table_the_paper_beside_and_the_suite(two_runs):
    (a, _), _ = two_runs
    text = (a / "REPORT.md").read_text()
    for title in ("Headline", "Table 1", "Table 2", "Table 3", "Table 4", "Table 5",
                  "Table 6", "agrees with the paper", "Operator view", "Long fault-free suite",
                  "Oracle reference at matched false-alarm rate", "matched 1 % per-sample FAR",
                  "What the isolator publishes during false alarms", "persistence rules",
                  "Closing note"):
        assert title in text, title
    # every delay statistic says how many runs never confirmed
    assert text.count("(missed ") >= 20
    # the tiny models are not the shipped (full) ones: the check compares and says so
    assert "The retrained models differ from the shipped `models/`" in text
    # the paper's numbers are printed beside ours
    for _, delay, far, tdr in PAPER_TABLE4.values():
        assert f"{delay} / — / {far:.2f} / {tdr:.2f}" in text
    assert "69.3 / 9.9 / 0 / 20.79" in text and f"{PAPER_TABLE6[3][3]:g}" in text
    # the suite, its seeds and the fault sizes are written next to the tables
    assert text.count("*Suite nominal faults + fault-free:") >= 3
    assert "sizes 0.33 × nominal" in text and "seeds 37" in text
    data = json.loads((a / "r.json").read_text())
    names = {r["scenario"] for r in data["suites"]["nominal"]["scenarios"]}
    assert names == {p.stem for p in suite_paths("tiny")["nominal"]}
    assert data["identical_to_shipped"] is False
    assert "residual_bank.json" in data["comparison"]["differences"]
    # calibration on validation runs only, and the rule chosen there
    val = data["suites"]["nominal"]["validation"]["runs"]
    assert val and all(v.startswith("val_ff_") for v in val)
    assert {"k", "n", "candidates"} <= set(data["rule_choice"])
    assert all(n.startswith("val_") for n in data["rule_choice"]["validation_fault_runs"])
    assert "3/5" in data["suites_by_rule"]
    # the summary the README quotes is written beside the report
    summ = json.loads((a / "report_summary.json").read_text())
    assert summ["mlp"]["1/1"]["long"]["runs"] == 2
    # figures were written beside the report and are referenced by it
    figs = sorted((a / "figures").glob("report_*.png"))
    assert len(figs) >= 8
    for f in figs:
        assert f"figures/{f.name}" in text
        assert f.stat().st_size < 150_000


@pytest.mark.parametrize("level", ["quick", "full"])
def test_every_suite_file_of_the_larger_levels_loads(level):
    """The quick and full reproductions run the same pipeline as the tiny one above, on these
    files: each one exists and is a valid scenario."""
    from gt_fdi.scenario import load_scenario

    suites = suite_paths(level)
    assert len(suites["nominal"]) > 5 and suites["small"]
    for path in suites["nominal"] + suites["small"]:
        assert load_scenario(path).duration > 0, path


def test_model_comparison_covers_weights_and_metadata(tmp_path):
    shipped = models_dir()
    copy = tmp_path / "models"
    shutil.copytree(shipped, copy)
    assert compare_model_dirs(copy, shipped)["identical"]

    def edit(name, change):
        p = copy / name
        meta = json.loads(p.read_text())
        change(meta)
        p.write_text(json.dumps(meta))

    # creation time and library versions change between identical trainings: ignored
    edit("residual_bank.json", lambda m: m.update(created_utc="2000-01-01T00:00:00+00:00"))
    edit("classifier.json", lambda m: m["versions"].update(torch="0"))
    assert compare_model_dirs(copy, shipped)["identical"]
    # a threshold, the default mode, the classifier's residual statistics: each detected
    edit("residual_bank.json",
         lambda m: m["extra"]["thresholds"]["free_run"]["sigma"].__setitem__(1, 9.0))
    edit("arx_bank.json", lambda m: m["extra"].update(default_mode="one_step"))
    edit("classifier.json", lambda m: m["residual_stats"]["mu"].__setitem__(0, 1.0))
    c = compare_model_dirs(copy, shipped)
    assert not c["identical"]
    assert c["differences"]["residual_bank.json"] == ["extra.thresholds.free_run.sigma[1]"]
    assert c["differences"]["arx_bank.json"] == ["extra.default_mode"]
    assert c["differences"]["classifier.json"] == ["residual_stats.mu[0]"]
    assert c["files"]["residual_bank.pt"] and c["files"]["classifier.npz"]
    # a weight file that differs by one byte
    shutil.copytree(shipped, tmp_path / "m2")
    w = tmp_path / "m2" / "classifier.npz"
    b = bytearray(w.read_bytes())
    b[-1] ^= 1
    w.write_bytes(bytes(b))
    c = compare_model_dirs(tmp_path / "m2", shipped)
    assert not c["identical"] and not c["files"]["classifier.npz"]


def test_reproduce_refuses_contradictory_options(capsys):
    assert main(["reproduce", "--shipped", "--write-models", "--tiny"]) == 2
    assert "exclude" in capsys.readouterr().err
