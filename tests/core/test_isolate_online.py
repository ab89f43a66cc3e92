"""The online isolator: decisions, hold logic, gaps, and equality with the batch form."""

from __future__ import annotations

import numpy as np
import pytest

from gt_fdi import FAULT_LABELS, NONE, UNKNOWN
from gt_fdi.isolate import (
    ClassifierConfig,
    Isolator,
    IsolatorConfig,
    SymptomConfig,
    isolate_run,
    select_patterns,
    train_classifier,
)
from gt_fdi.isolate.online import _Vote
from gt_fdi.isolate.synthetic import MU, SIGMA, labelled_runs, synthetic_residual_run


@pytest.fixture(scope="module")
def clf():
    P = select_patterns([lab for _, lab in labelled_runs(seeds=(0, 1), detect_delay=30)],
                        per_class=80, seed=0)
    return train_classifier(P.X, P.y, config=ClassifierConfig(hidden=(8, 6), epochs=20),
                            symptom_config=SymptomConfig(), residual_mu=MU, residual_sigma=SIGMA)


def _stream(iso: Isolator, R, det, ready):
    return [iso.push(R[k], bool(det[k]), bool(ready[k])) for k in range(len(R))]


def _messy_run(fault: int, seed: int):
    r = synthetic_residual_run(fault, seed, detect_delay=20)
    R, det, ready = r.residuals.copy(), r.detected.copy(), r.ready.copy()
    R[400, 1] = np.nan  # non-finite residual inside the fault
    ready[500:503] = False  # a gap
    det[350] = False  # alarm drop-outs
    det[600:640] = False
    det[100:104] = True  # a false alarm before inception
    return r, R, det, ready


@pytest.mark.parametrize("fault", [1, 4])
def test_streaming_isolator_equals_batch(clf, fault):
    cfg = IsolatorConfig(vote_window=7, release=10, warmup=12)
    r, R, det, ready = _messy_run(fault, 77 + fault)
    iso = Isolator(clf, MU, SIGMA, cfg)
    dec = _stream(iso, R, det, ready)
    res = isolate_run(clf, MU, SIGMA, R, det, ready, cfg)
    np.testing.assert_array_equal([d.fault for d in dec], res.fault)
    np.testing.assert_array_equal([d.detected for d in dec], res.detected)
    out = np.array([d.output for d in dec])
    np.testing.assert_array_equal(np.isnan(out), np.isnan(res.output))
    np.testing.assert_allclose(out, res.output, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose([d.distance for d in dec], res.distance, rtol=1e-9, atol=1e-12)
    assert [d.label for d in dec] == [FAULT_LABELS[int(f)] for f in res.fault]
    # the run is isolated as its fault by the end, and some decisions were UNKNOWN (warm-up)
    assert res.fault[-1] == fault
    assert (res.fault[503:515] == UNKNOWN).all()
    assert iso.n_not_ready == 5 + 3 and iso.n_nonfinite == 1 and iso.n_resets == 3


def test_not_ready_and_nan_residuals_never_yield_a_fault_class(clf):
    iso = Isolator(clf, MU, SIGMA, IsolatorConfig(vote_window=1, warmup=0))
    big = MU + SIGMA * np.array([-6.0, 0.0, 5.0, 0.0])  # a strong f1 pattern
    for _ in range(60):
        d = iso.push(big, detected=True, ready=True)
    assert d.fault == 1
    d = iso.push(big, detected=True, ready=False)
    assert (d.fault, d.detected, d.label) == (NONE, False, "none")
    assert np.isnan(d.output).all() and np.isnan(d.distance)
    for bad in ([np.nan, 0, 0, 0], [0, np.inf, 0, 0]):
        d = iso.push(np.array(bad), detected=True, ready=True)
        assert d.fault == NONE and not d.detected
    assert iso.n_not_ready == 1 and iso.n_nonfinite == 2 and iso.n_samples == 63
    # never detected -> always NONE, though the raw output is reported
    iso.reset()
    for _ in range(30):
        d = iso.push(big, detected=False, ready=True)
        assert d.fault == NONE and not d.detected and np.isfinite(d.output).all()
    R = np.tile(big, (50, 1))
    res = isolate_run(clf, MU, SIGMA, R, np.ones(50, bool), np.zeros(50, bool))
    assert (res.fault == NONE).all() and not res.detected.any()


def test_warmup_after_a_gap_reports_unknown_until_filters_settle(clf):
    iso = Isolator(clf, MU, SIGMA)  # default warm-up = tau_signed / Ts = 25 samples
    assert iso.warmup == 25
    big = MU + SIGMA * np.array([0.0, 6.0, 0.0, 0.0])
    faults = [iso.push(big, True, True).fault for _ in range(40)]
    assert faults[:25] == [UNKNOWN] * 25 and faults[-1] == 2


def test_majority_vote_hold_logic():
    v = _Vote(window=3, release=2)
    assert [v.vote(c) for c in (1, 1, 2)] == [1, 1, 1]
    assert v.vote(2) == 2  # window (1, 2, 2)
    v2 = _Vote(window=2, release=5)
    assert v2.vote(1) == 1 and v2.vote(3) == 3  # tie -> the most recent
    v.idle()
    assert v.vote(4) == 2  # one drop-out keeps the window (2, 2) + 4 -> (2, 2, 4)
    v.idle()
    v.idle()  # release reached: a new episode
    assert v.vote(4) == 4


def test_isolator_publishes_the_majority_of_the_last_raw_classes(clf):
    W = 9
    cfg = IsolatorConfig(vote_window=W, warmup=0)
    r = synthetic_residual_run(1, 5, detect_delay=5, size=1.0)  # weak: raw class flickers
    res = isolate_run(clf, MU, SIGMA, r.residuals, r.detected, r.ready, cfg)
    det = np.flatnonzero(r.detected)
    raw = res.raw_fault[det]
    assert np.sum(np.diff(raw) != 0) >= 2  # the test needs flips to smooth
    for i, k in enumerate(det):
        win = list(raw[max(0, i - W + 1) : i + 1])
        best = max(set(win), key=lambda c: (win.count(c), max(j for j, v in
                                                              enumerate(win) if v == c)))
        assert res.fault[k] == best
    assert np.sum(np.diff(res.fault[det]) != 0) < np.sum(np.diff(raw) != 0)


def test_reject_distance_votes_unknown(clf):
    iso = Isolator(clf, MU, SIGMA, IsolatorConfig(vote_window=1, warmup=0,
                                                  reject_distance=1e-9))
    d = iso.push(MU + SIGMA * 4.0, True, True)
    assert d.fault == UNKNOWN and d.detected


def test_constructor_checks(clf):
    with pytest.raises(ValueError, match="classifier expects 8"):
        Isolator(clf, MU, SIGMA, symptom_config=SymptomConfig(energy=False))
    iso = Isolator.from_classifier(clf)
    np.testing.assert_array_equal(iso.filter.mu, MU)
    with pytest.raises(ValueError, match="vote_window"):
        IsolatorConfig(vote_window=0)
