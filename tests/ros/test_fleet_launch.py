"""The fleet graph as started: the installed launch file reads FLEET_GRAPH, ``gt-fdi fleet
--print`` gives one FDI process per site in its namespace and the simulator, and ``gt-fdi
fleet`` runs them (every site's decisions arrive) and stops them all on Ctrl-C."""

from __future__ import annotations

import importlib.util
import signal
import sys
from pathlib import Path

from gt_fdi_msgs.msg import FaultIsolationArray
from rclpy.qos import QoSProfile, ReliabilityPolicy

from gt_fdi import ament
from gt_fdi.cli import build_parser
from gt_fdi.commands import fleet as fleet_cmd
from gt_fdi.fleet.spec import load_fleet
from gt_fdi.fleet_graph import FLEET_GRAPH

ROOT = Path(__file__).resolve().parents[2]
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _fleet_file(tmp_path: Path, sites=("east", "west"), duration: int = 300) -> Path:
    text = 'name = "t"\nseed = 3\n'
    for s in sites:
        text += f'[[sites]]\nname = "{s}"\nturbines = 3\nduration = {duration}\n'
    path = tmp_path / "fleet.toml"
    path.write_text(text)
    return path


def test_installed_fleet_launch_file_reads_the_core_description():
    share = ament.package_prefix("gt_fdi_bringup") / "share" / "gt_fdi_bringup"
    spec = importlib.util.spec_from_file_location("fleet_launch", share / "launch"
                                                  / "fleet.launch.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.FLEET_GRAPH is FLEET_GRAPH


def test_print_lists_one_fdi_process_per_site_and_the_simulator(tmp_path, capsys):
    fleet = _fleet_file(tmp_path)
    args = build_parser().parse_args(["fleet", "--fleet", str(fleet), "--print", "--speed", "4"])
    assert fleet_cmd.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    fdi = str(ament.resolve_executable("gt_fleet", "fleet_fdi_node"))
    sim = str(ament.resolve_executable("gt_fleet", "fleet_sim_node"))
    assert [ln.split()[0] for ln in lines] == [fdi, fdi, sim]
    assert "__ns:=/east" in lines[0] and "site:=\"east\"" in lines[0]
    assert "__ns:=/west" in lines[1] and "__ns" not in lines[2]
    assert 'sites:="east,west"' in lines[2] and "speed:=4.0" in lines[2]


def test_fleet_command_runs_every_site_and_stops_them_all(ros, procs, tmp_path):
    fleet = _fleet_file(tmp_path, duration=5000)
    ids = {s.name: [t.id for t in s.turbines] for s in load_fleet(fleet).sites}
    got = {"east": [], "west": []}
    io = ros.node("probe")
    for s in got:
        io.create_subscription(FaultIsolationArray, f"/{s}/fdi/fault_array", got[s].append, QOS)
    p = procs.start([sys.executable, "-m", "gt_fdi.cli", "fleet", "--fleet", fleet,
                     "--speed", "2", "--out", tmp_path / "logs"])
    ok = ros.spin_until(lambda: all(len(v) >= 5 for v in got.values()), timeout=180)
    assert ok, (p.poll(), {s: len(v) for s, v in got.items()},
                "\n".join(f.read_text()[-800:] for f in (tmp_path / "logs").glob("*.log")))
    assert all(list(m.ids) == ids[s] for s, v in got.items() for m in v)
    assert procs.stop(p, signal.SIGINT, timeout=60) == 0
    assert ros.spin_until(lambda: all(io.count_publishers(f"/{s}/fdi/fault_array") == 0
                                      for s in got), timeout=30), "a site process is left"
    logs = sorted(f.name for f in (tmp_path / "logs").glob("*.log"))
    assert logs == ["east.fleet_fdi_node.log", "fleet_sim_node.log", "west.fleet_fdi_node.log"]
