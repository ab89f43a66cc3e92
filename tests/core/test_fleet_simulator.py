"""The fleet simulator: every turbine equals its own single run, sample by sample."""

from __future__ import annotations

import numpy as np
import pytest

from gt_fdi.fleet.simulator import FIELDS, FleetSimulator
from gt_fdi.fleet.spec import TurbineSpec, fleet_from_dict
from gt_fdi.plant.runner import simulate


def _turbines() -> tuple[TurbineSpec, ...]:
    doc = {"name": "t", "seed": 5, "sites": [
        {"name": "a", "turbines": 2, "duration": 300, "profile": "mixed",
         "faults": {"fraction": 1.0, "inception": [10, 100], "ramp": [0, 50]}},
        {"name": "b", "turbines": 1, "duration": 170}]}
    return fleet_from_dict(doc).turbines


def test_each_turbine_equals_its_own_run() -> None:
    turbines = _turbines()
    sim = FleetSimulator(turbines, block=125)
    runs = [simulate(t.scenario) for t in turbines]
    n_max = max(len(r) for r in runs)
    for k in range(n_max + 3):
        s = sim.step()
        assert s.sample == k and s.ids == tuple(t.id for t in turbines)
        for i, r in enumerate(runs):
            if k < len(r):
                assert s.present[i]
                want = np.array([r[c][k] for c in FIELDS])
                np.testing.assert_array_equal(s.values[i], want)
                assert s.fault[i] == r.fault[k] and s.fault_size[i] == r.fault_size[k]
            else:
                assert not s.present[i] and np.all(np.isnan(s.values[i]))
    assert sim.done
    assert s.values.shape == (3, 8) and s.fault.dtype == np.uint8


def test_block_size_does_not_change_the_samples() -> None:
    turbines = _turbines()
    a, b = FleetSimulator(turbines, block=125), FleetSimulator(turbines, block=7)
    for _ in range(260):
        sa, sb = a.step(), b.step()
        np.testing.assert_array_equal(sa.values, sb.values)
        np.testing.assert_array_equal(sa.present, sb.present)


def test_refills_are_staggered_over_the_block() -> None:
    """After the first step, each step simulates ahead n / block turbines, not all every
    block steps (a publishing stall)."""
    doc = {"name": "t", "seed": 3, "sites": [{"name": "a", "turbines": 8, "duration": 400}]}
    turbines = fleet_from_dict(doc).turbines
    sim = FleetSimulator(turbines, block=4)
    sim.step()
    assert sim.refilled == 8
    counts = []
    for _ in range(40):
        sim.step()
        counts.append(sim.refilled)
    assert counts == [2] * 40


def test_repeated_ids_rejected() -> None:
    t = _turbines()[0]
    with pytest.raises(ValueError, match="unique"):
        FleetSimulator([t, t])


def test_noise_across_the_single_simulators_chunk() -> None:
    """Block-wise noise draws past 4096 samples equal one whole-run draw."""
    doc = {"name": "t", "seed": 9, "sites": [{"name": "a", "turbines": 1, "duration": 4400}]}
    t = fleet_from_dict(doc).turbines
    r = simulate(t[0].scenario)
    sim = FleetSimulator(t, block=125)
    got = np.array([sim.step().values[0] for _ in range(4400)])
    np.testing.assert_array_equal(got, np.column_stack([r[c] for c in FIELDS]))
