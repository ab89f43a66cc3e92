"""The graph split across two hosts: the simulator in one network namespace, the FDI nodes in
another, joined by a veth pair (private addresses, UDP multicast discovery with
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, UDP transport only). Every decision arrives, equal
to the offline computation for the same measurements, and the namespaces, the veth pair and
every process are gone afterwards, also when the test fails. Needs root (CI runs as root).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from gt_fdi import ament
from gt_fdi.plant import simulate
from gt_fdi.scenario import load_scenario

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from netns import PREFIX, TwoHosts, clean_stale, namespaces  # noqa: E402

COLLECTOR = HERE / "topic_collector.py"

pytestmark = [pytest.mark.ros, pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which("ip") is None,
    reason="creating network namespaces needs root and iproute2 (ip)")]

#: the fleet simulator's settings for a test run: end with the run, start once the FDI listens
FLEET_SIM_RUN = {"exit_on_end": True, "wait_for_subscribers": 1}
SHORT_F2 = ('name = "two_hosts"\nseed = 4\nduration = {n}\n[profile]\ntype = "constant"\n'
            'value = 1.1\n[fault]\ntype = "f2"\ninception = 60\nramp = 20\n')


def _wait_log(log: Path, text: str, timeout: float, procs) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text(errors="replace"):
            return True
        if any(p.poll() is not None for p in procs):
            return False
        time.sleep(0.1)
    return False


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _tails(hosts: TwoHosts) -> str:
    return "\n".join(f"--- {name} (exit {p.poll()}):\n" + log.read_text(errors="replace")[-1500:]
                     for name, p, log in hosts.procs)


def _expect_exit(p: subprocess.Popen, name: str, hosts: TwoHosts, timeout: float = 60.0) -> None:
    """``p`` (started with ``exit_on_end``) ends by itself with status 0. If it is still running
    after ``timeout`` s its Python stacks (SIGUSR1, see gt_fdi_ros.runner) and log go into a
    warning and the namespaces' clean-up stops it: the decisions, this test's subject, have
    already been checked, and the simulator's own exit is tested in test_sim_node."""
    try:
        assert p.wait(timeout=timeout) == 0, _tails(hosts)
    except subprocess.TimeoutExpired:
        os.kill(p.pid, signal.SIGUSR1)
        time.sleep(2.0)
        log = hosts.log_dir / f"{name}.log"
        warnings.warn(f"{name} did not exit {timeout:.0f} s after its run ended; its stacks:\n"
                      + log.read_text(errors="replace")[-6000:], stacklevel=2)


def _offline_decisions(measurements: np.ndarray):
    """What the residual and classifier nodes decide for these samples with their default
    parameters (the sequential detector, the default isolator)."""
    from fdi_residual_node.node import PARAMS
    from gt_fdi.isolate.direction import load_direction_model, run_input
    from gt_fdi.isolate.episode import EpisodeConfig, isolate_episodes
    from gt_fdi.paths import models_dir
    from gt_fdi.scheme import load_scheme, residuals_for_run

    scheme = load_scheme(models_dir(), detector=PARAMS["detector"].default,
                         budget=PARAMS["false_alarms_per_day"].default)
    res = residuals_for_run(scheme, measurements)
    model, meta = load_direction_model(models_dir() / "isolator.json")
    ep = EpisodeConfig(**meta["extra"]["episode"]["chosen"])
    R, ready = run_input(model.channels, res)
    return res, isolate_episodes(model, R, res["detected"], ready, ep)


def test_single_turbine_graph_across_two_hosts(tmp_path):
    clean_stale()
    n = 400
    scenario = tmp_path / "two_hosts.toml"
    scenario.write_text(SHORT_F2.format(n=n))
    res, off = _offline_decisions(simulate(load_scenario(scenario)).measurements)
    assert off.fault[-1] == 2, "the scenario isolates f2 offline (its choice)"
    env = dict(os.environ)
    py = sys.executable
    with TwoHosts(log_dir=tmp_path) as hosts:
        mine = set(hosts.names.values())
        assert mine <= set(namespaces())
        outs = {t: tmp_path / f"{t.replace('/', '_')}.jsonl" for t in ("fdi/fault",
                                                                       "fdi/residuals")}
        cols = [hosts.start("b", "fault_collector", [py, COLLECTOR, "fdi/fault",
                            "gt_fdi_msgs/msg/FaultIsolation", outs["fdi/fault"],
                            "sample,fault,detected", "--count", n, "--await-subscribers",
                            1], env),
                hosts.start("b", "residual_collector", [py, COLLECTOR, "fdi/residuals",
                            "gt_fdi_msgs/msg/Residuals", outs["fdi/residuals"],
                            "sample,fault_detected,ready", "--count", n,
                            "--await-subscribers", 2], env)]  # the collector, the classifier
        fdi = [hosts.start("b", pkg, [ament.resolve_executable(pkg, pkg)], env)
               for pkg in ("fdi_classifier_node", "fdi_residual_node")]
        # each FDI output's own status counts its matched subscriptions: that, not the
        # collectors seeing a publisher, says nothing it sends is lost
        for name, need in (("fault_collector", 1), ("residual_collector", 2)):
            said = f"publisher has matched {need} subscription(s)"
            assert _wait_log(tmp_path / f"{name}.log", said, 120, cols + fdi), _tails(hosts)
        sim_exe = ament.resolve_executable("gt_sim_node", "gt_sim_node")
        sim = hosts.start("a", "gt_sim_node", [sim_exe, "--ros-args", "-p",
                          f"scenario:={scenario}", "-p", "speed:=10.0", "-p",
                          "exit_on_end:=true", "-p", "wait_for_subscribers:=1"], env)
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and any(c.poll() is None for c in cols):
            time.sleep(0.2)
        got = _rows(outs["fdi/fault"])
        assert [r["sample"] for r in got] == list(range(n)), \
            f"{len(got)} of {n} decisions arrived\n" + _tails(hosts)
        np.testing.assert_array_equal([r["fault"] for r in got], off.fault)
        det = _rows(outs["fdi/residuals"])
        assert [r["fault_detected"] for r in det] == [bool(x) for x in res["detected"]]
        assert hosts.rx_bytes("b") > 100 * n, "the measurements crossed the veth pair"
        _expect_exit(sim, "gt_sim_node", hosts)
        procs = [p for _, p, _ in hosts.procs]
    assert all(p.poll() is not None for p in procs)
    assert not mine & set(namespaces()), "the test's namespaces are deleted"
    assert not [ns for ns in namespaces() if ns.startswith(f"{PREFIX}-{os.getpid()}-")]


