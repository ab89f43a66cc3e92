"""The fleet graph description: one FDI process per selected site in the site's namespace, then
one simulator for the same sites; launch arguments are checked with a reason naming them; the
``gt-fdi fleet`` options give the same plan as the launch arguments."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from gt_fdi.commands import fleet as fleet_cmd
from gt_fdi.fleet.spec import load_fleet
from gt_fdi.fleet_graph import FLEET_GRAPH
from gt_fdi.graph import GraphArgumentError

ROOT = Path(__file__).resolve().parents[2]
DEMO = str(ROOT / "fleets" / "demo.toml")
BIG = str(ROOT / "fleets" / "fleet_1000.toml")


def _shape(plan) -> list[tuple[str, str]]:
    return [(n.namespace, n.spec.executable) for n in plan]


def test_one_fdi_process_per_site_then_the_simulator():
    plan = FLEET_GRAPH.plan({"fleet": BIG})
    sites = [s.name for s in load_fleet(BIG).sites]
    assert len(sites) == 4
    assert _shape(plan) == [(s, "fleet_fdi_node") for s in sites] + [("", "fleet_sim_node")]
    assert all(n.spec.package == "gt_fleet" for n in plan)
    assert [n.parameters["site"] for n in plan[:-1]] == sites
    assert all(n.parameters["fleet"] == BIG for n in plan)
    assert plan[-1].parameters == {"fleet": BIG, "sites": ",".join(sites), "speed": 1.0}
    assert all(n.parameters["use_sim_time"] is False for n in plan[:-1])


def test_site_selection_and_sides_split_a_fleet_over_hosts():
    south = FLEET_GRAPH.plan({"fleet": DEMO, "sites": "south", "simulator": "false"})
    assert _shape(south) == [("south", "fleet_fdi_node")]
    sim = FLEET_GRAPH.plan({"fleet": DEMO, "fdi": "false", "speed": "10",
                            "use_sim_time": "true"})
    assert _shape(sim) == [("", "fleet_sim_node")]
    assert sim[0].parameters == {"fleet": DEMO, "sites": "north,south", "speed": 10.0,
                                 "publish_clock": True}
    both = FLEET_GRAPH.plan({"fleet": DEMO, "sites": "south, north", "model_dir": "/m",
                             "params_file": "/etc/fleet.yaml"})
    assert _shape(both) == [("north", "fleet_fdi_node"), ("south", "fleet_fdi_node"),
                            ("", "fleet_sim_node")]  # file order, whatever the selection's
    assert both[0].parameters["model_dir"] == "/m"
    assert all(n.params_files == ("/etc/fleet.yaml",) for n in both)


@pytest.mark.parametrize("values, reason", [
    ({}, "launch argument fleet (the fleet file) is required"),
    ({"fleet": DEMO, "sites": "north,east"}, "unknown site(s) east; the fleet file has north, "
                                              "south"),
    ({"fleet": DEMO, "speed": "fast"}, "speed must be a number; got 'fast'"),
    ({"fleet": DEMO, "simulator": "yes"}, "simulator must be one of true, false"),
    ({"fleet": DEMO, "site": "north"}, "unknown launch argument(s) site"),
])
def test_bad_launch_arguments_are_refused_naming_them(values, reason):
    with pytest.raises(GraphArgumentError) as e:
        FLEET_GRAPH.plan(values)
    assert reason in str(e.value)


def _args(**kw) -> argparse.Namespace:
    d = {"fleet": DEMO, "sites": "", "no_simulator": False, "no_fdi": False, "speed": 1.0,
         "sim_time": False, "models": "", "params_file": "", "seconds": 0.0, "out": None,
         "print_only": True}
    d.update(kw)
    return argparse.Namespace(**d)


def test_cli_options_are_the_launch_arguments():
    a = _args(sites="south", no_simulator=True, speed=5.0, sim_time=True)
    assert FLEET_GRAPH.plan(fleet_cmd.launch_values(a)) == FLEET_GRAPH.plan(
        {"fleet": DEMO, "sites": "south", "simulator": "false", "speed": "5.0",
         "use_sim_time": "true"})


def test_cli_refuses_a_bad_fleet_file_or_nothing_to_run(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[[sites]]\nname = "9north"\nturbines = 2\n')
    assert fleet_cmd.main(_args(fleet=str(bad))) == 2
    assert "sites[0].name" in capsys.readouterr().out
    assert fleet_cmd.main(_args(no_simulator=True, no_fdi=True)) == 2
    assert "nothing to start" in capsys.readouterr().out
