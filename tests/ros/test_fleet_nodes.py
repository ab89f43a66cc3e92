"""The fleet nodes in one executor: every turbine's residuals and decisions in the site arrays
equal what the single-turbine residual and classifier nodes publish for the same measurements
(one turbine with a rejected sample, a gap and a duplicate): flags, fault codes, labels and
samples identical, floats to the rounding of the batched products; bad array messages stay
local; the fleet simulator publishes what FleetSimulator computes; simulator -> FDI end to end.
"""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from gt_fdi_msgs.msg import (
    FaultIsolation,
    FaultIsolationArray,
    FaultTruthArray,
    FleetStatus,
    GasTurbineMeasurement,
    GasTurbineMeasurementArray,
    Residuals,
    ResidualsArray,
)
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi import ament
from gt_fdi.fleet import status
from gt_fdi.fleet.simulator import FleetSimulator
from gt_fdi.fleet.spec import load_fleet
from gt_fleet.convert import FIELDS, measurement_array
from gt_fleet.fdi_node import FleetFdiNode
from gt_fleet.sim_node import FleetSimNode

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
SITE = "plant"
# seed 8 gives t0 f1 and t1 f2 (abrupt, 1.5 x nominal, from sample 80) and t2 fault-free
FLEET = """name = "test"
seed = 8
[[sites]]
name = "plant"
turbines = 3
id_prefix = "t"
duration = {duration}
profile = "random"
[sites.faults]
fraction = 0.67
kinds = ["f1", "f2"]
size = [1.5, 1.5]
inception = [80, 80]
ramp = [0, 0]
"""
RES_FIELDS = ("residual", "alarm", "fault_detected", "ready", "ff_residual", "ff_alarm",
              "ff_ready", "toc_parity_residual", "toc_parity_ready", "statistic", "threshold")
RES_SITE = ("lower", "upper", "ff_lower", "ff_upper", "beta", "mode", "detector",
            "false_alarms_per_day")
ISO_FIELDS = ("fault", "label", "distance", "detected", "confidence", "size",
              "size_uncertainty", "size_unit")


def _fleet(tmp_path, duration: int = 360, text: str = FLEET):
    path = tmp_path / "fleet.toml"
    path.write_text(text.format(duration=duration))
    return path


def _values(status_msg) -> dict:
    return {kv.key: kv.value for kv in status_msg.values}


def _rows(arrays, width: dict[str, int]) -> dict[str, list[dict]]:
    """Per turbine id, one dict of fields per array entry (row-wise fields cut out)."""
    out: dict[str, list[dict]] = {}
    for m in arrays:
        for j, tid in enumerate(m.ids):
            row = {"sample": m.sample[j], "stamp": (m.header.stamp.sec, m.header.stamp.nanosec)}
            for name in m.get_fields_and_field_types():
                v = getattr(m, name)
                w = width.get(name, 0) or (m.output_width if name == "output" else 0)
                if name in ("header", "ids", "sample"):
                    continue
                if w:
                    row[name] = list(v[w * j:w * j + w])
                elif isinstance(v, (list, tuple)) or hasattr(v, "typecode"):
                    row[name] = v[j] if len(v) == len(m.ids) else list(v)
                else:
                    row[name] = v.tolist() if hasattr(v, "tolist") else v
            out.setdefault(tid, []).append(row)
    return out


#: floats agree to the rounding of the batched products (matrix-matrix in the fleet monitor,
#: matrix-vector per turbine: a few ulp, far below any band); everything else is identical
ATOL = {"residual": 1e-8, "statistic": 1e-9, "ff_residual": 1e-12, "distance": 1e-9,
        "confidence": 1e-9, "size": 1e-9, "size_uncertainty": 1e-9, "output": 1e-9}


def _same(a, b, field: str = "") -> bool:
    if isinstance(a, str):
        return a == b
    a, b = np.asarray(a), np.asarray(b)
    if field not in ATOL:
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(np.array_equal(np.isnan(a), np.isnan(b))
                and np.allclose(a, b, rtol=1e-9, atol=ATOL[field], equal_nan=True))


