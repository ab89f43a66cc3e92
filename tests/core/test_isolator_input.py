"""The isolator's residual channels: the bank's four, and for the shipped default isolator the
fuel-path residual of ff as a fifth, ready only when that residual is; and what the fifth
channel does for fuel actuator friction (f4) on a simulated run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gt_fdi import NONE
from gt_fdi.isolate import Isolator, load_classifier
from gt_fdi.isolate.direction import isolator_input, load_direction_model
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
    with pytest.raises(ValueError, match="4 or 5 residual channels, this one 6"):
        isolator_input(6, R, ready)


def test_message_input_follows_the_isolator(shipped):
    model, cfg = shipped
    assert model.channels == 5 and model.n_in == 10  # the shipped default takes ff too
    r = np.array([0.1, 0.2, 0.3, 0.4])
    row, ok = message_input(DirectionIsolator(model, cfg), r, True, 0.5, True)
    assert row.tolist() == [0.1, 0.2, 0.3, 0.4, 0.5] and ok
    _, ok = message_input(DirectionIsolator(model, cfg), r, True, math.nan, False)
    assert not ok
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
    R, ready = isolator_input(model.channels, res["residual"], res["ready"],
                              res["fuel_residual"])
    d = isolate_episodes(model, R, res["detected"], ready, cfg)
    named = d.fault[np.isin(d.fault, (1, 2, 3, 4))]
    assert named.size and set(named.tolist()) == {4}
    assert np.isfinite(d.size[d.fault == 4]).all()
    R, ready = isolator_input(model.channels, res["residual"], res["ready"], None)
    blind = isolate_episodes(model, R, res["detected"], ready, cfg)
    assert np.all(blind.fault == NONE)
