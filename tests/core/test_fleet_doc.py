"""docs/fleet.md against what it describes: the launch-argument table is FLEET_GRAPH's and the
``gt-fdi fleet`` options', the example fleet file is valid, the shipped fleets are as stated, and
the benchmark block is what bench/fleet_doc.py renders from bench/results/fleet.json."""

from __future__ import annotations

import json
import re
import sys
import tomllib
from pathlib import Path

import pytest

from gt_fdi.cli import build_parser
from gt_fdi.fleet.spec import fleet_from_dict, load_fleet
from gt_fdi.fleet_graph import FLEET_GRAPH

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "fleet.md").read_text()
sys.path.insert(0, str(ROOT / "bench"))
import fleet_doc  # noqa: E402


def _rows(name: str) -> list[list[str]]:
    body = re.search(rf"<!-- {name}:begin -->\n(.*?)<!-- {name}:end -->", DOC, re.S).group(1)
    return [[c.strip() for c in line.strip("|").split("|")] for line in body.splitlines()[2:]]


def test_argument_table_is_the_fleet_graphs_and_the_cli_options():
    rows = _rows("fleet-args")
    assert [r[0].strip("`") for r in rows] == [a.name for a in FLEET_GRAPH.arguments]
    for r, a in zip(rows, FLEET_GRAPH.arguments, strict=True):
        if a.default:
            assert r[2] == f"`{a.default}`", a.name
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["fleet"]
    options = {o for act in sub._actions for o in act.option_strings}
    for r in rows:
        assert r[1].strip("`").split()[0] in options, r[1]


def test_example_fleet_file_is_valid_and_the_shipped_fleets_are_as_stated():
    example = re.search(r"```toml\n(.*?)```", DOC, re.S).group(1)
    spec = fleet_from_dict(tomllib.loads(example), base=ROOT / "fleets")
    assert [s.name for s in spec.sites] == ["north", "south"]
    ids = [t.id for t in spec.sites[1].turbines]
    assert (len(ids), ids[0], ids[-1]) == (100, "south-00", "south-99")
    big = load_fleet(ROOT / "fleets" / "fleet_1000.toml")
    assert "four sites × 250" in DOC
    assert [len(s.turbines) for s in big.sites] == [250] * 4
    assert [len(s.turbines) for s in load_fleet(ROOT / "fleets" / "demo.toml").sites] == [2, 4]


def test_benchmark_block_is_rendered_from_the_committed_result():
    if not fleet_doc.RESULT.exists():
        pytest.skip("bench/results/fleet.json not written yet (bench/bench_fleet.py --publish)")
    r = json.loads(fleet_doc.RESULT.read_text())
    assert fleet_doc.block() == fleet_doc.render(r)
    assert r["summary"] == fleet_doc.summary(r)
