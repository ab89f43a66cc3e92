"""The hybrid isolator: class probabilities from the coded MLP (mixed with the signature
directions' by ``class_weight``), while rejection, one decision per episode and the size
estimate stay the direction model's; its model file and its calibration."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.special import expit

from gt_fdi import NONE, UNKNOWN
from gt_fdi.ident.io import ModelFileError
from gt_fdi.isolate import ClassifierConfig, compute_symptoms, select_patterns, train_classifier
from gt_fdi.isolate import episode as ep
from gt_fdi.isolate import synthetic as syn
from gt_fdi.isolate.direction import fit_size_gains, load_direction_model, save_direction_model
from gt_fdi.isolate.hybrid import code_loglik, code_posterior, fit_code_temperature, mlp_logits

MU, SIGMA, synthetic_residual_run = syn.MU, syn.SIGMA, syn.synthetic_residual_run
DirectionIsolator, EpisodeConfig, isolate_episodes = (ep.DirectionIsolator, ep.EpisodeConfig,
                                                      ep.isolate_episodes)

FAULTS = (1, 2, 3, 4)
CFG = EpisodeConfig(window=25, commit=0.8, min_samples=5)


@pytest.fixture(scope="module")
def parts():
    m, val = syn.synthetic_direction_model()
    runs = [lab for _, lab in syn.labelled_runs(seeds=(0, 1, 2), detect_delay=30)]
    P = select_patterns(runs, per_class=300, seed=0)
    fit_size_gains(m, P.X, P.y, np.ones(len(P.y)))  # any unit: the estimate must exist
    clf = train_classifier(P.X, P.y, config=ClassifierConfig(epochs=40, seed=0))
    m.class_model = clf
    m.class_temperature = fit_code_temperature(clf, val.X, val.y)
    return m, val


@pytest.fixture(scope="module")
def hybrid(parts):
    return parts[0].with_class_weight(1.0)


def test_code_posterior_is_the_product_of_the_bits():
    z = np.array([[2.0, -1.0], [0.0, 0.0], [-30.0, 40.0]])
    p = code_posterior(z, _paper_codes(), temperature=1.0)
    b = expit(z)
    want = np.stack([(1 - b[:, 0]) * (1 - b[:, 1]), (1 - b[:, 0]) * b[:, 1],
                     b[:, 0] * (1 - b[:, 1]), b[:, 0] * b[:, 1]], axis=1)  # 00 01 10 11
    np.testing.assert_allclose(p, want, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    hot = code_posterior(z[:1], _paper_codes(), temperature=3.0)
    assert hot.max() < p[0].max()  # a higher temperature flattens


def _paper_codes():
    from gt_fdi.isolate import PAPER_CODES
    return PAPER_CODES


def test_mlp_rows_do_not_depend_on_their_neighbours(hybrid):
    clf = hybrid.class_model
    S = compute_symptoms(synthetic_residual_run(3, 8100).residuals, MU, SIGMA)[30:400]
    Z = mlp_logits(clf, S)
    np.testing.assert_allclose(expit(Z), clf.outputs(S), rtol=1e-12)
    ev = hybrid.evaluate(S)
    for k in range(0, len(S), 37):
        np.testing.assert_array_equal(Z[k], mlp_logits(clf, S[k])[0])
        np.testing.assert_array_equal(ev.posterior[k], hybrid.evaluate(S[k]).posterior[0])


def test_class_weight_mixes_the_two_posteriors(parts):
    m, _ = parts
    S = compute_symptoms(synthetic_residual_run(1, 8200).residuals, MU, SIGMA)[30:300]
    d = m.with_class_weight(0.0).evaluate(S)
    h = m.with_class_weight(1.0).evaluate(S)
    mix = m.with_class_weight(0.5).evaluate(S)
    pm = code_posterior(mlp_logits(m.class_model, S), m.class_model.codes, m.class_temperature)
    np.testing.assert_allclose(h.posterior, pm, rtol=1e-12)
    np.testing.assert_allclose(mix.posterior, 0.5 * (d.posterior + pm), rtol=1e-12)
    assert not np.allclose(d.posterior, pm, atol=1e-3)  # the two really differ
    # rejection and projections are the direction model's, whatever the weight
    np.testing.assert_array_equal(h.accepted, d.accepted)
    np.testing.assert_array_equal(h.projection, d.projection)


def test_temperature_is_the_validation_likelihood_minimum(parts):
    m, val = parts
    z = mlp_logits(m.class_model, val.X)
    idx = np.array([m.class_model.codes.index(f) for f in val.y])

    def nll(t: float) -> float:
        ll = code_loglik(z, m.class_model.codes, t)
        ll = ll - np.log(np.exp(ll).sum(axis=1, keepdims=True))
        return float(-np.mean(ll[np.arange(len(idx)), idx]))

    t = m.class_temperature
    assert nll(t) <= min(nll(0.8 * t), nll(1.25 * t), nll(1.0))


@pytest.mark.parametrize("fault", FAULTS)
def test_hybrid_names_each_fault_once(hybrid, fault):
    r = synthetic_residual_run(fault, 8300 + fault, size=6.0, detect_delay=30)
    d = isolate_episodes(hybrid, r.residuals, r.detected, r.ready, CFG)
    pub = d.fault[d.detected]
    assert pub[0] == UNKNOWN and pub[-1] == fault
    assert len(np.flatnonzero(pub[1:] != pub[:-1])) == 1
    assert np.isfinite(d.size[-1]) and d.size[-1] > 0


def test_hybrid_rejects_a_fault_unlike_the_four(hybrid):
    # pccb down alone: the MLP still names one of its four classes, the direction model's
    # distance rejects every sample, so the episode stays UNKNOWN
    R, det, ready = syn.unknown_fault_run()
    d = isolate_episodes(hybrid, R, det, ready, CFG)
    assert np.nanmax(d.posterior[det][-200:], axis=1).mean() > 0.5  # the MLP is not shy
    assert not d.accepted[det][-200:].any()
    assert np.all(d.fault[det] == UNKNOWN)


@pytest.mark.parametrize("seed", [7300, 7301, 7302])
def test_hybrid_false_alarm_stays_unnamed(hybrid, seed):
    # fault-free noise detected over two long stretches: the MLP leans to some class, the
    # evidence floor rejects the weak samples, nothing is named
    r = synthetic_residual_run(NONE, seed)
    on = (np.arange(len(r.truth)) % 300 >= 100) & r.ready
    d = isolate_episodes(hybrid, r.residuals, on, r.ready, CFG)
    assert np.mean(np.nanmax(d.posterior[on], axis=1) > 0.5) > 0.5
    assert set(np.unique(d.fault[on])) == {UNKNOWN}


def test_hybrid_streaming_equals_batch(hybrid):
    r = synthetic_residual_run(4, 8400, detect_delay=20)
    R, det, ready = r.residuals.copy(), r.detected.copy(), r.ready.copy()
    R[400, 1] = np.nan
    det[600:640] = False
    b = isolate_episodes(hybrid, R, det, ready, CFG)
    iso = DirectionIsolator(hybrid, CFG)
    s = [iso.push(R[k], bool(det[k]), bool(ready[k]), sample=k) for k in range(len(R))]
    np.testing.assert_array_equal([x.fault for x in s], b.fault)
    np.testing.assert_array_equal([x.confidence for x in s], b.confidence)
    assert 4 in b.fault


def test_hybrid_model_file_round_trip_and_errors(parts, tmp_path):
    m = parts[0].with_class_weight(0.5)
    path = save_direction_model(tmp_path / "isolator.json", m)
    back, _ = load_direction_model(path)
    assert back.class_weight == 0.5 and back.class_temperature == m.class_temperature
    S = compute_symptoms(synthetic_residual_run(2, 8500).residuals, MU, SIGMA)[30:]
    np.testing.assert_array_equal(back.evaluate(S).posterior, m.evaluate(S).posterior)
    d = json.loads(path.read_text())
    for key, value, message in (("weight", 1.5, "class_weight"),
                                ("input_mean", [0.0] * 3, "input_mean"),
                                ("codes", {"faults": [1, 2, 3, 5],
                                           "words": [[0, 0], [0, 1], [1, 0], [1, 1]]},
                                 "does not fit")):
        bad = json.loads(json.dumps(d))
        bad["class_model"][key] = value
        path.write_text(json.dumps(bad))
        with pytest.raises(ModelFileError, match=message):
            load_direction_model(path)
    d["class_model"] = None  # an earlier file: the directions alone
    path.write_text(json.dumps(d))
    assert not load_direction_model(path)[0].hybrid


def test_weight_needs_a_network(parts):
    with pytest.raises(ValueError, match="class_weight"):
        parts[0].with_class_weight(0.5).__class__(
            faults=FAULTS, mean=parts[0].mean, cov=parts[0].cov, class_weight=0.5)
