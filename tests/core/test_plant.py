"""Plant simulator: physics balances, envelope, nonlinearity, faults, determinism, API."""

from __future__ import annotations

import argparse
import csv

import numpy as np
import pytest

from gt_fdi import FUEL_ACTUATOR_FRICTION, NONE, THERMOCOUPLE_DRIFT
from gt_fdi.plant import (
    DEFAULT,
    PlantEnvelopeError,
    Simulator,
    simulate,
    simulate_batch,
    steady_state,
)
from gt_fdi.scenario import Scenario, builtin_dir, load_scenario

AV_GRID = (0.95, 1.05, 1.15, 1.25, 1.35, 1.50)
SIGMA = np.array([DEFAULT.sig_q_rel * 4675.0, DEFAULT.sig_t, 2300.0, 2400.0])  # approx


def constant(av: float, fault: str = "none", duration: int = 400, **fault_kw) -> Scenario:
    d = {"name": "const", "seed": 5, "duration": duration,
         "profile": {"type": "constant", "value": av},
         "fault": {"type": fault, "inception": 10, "ramp": 0, **fault_kw}}
    if fault == "none":
        d["fault"] = {"type": "none"}
    return Scenario.from_dict(d)


def table(points: list[list[float]], duration: int, fault: str = "none", seed: int = 5,
          **fault_kw) -> Scenario:
    return Scenario.from_dict({
        "name": "table", "seed": seed, "duration": duration,
        "profile": {"type": "table", "points": points},
        "fault": {"type": fault, **fault_kw}})


def settled(av: float) -> dict[str, float]:
    sim = Simulator(constant(av), noise=False)
    return sim.step()


# ------------------------------------------------------------------ steady state


@pytest.mark.parametrize("av", AV_GRID)
def test_steady_state_balances_and_envelope(av: float) -> None:
    s = settled(av)
    p = DEFAULT
    # equilibrium reached
    assert abs(s["domega"]) < 1e-6 and abs(s["n"] - 1.0) < 1e-4
    # mass balance: compressor = bleed + combustor; turbine = combustor + fuel; valve = all
    assert s["wc"] == pytest.approx(s["wb"] + s["wcc"], rel=1e-3)
    assert s["wt"] == pytest.approx(s["wcc"] + s["wf"], rel=1e-3)
    assert s["wv"] == pytest.approx(s["wc"] + s["wf"], rel=1e-3)
    # energy: heat release = enthalpy rise of the gas (inlet -> valve) + net shaft work
    dh = s["wv"] * p.cpg * s["t4"] - s["wc"] * p.cpa * s["t1"]
    assert s["q"] == pytest.approx(dh + (s["pt"] - s["pc"]), rel=5e-3)
    assert s["pt"] - s["pc"] == pytest.approx(s["ploss"], rel=5e-3)
    # documented envelope (docs/plant.md)
    assert 850.0 < s["t3"] < 1450.0
    assert 595.0 < s["t2"] < 645.0
    assert 19.0 < s["wc"] < 21.0
    assert 9.5 < s["p2"] / s["p1"] < 13.0
    assert s["sm"] > 0.08
    assert s["p2"] > s["p3"] > s["p4"] > p.pamb
    # sensors settled on the true values and published without noise
    assert s["toc"] == pytest.approx(s["t2"], abs=1e-6)
    assert s["pocc"] == pytest.approx(s["p3"], rel=1e-9)
    assert s["pccb"] == pytest.approx(s["p2"], rel=1e-9)
    assert s["qoc"] == pytest.approx(s["qc"], rel=1e-9)


@pytest.mark.parametrize("a0", [0.98, 1.20, 1.45])
def test_governor_holds_speed_through_valve_step(a0: float) -> None:
    r = simulate(table([[0, a0], [100, a0], [101, a0 + 0.03], [400, a0 + 0.03]], 400),
                 noise=False)
    n = r["n"]
    assert np.abs(n - 1.0).max() < 0.005  # within +-0.5 %
    assert np.abs(n[101:] - 1.0).max() > 1e-4  # the step does disturb the speed
    assert np.abs(n[101 + 75:] - 1.0).max() < 5e-4  # settled 6 s after the step
    assert r["ff"][-1] != pytest.approx(r["ff"][50], rel=1e-3)  # fuel moved instead