def test_each_turbine_equals_the_single_turbine_nodes(ros, tmp_path):
    path = _fleet(tmp_path)
    site = load_fleet(path).site(SITE)
    ids = site.ids
    sim = FleetSimulator(site.turbines)
    io = ros.node("io")
    arr_res, arr_iso = [], []
    io.create_subscription(ResidualsArray, f"{SITE}/fdi/residual_array", arr_res.append, QOS)
    io.create_subscription(FaultIsolationArray, f"{SITE}/fdi/fault_array", arr_iso.append, QOS)
    pub_arr = io.create_publisher(GasTurbineMeasurementArray, f"{SITE}/gt/measurement_array",
                                  QOS)
    single_res = {t: [] for t in ids}
    single_iso = {t: [] for t in ids}
    pub_one = {}
    for i, tid in enumerate(ids):
        ns = f"{ros.ns}/single_{i}"
        ros.add(FdiResidualNode(context=ros.context, namespace=ns))
        ros.add(FdiClassifierNode(context=ros.context, namespace=ns))
        io.create_subscription(Residuals, f"{ns}/fdi/residuals", single_res[tid].append, QOS)
        io.create_subscription(FaultIsolation, f"{ns}/fdi/fault", single_iso[tid].append, QOS)
        pub_one[tid] = io.create_publisher(GasTurbineMeasurement, f"{ns}/gt/measurements", QOS)
    fleet = ros.add(FleetFdiNode(context=ros.context, namespace=f"{ros.ns}/{SITE}",
                                 parameter_overrides=[Parameter("fleet", value=str(path))]))
    assert fleet.ids == ids and fleet.site == SITE
    assert ros.spin_until(lambda: pub_arr.get_subscription_count() >= 1 and all(
        p.get_subscription_count() >= 1 for p in pub_one.values()))
    # turbine t1: NaN toc at 60 (rejected), absent 150..154 (a gap), 250 sent as 249 again
    # (a duplicate: nothing published for it)
    hurt = ids[1]
    expected = {t: 0 for t in ids}
    last = {}
    n_arrays = 0
    for k in range(site.turbines[0].scenario.duration):
        s = sim.step()
        listed, samples, rows = [], [], []
        for i, tid in enumerate(ids):
            v, kk = s.values[i].copy(), k
            if tid == hurt and 150 <= k < 155:
                continue
            if tid == hurt and k == 60:
                v[FIELDS.index("toc")] = np.nan
            if tid == hurt and k == 250:
                kk, v = 249, last[tid]
            last[tid] = v
            expected[tid] += not (tid == hurt and k == 250)
            listed.append(tid)
            samples.append(kk)
            rows.append(v)
            one = GasTurbineMeasurement(
                sample=kk, **{f: float(x) for f, x in zip(FIELDS, v, strict=True)})
            one.header.stamp.sec = k
            pub_one[tid].publish(one)
        m = measurement_array(listed, np.array(samples), np.array(rows))
        m.header.stamp.sec, m.header.frame_id = k, SITE
        pub_arr.publish(m)
        n_arrays += 1
        if k % 20 == 19:
            assert ros.spin_until(lambda n=n_arrays: len(arr_iso) >= n and all(
                len(single_iso[t]) >= expected[t] for t in ids), timeout=60), k
    assert ros.spin_until(lambda: len(arr_iso) >= n_arrays, timeout=60)
    assert expected[hurt] == site.turbines[1].scenario.duration - 5 - 1
    res = _rows(arr_res, {"residual": 4, "alarm": 4})
    iso = _rows(arr_iso, {})
    for tid in ids:
        one_res, one_iso = single_res[tid], single_iso[tid]
        assert len(res[tid]) == len(one_res) == len(iso[tid]) == len(one_iso) == expected[tid]
        for got, want in zip(res[tid], one_res, strict=True):
            assert got["sample"] == want.sample and got["stamp"][0] == want.header.stamp.sec
            for f in RES_FIELDS:
                w = getattr(want, "fault_detected" if f == "fault_detected" else f)
                assert _same(got[f], w, f), (tid, want.sample, f, got[f], w)
            for f in RES_SITE:
                assert _same(got[f], getattr(want, f)), (tid, f)
        for got, want in zip(iso[tid], one_iso, strict=True):
            assert got["sample"] == want.sample
            for f in ISO_FIELDS:
                assert _same(got[f], getattr(want, f), f), (tid, want.sample, f)
            assert _same(got["output"], want.output, "output")
            assert got["isolator"] == want.isolator
    # the run is not trivial: both faults named, the healthy turbine never; t1's rejected
    # sample and gap show as not ready in its own rows only
    final = {tid: iso[tid][-1]["fault"] for tid in ids}
    assert final == {ids[0]: 1, ids[1]: 2, ids[2]: 0}, final
    by_k = {tid: {r["sample"]: r for r in res[tid]} for tid in ids}
    assert not by_k[hurt][60]["ready"] and not by_k[hurt][155]["ready"]
    assert 150 not in by_k[hurt] and by_k[ids[0]][60]["ready"] and by_k[ids[2]][155]["ready"]


