"""One graph description: the launch file, ``gt-fdi demo`` and the one-process executable
start the nodes of :data:`gt_fdi.graph.GRAPH` with its parameter file; that file is valid for
every node (rcl parses its ``/**/<node>`` keys, each key is a parameter the node declares)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import signal
import threading
from pathlib import Path

import pytest
import yaml
from gt_fdi_msgs.msg import FaultIsolation, GasTurbineMeasurement
from rclpy.qos import QoSProfile, ReliabilityPolicy

from gt_fdi import FAULT_LABELS, ament, launch
from gt_fdi.commands import demo
from gt_fdi.graph import GRAPH, GraphArgumentError, shipped_params_file

ROOT = Path(__file__).resolve().parents[2]
SOURCE_YAML = ROOT / "gt_fdi_bringup" / "config" / "gt_fdi.yaml"
ARGUMENTS = ["namespace", "use_sim_time", "params_file", "simulator", "scenario", "speed"]


def _launch_module(path: Path):
    spec = importlib.util.spec_from_file_location("gt_fdi_launch", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # launch/launch_ros are imported only when generating
    return mod


def _installed_launch_file() -> Path:
    share = ament.package_prefix("gt_fdi_bringup") / "share" / "gt_fdi_bringup"
    return share / "launch" / "gt_fdi.launch.py"


def test_launch_file_and_demo_use_the_same_graph_object():
    assert _launch_module(_installed_launch_file()).GRAPH is GRAPH
    assert demo.GRAPH is GRAPH
    assert [a.name for a in GRAPH.arguments] == ARGUMENTS
    installed = shipped_params_file()
    assert installed != SOURCE_YAML and installed.read_text() == SOURCE_YAML.read_text()


def test_plan_follows_the_launch_arguments():
    full = GRAPH.plan({"namespace": "turbine_7", "use_sim_time": "true", "speed": "10",
                       "scenario": "/x/f3.toml"})
    assert [n.spec.name for n in full] == ["fdi_classifier_node", "fdi_residual_node",
                                          "gt_sim_node"]
    assert all(n.namespace == "turbine_7" and n.params_files == (str(shipped_params_file()),)
               for n in full)
    fdi, sim = full[:2], full[2]
    assert all(n.parameters == {"use_sim_time": True} for n in fdi)
    assert sim.parameters == {"speed": 10.0, "scenario": "/x/f3.toml", "publish_clock": True}
    plant = GRAPH.plan({"simulator": "false", "params_file": "/etc/gt.yaml"})
    assert [n.spec.name for n in plant] == ["fdi_classifier_node", "fdi_residual_node"]
    assert plant[0].params_files == ("/etc/gt.yaml",)
    for bad in ({"simulator": "maybe"}, {"speed": "fast"}, {"namspace": "x"}):
        with pytest.raises(GraphArgumentError):
            GRAPH.plan(bad)


def test_parameter_file_is_read_by_every_node(ros):
    from fdi_classifier_node.node import FdiClassifierNode
    from fdi_residual_node.node import FdiResidualNode
    from gt_sim_node.node import GtSimNode

    doc = yaml.safe_load(SOURCE_YAML.read_text())
    classes = {"fdi_classifier_node": FdiClassifierNode, "fdi_residual_node": FdiResidualNode,
               "gt_sim_node": GtSimNode}
    assert sorted(doc) == sorted(f"/**/{n.name}" for n in GRAPH.nodes)
    cli = ["--ros-args", "--params-file", str(SOURCE_YAML)]
    for spec in GRAPH.nodes:
        node = ros.add(classes[spec.package](context=ros.context, namespace=ros.ns,
                                             cli_args=cli))
        for key, value in doc[f"/**/{spec.name}"]["ros__parameters"].items():
            assert node.has_parameter(key), f"{spec.name} declares no parameter {key}"
            assert node.get_parameter(key).value == value, (spec.name, key)
    residual = doc["/**/fdi_residual_node"]["ros__parameters"]
    choice = json.loads((ROOT / "docs" / "report_summary.json").read_text())["rule_choice"]
    assert (residual["detect_k"], residual["detect_n"]) == (choice["k"], choice["n"]), \
        "the shipped detection rule is the one the validation runs choose (docs/REPORT.md)"


def test_launch_description_when_launch_ros_is_installed():
    pytest.importorskip("launch_ros", reason="launch_ros is not installed (no Jazzy wheels)")
    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    ld = _launch_module(_installed_launch_file()).generate_launch_description()
    declared = [e for e in ld.entities if isinstance(e, DeclareLaunchArgument)]
    assert [a.name for a in declared] == ARGUMENTS
    ctx = LaunchContext()
    for a in declared:
        a.visit(ctx)
    ctx.launch_configurations.update({"simulator": "false", "namespace": "t7"})
    opaque = next(e for e in ld.entities if isinstance(e, OpaqueFunction))
    nodes = opaque.execute(ctx)
    assert [n.node_package for n in nodes] == ["fdi_classifier_node", "fdi_residual_node"]


def test_one_process_graph_runs_a_scenario_and_exits(ros, procs, tmp_path):
    short = tmp_path / "short.toml"
    short.write_text('name = "short"\nseed = 4\nduration = 150\n[profile]\ntype = "constant"\n'
                     'value = 1.1\n[fault]\ntype = "f2"\ninception = 60\nramp = 20\n')
    io = ros.node("collector")
    got, matched = [], ros.output_matches(io)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    io.create_subscription(FaultIsolation, "fdi/fault", got.append, qos)
    exe = ament.resolve_executable("gt_fdi_bringup", "graph")
    p = procs.start([exe, "--ros-args", "--params-file", SOURCE_YAML, "-r", f"__ns:={ros.ns}",
                     "-p", f"scenario:={short}", "-p", "speed:=10.0", "-p",
                     "exit_on_end:=true", "-p", "wait_for_subscribers:=2"])
    # the simulator holds its first sample for a second gt/measurements subscriber: this
    # node's, made once the classifier reports its fdi/fault publisher matched to this node
    assert ros.spin_until(lambda: matched("fdi_classifier_node", "fdi/fault") >= 1
                          or p.poll() is not None, timeout=120), matched.statuses
    io.create_subscription(GasTurbineMeasurement, "gt/measurements", lambda m: None, qos)
    ros.spin_until(lambda: p.poll() is not None, timeout=180)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    ros.spin_for(0.5)
    assert [m.sample for m in got] == list(range(150)), f"{len(got)} decisions"
    assert "scenario finished after 150 samples" in err
    assert "starting with" not in err, "the simulator gave up waiting for this node"


def test_one_process_graph_without_simulator(ros, procs):
    io = ros.node("probe")
    exe = ament.resolve_executable("gt_fdi_bringup", "graph")
    p = procs.start([exe, "--no-simulator", "--ros-args", "-r", f"__ns:={ros.ns}"])
    assert ros.spin_until(lambda: io.count_publishers("fdi/fault") == 1
                          and io.count_subscribers("gt/measurements") == 1, timeout=120), \
        p.stderr.read() if p.poll() is not None else "not up"
    assert io.count_publishers("gt/measurements") == 0
    assert procs.stop(p, signal.SIGINT) == 0


def _demo_args(scenario: Path, out: Path, models: Path | None = None) -> argparse.Namespace:
    return argparse.Namespace(scenario=str(scenario), speed=10.0, out=str(out), live=False,
                              port=8765, models=None if models is None else str(models))


def test_demo_runs_the_graph_and_summarises_the_bag(tmp_path, capsys):
    short = tmp_path / "short.toml"
    short.write_text('name = "short"\nseed = 4\nduration = 150\n[profile]\ntype = "constant"\n'
                     'value = 1.1\n[fault]\ntype = "f2"\ninception = 60\nramp = 20\n')
    out = tmp_path / "demo"
    assert demo.main(_demo_args(short, out)) == 0, capsys.readouterr().out
    printed = capsys.readouterr().out
    logs = "\n".join(f"{p.name}:\n{p.read_text()[-3000:]}" for p in sorted(out.glob("*.log")))
    assert "did not report matching" not in printed and "did not hold all" not in printed, \
        printed + logs
    rec = (out / "recorder.log").read_text()
    assert all(f"/fdi/{t} reaches its subscribers" in rec for t in ("residuals", "fault")), logs
    assert all(f"/fdi/{t}: 150 messages recorded" in rec for t in ("residuals", "fault")), logs
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fault_injected"] == FAULT_LABELS[2] and summary["inception"] == 60
    assert (summary["measurements"], summary["residuals"], summary["isolations"]) == \
        (150, 150, 150), logs
    assert (out / "plot.png").stat().st_size > 0
    assert {p.name for p in out.glob("*.log")} == \
        {"recorder.log", *(f"{n.name}.log" for n in GRAPH.nodes)}


def test_demo_records_the_decisions_of_a_classifier_that_lags(tmp_path, capsys, monkeypatch):
    """The classifier is paused (SIGSTOP) while the plant runs and resumed 2 s after its end:
    the demo waits for the recorder to hold every decision before it stops the graph. Paused,
    it cannot finish matching its subscription either, so this also fails when the plant
    starts before fdi/residuals has matched the classifier (its residuals are then lost)."""
    real_wait = launch.Graph.wait

    def wait(self, name, timeout, stop=None):
        if name != "gt_sim_node":
            return real_wait(self, name, timeout, stop)
        pid = self.procs["fdi_classifier_node"].popen.pid
        os.killpg(pid, signal.SIGSTOP)
        try:
            return real_wait(self, name, timeout, stop)
        finally:
            threading.Timer(2.0, os.killpg, (pid, signal.SIGCONT)).start()

    monkeypatch.setattr(launch.Graph, "wait", wait)
    short = tmp_path / "short.toml"
    short.write_text('name = "short"\nseed = 4\nduration = 150\n[profile]\ntype = "constant"\n'
                     'value = 1.1\n[fault]\ntype = "f2"\ninception = 60\nramp = 20\n')
    out = tmp_path / "demo"
    assert demo.main(_demo_args(short, out)) == 0, capsys.readouterr().out
    assert "did not hold all" not in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["residuals"], summary["isolations"]) == (150, 150)


def test_demo_stops_at_once_when_an_fdi_node_refuses_to_start(tmp_path, capsys):
    out = tmp_path / "demo"
    missing = tmp_path / "no_models"
    rc = demo.main(_demo_args(ROOT / "scenarios" / "demo_f1.toml", out, missing))
    text = capsys.readouterr().out
    assert rc == 1, text
    # whichever FDI node refused first ends the wait, with its one-line reason
    assert "_node exited with 2" in text and f"{missing}' is not a directory" in text
    assert "the FDI nodes did not come up" in text
    assert not (out / "gt_sim_node.log").exists()  # the plant never started
