"""gt-fdi reproduce: same inputs, same numbers; models/ untouched; the report's content."""

from __future__ import annotations

import hashlib
import json

import pytest

from gt_fdi.cli import main
from gt_fdi.paths import models_dir
from gt_fdi.report import PAPER_TABLE4, PAPER_TABLE6, strip_timing, suite_paths


def _digest_models() -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(models_dir().iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    before = _digest_models()
    outs = []
    for i in range(2):
        d = tmp_path_factory.mktemp(f"rep{i}")
        rc = main(["reproduce", "--quick", "--out", str(d / "REPORT.md"), "--json",
                   str(d / "r.json"), "--quiet"])
        assert rc == 0
        outs.append(d)
    return outs, before


def test_rerun_gives_identical_tables_and_json(two_runs):
    (a, b), _ = two_runs
    ja, jb = (json.loads((d / "r.json").read_text()) for d in (a, b))
    assert ja == jb
    ra, rb = ((d / "REPORT.md").read_text() for d in (a, b))
    assert strip_timing(ra) == strip_timing(rb)
    assert "Wall time" in ra and "Wall time" not in strip_timing(ra)


def test_reproduce_never_touches_the_shipped_models(two_runs):
    _, before = two_runs
    assert _digest_models() == before


def test_report_holds_every_table_the_paper_beside_and_the_suite(two_runs):
    (a, _), _ = two_runs
    text = (a / "REPORT.md").read_text()
    for title in ("Headline", "Table 1", "Table 2", "Table 3", "Table 4", "Table 5",
                  "Table 6", "agrees with the paper"):
        assert title in text, title
    # the paper's numbers are printed beside ours
    for _, delay, far, tdr in PAPER_TABLE4.values():
        assert f"{delay} / — / {far:.2f} / {tdr:.2f}" in text
    assert "69.3 / 9.9 / 0 / 20.79" in text and f"{PAPER_TABLE6[3][3]:g}" in text
    # the suite, its seeds and the fault sizes are written next to the tables
    assert text.count("*Suite nominal faults + fault-free:") >= 3
    assert "sizes 0.33 × nominal" in text and "seeds 37" in text
    data = json.loads((a / "r.json").read_text())
    names = {r["scenario"] for r in data["suites"]["nominal"]["scenarios"]}
    assert names == {p.stem for p in suite_paths("quick")["nominal"]}
    # figures were written beside the report and are referenced by it
    figs = sorted((a / "figures").glob("report_*.png"))
    assert len(figs) >= 8
    for f in figs:
        assert f"figures/{f.name}" in text
        assert f.stat().st_size < 150_000


def test_reproduce_refuses_contradictory_options(capsys):
    assert main(["reproduce", "--shipped", "--write-models", "--tiny"]) == 2
    assert "exclude" in capsys.readouterr().err
