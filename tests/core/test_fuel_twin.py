"""The oracle's fuel-path reference: the fuel-path twin keeps every fault outside the fuel
path, so the oracle's ff channel sees the actuator's faults and not the governor's answer to a
gas-path fault (which needs the unmeasured load to predict)."""

from __future__ import annotations

import numpy as np

from gt_fdi import FUEL_ACTUATOR_FRICTION, NONE, TURBINE_SEAL_DAMAGE
from gt_fdi.detector_calibration import fuel_twin_measurements
from gt_fdi.plant import simulate
from gt_fdi.scenario import Scenario

BASE = {"name": "s", "seed": 3, "duration": 1500,
        "profile": {"type": "random", "low": 1.0, "high": 1.3}}


def scen(**extra) -> Scenario:
    return Scenario.from_dict({**BASE, **extra})


def test_fuel_path_twin_drops_the_fuel_path_faults_only() -> None:
    s = scen(fault={"type": "f3", "inception": 300, "ramp": 0, "size": 1.0},
             faults=[{"type": "f4", "inception": 400, "ramp": 0, "size": 1.0},
                     {"type": "actuator_deadband", "inception": 400, "ramp": 0, "size": 1.0},
                     {"type": "bias", "channel": "ff", "size": 0.01, "inception": 400,
                      "ramp": 0},
                     {"type": "bias", "channel": "toc", "size": 2.0, "inception": 400,
                      "ramp": 0},
                     {"type": "turbine_leak", "inception": 500, "ramp": 0, "size": 2.0}])
    t = s.fuel_path_twin()
    assert t.fault.code == TURBINE_SEAL_DAMAGE and not t.noise.enabled
    assert [(f.kind, f.channel) for f in t.faults] == [("bias", "toc"), ("turbine_leak", "")]
    assert (t.seed, t.duration, t.profile) == (s.seed, s.duration, s.profile)
    f4 = scen(fault={"type": "f4", "inception": 300, "ramp": 0, "size": 1.0}).fuel_path_twin()
    assert f4.fault.code == NONE and f4.faults == ()
    assert s.fault.code != FUEL_ACTUATOR_FRICTION  # the input is untouched


def test_oracle_ff_sees_the_actuator_fault_and_not_the_governor_answer() -> None:
    f3 = scen(fault={"type": "f3", "inception": 300, "ramp": 0, "size": 2.0})
    run, twin = simulate(f3), simulate(f3.twin())
    after = slice(600, None)
    closed = run.measurements[after, 1] - twin.measurements[after, 1]
    fuel = run.measurements[after, 1] - fuel_twin_measurements(f3, twin)[after, 1]
    noise = np.std(fuel)
    # the governor opens the fuel to hold the speed against the leak: the closed-loop twin
    # (no leak) charges that to ff, the fuel-path twin (same leak) does not
    assert np.mean(closed) > 5 * noise
    assert abs(np.mean(fuel)) < 0.5 * noise
    f4 = scen(fault={"type": "f4", "inception": 300, "ramp": 0, "size": 2.0})
    twin4 = simulate(f4.twin())
    # every fault in the fuel path: the reference is the fault-free twin's ff itself
    assert np.array_equal(fuel_twin_measurements(f4, twin4), twin4.measurements)
