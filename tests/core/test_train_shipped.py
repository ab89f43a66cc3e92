"""The shipped models in models/: behaviour on fresh runs the pipeline never saw.

Tolerances (documented in docs/method.md, "Checks on the shipped models"): with beta = 2 a
Gaussian residual leaves its band on 4.55 % of the samples; the residuals are not exactly
Gaussian nor white and the test run is a different operating profile, so the alarm rate of
each residual on a fault-free test run is accepted in [1 %, 10 %], and the mean residual must
stay within 0.5 sigma of the threshold-set mean.
"""

from __future__ import annotations

import numpy as np
import pytest

from gt_fdi import OUTPUTS
from gt_fdi.dataset import generate, ident_dir, load_split_scenarios
from gt_fdi.ident import mse
from gt_fdi.plant import simulate
from gt_fdi.scenario import load_scenario
from gt_fdi.scheme import load_scheme, residuals_for_run

K0 = 250


@pytest.fixture(scope="module")
def scheme():
    return load_scheme()  # MLP bank, default mode, beta 2


@pytest.fixture(scope="module")
def test_scenario():
    sc = load_scenario(ident_dir() / "test_random.toml")
    assert sc.role == "test"
    return sc


@pytest.fixture(scope="module")
def fault_free(scheme, test_scenario):
    return residuals_for_run(scheme, simulate(test_scenario))


def test_fault_free_test_run_residuals_are_centred(scheme, fault_free):
    R = fault_free["residual"][fault_free["ready"]]
    b = scheme.band
    offset = np.abs(R.mean(axis=0) - b.mu) / b.sigma
    assert np.all(offset < 0.5), dict(zip(OUTPUTS, offset.round(3), strict=True))
    assert np.all(np.abs(R.mean(axis=0)) < 0.5 * b.sigma)


def test_fault_free_alarm_rate_matches_beta(scheme, fault_free):
    rd = fault_free["ready"]
    rate = fault_free["alarm"][rd].mean(axis=0)
    assert np.all((rate >= 0.01) & (rate <= 0.10)), dict(zip(OUTPUTS, rate.round(4),
                                                             strict=True))
    # wider bands, fewer alarms
    r3 = scheme.with_beta(3.0).band.alarms(fault_free["residual"][rd]).mean(axis=0)
    assert np.all(r3 < rate)


@pytest.mark.parametrize("fault", [1, 2, 3, 4])
def test_each_nominal_fault_leaves_the_band_after_inception(scheme, test_scenario, fault):
    sc = test_scenario.with_fault(fault, size=1.0, inception=K0, ramp=1000)
    assert sc.role == "test"
    res = residuals_for_run(scheme, simulate(sc))
    k = np.arange(len(res["ready"]))
    before = res["ready"] & (k < K0)
    after = res["ready"] & (k >= K0)
    rb = res["alarm"][before].mean(axis=0)
    ra = res["alarm"][after].mean(axis=0)
    # at least one residual alarms clearly more often after inception than before
    ratio = ra / np.maximum(rb, 0.02)
    assert ratio.max() >= 2.0, dict(before=rb.round(3), after=ra.round(3))
    assert res["detected"][after].mean() > res["detected"][before].mean()


def test_mlp_beats_arx_on_validation_mse_recomputed():
    """Recomputed from freshly simulated validation runs (not read from the metadata)."""
    mlp = load_scheme(bank="mlp")
    arx = load_scheme(bank="arx")
    val = generate({"validation": load_split_scenarios(splits=("validation",))["validation"]})
    u = val.u("validation")
    for mode in ("one_step", "free_run"):
        for o in OUTPUTS:
            y = val.y("validation", o)
            e_mlp = mse(y, mlp.predictors[o].predict(u, y, mode))
            e_arx = mse(y, arx.predictors[o].predict(u, y, mode))
            assert e_mlp < e_arx, (o, mode, e_mlp, e_arx)
            stored = mlp.metadata["extra"]["table1"][o]["mlp"][f"validation_{mode}_mse"]
            assert e_mlp == pytest.approx(stored, rel=1e-4)


def test_model_error_on_an_unseen_test_run_is_smaller_for_the_mlp(test_scenario):
    """Against the noise-free twin of a test-role run, the MLP's free-run model error is
    below the ARX baseline's for every output."""
    mlp = load_scheme(bank="mlp")
    arx = load_scheme(bank="arx")
    d = generate({"test": [test_scenario]}, purpose="evaluation")
    u = d.u("test")
    for o in OUTPUTS:
        y, twin = d.y("test", o), d.twin("test", o)
        e_mlp = mse(twin, mlp.predictors[o].predict(u, y, "free_run"))
        e_arx = mse(twin, arx.predictors[o].predict(u, y, "free_run"))
        assert e_mlp < e_arx, (o, e_mlp, e_arx)