def test_steady_state_gains_are_nonlinear() -> None:
    keys = ("qoc", "toc", "pocc", "pccb")
    ys = np.array([[settled(av)[k] for k in keys] for av in AV_GRID])
    gains = np.diff(ys, axis=0) / np.diff(AV_GRID)[:, None]
    ratio = np.abs(gains).max(axis=0) / np.abs(gains).min(axis=0)
    for k, g, q in zip(keys, gains.T, ratio, strict=True):
        print(f"d{k}/dav over {AV_GRID}: {np.array2string(g, precision=4)}; ratio {q:.2f}")
    assert np.all(np.sign(gains) == np.sign(gains[0]))  # monotonic over the range
    assert np.all(ratio >= 2.0)


# ------------------------------------------------------------------ faults


def _fault_vs_twin(fault: str, av: float = 1.2) -> tuple[np.ndarray, object, object]:
    s = constant(av, fault, duration=500)
    r, t = simulate(s, noise=False), simulate(s.twin())
    return (r.outputs - t.outputs)[-1], r, t


def test_f1_compressor_contamination_directions() -> None:
    d, r, t = _fault_vs_twin("f1")
    assert d[0] < -2 * SIGMA[0] and d[2] < -5 * SIGMA[2] and d[3] < -5 * SIGMA[3]
    assert d[1] > 0.0  # efficiency loss outweighs the lower pressure ratio
    assert r["eta_c"][-1] < t["eta_c"][-1] and r["wc"][-1] < t["wc"][-1]
    assert r["sm"][-1] < t["sm"][-1]


def test_f2_thermocouple_drift_changes_measured_toc_only() -> None:
    d, r, t = _fault_vs_twin("f2")
    assert d[1] == pytest.approx(DEFAULT.f2_drift, abs=1e-9)
    assert np.all(d[[0, 2, 3]] == 0.0)
    assert np.array_equal(r["t2"], t["t2"])  # gas temperature unchanged
    assert np.array_equal(r["toc_sensor"], t["toc_sensor"])


def test_f3_turbine_seal_damage_directions() -> None:
    d, r, t = _fault_vs_twin("f3")
    assert d[0] > 0.0 and d[1] > 0.5 * SIGMA[1]
    assert d[2] > 5 * SIGMA[2] and d[3] > 5 * SIGMA[3]
    assert r["eta_t"][-1] < t["eta_t"][-1] and r["wf"][-1] > t["wf"][-1]
    assert r["t3"][-1] > t["t3"][-1]


def test_f4_actuator_friction_dynamic_not_steady() -> None:
    pts = [[0, 1.10]]
    for i, k in enumerate(range(150, 1350, 150)):
        a = 1.10 if i % 2 else 1.14
        pts += [[k - 1, pts[-1][1]], [k, a]]
    s = table(pts, 1350, "f4", inception=100, ramp=0)
    r, t = simulate(s, noise=False), simulate(s.twin())
    d = r.outputs - t.outputs
    after = d[300:]
    # dynamic effect: visible pressure deviations after the valve steps
    assert np.abs(after[:, 2]).max() > 1.0 * SIGMA[2]
    assert np.sqrt((after[:, 2] ** 2).mean()) > 0.2 * SIGMA[2]
    # no steady offset: window means stay well below the noise level
    for a in range(300, 1350, 150):
        assert np.all(np.abs(d[a:a + 150].mean(axis=0)) < 0.25 * SIGMA)
    assert r["stuck"][300:].mean() > 0.3 and t["stuck"].max() == 0.0