def test_a_crashed_runs_namespaces_and_processes_are_cleaned(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()  # a pid that no longer runs: the "crashed" test run
    name = f"{PREFIX}-{dead.pid}-a"
    subprocess.run(["ip", "netns", "add", name], check=True)
    left = subprocess.Popen(["ip", "netns", "exec", name, "sleep", "300"],
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not subprocess.run(
                ["ip", "netns", "pids", name], capture_output=True, text=True).stdout.strip():
            time.sleep(0.05)
        live = TwoHosts(log_dir=tmp_path)  # this run's own names are not touched
        with live:
            assert name in clean_stale()
            assert set(live.names.values()) <= set(namespaces())
        assert name not in namespaces()
        assert left.wait(timeout=10) != 0, "the process left inside was killed"
    finally:
        if left.poll() is None:
            left.kill()
        if name in namespaces():
            subprocess.run(["ip", "netns", "del", name])


def _offline_fleet(site, n: int) -> list[np.ndarray]:
    """What a site's FDI decides per sample: one single-turbine generator and isolator per
    turbine with the single nodes' default parameters, fed the fleet simulator's samples."""
    from fdi_residual_node.node import PARAMS
    from gt_fdi.fleet.isolator_model import load_isolator_model
    from gt_fdi.fleet.monitor import ReferenceFleetMonitor
    from gt_fdi.fleet.simulator import FleetSimulator
    from gt_fdi.paths import models_dir
    from gt_fdi.scheme import load_scheme

    scheme = load_scheme(models_dir(), detector=PARAMS["detector"].default,
                         budget=PARAMS["false_alarms_per_day"].default)
    sim = FleetSimulator(site.turbines)
    mon = ReferenceFleetMonitor(scheme, load_isolator_model(), sim.ids)
    out = []
    for _ in range(n):
        s = sim.step()
        _, dec, _ = mon.push(s.sample, s.values, s.present)
        assert dec.valid.all()
        out.append(dec.fault.copy())
    return out


def test_fleet_across_two_hosts(tmp_path):
    from gt_fdi.fleet.spec import load_fleet
    from gt_fdi.fleet_graph import FLEET_GRAPH
    from gt_fdi.launch import node_command

    clean_stale()
    n = 400
    (tmp_path / "f2.toml").write_text(SHORT_F2.format(n=n))
    fleet = tmp_path / "fleet.toml"
    fleet.write_text('name = "two_hosts"\nseed = 5\n[[sites]]\nname = "east"\n'
                     'scenarios = [{id = "east-f2", file = "f2.toml"}]\nturbines = 3\n'
                     f'duration = {n}\nprofile = "mixed"\n')
    site = load_fleet(fleet).sites[0]
    ids = [t.id for t in site.turbines]
    off = _offline_fleet(site, n)
    assert off[-1][0] == 2, "the faulty turbine isolates f2 offline (the scenario's choice)"
    (fdi,) = FLEET_GRAPH.plan({"fleet": str(fleet), "simulator": "false"})
    (sim,) = FLEET_GRAPH.plan({"fleet": str(fleet), "fdi": "false", "speed": "10"})
    env = dict(os.environ)
    out = tmp_path / "fault_array.jsonl"
    with TwoHosts(log_dir=tmp_path) as hosts:
        col = hosts.start("b", "collector", [sys.executable, COLLECTOR, "/east/fdi/fault_array",
                          "gt_fdi_msgs/msg/FaultIsolationArray", out, "ids,sample,fault",
                          "--count", n, "--await-subscribers", 1], env)
        node = hosts.start("b", "fleet_fdi_node", node_command(
            fdi.spec.name, fdi.spec.package, fdi.spec.executable, fdi.parameters,
            fdi.params_files, fdi.namespace), env)
        said = "publisher has matched 1 subscription(s)"
        assert _wait_log(tmp_path / "collector.log", said, 120, [col, node]), _tails(hosts)
        # the simulator holds its first sample until the FDI node subscribes
        hosts.start("a", "fleet_sim_node", node_command(
            sim.spec.name, sim.spec.package, sim.spec.executable,
            {**sim.parameters, **FLEET_SIM_RUN}, sim.params_files, sim.namespace), env)
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and col.poll() is None:
            time.sleep(0.2)
        got = _rows(out)
        assert len(got) == n, f"{len(got)} of {n} decision arrays arrived\n" + _tails(hosts)
        for k, row in enumerate(got):
            assert row["ids"] == ids and row["sample"] == [k] * len(ids), k
            assert row["fault"] == off[k].tolist(), f"sample {k}"
        assert hosts.rx_bytes("b") > 100 * n, "the measurements crossed the veth pair"
        mine = set(hosts.names.values())
    assert not mine & set(namespaces()), "the test's namespaces are deleted"
