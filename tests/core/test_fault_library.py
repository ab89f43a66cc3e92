"""The fault library: each fault's physics (sign and rough size), sensor faults on the
readings, several faults per run and their ground truth, the [[faults]] format's errors, and
the held-out suites of scenarios/unknown/."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from gt_fdi import UNKNOWN
from gt_fdi.plant import DEFAULT, Simulator, simulate, simulate_batch
from gt_fdi.scenario import Scenario, ScenarioError, builtin_dir, load_scenario

END = slice(-100, None)  # settled part of the runs below (full size from sample 300)


def _scenario(faults: list[dict], *, profile: dict | None = None, duration: int = 900,
              noise: bool = False, **extra) -> Scenario:
    return Scenario.from_dict({
        "name": "lib", "seed": 3, "duration": duration,
        "profile": profile or {"type": "constant", "value": 1.2},
        "load": {"type": "constant", "value": 1.0}, "noise": {"enabled": noise},
        "faults": faults, **extra})


def _pair(kind: str, size: float, **kw) -> tuple:
    s = _scenario([{"type": kind, "size": size, "inception": 100, "ramp": 200, **kw}])
    return simulate(s), simulate(s.twin())


def _rel(r, t, key: str) -> float:
    """Settled relative change of ``key`` against the twin [%]."""
    return 100.0 * (r[key][END].mean() / t[key][END].mean() - 1.0)


def _diff(r, t, key: str) -> float:
    return float((r[key] - t[key])[END].mean())


# ---------------------------------------------------------------- component faults


def test_compressor_flow_loss_cuts_air_flow_and_pressures() -> None:
    r, t = _pair("compressor_flow_loss", 2.5)
    assert -3.0 < _rel(r, t, "wc") < -1.5  # the governor's speed hold keeps it near 2.5 %
    for k in ("pocc", "pccb", "qoc"):
        assert _rel(r, t, k) < -1.0, k
    assert _diff(r, t, "toc") < -1.0  # a lower pressure ratio: cooler delivery air
    assert abs(_rel(r, t, "eta_c")) < 0.5  # not an efficiency fault


def test_compressor_efficiency_loss_heats_the_delivery_air() -> None:
    r, t = _pair("compressor_efficiency_loss", 2.0)
    assert -2.2 < _rel(r, t, "eta_c") < -1.8
    assert 4.0 < _diff(r, t, "toc") < 12.0  # about 2 % of the ~350 K temperature rise
    assert _rel(r, t, "ff") > 0.5 and _rel(r, t, "qoc") > 0.5  # more compressor work, fuel
    assert abs(_rel(r, t, "wc")) < 0.5


def test_turbine_efficiency_loss_costs_fuel_without_a_leak() -> None:
    r, t = _pair("turbine_efficiency_loss", 3.0)
    assert -3.2 < _rel(r, t, "eta_t") < -2.8
    assert 3.0 < _rel(r, t, "ff") < 9.0
    assert _diff(r, t, "t3") > 20.0 and _rel(r, t, "pocc") > 0.5
    assert float(r["wleak"].max()) == 0.0


def test_turbine_leak_bypasses_the_rotor_and_lowers_the_pressures() -> None:
    r, t = _pair("turbine_leak", 3.0)
    share = float((r["wleak"] / r["wt"])[END].mean())
    assert share == pytest.approx(0.03 / 1.03, rel=1e-6)
    assert _rel(r, t, "ff") > 3.0 and _rel(r, t, "pocc") < -0.5  # opposite to f3's pocc


def test_bleed_leak_loses_delivery_air_and_keeps_the_mass_balance() -> None:
    r, t = _pair("bleed_leak", 3.0)
    assert float((r["wovb"] / r["wc"])[END].mean()) == pytest.approx(0.03, rel=1e-9)
    assert float(t["wovb"].max()) == 0.0
    assert _rel(r, t, "pocc") < -0.5 and _rel(r, t, "pccb") < -0.5 and _rel(r, t, "ff") > 1.0
    m = r["m2"] + r["m3"] + r["m4"]
    imbalance = (m - m[0]) - (r["acc_m_in"] + r["acc_m_fuel"] - r["acc_m_out"])
    assert np.abs(imbalance).max() < 1e-9 * r["acc_m_in"][-1]
    e = r["u2"] + r["u3"] + r["u4"] + r["e_kin"]
    ef = r["acc_e_in"] + r["acc_e_fuel"] - r["acc_e_out"] - r["acc_e_shaft"]
    assert np.abs((e - e[0]) - ef).max() < 5e-3 * r["acc_e_fuel"][-1]


RAMPS = {"type": "ramps", "low": 1.0, "high": 1.4, "ramp": 150, "hold": 50}


@pytest.mark.parametrize("kind, size, lo, hi", [
    ("actuator_friction", 2.0, 0.8, 1.5),  # bound: the breakaway band
    ("actuator_deadband", 1.0, 1.0, 3.0),  # bound: the band; the actuator lag adds to it
])
def test_actuator_faults_let_the_fuel_valve_stick_without_a_steady_offset(
        kind: str, size: float, lo: float, hi: float) -> None:
    s = _scenario([{"type": kind, "size": size, "inception": 100, "ramp": 0}], profile=RAMPS,
                  duration=1200)
    r, t = simulate(s), simulate(s.twin())
    band = size / 100 * DEFAULT.wf_max
    tail = slice(300, None)
    lag = np.abs(r["wf"] - r["wf_dem"])[tail].max()
    assert lo * band < lag < hi * band
    assert np.abs(t["wf"] - t["wf_dem"])[tail].max() < 0.1 * band
    assert r["stuck"][tail].mean() > 0.1 and t["stuck"].max() == 0.0
    dff = (r["ff"] - t["ff"])[tail]
    assert abs(dff.mean()) < 0.05 * np.sqrt((dff ** 2).mean())  # dynamic, zero mean


# ---------------------------------------------------------------- sensor faults


def test_sensor_bias_moves_one_reading_only() -> None:
    r, t = _pair("bias", 3.0, channel="toc")
    k = r["sample"]
    d = r["toc"] - t["toc"]
    assert np.all(d[k < 100] == 0.0)
    np.testing.assert_allclose(d[k >= 300], 3.0, atol=1e-9)
    np.testing.assert_allclose(d[(k >= 100) & (k < 300)], 3.0 * (k[(k >= 100) & (k < 300)]
                                                                 - 99) / 200, atol=1e-9)
    for c in ("av", "ff", "qoc", "pocc", "pccb", "tamb", "pamb", "t2", "toc_sensor"):
        assert np.array_equal(r[c], t[c]), c


def test_sensor_drift_keeps_growing_past_its_ramp() -> None:
    s = _scenario([{"type": "drift", "channel": "pccb", "size": -10_000.0, "inception": 100,
                    "ramp": 400}])
    r, t = simulate(s), simulate(s.twin())
    d = r["pccb"] - t["pccb"]
    assert d[499] == pytest.approx(-10_000.0, abs=1e-6)  # size after `ramp` samples
    assert d[899] == pytest.approx(-20_000.0, abs=1e-6)  # twice that after twice the ramp
    assert r["fault_size"][899] == pytest.approx(-20_000.0)


def test_stuck_sensor_holds_its_reading_of_the_inception_sample() -> None:
    s = _scenario([{"type": "stuck", "channel": "pocc", "inception": 200, "ramp": 0}],
                  profile=RAMPS, noise=True)
    r = simulate(s)
    live = simulate(s, fault=False)
    assert np.all(r["pocc"][200:] == live["pocc"][200])
    assert np.array_equal(r["pocc"][:200], live["pocc"][:200])
    assert np.ptp(live["pocc"][200:]) > 10_000  # it would have moved (noise sigma ~2 kPa)
    assert np.array_equal(r["pccb"], live["pccb"])


def test_partly_stuck_sensor_keeps_a_fraction_of_the_change() -> None:
    s = _scenario([{"type": "stuck", "channel": "pocc", "size": 0.75, "inception": 200,
                    "ramp": 0}], profile=RAMPS)
    r, live = simulate(s), simulate(s, fault=False)
    np.testing.assert_allclose(r["pocc"][200:] - live["pocc"][200],
                               0.25 * (live["pocc"][200:] - live["pocc"][200]), atol=1e-6)


def test_added_sensor_noise_has_its_sigma_and_its_own_stream() -> None:
    s = _scenario([{"type": "noise", "channel": "toc", "size": 2.0, "inception": 200,
                    "ramp": 0}], duration=3000, noise=True)
    r, clean = simulate(s), simulate(s, fault=False)
    d = r["toc"] - clean["toc"]
    assert np.all(d[:200] == 0.0)
    assert 1.9 < d[200:].std() < 2.1
    assert np.array_equal(r["qoc"], clean["qoc"])  # plant noise stream untouched


# ---------------------------------------------------------------- several faults, truth


def test_preset_entry_equals_the_fault_table() -> None:
    table = _scenario([], noise=True, fault={"type": "f3", "size": 1.2, "inception": 100,
                                             "ramp": 300})
    entry = _scenario([{"type": "turbine_seal_damage", "size": 1.2, "inception": 100,
                        "ramp": 300}], noise=True)
    a, b = simulate(table), simulate(entry)
    assert np.array_equal(a.measurements, b.measurements)
    assert np.array_equal(a.fault, b.fault) and np.array_equal(a.fault_size, b.fault_size)
    assert entry.fault_labels == ("turbine_seal_damage",)


def test_staggered_faults_truth_and_labels() -> None:
    s = _scenario([{"type": "f1", "inception": 200, "ramp": 0},
                   {"type": "bias", "channel": "toc", "size": -3.0, "inception": 400,
                    "ramp": 0}], fault={"type": "none"})
    sim = Simulator(s)
    rows = [sim.step() for _ in range(500)]
    assert [rows[k]["fault"] for k in (199, 200, 399, 400)] == [0, 1, 1, UNKNOWN]
    assert [rows[k]["fault_mask"] for k in (199, 200, 400)] == [0, 0b10, 0b110]
    assert rows[300]["fault_size"] == 1.0 and rows[450]["fault_size"] == 0.0
    t = sim.truth(rows[450])
    assert t == {"fault": UNKNOWN, "label": "compressor_contamination+toc_bias", "size": 0.0,
                 "severity": 0.0, "inception": 200, "ramp": 0}
    assert sim.truth(rows[300])["label"] == "compressor_contamination"
    assert sim.truth(rows[100]) == {"fault": 0, "label": "none", "size": 0.0, "severity": 0.0,
                                    "inception": 0, "ramp": 0}
    assert s.first_inception == 200


def test_library_fault_truth_names_it_and_gives_its_size_in_its_unit() -> None:
    s = _scenario([{"type": "bleed_leak", "size": 2.0, "inception": 100, "ramp": 400}],
                  fault={"type": "f2", "inception": 600, "ramp": 0})
    sim = Simulator(s)
    rows = [sim.step() for _ in range(700)]
    t = sim.truth(rows[299])
    assert (t["fault"], t["label"], t["size"], t["inception"], t["ramp"]) == (
        UNKNOWN, "bleed_leak", 2.0, 100, 400)
    assert t["severity"] == pytest.approx(0.5)
    both = sim.truth(rows[650])
    assert both["label"] == "thermocouple_drift+bleed_leak" and both["inception"] == 100
    assert rows[650]["fault_mask"] == 0b11


def test_live_fault_change_keeps_the_library_faults() -> None:
    s = _scenario([{"type": "bias", "channel": "qoc", "size": 50.0, "inception": 0,
                    "ramp": 0}])
    sim = Simulator(s)
    sim.step()
    sim.set_fault("f4", size=1.0, ramp=0)
    row = sim.step()
    assert row["fault"] == UNKNOWN and sim.truth(row)["label"] == "fuel_actuator_friction+qoc_bias"
    sim.clear_fault()
    row = sim.step()
    assert sim.truth(row)["label"] == "qoc_bias"


def test_step_run_and_batch_agree_with_library_faults() -> None:
    faults = [{"type": "stuck", "channel": "pccb", "inception": 150, "ramp": 100},
              {"type": "noise", "channel": "ff", "size": 0.002, "inception": 50, "ramp": 0},
              {"type": "actuator_deadband", "size": 1.0, "inception": 100, "ramp": 50}]
    s = _scenario(faults, profile=RAMPS, duration=400, noise=True)
    whole = simulate(s)
    sim = Simulator(s)
    parts = [sim.run(137), *[sim.step() for _ in range(63)], sim.run()]
    for k in ("ff", "pccb", "pocc", "fault", "fault_mask", "wf"):
        stepped = np.concatenate([np.atleast_1d(p[k]) for p in parts])
        assert np.array_equal(stepped, whole[k]), k
    other = _scenario(faults[:1], profile=RAMPS, duration=400, noise=True)
    batch = simulate_batch([s, other])
    assert np.array_equal(batch[0].measurements, whole.measurements)
    assert np.array_equal(batch[1].measurements, simulate(other).measurements)


def test_scenario_with_faults_round_trips_through_toml(tmp_path: Path) -> None:
    path = tmp_path / "two.toml"
    path.write_text("""name = "two"
