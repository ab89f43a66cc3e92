"""Bad input at the FDI nodes: rejected measurements, gaps, not-ready or NaN residuals, and
missing model files. The nodes report and go on, or refuse to start naming the file."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from gt_fdi_msgs.msg import FaultIsolation, GasTurbineMeasurement, Residuals
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi import ament
from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario

QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)


def _diag(node, store):
    node.create_subscription(DiagnosticArray, "/diagnostics",
                             lambda a: store.extend(a.status), 50)


def _values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def test_residual_node_rejects_bad_measurements_and_refills_after_gaps(ros):
    run = simulate(load_scenario(builtin_dir() / "fault_free.toml")).measurements[:120]
    io = ros.node("io")
    out, diag = [], []
    io.create_subscription(Residuals, "fdi/residuals", out.append, QOS)
    _diag(io, diag)
    pub = io.create_publisher(GasTurbineMeasurement, "gt/measurements", QOS)
    node = ros.add(FdiResidualNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    sent = []
    for k, row in enumerate(run):
        if 70 <= k < 75:
            continue  # a gap of five samples
        v = row.copy()
        if k == 30:
            v[3] = np.nan   # toc NaN
        if k == 40:
            v[4] = -1.0     # pocc negative: impossible
        pub.publish(GasTurbineMeasurement(sample=k, av=v[0], ff=v[1], qoc=v[2], toc=v[3],
                                          pocc=v[4], pccb=v[5]))
        sent.append(k)
    assert ros.spin_until(lambda: len(out) >= len(sent), timeout=20)
    by_k = {m.sample: m for m in out}
    assert sorted(by_k) == sent, "one residual message per measurement, bad ones included"
    warm = node.scheme.warmup
    assert all(by_k[k].ready for k in range(warm, 30))
    for bad in (30, 40):
        assert not by_k[bad].ready and np.all(np.isnan(by_k[bad].residual))
        # the delay lines refill after the hole before residuals are ready again
        assert not any(by_k[k].ready for k in range(bad + 1, bad + 1 + warm))
        assert by_k[bad + 1 + warm].ready
    assert not any(by_k[k].ready for k in range(75, 75 + warm)) and by_k[75 + warm].ready
    ros.spin_until(lambda: any(_values(s).get("rejected") == "2" for s in diag), timeout=5)
    st = [s for s in diag if "fdi_residual_node" in s.name]
    last = _values(st[-1])
    assert last["rejected"] == "2" and last["gaps"] == "1"
    assert any(s.level == s.WARN and "rejected" in s.message for s in st)
    assert "sample 40: rejected: pocc = -1 outside" in last["last_problem"]


def test_classifier_never_isolates_on_unready_or_nan_residuals(ros):
    io = ros.node("io")
    out = []
    io.create_subscription(FaultIsolation, "fdi/fault", out.append, QOS)
    pub = io.create_publisher(Residuals, "fdi/residuals", QOS)
    ros.add(FdiClassifierNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    big = [-500.0, 8.0, 30000.0, 30000.0]  # far outside every band
    msgs = []
    for k in range(60):
        ready = k % 3 != 0
        r = [np.nan, 0.0, 0.0, 0.0] if k % 3 == 1 else big
        msgs.append(Residuals(sample=k, residual=r, ready=ready, fault_detected=True))
    for m in msgs:
        pub.publish(m)
    assert ros.spin_until(lambda: len(out) >= len(msgs), timeout=20)
    for m, d in zip(msgs, out, strict=True):
        if not m.ready or not np.all(np.isfinite(m.residual)):
            assert d.fault == FaultIsolation.NONE and not d.detected, m.sample


def test_default_isolator_live_equals_offline_and_switches_to_paper(ros):
    # residuals of a short f2 run through the shipped bank, published to the classifier node
    # with the residual node's detection; the live decisions equal isolate_episodes
    from gt_fdi.isolate.direction import load_direction_model, run_input
    from gt_fdi.isolate.episode import EpisodeConfig, isolate_episodes
    from gt_fdi.paths import models_dir
    from gt_fdi.scheme import load_scheme, residuals_for_run

    sc = load_scenario(builtin_dir() / "f2_nominal.toml")
    res = residuals_for_run(load_scheme(), simulate(sc).measurements[:900], fuel=True)
    model, meta = load_direction_model(models_dir() / "isolator.json")
    assert model.channels == 6  # the shipped isolator takes the fuel path and toc parity too
    ep = EpisodeConfig(**meta["extra"]["episode"]["chosen"])
    ff, par = res["fuel_residual"], res["parity_residual"]
    Ri, ri = run_input(model.channels, res)
    off = isolate_episodes(model, Ri, res["detected"], ri, ep)
    io = ros.node("io")
    out = []
    io.create_subscription(FaultIsolation, "fdi/fault", out.append, QOS)
    pub = io.create_publisher(Residuals, "fdi/residuals", QOS)
    node = ros.add(FdiClassifierNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    R = np.nan_to_num(res["residual"])
    for k in range(len(R)):
        pub.publish(Residuals(sample=k, residual=R[k].tolist(), ready=bool(res["ready"][k]),
                              fault_detected=bool(res["detected"][k]),
                              ff_residual=float(ff[k]), ff_ready=bool(np.isfinite(ff[k])),
                              toc_parity_residual=float(par[k]),
                              toc_parity_ready=bool(np.isfinite(par[k]))))
        if k % 100 == 99:
            ros.spin_until(lambda k=k: len(out) >= k - 50, timeout=60)
    assert ros.spin_until(lambda: len(out) >= len(R), timeout=120)
    np.testing.assert_array_equal([m.fault for m in out], off.fault)
    np.testing.assert_allclose([m.confidence for m in out], off.confidence, atol=1e-9)
    assert out[-1].fault == FaultIsolation.THERMOCOUPLE_DRIFT and out[-1].size_unit == "K"
    assert out[-1].isolator == "default" and np.isfinite(out[-1].size)
    # live switch to the signature directions alone: the same file, the MLP's share 0
    r = node.set_parameters([Parameter("isolator", value="direction")])[0]
    assert r.successful, r.reason
    n0 = len(out)
    for k in range(len(R), len(R) + 40):
        pub.publish(Residuals(sample=k, residual=R[-1].tolist(), ready=True,
                              fault_detected=True, ff_residual=float(ff[-1]), ff_ready=True,
                              toc_parity_residual=float(par[-1]), toc_parity_ready=True))
    assert ros.spin_until(lambda: len(out) >= n0 + 40, timeout=60)
    from gt_fdi.fleet.isolator_model import preset
    from gt_fdi.isolate.episode import DirectionIsolator

    alone, chosen = preset(model, meta, "direction")
    iso = DirectionIsolator(alone, EpisodeConfig(**{k: chosen[k] for k in (
        "window", "commit", "min_samples", "streak")}))
    want = [iso.push(np.r_[R[-1], ff[-1], par[-1]], True, True).output for _ in range(40)]
    np.testing.assert_allclose([list(m.output) for m in out[n0:n0 + 40]], want, atol=1e-12)
    assert out[-1].isolator == "direction" and not alone.hybrid
    assert model.class_weight == meta["extra"]["episode"]["class_weight"]
    # live switch to the paper preset: the node goes on, now with the coded MLP's outputs
    r = node.set_parameters([Parameter("isolator", value="paper")])[0]
    assert r.successful, r.reason
    bad = node.set_parameters([Parameter("isolator", value="best")])[0]
    assert not bad.successful and "default" in bad.reason
    n0 = len(out)
    for k in range(len(R) + 40, len(R) + 80):
        pub.publish(Residuals(sample=k, residual=R[-1].tolist(), ready=True,
                              fault_detected=True, ff_residual=float(ff[-1]), ff_ready=True,
                              toc_parity_residual=float(par[-1]), toc_parity_ready=True))
    assert ros.spin_until(lambda: len(out) >= n0 + 40, timeout=60)
    assert out[-1].isolator == "paper" and len(out[-1].output) == 2
    assert np.isnan(out[-1].confidence)


def test_missing_models_refuse_to_start_naming_the_file(tmp_path, procs):
    for pkg, name in (("fdi_residual_node", "residual_bank.json"),
                      ("fdi_classifier_node", "classifier.json")):
        p = procs.start([ament.resolve_executable(pkg, pkg), "--ros-args", "-p",
                         f"model_dir:={tmp_path}"])
        _, err = p.communicate(timeout=60)
        assert p.returncode == 2, err
        assert "refusing to start" in err and str(tmp_path / name) in err, err


def test_residual_node_publishes_the_fuel_path_channel_as_offline(ros):
    """ff_* fields: the shipped fuel-path model's residuals of the same samples, its band at
    the node's beta, not ready while its delay line refills after a rejected sample."""
    from gt_fdi.fuel_path import load_fuel_path

    run = simulate(load_scenario(builtin_dir() / "f4_nominal.toml")).measurements[:400]
    io = ros.node("io")
    out = []
    io.create_subscription(Residuals, "fdi/residuals", out.append, QOS)
    pub = io.create_publisher(GasTurbineMeasurement, "gt/measurements", QOS)
    node = ros.add(FdiResidualNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    bad = 150
    for k, v in enumerate(run):
        ff = np.nan if k == bad else v[1]
        pub.publish(GasTurbineMeasurement(sample=k, av=v[0], ff=ff, qoc=v[2], toc=v[3],
                                          pocc=v[4], pccb=v[5]))
        if k % 50 == 49:  # in chunks well inside the node's queue depth
            assert ros.spin_until(lambda n=k + 1: len(out) >= n, timeout=30)
    assert ros.spin_until(lambda: len(out) >= len(run), timeout=30)
    by_k = {m.sample: m for m in out}
    model = load_fuel_path()
    W = model.warmup
    band = model.band(node.scheme.beta)
    assert all(m.ff_lower == band.lower[0] and m.ff_upper == band.upper[0] for m in out)
    first = model.residuals(run[:bad, 0], run[:bad, 1])
    after = model.residuals(run[bad + 1:, 0], run[bad + 1:, 1])
    got = np.array([by_k[k].ff_residual for k in range(len(run))])
    ready = np.array([by_k[k].ff_ready for k in range(len(run))])
    np.testing.assert_array_equal(ready, np.r_[first["ready"], False, after["ready"]])
    np.testing.assert_array_equal(got[:bad][first["ready"]], first["residual"][first["ready"]])
    np.testing.assert_array_equal(got[bad + 1:][after["ready"]],
                                  after["residual"][after["ready"]])
    assert np.isnan(got[~ready]).all()
    assert [by_k[k].ff_alarm for k in range(len(run))] == \
        np.r_[first["alarm"], False, after["alarm"]].tolist()
    assert node.gen.fuel is not None and W > 0
    # the toc parity channel: the shipped parity model's residuals of the same samples, not
    # ready while its delay line refills after the rejected one
    from gt_fdi.toc_parity import load_toc_parity

    par = load_toc_parity()
    p1, p2 = par.residuals(run[:bad]), par.residuals(run[bad + 1:])
    got = np.array([by_k[k].toc_parity_residual for k in range(len(run))])
    ready = np.array([by_k[k].toc_parity_ready for k in range(len(run))])
    np.testing.assert_array_equal(ready, np.r_[p1["ready"], False, p2["ready"]])
    np.testing.assert_allclose(got[:bad][p1["ready"]], p1["residual"][p1["ready"]], atol=1e-9)
    np.testing.assert_allclose(got[bad + 1:][p2["ready"]], p2["residual"][p2["ready"]],
                               atol=1e-9)
    assert np.isnan(got[~ready]).all()
