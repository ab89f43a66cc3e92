"""The isolator's residual channels: the bank's four, and for the shipped default isolator the
fuel-path residual of ff as a fifth and the toc parity residual as a sixth, a sample ready only
when each of them is; and what the fifth channel does for fuel actuator friction (f4) on a
simulated run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gt_fdi import NONE
from gt_fdi.isolate import Isolator, load_classifier
from gt_fdi.isolate.direction import isolator_input, load_direction_model, run_input
from gt_fdi.isolate.episode import DirectionIsolator, EpisodeConfig, isolate_episodes, message_input
from gt_fdi.paths import models_dir
from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario
from gt_fdi.scheme import load_scheme, residuals_for_run


@pytest.fixture(scope="module")
def shipped():
    model, meta = load_direction_model(models_dir() / "isolator.json")
    return model, EpisodeConfig(**meta["extra"]["episode"]["chosen"])


def test_four_channels_pass_through_and_five_append_the_fuel_path_residual():
    R, ready = np.arange(12.0).reshape(3, 4), np.array([True, True, False])
    same, rd = isolator_input(4, R, ready, np.ones(3))
    assert np.array_equal(same, R) and np.array_equal(rd, ready)
    ff = np.array([0.5, np.nan, 0.7])
    R5, rd5 = isolator_input(5, R, ready, ff)
    assert R5.shape == (3, 5) and np.array_equal(R5[:, :4], R) and R5[0, 4] == 0.5
    assert rd5.tolist() == [True, False, False]  # NaN fuel residual: not ready
    _, rd5 = isolator_input(5, R, ready, ff, np.array([False, True, True]))
    assert rd5.tolist() == [False, False, False]  # ff_ready false: not ready either
    row, ok = isolator_input(5, R[0], True, 0.25, True)
    assert row.tolist() == [0.0, 1.0, 2.0, 3.0, 0.25] and ok is True
    _, ok = isolator_input(5, R[0], True, None)
    assert ok is False  # no fuel-path residual at all
    par = np.array([1.5, 2.5, np.nan])
    R6, rd6 = isolator_input(6, R, np.ones(3, bool), np.array([0.5, 0.6, 0.7]),
                             parity_residual=par)
    assert R6.shape == (3, 6) and R6[:, 4].tolist() == [0.5, 0.6, 0.7]
    assert R6[:2, 5].tolist() == [1.5, 2.5] and rd6.tolist() == [True, True, False]
    _, rd6 = isolator_input(6, R, np.ones(3, bool), np.array([0.5, np.nan, 0.7]), None, par,
                            np.array([False, True, True]))
    assert rd6.tolist() == [False, False, False]  # parity_ready false, a NaN ff, a NaN parity
    row, ok = isolator_input(6, R[0], True, 0.25, True, -1.0, True)
    assert row.tolist() == [0.0, 1.0, 2.0, 3.0, 0.25, -1.0] and ok is True
    _, ok = isolator_input(6, R[0], True, 0.25, True)
    assert ok is False  # no toc parity residual at all
    with pytest.raises(ValueError, match="4, 5 or 6 residual channels, this one 7"):
        isolator_input(7, R, ready)


def test_message_input_follows_the_isolator(shipped):
    model, cfg = shipped
    assert model.channels == 6 and model.n_in == 12  # the shipped default: ff and parity too
    r = np.array([0.1, 0.2, 0.3, 0.4])
    row, ok = message_input(DirectionIsolator(model, cfg), r, True, 0.5, True, -0.6, True)
    assert row.tolist() == [0.1, 0.2, 0.3, 0.4, 0.5, -0.6] and ok
    _, ok = message_input(DirectionIsolator(model, cfg), r, True, math.nan, False, -0.6, True)
    assert not ok
    _, ok = message_input(DirectionIsolator(model, cfg), r, True, 0.5, True)
    assert not ok  # a message without the parity channel
    clf, _ = load_classifier(models_dir() / "classifier.json")
    row, ok = message_input(Isolator.from_classifier(clf), r, True, math.nan, False)
    assert row.tolist() == r.tolist() and ok  # the paper preset keeps the four residuals


def test_fuel_actuator_friction_is_named_from_the_fuel_path_channel(shipped):
    """f4 at nominal size: named f4 by the end of the run with the fuel-path residual; the
    same residuals without it are never ready for this isolator (NONE throughout)."""
    model, cfg = shipped
    sc = load_scenario(builtin_dir() / "f4_nominal.toml")
    res = residuals_for_run(load_scheme(detector="sequential"), simulate(sc))
    assert res["detected"][sc.fault.inception:].any()
    R, ready = run_input(model.channels, res)
    d = isolate_episodes(model, R, res["detected"], ready, cfg)
    named = d.fault[np.isin(d.fault, (1, 2, 3, 4))]
    assert named.size and set(named.tolist()) == {4}
    assert np.isfinite(d.size[d.fault == 4]).all()
    R, ready = isolator_input(model.channels, res["residual"], res["ready"], None,
                              parity_residual=res["parity_residual"])
    blind = isolate_episodes(model, R, res["detected"], ready, cfg)
    assert np.all(blind.fault == NONE)


def test_thermocouple_drift_is_named_with_the_parity_channel(shipped):
    """f2 at nominal size: named f2 with the toc parity residual; without it the samples are
    never ready for this isolator (NONE throughout)."""
    model, cfg = shipped
    sc = load_scenario(builtin_dir() / "f2_nominal.toml")
    res = residuals_for_run(load_scheme(detector="sequential"), simulate(sc))
    par = res["parity_residual"]
    assert np.isfinite(par[sc.fault.inception:]).all()
    R, ready = run_input(model.channels, res)
    d = isolate_episodes(model, R, res["detected"], ready, cfg)
    named = d.fault[np.isin(d.fault, (1, 2, 3, 4))]
    assert named.size and set(named.tolist()) == {2}
    R, ready = isolator_input(model.channels, res["residual"], res["ready"],
                              res["fuel_residual"])
    assert np.all(isolate_episodes(model, R, res["detected"], ready, cfg).fault == NONE)