def test_bad_array_messages_stay_local_and_live_budget(ros, tmp_path):
    path = _fleet(tmp_path)
    site = load_fleet(path).site(SITE)
    ids = list(site.ids)
    sim = FleetSimulator(site.turbines)
    io = ros.node("io")
    res, diag, stat = [], [], []
    io.create_subscription(ResidualsArray, f"{SITE}/fdi/residual_array", res.append, QOS)
    io.create_subscription(FleetStatus, f"{SITE}/fleet/status", stat.append, QOS)
    io.create_subscription(DiagnosticArray, "/diagnostics", diag.append, QOS)
    pub = io.create_publisher(GasTurbineMeasurementArray, f"{SITE}/gt/measurement_array", QOS)
    node = ros.add(FleetFdiNode(context=ros.context, namespace=f"{ros.ns}/{SITE}",
                                parameter_overrides=[Parameter("fleet", value=str(path))]))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    sent = 0

    def send(m):
        nonlocal sent
        pub.publish(m)
        sent += 1

    for k in range(60):
        s = sim.step()
        ks = np.full(3, k)
        v = s.values.copy()
        if k == 30:  # av one value short: the whole message is dropped
            m = measurement_array(ids, ks, v)
            m.av = m.av[:2]
        elif k == 31:  # an unknown turbine beside the three
            m = measurement_array([*ids, "zz"], np.r_[ks, k], np.vstack([v, v[:1]]))
        elif k == 32:  # t0 listed twice: the first entry counts
            m = measurement_array([ids[0], *ids], np.r_[k, ks], np.vstack([v[:1], v]))
        elif k == 40:  # NaN for t2 only
            v[2, FIELDS.index("pocc")] = np.nan
            m = measurement_array(ids, ks, v)
        else:
            m = measurement_array(ids, ks, v)
        m.header.frame_id = SITE
        send(m)
        ros.spin_until(lambda late=k >= 30: len(res) >= sent - late, timeout=20)
    assert ros.spin_until(lambda: len(res) >= sent - 1, timeout=30)
    rows = _rows(res, {"residual": 4, "alarm": 4})
    by_k = {tid: {r["sample"]: r for r in rows[tid]} for tid in ids}
    assert all(30 not in by_k[t] for t in ids), "the malformed message publishes nothing"
    assert "zz" not in rows and all(len(rows[t]) == 59 for t in ids)
    assert not by_k[ids[2]][40]["ready"] and np.isnan(by_k[ids[2]][40]["residual"]).all()
    warm = node.scheme.warmup
    assert by_k[ids[0]][40]["ready"] and by_k[ids[1]][40]["ready"]
    assert by_k[ids[0]][59]["ready"] and by_k[ids[2]][41 + warm]["ready"]
    # live budget: the threshold follows; an out-of-range value is refused, the node goes on
    before = by_k[ids[0]][59]["threshold"]
    ok = node.set_parameters([Parameter("false_alarms_per_day", value=0.25)])[0]
    bad = node.set_parameters([Parameter("false_alarms_per_day", value=-1.0)])[0]
    assert ok.successful and not bad.successful and "false_alarms_per_day" in bad.reason
    s = sim.step()
    send(measurement_array(ids, np.full(3, 60), s.values))
    assert ros.spin_until(lambda: len(res) >= sent - 1, timeout=20)
    after = res[-1]
    assert after.false_alarms_per_day == 0.25
    assert after.threshold[0] == pytest.approx(node.scheme.with_budget(0.25).threshold)
    assert after.threshold[0] != before
    # live isolator switch, as on the classifier node: the next decisions are the paper's
    iso = []
    io.create_subscription(FaultIsolationArray, f"{SITE}/fdi/fault_array", iso.append, QOS)
    assert ros.spin_until(lambda: node.count_subscribers("fdi/fault_array") >= 1)
    ok = node.set_parameters([Parameter("isolator", value="paper")])[0]
    assert ok.successful, ok.reason
    send(measurement_array(ids, np.full(3, 61), sim.step().values))
    assert ros.spin_until(lambda: len(iso) >= 1, timeout=20)
    assert iso[-1].isolator == "paper" and iso[-1].output_width == 2
    assert len(iso[-1].output) == 6 and np.isnan(iso[-1].confidence).all()
    # diagnostics: the node's status counts each bad input; one status per turbine beside it
    name = node.get_fully_qualified_name()

    def latest():
        for arr in reversed(diag):
            mine = {s.name: s for s in arr.status if s.name.startswith(name)}
            if name in mine and _values(mine[name]).get("bad_messages") == "1":
                return mine
        return None

    assert ros.spin_until(lambda: latest() is not None, timeout=10)
    mine = latest()
    v = _values(mine[name])
    assert (v["bad_messages"], v["unknown_entries"], v["repeated_entries"]) == ("1", "1", "1")
    assert sorted(mine) == sorted([name] + [f"{name}/{t}" for t in ids])
    assert _values(mine[f"{name}/{ids[2]}"])["rejected"] == "1"
    assert _values(mine[f"{name}/{ids[0]}"])["rejected"] == "0"
    assert _values(mine[f"{name}/{ids[0]}"])["gaps"] == "1"  # the dropped message
    # the operator status: every turbine ok (healthy so far), listed in the site's order
    assert stat and list(stat[-1].ids) == ids and stat[-1].site == SITE
    assert list(stat[-1].state) == [status.OK] * 3 and stat[-1].n_ok == 3


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.mark.parametrize("stagger", [True, False])
def test_sim_node_publishes_every_site_as_the_fleet_simulator(ros, tmp_path, stagger):
    text = """name = "two"
seed = 3
[[sites]]
name = "east"
turbines = 2
id_prefix = "e"
duration = 90
[[sites]]
name = "west"
turbines = 1
id_prefix = "w"
duration = 50
"""
    path = tmp_path / "two.toml"
    path.write_text(text)
    fleet = load_fleet(path)
    io = ros.node("io")
    got = {s.name: [] for s in fleet.sites}
    truth = {s.name: [] for s in fleet.sites}
    clock = []
    for s in fleet.sites:
        io.create_subscription(GasTurbineMeasurementArray, f"{s.name}/gt/measurement_array",
                               got[s.name].append, QOS)
        io.create_subscription(FaultTruthArray, f"{s.name}/gt/fault_truth_array",
                               truth[s.name].append, QOS)
    io.create_subscription(Clock, "/clock", clock.append, QOS)
    node = ros.add(FleetSimNode(context=ros.context, namespace=ros.ns, parameter_overrides=[
        Parameter("fleet", value=str(path)), Parameter("speed", value=10.0),
        Parameter("wait_for_subscribers", value=1), Parameter("stagger_sites", value=stagger)]))
    assert ros.spin_until(lambda: node.state == "finished", timeout=60)
    ros.spin_for(0.3)
    for s in fleet.sites:
        ref = FleetSimulator(s.turbines)
        n = s.turbines[0].scenario.duration
        assert len(got[s.name]) == len(truth[s.name]) == n, s.name
        for k, (m, t) in enumerate(zip(got[s.name], truth[s.name], strict=True)):
            r = ref.step()
            assert list(m.ids) == list(s.ids) and list(m.sample) == [k] * len(s.ids)
            assert m.header.frame_id == s.name and t.header == m.header
            for j, f in enumerate(FIELDS):
                np.testing.assert_array_equal(np.asarray(getattr(m, f)), r.values[:, j])
            assert list(t.fault) == r.fault.tolist() and list(t.size) == r.fault_size.tolist()
    # sample instants: 80 ms apart per site; staggered, west (site 2 of 2) half a period after
    # east, and /clock ticks at every instant a site is sampled; lockstep, one instant for both
    east, west = ([_ns(m.header.stamp) for m in got[s]] for s in ("east", "west"))
    assert set(np.diff(east)) == {80_000_000}
    offset = 40_000_000 if stagger else 0
    assert [w - e for e, w in zip(east, west, strict=False)] == [offset] * 50
    ticks = [_ns(c.clock) for c in clock]
    assert ticks == sorted(set(east) | set(west))
    assert len(clock) == (140 if stagger else 90)


