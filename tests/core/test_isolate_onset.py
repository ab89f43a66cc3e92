"""Onset Gaussians of the default isolator: an abrupt fault's transient direction is accepted
as its class, the settled direction and the size estimate are unchanged, the model file keeps
them, and training takes the onsets of abrupt single-fault runs only."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from gt_fdi import NONE
from gt_fdi.ident.io import ModelFileError
from gt_fdi.isolate.direction import (
    DirectionModel,
    fit_direction_model,
    load_direction_model,
    save_direction_model,
)
from gt_fdi.training.isolator import onset_patterns

FAULTS = (1, 2, 3, 4)
#: settled signature directions of four classes in 8 symptom columns (4 signed, 4 energies),
#: and a transient that class 3 shows first, unlike all four
SETTLED = np.eye(8)[:4] + 0.3 * np.eye(8)[4:]
TRANSIENT_3 = np.eye(8)[7] * 1.0 + np.eye(8)[0] * 0.2


def _patterns(directions: np.ndarray, labels, n: int, seed: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """``n`` noisy patterns of length 5-10 around each of ``directions``."""
    rng = np.random.default_rng(seed)
    X, y = [], []
    for d, f in zip(directions, labels, strict=True):
        u = d / np.linalg.norm(d) + 0.03 * rng.standard_normal((n, d.size))
        X.append(np.abs(u) * rng.uniform(5, 10, (n, 1)))
        y.append(np.full(n, f))
    return np.concatenate(X), np.concatenate(y)


@pytest.fixture(scope="module")
def models():
    X, y = _patterns(SETTLED, FAULTS, 200, 0)
    # onsets: the transient for class 3, the settled direction for the others
    onset = _patterns(np.vstack([SETTLED[:2], TRANSIENT_3, SETTLED[3]]), FAULTS, 100, 1)
    plain = fit_direction_model(X, y, FAULTS, max_distance=4.0)
    return plain, fit_direction_model(X, y, FAULTS, onset=onset, max_distance=4.0)


def test_a_transient_unlike_every_signature_is_accepted_as_its_class_with_onsets(models):
    plain, with_onset = models
    Xt, _ = _patterns(TRANSIENT_3[None], (3,), 50, 2)
    ev0, ev1 = plain.evaluate(Xt), with_onset.evaluate(Xt)
    assert not ev0.accepted.any() and np.all(ev0.distance > 4.0)
    assert ev1.accepted.all() and np.all(np.asarray(FAULTS)[ev1.best] == 3)
    assert with_onset.training["onset_patterns"] == 400


def test_onsets_keep_settled_directions_and_projections(models):
    plain, with_onset = models
    Xs, ys = _patterns(SETTLED, FAULTS, 50, 3)
    ev0, ev1 = plain.evaluate(Xs), with_onset.evaluate(Xs)
    assert np.all(np.asarray(FAULTS)[ev1.best] == ys) and ev1.accepted.all()
    np.testing.assert_allclose(ev1.projection, ev0.projection)
    assert np.all(ev1.distance <= ev0.distance + 1e-12)


def test_onset_model_file_round_trip_and_old_files(models, tmp_path):
    _, with_onset = models
    path = save_direction_model(tmp_path / "isolator.json", with_onset)
    back, _ = load_direction_model(path)
    Xt, _ = _patterns(np.vstack([SETTLED, TRANSIENT_3]), (1, 2, 3, 4, 3), 20, 4)
    np.testing.assert_allclose(back.evaluate(Xt).posterior, with_onset.evaluate(Xt).posterior)
    np.testing.assert_allclose(back.evaluate(Xt).distance, with_onset.evaluate(Xt).distance)
    d = json.loads(path.read_text())
    d.pop("onset")  # a file written before onsets: one Gaussian per class
    path.write_text(json.dumps(d))
    assert load_direction_model(path)[0].onset_mean is None
    d["onset"] = {"mean": d["mean"][:3], "cov": d["cov"]}
    path.write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match="onset mean"):
        load_direction_model(path)


def test_onset_mean_and_cov_come_together(models):
    plain, _ = models
    with pytest.raises(ValueError, match="come together"):
        DirectionModel(FAULTS, plain.mean, plain.cov, onset_mean=plain.mean)


def _run(code: int, ramp: int, n: int = 60, start: int = 10, detect_from: int = 15,
         second: int | None = None):
    """A stand-in for a prepared run: truth ``code`` from ``start`` (a second fault from 40),
    severity ramping over ``ramp`` samples, detected from ``detect_from``."""
    truth = np.full(n, NONE)
    truth[start:] = code
    if second is not None:
        truth[40:] = second
    size = np.zeros(n)
    size[start:] = np.minimum(1.0, (np.arange(n - start) + 1) / max(ramp, 1))
    detected = np.arange(n) >= detect_from
    S = np.arange(n, dtype=float)[:, None] * np.ones((1, 4))
    S[detect_from + 1] = np.nan  # a sample whose symptoms are not ready
    return SimpleNamespace(truth=truth, code=code, detected=detected, symptoms=S,
                           run=SimpleNamespace(fault_size=size))


def test_onset_patterns_are_the_first_detected_samples_of_abrupt_single_faults():
    runs = [_run(f, 0) for f in FAULTS] + [_run(1, 30), _run(2, 0, second=3)]
    X, y = onset_patterns(runs, 5)
    assert np.array_equal(y, np.repeat(FAULTS, 5))
    # detected from 15, sample 16 not ready: 15, 17, 18, 19, 20 of each abrupt run
    np.testing.assert_array_equal(X[:5, 0], [15, 17, 18, 19, 20])
    assert onset_patterns([_run(f, 0) for f in FAULTS[:3]] + [_run(4, 30)], 5) is None


def test_onset_patterns_of_ramped_faults_too_when_asked():
    runs = [_run(f, 0) for f in FAULTS[:3]] + [_run(4, 30), _run(2, 0, second=3)]
    X, y = onset_patterns(runs, 5, gradual=True)
    # the ramped f4 run counts now; the two-fault run still does not
    assert np.array_equal(y, np.repeat(FAULTS, 5))
    np.testing.assert_array_equal(X[15:, 0], [15, 17, 18, 19, 20])
