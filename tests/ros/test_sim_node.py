"""gt_sim_node: in-process at faster than real time with /clock, live fault injection, library
and multi-fault truth, parameter validation, and the installed executable publishing every
sample in order with 80 ms stamps (no wall-clock rate assertion)."""

from __future__ import annotations

import numpy as np
from gt_fdi_msgs.msg import FaultTruth, GasTurbineMeasurement
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from gt_fdi import THERMOCOUPLE_DRIFT, UNKNOWN, ament
from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario
from gt_sim_node.node import GtSimNode

QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
# The in-process listener shares one executor with the simulator: on a loaded machine it
# takes fewer messages per cycle than a 50x simulator publishes, so its queue holds a whole
# run (loss under overload is the robustness tests' subject, not this one's).
DEEP = QoSProfile(depth=4000, reliability=ReliabilityPolicy.RELIABLE)


def _sim(ros, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(GtSimNode(context=ros.context, namespace=ros.ns,
                             parameter_overrides=overrides))


def _long_free(tmp_path) -> str:
    """The built-in fault-free scenario, 40x longer: at 50x a stalled executor's catch-up
    burst can finish the 2000 samples before a test has set its parameters, and then no
    sample follows them."""
    text = (builtin_dir() / "fault_free.toml").read_text()
    assert "\nduration = 2000\n" in text
    path = tmp_path / "long_free.toml"
    path.write_text(text.replace("\nduration = 2000\n", "\nduration = 80000\n"))
    return str(path)


def _listen(ros, node, qos=QOS):
    meas, truth, clock = [], [], []
    node.create_subscription(GasTurbineMeasurement, "gt/measurements", meas.append, qos)
    node.create_subscription(FaultTruth, "gt/fault_truth", truth.append, qos)
    node.create_subscription(Clock, "/clock", clock.append, qos)
    return meas, truth, clock


def test_fast_run_with_clock_matches_the_core_simulator(ros):
    scen = str(builtin_dir() / "f2_nominal.toml")
    listener = ros.node("listener")
    meas, truth, clock = _listen(ros, listener, DEEP)
    # start once the listener is matched: messages published before discovery are not "lost"
    sim = _sim(ros, scenario=scen, speed=50.0, wait_for_subscribers=1)
    assert ros.spin_until(lambda: len(meas) >= 400, timeout=60)
    sim.timer.cancel()
    ros.spin_for(0.2)
    k = [m.sample for m in meas]
    assert k == list(range(len(k))), "samples must arrive in order without loss"
    ref = simulate(load_scenario(scen)).measurements[: len(meas)]
    got = np.array([[m.av, m.ff, m.qoc, m.toc, m.pocc, m.pccb] for m in meas])
    np.testing.assert_array_equal(got, ref)
    # /clock carries the header stamps: start + k * 80 ms
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in meas]
    assert np.all(np.diff(stamps) == 80_000_000)
    cl = [c.clock.sec * 10**9 + c.clock.nanosec for c in clock]
    assert cl and set(cl) <= set(stamps)
    assert [t.sample for t in truth[:len(meas)]] == k[: len(truth)]
    assert all(t.fault == 0 for t in truth if t.sample < 250)
    assert all(t.fault == THERMOCOUPLE_DRIFT and 0 < t.severity <= 1 for t in truth
               if t.sample > 250)


def test_live_fault_injection_and_clearing_show_in_truth(ros, tmp_path):
    listener = ros.node("listener")
    _, truth, _ = _listen(ros, listener)
    sim = _sim(ros, scenario=_long_free(tmp_path), speed=50.0)
    assert ros.spin_until(lambda: len(truth) >= 50, timeout=30)
    assert all(t.fault == 0 for t in truth)
    res = sim.set_parameters([Parameter("fault", value="f3"), Parameter("ramp", value=20)])
    assert all(r.successful for r in res)
    k_inj = sim.sim.sample
    assert ros.spin_until(lambda: truth[-1].sample > k_inj + 40, timeout=30)
    after = [t for t in truth if t.sample > k_inj + 25]
    assert after and all(t.fault == 3 and t.severity == 1.0 and t.inception == k_inj
                         for t in after)
    assert sim.set_parameters([Parameter("fault", value="none")])[0].successful
    k_clr = sim.sim.sample
    assert ros.spin_until(lambda: truth[-1].sample > k_clr + 5, timeout=30)
    assert all(t.fault == 0 for t in truth if t.sample >= k_clr)