seed = 5
duration = 300

[profile]
type = "constant"
value = 1.1

[fault]
type = "f2"

[[faults]]
type = "drift"
channel = "pamb"
size = 300.0
ramp = 100

[[faults]]
type = "actuator_friction"
size = 1.5
inception = 40
ramp = 0
""")
    s = load_scenario(path)
    assert s.fault_labels == ("thermocouple_drift", "pamb_drift", "actuator_friction")
    assert s.faults[0].inception == 250 and s.faults[1].ramp == 0
    assert Scenario.from_dict(s.to_dict(), source=s.source) == s
    assert "faults" not in load_scenario(builtin_dir() / "f1_nominal.toml").to_dict()
    assert s.twin().faults == () and s.twin().first_inception is None


# ---------------------------------------------------------------- format errors

BAD = [
    ({"faults": {"type": "f1"}}, "faults", "array of tables"),
    ({"faults": ["f1"]}, "faults[0]", "must be a table"),
    ({"faults": [{"size": 1.0}]}, "faults[0].type", "missing"),
    ({"faults": [{"type": "gremlin"}]}, "faults[0].type", "'gremlin' unknown"),
    ({"faults": [{"type": 3}]}, "faults[0].type", "must be a fault name"),
    ({"faults": [{"type": "bias", "size": 1.0}]}, "faults[0].channel", "missing"),
    ({"faults": [{"type": "noise", "channel": "speed", "size": 1.0}]}, "faults[0].channel",
     "'speed' unknown"),
    ({"faults": [{"type": "bleed_leak", "channel": "toc", "size": 1.0}]},
     "faults[0].channel", "not allowed"),
    ({"faults": [{"type": "bleed_leak"}]}, "faults[0].size", "missing"),
    ({"faults": [{"type": "bleed_leak", "size": 0.0}]}, "faults[0].size", "out of range"),
    ({"faults": [{"type": "bleed_leak", "size": "3%"}]}, "faults[0].size",
     "must be a number (in % of compressor delivery flow)"),
    ({"faults": [{"type": "compressor_flow_loss", "size": 25.0}]}, "faults[0].size",
     "(0, 20] % of corrected-flow capacity"),
    ({"faults": [{"type": "bias", "channel": "toc", "size": 400.0}]}, "faults[0].size",
     "[-150, 0) or (0, 150] K"),
    ({"faults": [{"type": "bias", "channel": "toc", "size": 0.0}]}, "faults[0].size",
     "out of range"),
    ({"faults": [{"type": "stuck", "channel": "toc", "size": 1.5}]}, "faults[0].size",
     "(0, 1]"),
    ({"faults": [{"type": "noise", "channel": "pocc", "size": -5.0}]}, "faults[0].size",
     "out of range"),
    ({"faults": [{"type": "f2", "size": 6.0}]}, "faults[0].size", "(0.0, 5.0]"),
    ({"faults": [{"type": "f1", "size": "big"}]}, "faults[0].size", "must be a number"),
    ({"faults": [{"type": "f1", "ramp": -5}]}, "faults[0].ramp", "out of range"),
    ({"faults": [{"type": "f1", "inception": 2000}]}, "faults[0].inception", "out of range"),
    ({"faults": [{"type": "drift", "channel": "av", "size": 0.1, "ramp": 0}]},
     "faults[0].ramp", ">= 1 for a drift"),
    ({"faults": [{"type": "f1", "until": 5}]}, "faults[0].until", "unknown field"),
    ({"faults": [{"type": "bias", "channel": "toc", "size": 1.0},
                 {"type": "bias", "channel": "toc", "size": 2.0}]}, "faults[1].type",
     "toc_bias is already injected by faults[0]"),
    ({"fault": {"type": "f1"}, "faults": [{"type": "compressor_contamination"}]},
     "faults[0].type", "already injected by fault"),
]


@pytest.mark.parametrize("extra, field, text", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_fault_entries_name_their_field(extra: dict, field: str, text: str) -> None:
    d = {"name": "bad", "seed": 1, "duration": 1000, "profile": {"type": "constant",
                                                                  "value": 1.2}, **extra}
    with pytest.raises(ScenarioError) as err:
        Scenario.from_dict(d)
    assert err.value.field == field
    assert text in str(err.value)


# ---------------------------------------------------------------- held-out suites

UNKNOWN_DIR = builtin_dir() / "unknown"


def test_unknown_suites_hold_library_faults_with_the_documented_roles() -> None:
    scs = [load_scenario(p) for p in sorted(UNKNOWN_DIR.glob("*.toml"))]
    by_suite: dict[str, list[Scenario]] = {}
    for s in scs:
        by_suite.setdefault(s.suite, []).append(s)
        assert s.fault.code == 0 and s.faults, s.name
        assert len(s.faults) > 1 or not s.faults[0].preset, s.name  # never one preset alone
        assert s.role == {"validation-unknown": "validation", "test-unknown": "test",
                          "test-unknown2": "test", "validation-pairs": "validation",
                          "validation-pairs2": "validation"}[s.suite]
    assert {k: len(v) for k, v in by_suite.items()} == {
        "validation-unknown": 9, "test-unknown": 30, "test-unknown2": 50, "validation-pairs": 30,
        "validation-pairs2": 30}
    val = {f.label for s in by_suite["validation-unknown"] for f in s.faults}
    test = {f.label for s in by_suite["test-unknown"] for f in s.faults}
    # the second test suite: the same cases under all five profile kinds, sizes scaled
    again = {}
    for s in by_suite["test-unknown2"]:
        again.setdefault(s.name.split("_", 1)[1].rsplit("_", 1)[0], set()).add(s.profile.kind)
    first = {s.name.split("_", 1)[1].rsplit("_", 1)[0] for s in by_suite["test-unknown"]}
    assert set(again) == first and all(len(k) == 5 for k in again.values())
    assert {f.label for s in by_suite["test-unknown2"] for f in s.faults} == test
    assert not val & (test - {"compressor_contamination"})  # validation never sees a test fault
    assert len({s.seed for s in scs}) == len(scs)
    # the validation pairs: the test suites' two-fault cases, each kind in both variants,
    # the second suite the same runs on other seeds
    runs = {}
    for suite in ("validation-pairs", "validation-pairs2"):
        pairs = {}
        for s in by_suite[suite]:
            assert len(s.faults) == 2, s.name
            pairs.setdefault("+".join(s.fault_labels), set()).add((s.profile.kind, s.name[-1]))
        assert set(pairs) == {"+".join(s.fault_labels) for s in by_suite["test-unknown"]
                              if len(s.faults) == 2}
        assert all(len(v) == 10 for v in pairs.values())
        runs[suite] = {s.name.split("_", 1)[1]: s.faults for s in by_suite[suite]}
    assert runs["validation-pairs"] == runs["validation-pairs2"]


def test_unknown_readme_table_is_generated_from_detection_json() -> None:
    sys.path.insert(0, str(builtin_dir()))
    try:
        import generate_unknown as gen
    finally:
        sys.path.remove(str(builtin_dir()))
    data = json.loads((UNKNOWN_DIR / "detection.json").read_text())
    readme = (UNKNOWN_DIR / "README.md").read_text()
    assert f"{gen.BEGIN}\n{gen.table(data)}\n{gen.END}" in readme
    names = sorted(p.stem for p in UNKNOWN_DIR.glob("*.toml"))
    assert sorted(r["run"] for r in data["runs"]) == names
    for r in data["runs"]:
        s = load_scenario(UNKNOWN_DIR / f"{r['run']}.toml")
        assert (r["faults"], r["spec"], r["seed"], r["suite"]) == (
            "+".join(s.fault_labels), gen.describe(s), s.seed, s.suite), r["run"]


def test_first_fault_is_the_earliest_of_fault_and_faults_entries() -> None:
    lib = _scenario([{"type": "turbine_leak", "size": 2.0, "inception": 300, "ramp": 0}])
    assert lib.first_fault == (UNKNOWN, None) and lib.first_inception == 300
    pre = _scenario([{"type": "f3", "size": 0.5, "inception": 150, "ramp": 0},
                     {"type": "bias", "channel": "toc", "size": 2.0, "inception": 100,
                      "ramp": 0}], fault={"type": "f1", "inception": 400, "ramp": 0})
    assert pre.first_fault == (UNKNOWN, None) and pre.first_inception == 100
    later = _scenario([{"type": "f3", "size": 0.5, "inception": 150, "ramp": 0}],
                      fault={"type": "f1", "inception": 400, "ramp": 0})
    assert later.first_fault == (3, 0.5)
    assert _scenario([]).first_fault == (0, None)
