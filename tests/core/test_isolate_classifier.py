"""Code words, nearest-code decoding, the LM-trained classifier, patterns and Table 6 metrics."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from gt_fdi import NONE, UNKNOWN
from gt_fdi.isolate import (
    PAPER_CODES,
    ClassifierConfig,
    CodeTable,
    LabelledRun,
    confusion_matrix,
    decode,
    forward_jacobian,
    isolate_run,
    isolation_time,
    n_params,
    select_patterns,
    train_classifier,
    unflatten,
)
from gt_fdi.isolate.synthetic import MU, SIGMA, labelled_runs


def test_paper_code_table_and_nearest_code_decoding():
    assert PAPER_CODES.faults == (1, 2, 3, 4)
    assert [PAPER_CODES.word_string(f) for f in (1, 2, 3, 4)] == ["00", "01", "10", "11"]
    out = np.array([[0.1, 0.2], [0.4, 0.9], [0.8, 0.45], [0.6, 0.7], [0.49, 0.51], [np.nan, 0]])
    f, d = decode(out)
    np.testing.assert_array_equal(f, [1, 2, 3, 4, 2, UNKNOWN])
    np.testing.assert_allclose(d[:5], [np.hypot(0.1, 0.2), np.hypot(0.4, 0.1),
                                       np.hypot(0.2, 0.45), np.hypot(0.4, 0.3),
                                       np.hypot(0.49, 0.49)])
    assert np.isnan(d[5])
    f1, _ = decode(np.array([0.5, 0.5]))  # exact tie -> first class of the table
    assert f1.tolist() == [1]
    with_none = CodeTable.binary((NONE, 1, 2, 3, 4))
    assert with_none.n_bits == 3 and with_none.word_string(4) == "100"
    assert decode(np.array([[0.9, 0.1, 0.1]]), with_none)[0].tolist() == [4]
    with pytest.raises(ValueError, match="distinct"):
        CodeTable((1, 2), np.array([[0, 1], [0, 1]]))
    with pytest.raises(ValueError, match="binary"):
        CodeTable((1, 2), np.array([[0.5], [1]]))
    assert "| f4 | fuel_actuator_friction | 11 |" in PAPER_CODES.markdown()


def test_analytic_jacobian_equals_autograd():
    g = torch.Generator().manual_seed(5)
    hidden, c, k = (6, 4), 3, 5
    P = n_params(k, hidden, c)
    theta = torch.randn(P, generator=g, dtype=torch.float64)
    X = torch.randn(7, k, generator=g, dtype=torch.float64)
    y, J = forward_jacobian(theta, X, hidden, c)
    J_ad = torch.autograd.functional.jacobian(
        lambda t: forward_jacobian(t, X, hidden, c, jacobian=False)[0].reshape(-1), theta)
    assert J.shape == (7 * c, P)
    torch.testing.assert_close(J, J_ad, rtol=1e-10, atol=1e-12)
    # the forward pass is the documented network
    p = unflatten(theta, k, hidden, c)
    ref = torch.sigmoid(torch.tanh(torch.tanh(X @ p["W1"].T + p["b1"]) @ p["W2"].T + p["b2"])
                        @ p["W3"].T + p["b3"])
    torch.testing.assert_close(y, ref)
    assert n_params(8, (25, 15), 2) == 647


def _toy_patterns(n: int = 200, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.repeat([1, 2, 3, 4], n // 4)
    centres = {1: [-3, 0, 3, 0], 2: [0, 3, 0, 0], 3: [0, 0, -3, 3], 4: [0, 0, 0, 0]}
    X = np.array([centres[c] for c in y], float) + rng.normal(0, 0.5, (n, 4))
    return X, y


def test_training_is_deterministic_for_a_seed_and_fits():
    X, y = _toy_patterns()
    cfg = ClassifierConfig(hidden=(6, 5), epochs=15, seed=3)
    a = train_classifier(X, y, config=cfg)
    b = train_classifier(X, y, config=cfg)
    for k in a.weights:
        np.testing.assert_array_equal(a.weights[k], b.weights[k])
    c = train_classifier(X, y, config=ClassifierConfig(hidden=(6, 5), epochs=15, seed=4))
    assert not np.array_equal(a.weights["W1"], c.weights["W1"])
    assert a.training["train_mse"] < 0.05
    assert (a.classify(X).fault == y).mean() > 0.95
    assert a.training["n_train"] == 200 and a.training["patterns_per_class"]["3"] == 50
    assert a.training["data_sha256"] == b.training["data_sha256"]


def test_validation_set_keeps_minimum_and_reports_it():
    X, y = _toy_patterns(seed=1)
    Xv, yv = _toy_patterns(80, seed=2)
    clf = train_classifier(X, y, config=ClassifierConfig(hidden=(6, 5), epochs=25, patience=5),
                           X_val=Xv, y_val=yv)
    t = clf.training
    assert t["n_val"] == 80 and t["val_mse"] is not None
    assert 0 <= t["best_epoch"] <= t["epochs_run"] <= 25
    Yv = clf.outputs(Xv)
    np.testing.assert_allclose(((Yv - PAPER_CODES.targets(yv)) ** 2).mean(), t["val_mse"],
                               rtol=1e-9)
    with pytest.raises(ValueError, match="not a class"):
        train_classifier(X, np.where(y == 4, 7, y))
    with pytest.raises(ValueError, match="finite"):
        train_classifier(np.where(X > 3, np.nan, X), y)


def test_pattern_selection_is_balanced_reproducible_and_from_detected_faulty_samples():
    runs = [lab for _, lab in labelled_runs(seeds=(0, 1), detect_delay=30)]
    runs[0].detected[400:] = False  # fewer f1 candidates in that run
    P = select_patterns(runs, per_class=100, seed=7)
    Q = select_patterns(runs, per_class=100, seed=7)
    np.testing.assert_array_equal(P.X, Q.X)
    assert np.bincount(P.y, minlength=5)[1:].tolist() == [100] * 4
    for r, k, c in zip(P.run, P.sample, P.y, strict=True):
        assert runs[r].truth[k] == c and runs[r].detected[k] and k >= runs[r].inception
    assert len(set(P.run[P.y == 1])) == 2  # drawn across runs
    big = select_patterns(runs, per_class=10_000, seed=0)
    n_f1 = sum(int((r.detected & (r.truth == 1)).sum()) for r in runs)
    assert np.bincount(big.y)[1:].tolist() == [n_f1] * 4  # balanced at the smallest pool
    tr, va = P.split(0.25, seed=0)
    assert len(va) == 100 and np.bincount(va.y)[1:].tolist() == [25] * 4
    assert not set(zip(tr.run, tr.sample, strict=True)) & set(zip(va.run, va.sample,
                                                                    strict=True))
    with pytest.raises(ValueError, match="class 4"):
        select_patterns([r for r in runs if r.fault != 4])
    none = select_patterns(runs, classes=(NONE, 1), per_class=50, seed=0)
    assert (none.sample[none.y == NONE] < 250).all()


def test_pipeline_isolates_held_out_synthetic_runs():
    train = labelled_runs(seeds=(0, 1, 2), detect_delay=30)
    test = labelled_runs(seeds=(100, 101), detect_delay=30)
    P = select_patterns([lab for _, lab in train], per_class=150, seed=0)
    tr, va = P.split(0.25, seed=1)
    clf = train_classifier(tr.X, tr.y, config=ClassifierConfig(epochs=40), X_val=va.X,
                           y_val=va.y)
    assert clf.hidden == (25, 15) and clf.n_in == 8 and clf.n_out == 2
    X = np.concatenate([lab.symptoms[lab.detected] for _, lab in test])
    y = np.concatenate([lab.truth[lab.detected] for _, lab in test])
    cm = confusion_matrix(y, clf.classify(X).fault)
    assert cm.accuracy > 0.9, cm.markdown()
    assert np.all(np.diag(cm.percent[:, :4]) > 80.0), cm.markdown()
    # the online decisions become and stay correct in every held-out run
    for run, lab in test:
        res = isolate_run(clf, MU, SIGMA, run.residuals, run.detected, run.ready)
        t = isolation_time(res.fault, run.fault, run.inception, run.ready)
        assert t is not None and t.delay < 200, lab.name


def test_confusion_matrix_rows_sum_to_100_and_render():
    actual = np.array([1, 1, 1, 1, 2, 2, 3, 4, 4, 4])
    pred = np.array([1, 1, 4, UNKNOWN, 2, 2, 3, 4, 1, 4])
    cm = confusion_matrix(actual, pred)
    np.testing.assert_allclose(cm.percent.sum(axis=1), 100.0)
    np.testing.assert_allclose(cm.percent[0], [50, 0, 0, 25, 25])
    assert cm.accuracy == pytest.approx(0.7)
    md = cm.markdown()
    assert md.splitlines()[0] == "| actual \\ predicted | f1 | f2 | f3 | f4 | other | patterns |"
    assert "| f1 | 50.0 | 0.0 | 0.0 | 25.0 | 25.0 | 4 |" in md
    clean = confusion_matrix(actual[4:], pred[4:]).markdown()
    assert "other" not in clean and "| f1 | — | — | — | — | 0 |" in clean


def test_isolation_time_becomes_and_stays_correct():
    d = np.array([0, 0, 0, 2, 2, 3, 3, 0, 3, 3])
    t = isolation_time(d, 3, inception=2)
    assert t is not None and (t.sample, t.delay) == (8, 6)
    ready = np.ones(10, bool)
    ready[7] = False  # the wrong sample is not ready -> ignored
    assert isolation_time(d, 3, 2, ready).sample == 5
    assert isolation_time(d, 2, 2) is None
    assert isolation_time(np.full(5, 1), 1, 1).delay == 0


def test_labelled_run_validates_shapes():
    with pytest.raises(ValueError, match="disagree"):
        LabelledRun(np.zeros((5, 8)), np.zeros(4))
    lab = LabelledRun(np.zeros((5, 8)), np.array([0, 0, 3, 3, 3]))
    assert lab.inception == 2 and lab.fault == 3
    assert LabelledRun(np.zeros((2, 8)), np.zeros(2)).fault == NONE