def test_library_and_multi_fault_scenario_truth(ros, tmp_path):
    scen = tmp_path / "two.toml"
    scen.write_text('name = "two"\nseed = 7\nduration = 400\n[profile]\ntype = "constant"\n'
                    'value = 1.2\n[[faults]]\ntype = "bleed_leak"\nsize = 2.0\n'
                    'inception = 40\nramp = 20\n[[faults]]\ntype = "bias"\nchannel = "toc"\n'
                    'size = 4.0\ninception = 100\nramp = 0\n')
    listener = ros.node("listener")
    meas, truth, _ = _listen(ros, listener, DEEP)
    sim = _sim(ros, scenario=str(scen), speed=50.0, wait_for_subscribers=1)
    assert ros.spin_until(lambda: len(truth) >= 130 and len(meas) >= 130, timeout=60)
    sim.timer.cancel()
    by_k = {t.sample: t for t in truth}
    assert (by_k[39].fault, by_k[39].label) == (0, "none")
    t = by_k[49]
    assert (t.fault, t.label, t.size, t.inception, t.ramp) == (UNKNOWN, "bleed_leak", 2.0, 40,
                                                               20)
    assert t.severity == 0.5
    t = by_k[120]
    assert (t.fault, t.label, t.size, t.inception) == (UNKNOWN, "bleed_leak+toc_bias", 0.0, 40)
    ref = simulate(load_scenario(scen)).measurements[: len(meas)]
    got = np.array([[m.av, m.ff, m.qoc, m.toc, m.pocc, m.pccb] for m in meas])
    np.testing.assert_array_equal(got, ref)


def test_invalid_parameters_are_rejected_and_the_node_keeps_running(ros, tmp_path):
    listener = ros.node("listener")
    meas, _, _ = _listen(ros, listener)
    sim = _sim(ros, scenario=_long_free(tmp_path), speed=50.0)
    bad = {"fault": "f9", "size": 50.0, "ramp": -5}
    for name, value in bad.items():
        r = sim.set_parameters([Parameter(name, value=value)])[0]
        assert not r.successful and name in r.reason, (name, r.reason)
    r = sim.set_parameters([Parameter("speed", value=2.0)])[0]
    assert not r.successful and "read-only" in r.reason
    n = len(meas)
    assert ros.spin_until(lambda: len(meas) > n + 20, timeout=30)


def test_bad_scenario_file_refuses_to_start_naming_the_field(tmp_path, procs):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nseed = 1\nduration = 100\n[profile]\ntype = "constant"\n'
                   'value = 1.1\n[fault]\ntype = "f7"\n')
    exe = ament.resolve_executable("gt_sim_node", "gt_sim_node")
    p = procs.start([exe, "--ros-args", "-p", f"scenario:={bad}"])
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2
    assert "fault.type" in err and "refusing to start" in err


def test_installed_executable_publishes_every_sample_in_order_with_80_ms_stamps(ros, procs):
    exe = ament.resolve_executable("gt_sim_node", "gt_sim_node")
    listener = ros.node("listener")
    arrivals = []
    listener.create_subscription(GasTurbineMeasurement, "gt/measurements",
                                 lambda m: arrivals.append((m.sample, m.header.stamp)), QOS)
    p = procs.start([exe, "--ros-args", "-r", f"__ns:={ros.ns}"])
    assert ros.spin_until(lambda: len(arrivals) >= 5 or p.poll() is not None, timeout=60), \
        "no measurement from the installed gt_sim_node"
    assert p.poll() is None, p.stderr.read()
    first = len(arrivals)
    assert ros.spin_until(lambda: len(arrivals) >= first + 50, timeout=60), \
        f"only {len(arrivals) - first} more measurements"
    # count and order: every sample once, consecutive, none lost or repeated
    samples = [a[0] for a in arrivals]
    assert samples == list(range(samples[0], samples[0] + len(samples)))
    # stamps: the sample clock, exactly Ts = 80 ms apart (12.5 Hz of plant time)
    ns = np.array([a[1].sec * 10**9 + a[1].nanosec for a in arrivals], dtype=np.int64)
    assert np.all(np.diff(ns) == 80_000_000)
    assert np.all(ns - np.array(samples, dtype=np.int64) * 80_000_000 == ns[0]
                  - samples[0] * 80_000_000)
    assert procs.stop(p) == 0, "gt_sim_node must exit 0 on SIGINT"


def test_integer_for_a_float_parameter_and_exit_on_end(tmp_path, procs):
    """``-p speed:=20`` (an integer for a float) must not kill the node; a short scenario with
    exit_on_end finishes and exits 0."""
    short = tmp_path / "short.toml"
    short.write_text('name = "short"\nseed = 3\nduration = 60\n[profile]\ntype = "constant"\n'
                     'value = 1.1\n')
    exe = ament.resolve_executable("gt_sim_node", "gt_sim_node")
    p = procs.start([exe, "--ros-args", "-p", f"scenario:={short}", "-p", "speed:=20",
                     "-p", "exit_on_end:=true"])
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert "speed 20x" in err and "finished after 60 samples" in err