def test_simulator_to_fleet_fdi_isolates_and_reports_status(ros, tmp_path):
    path = _fleet(tmp_path, duration=260)
    io = ros.node("io")
    iso, stat = [], []
    io.create_subscription(FaultIsolationArray, f"{SITE}/fdi/fault_array", iso.append, QOS)
    io.create_subscription(FleetStatus, f"{SITE}/fleet/status", stat.append, QOS)
    fdi = ros.add(FleetFdiNode(context=ros.context, namespace=f"{ros.ns}/{SITE}",
                               parameter_overrides=[Parameter("fleet", value=str(path))]))
    sim = ros.add(FleetSimNode(context=ros.context, namespace=ros.ns, parameter_overrides=[
        Parameter("fleet", value=str(path)), Parameter("speed", value=8.0),
        Parameter("wait_for_subscribers", value=1)]))
    assert ros.spin_until(lambda: sim.state == "finished" and len(iso) >= 260, timeout=120), \
        (sim.state, len(iso))
    ros.spin_for(1.2)  # the status timer
    assert [list(m.sample) for m in iso] == [[k] * 3 for k in range(260)], "no sample lost"
    last = stat[-1]
    names = dict(zip(last.ids, last.state_label, strict=True))
    assert names == {"t0": "compressor_contamination", "t1": "thermocouple_drift",
                     "t2": "ok"}, names
    assert last.n_fault == 2 and last.n_ok == 1 and last.header.frame_id == SITE
    named = list(last.state).index(1)
    assert 80 < last.since[named] < 259 and 0 < last.confidence[named] <= 1
    assert np.isnan(last.confidence[2]) and last.size_unit[2] == ""
    assert fdi.monitor.counts()["processed"].tolist() == [260, 260, 260]


def test_executables_refuse_to_start_naming_the_reason(tmp_path, procs):
    fdi = ament.resolve_executable("gt_fleet", "fleet_fdi_node")
    sim = ament.resolve_executable("gt_fleet", "fleet_sim_node")
    missing = tmp_path / "nowhere.toml"
    cases = [([fdi], "no site"), ([fdi, "--ros-args", "-r", "__ns:=/atlantis"],
                                  "no site 'atlantis'"),
             ([sim, "--ros-args", "-p", f"fleet:={missing}"], str(missing)),
             ([sim, "--ros-args", "-p", "sites:=north,4x"], "'4x' is not a site name")]
    started = [(procs.start(argv), why) for argv, why in cases]
    for p, why in started:
        _, err = p.communicate(timeout=90)
        assert p.returncode == 2 and "refusing to start" in err and why in err, err