def test_fault_ramp_and_truth_labels() -> None:
    s = load_scenario(builtin_dir() / "f2_nominal.toml")
    r = simulate(s)
    k0, ramp = s.fault.inception, s.fault.ramp
    assert np.all(r.fault[:k0] == NONE) and np.all(r.fault[k0:] == THERMOCOUPLE_DRIFT)
    assert np.all(r.fault_size[:k0] == 0.0)
    assert r.fault_size[k0 + ramp // 2] == pytest.approx(0.5, abs=0.01)
    assert np.all(r.fault_size[k0 + ramp:] == 1.0)
    assert np.all(np.diff(r.fault_size) >= 0.0)
    assert r["drift"][-1] == pytest.approx(DEFAULT.f2_drift)


def test_live_fault_injection_and_clearing() -> None:
    sim = Simulator(constant(1.2, duration=300), noise=False)
    for _ in range(20):
        sim.step()
    sim.set_fault(FUEL_ACTUATOR_FRICTION, size=2.0, ramp=10)
    rows = [sim.step() for _ in range(20)]
    assert rows[0]["fault"] == FUEL_ACTUATOR_FRICTION and rows[-1]["fault_size"] == 2.0
    sim.clear_fault()
    row = sim.step()
    assert row["fault"] == NONE and row["fault_size"] == 0.0 and row["sample"] == 40
    sim.set_fault("f2", size=1.0, ramp=0)
    row = sim.step()
    assert row["fault"] == THERMOCOUPLE_DRIFT
    assert row["toc"] - row["toc_sensor"] == pytest.approx(DEFAULT.f2_drift)


# ------------------------------------------------------------------ determinism / API


def test_same_seed_bit_identical_and_seeds_differ() -> None:
    s = load_scenario(builtin_dir() / "f1_nominal.toml")
    a, b = simulate(s), simulate(s)
    for k in a.columns:
        assert np.array_equal(a[k], b[k]), k
    c = simulate(Scenario.from_dict({**s.to_dict(), "seed": s.seed + 1}))
    assert not np.array_equal(a.measurements, c.measurements)
    assert not np.array_equal(a["av_true"], c["av_true"])


def test_step_equals_block_run() -> None:
    s = load_scenario(builtin_dir() / "f4_nominal.toml")
    block = Simulator(s)
    res1 = block.run(300)
    live = Simulator(s)
    rows = [live.step() for _ in range(300)]
    for k in res1.columns:
        assert np.array_equal(res1[k], np.array([r[k] for r in rows])), k
    # mid-run fault injection in both paths
    block.set_fault("f3", 1.0, ramp=50)
    live.set_fault("f3", 1.0, ramp=50)
    res2 = block.run(5000)  # noise chunk boundary (4096) is crossed
    rows2 = [live.step() for _ in range(5000)]
    assert np.array_equal(res2.measurements, np.array([[r[k] for k in (
        "av", "ff", "qoc", "toc", "pocc", "pccb")] for r in rows2]))


def test_twin_is_fault_free_noise_free_same_profile() -> None:
    s = load_scenario(builtin_dir() / "f1_nominal.toml")
    r, t = simulate(s), simulate(s.twin())
    t2 = simulate(s, noise=False, fault=False)
    assert np.array_equal(t.measurements, t2.measurements)
    assert np.array_equal(r["av_true"], t["av_true"])
    assert np.all(t.fault == NONE)
    assert np.array_equal(t["av"], t["av_true"])  # no noise
    res = r.outputs[:250] - t.outputs[:250]  # before inception: noise only
    assert np.allclose(res.std(axis=0) / SIGMA, 1.0, atol=0.35)


def test_batch_equals_single_runs() -> None:
    names = ("fault_free", "f1_nominal", "f3_nominal")
    sc = [load_scenario(builtin_dir() / f"{n}.toml") for n in names]
    batch = simulate_batch(sc)
    for s, b in zip(sc, batch, strict=True):
        assert np.array_equal(simulate(s).measurements, b.measurements)


def test_envelope_violation_stops_cleanly() -> None:
    s = table([[0, 1.0], [100, 1.0], [400, 0.70]], 500)
    with pytest.raises(PlantEnvelopeError) as ei:
        simulate(s)
    e = ei.value
    assert e.variable in ("tit", "surge_margin") and 100 < e.sample < 400
    assert f"sample {e.sample}" in str(e) and "limit" in str(e)
    assert e.value > e.limit if e.variable == "tit" else e.value < e.limit
    assert len(e.result) == e.sample
    assert np.all(np.isfinite(e.result.measurements))
    with pytest.raises(PlantEnvelopeError, match="no steady state at the initial valve angle"):
        steady_state(0.5)


def test_result_csv_and_cli(tmp_path) -> None:
    from gt_fdi.commands import simulate as cmd

    parser = argparse.ArgumentParser()
    cmd.register(parser.add_subparsers())
    out = tmp_path / "run.csv"
    args = parser.parse_args(["simulate", "f2_nominal", "--out", str(out), "--duration", "300",
                              "--quiet"])
    assert args.func(args) == 0
    with out.open() as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == 301
    head = rows[0]
    for col in ("sample[-]", "av[rad]", "ff[kg/s]", "qoc[N m]", "toc[K]", "pocc[Pa]",
                "pccb[Pa]", "fault[-]", "t3[K]", "wc[kg/s]", "pc[W]"):
        assert col in head
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nseed = 1\nduration = 10\n[profile]\ntype = "wobble"\n')
    args = parser.parse_args(["simulate", str(bad), "--out", str(tmp_path / "b.csv")])
    assert args.func(args) == 2
    npz = tmp_path / "run.npz"
    args = parser.parse_args(["simulate", "fault_free", "--out", str(npz), "--duration", "50",
                              "--quiet"])
    assert args.func(args) == 0
    assert len(np.load(npz)["toc"]) == 50
