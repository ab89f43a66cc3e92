"""The default isolator: size-independent directions, rejection, one decision per episode,
size estimates, streaming equal to batch, and its model file."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from gt_fdi import NONE, UNKNOWN
from gt_fdi.ident.io import ModelFileError
from gt_fdi.isolate import SymptomConfig, compute_symptoms, select_patterns
from gt_fdi.isolate.direction import (
    direction_features,
    fit_direction_model,
    fit_size_gains,
    load_direction_model,
    noise_covariance,
    save_direction_model,
    size_relative_error,
)
from gt_fdi.isolate.episode import DirectionIsolator, EpisodeConfig, isolate_episodes
from gt_fdi.isolate.symptoms import variance_share
from gt_fdi.isolate.synthetic import (
    MU,
    SIGMA,
    labelled_runs,
    synthetic_direction_model,
    synthetic_residual_run,
    unknown_fault_run,
)

FAULTS = (1, 2, 3, 4)
CFG = EpisodeConfig(window=25, commit=0.8)


@pytest.fixture(scope="module")
def model():
    return synthetic_direction_model()[0]


def _run(model, fault, seed, size=None, **kw):
    r = synthetic_residual_run(fault, seed, size=size, detect_delay=30, **kw)
    return r, isolate_episodes(model, r.residuals, r.detected, r.ready, CFG)


def test_direction_does_not_depend_on_size():
    S = np.array([[-2.0, 0.1, 1.6, 0.0, 1.5, 0.0, 1.2, 0.0]])
    u1, n1 = direction_features(S)
    u3, n3 = direction_features(3 * S)
    np.testing.assert_allclose(u1, u3)
    assert n3[0] == pytest.approx(3 * n1[0])


@pytest.mark.parametrize("fault", FAULTS)
def test_fresh_runs_at_another_size_end_on_the_right_class(model, fault):
    # trained at sizes 4-8 sigma; scored at 3 and 12 sigma on other seeds
    for size in (3.0, 12.0):
        r, d = _run(model, fault, 7000 + fault, size=size)
        post = (r.truth == fault) & r.detected
        named = d.fault[post & (d.fault != UNKNOWN)]
        assert named.size > 0 and np.all(named == fault), (fault, size, np.unique(named))


@pytest.mark.parametrize("fault", FAULTS)
def test_class_changes_at_most_once_per_episode(model, fault):
    r, d = _run(model, fault, 7100 + fault)
    pub = d.fault[d.detected]
    changes = np.flatnonzero(pub[1:] != pub[:-1])
    assert len(changes) <= 1
    assert pub[0] == UNKNOWN and pub[-1] == fault


def test_none_unless_detected_even_with_strong_evidence(model):
    r = synthetic_residual_run(2, 7200, size=8.0, detect_delay=30)
    det = np.zeros(len(r.truth), bool)
    d = isolate_episodes(model, r.residuals, det, r.ready, CFG)
    assert np.all(d.fault == NONE)


def test_false_alarm_is_never_named(model):
    # fault-free noise with the detector forced on for long stretches
    for seed in range(3):
        r = synthetic_residual_run(NONE, 7300 + seed)
        det = np.zeros(len(r.truth), bool)
        det[100:300] = det[400:650] = True
        d = isolate_episodes(model, r.residuals, det, r.ready, CFG)
        assert set(np.unique(d.fault[det & r.ready])) <= {UNKNOWN}
        assert np.all(d.confidence[det] < CFG.commit)


def test_fault_outside_the_four_is_unknown(model):
    # pccb down alone: a direction none of the four has
    R, det, ready = unknown_fault_run()
    d = isolate_episodes(model, R, det, ready, CFG)
    assert np.all(d.fault[det] == UNKNOWN)
    assert not d.accepted[det][-200:].any()


def test_streaming_equals_batch_with_gaps(model):
    r = synthetic_residual_run(3, 7500, detect_delay=20)
    R, det, ready = r.residuals.copy(), r.detected.copy(), r.ready.copy()
    R[400, 1] = np.nan
    ready[500:503] = False
    det[600:640] = False
    b = isolate_episodes(model, R, det, ready, CFG)
    iso = DirectionIsolator(model, CFG)
    s = [iso.push(R[k], bool(det[k]), bool(ready[k]), sample=k) for k in range(len(R))]
    np.testing.assert_array_equal([x.fault for x in s], b.fault)
    np.testing.assert_allclose([x.confidence for x in s], b.confidence, rtol=1e-12, atol=1e-12)
    assert iso.state.changes <= iso.state.episodes


def test_size_estimate_within_20_percent(model):
    # magnitude = size in sigma of toc (f2 moves toc alone), gains fitted at sizes 4-8
    X, y, m = [], [], []
    for f in FAULTS[:3]:
        for s in range(3):
            r = synthetic_residual_run(f, 7600 + 10 * f + s, size=4.0 + 2 * s, detect_delay=30)
            S = compute_symptoms(r.residuals, MU, SIGMA, valid=r.ready)
            full = np.arange(len(S)) >= 250 + 150 + 50
            X.append(S[full])
            y.append(np.full(full.sum(), f))
            m.append(np.full(full.sum(), r.size))
    X, y, m = np.concatenate(X), np.concatenate(y), np.concatenate(m)
    fit_size_gains(model, np.concatenate([X, X[y == 1][:10]]),
                   np.concatenate([y, np.full(10, 4)]), np.concatenate([m, m[y == 1][:10]]))
    rel = size_relative_error(model, X, y, m)
    assert np.all(rel[:3] < 0.2)
    r, d = _run(model, 2, 7700, size=5.0)
    est = d.size[-1]
    assert d.fault[-1] == 2 and abs(est - 5.0) < 1.0
    assert d.size_sd[-1] == pytest.approx(rel[1] * est)


def test_model_file_round_trip_and_errors(model, tmp_path):
    path = save_direction_model(tmp_path / "isolator.json", model, metadata={"note": "x"})
    back, meta = load_direction_model(path)
    S = compute_symptoms(synthetic_residual_run(1, 7800).residuals, MU, SIGMA)[30:]
    np.testing.assert_allclose(back.evaluate(S).posterior, model.evaluate(S).posterior)
    assert meta["extra"]["note"] == "x"
    d = json.loads(path.read_text())
    d["format"] = "something_else"
    path.write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match="isolator.json.*format"):
        load_direction_model(path)
    with pytest.raises(ModelFileError, match="not found"):
        load_direction_model(tmp_path / "missing.json")


def _saved_and_streamed(limited, limit: str, R, ready, start, tmp_path):
    """``limited`` saved and loaded again (its ``limit`` field kept, no limit included), and
    its batch decisions on residuals ``R`` detected from sample ``start``, checked equal to
    the streaming isolator's; a file whose ``limit`` has the wrong length is refused."""
    path = save_direction_model(tmp_path / "isolator.json", limited)
    back, _ = load_direction_model(path)
    np.testing.assert_array_equal(getattr(back, limit), getattr(limited, limit))
    det = np.arange(len(R)) >= start
    b = isolate_episodes(back, R, det, ready, CFG)
    iso = DirectionIsolator(limited, CFG)
    out = [iso.push(R[k], bool(det[k]), bool(ready[k]), sample=k) for k in range(len(R))]
    np.testing.assert_array_equal([x.fault for x in out], b.fault)
    d = json.loads(path.read_text())
    d[limit] = [0.5, 0.5]
    path.write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match=f"{limit} has 2 entries for 4 classes"):
        load_direction_model(path)
    return back, b


def test_share_limit_rejects_a_noisier_residual_only_for_a_limited_class(model, tmp_path):
    # a toc thermocouple whose noise grows threefold and nothing else: its direction leans to
    # f2 (toc) and passes the distance test, but its variance share is high
    cfg = SymptomConfig(variance_share=True)
    r = synthetic_residual_run(NONE, 7950)
    R = r.residuals.copy()
    R[300:, 1] = MU[1] + 3.0 * (R[300:, 1] - MU[1])
    S = compute_symptoms(R, MU, SIGMA, cfg, r.ready)
    plain = model.evaluate(S[:, :8])
    share = variance_share(S, cfg, 4)
    free = np.arange(len(S)) < 300
    f2 = np.isfinite(share) & (plain.best == 1) & plain.accepted & ~free
    assert f2.sum() > 50 and np.median(share[f2]) > 0.8
    limited = replace(model, symptom_config=cfg, share_limit=np.array([0.5, 0.5, 0.5, np.inf]))
    unlimited = replace(limited, share_limit=np.array([np.inf] * 4))
    ev = limited.evaluate(S)
    np.testing.assert_array_equal(ev.posterior, plain.posterior)  # only acceptance changes
    np.testing.assert_array_equal(ev.share, share)
    np.testing.assert_array_equal(ev.accepted, plain.accepted & ~(share > 0.5))
    assert not ev.accepted[f2 & (share > 0.5)].any()
    np.testing.assert_array_equal(unlimited.evaluate(S).accepted, plain.accepted)
    with pytest.raises(ValueError, match="symptoms must have 12 columns"):
        limited.evaluate(S[:, :8])
    # the file keeps the limits, no limit (inf) included, and streaming equals batch
    back, b = _saved_and_streamed(limited, "share_limit", R, r.ready, 320, tmp_path)
    assert back.symptom_config.variance_share
    np.testing.assert_array_equal(b.accepted, ev.accepted)


def test_corr_limit_rejects_added_white_noise_only_for_a_limited_class(model, tmp_path):
    # the synthetic f4 raises the variance of an AR(0.5) residual on qoc and pocc, so its
    # deviation is correlated from sample to sample; white noise added on the same two
    # channels has the same direction but almost no lag correlation
    cfg = SymptomConfig(variance_share=True, lag_correlation=True)
    f4 = synthetic_residual_run(4, 7960, n=1500, size=8.0)
    free = synthetic_residual_run(NONE, 7961, n=1500)
    R = free.residuals.copy()
    rng = np.random.default_rng(7962)
    for c in (0, 2):
        R[400:, c] += SIGMA[c] * 4.0 * rng.standard_normal(1100)
    limited = replace(model, symptom_config=cfg, corr_limit=np.array([-np.inf] * 3 + [0.25]))
    late = np.arange(1500) >= 700
    for run, residuals, kept in ((f4, f4.residuals, True), (free, R, False)):
        S = compute_symptoms(residuals, MU, SIGMA, cfg, run.ready)
        plain = model.evaluate(S[:, :8])
        ev = limited.evaluate(S)
        leans = late & plain.accepted & (plain.best == 3)
        assert leans.sum() > 300  # both lean to f4 and pass the distance test
        np.testing.assert_array_equal(ev.posterior, plain.posterior)  # only acceptance changes
        np.testing.assert_array_equal(ev.accepted, plain.accepted & ~(ev.corr < 0.25))
        share = np.mean(ev.accepted[leans])
        assert share > 0.95 if kept else share < 0.05, share
    with pytest.raises(ValueError, match="symptoms must have 16 columns"):
        limited.evaluate(S[:, :12])
    # the file keeps the limits, no limit (-inf) included, and streaming equals batch
    back, b = _saved_and_streamed(limited, "corr_limit", R, free.ready, 420, tmp_path)
    assert back.symptom_config.lag_correlation
    np.testing.assert_array_equal(b.accepted, ev.accepted)
    assert not (b.fault == 4).any()  # the noise is never named f4
    assert (isolate_episodes(replace(back, corr_limit=None), R, np.arange(len(R)) >= 420,
                             free.ready, CFG).fault == 4).any()  # without the check it is


@pytest.fixture(scope="module")
def noisy(model):
    """The same class Gaussians widened by the fault-free symptom noise."""
    ff = [synthetic_residual_run(NONE, 950 + s) for s in range(3)]
    S = np.concatenate([compute_symptoms(r.residuals, MU, SIGMA, valid=r.ready) for r in ff])
    m = fit_direction_model(*_patterns(), FAULTS, symptom_config=SymptomConfig(),
                            residual_mu=MU, residual_sigma=SIGMA, noise_cov=noise_covariance(S))
    m.min_norm, m.max_distance = model.min_norm, model.max_distance
    return m


def _patterns():
    runs = [lab for _, lab in labelled_runs(seeds=(0, 1, 2), detect_delay=30)]
    P = select_patterns(runs, per_class=300, seed=0)
    return P.X, P.y


def test_noise_flattens_the_posterior_of_weak_evidence_only(model, noisy):
    # the f2 direction (toc up) at 0.06 and 25 sigma, beside a noise of about 0.23 sigma:
    # without noise the posterior ignores the length; with it the weak vector is far less
    # sure and the strong one stays sure
    S = np.array([[0.0, 0.5, 0.0, 0.0, 0.0, 0.4, 0.0, 0.0]])
    plain = [model.evaluate(k * S).posterior[0, 1] for k in (0.1, 40.0)]
    wide = [noisy.evaluate(k * S).posterior[0, 1] for k in (0.1, 40.0)]
    assert plain[0] == pytest.approx(plain[1])
    assert wide[0] < 0.8 * wide[1] and wide[1] > 0.99


def test_noise_model_round_trip_and_streaming(noisy, tmp_path):
    back, _ = load_direction_model(save_direction_model(tmp_path / "isolator.json", noisy))
    np.testing.assert_allclose(back.noise_cov, noisy.noise_cov)
    r = synthetic_residual_run(1, 7900, detect_delay=20)
    b = isolate_episodes(back, r.residuals, r.detected, r.ready, CFG)
    iso = DirectionIsolator(noisy, CFG)
    s = [iso.push(r.residuals[k], bool(r.detected[k]), bool(r.ready[k]), sample=k)
         for k in range(len(r.truth))]
    np.testing.assert_array_equal([x.fault for x in s], b.fault)
    assert b.fault[-1] == 1


def test_min_samples_names_the_class_sooner(model):
    # detection switched on once the fault's evidence is strong
    r = synthetic_residual_run(2, 8000, size=8.0, detect_delay=30)
    det = np.arange(len(r.truth)) >= 600
    late = isolate_episodes(model, r.residuals, det, r.ready, CFG)
    soon = isolate_episodes(model, r.residuals, det, r.ready,
                            EpisodeConfig(window=25, commit=0.8, min_samples=3))
    first = [int(np.argmax(d.fault == 2)) for d in (late, soon)]
    assert late.fault[-1] == soon.fault[-1] == 2
    assert first[1] < first[0] and first[0] - first[1] >= 20


def test_episode_config_errors():
    with pytest.raises(ValueError, match="min_samples"):
        EpisodeConfig(window=10, min_samples=11)
    with pytest.raises(ValueError, match="commit"):
        EpisodeConfig(commit=1.5)
    with pytest.raises(ValueError, match="window"):
        EpisodeConfig(window=0)


def test_a_streak_names_the_class_before_the_window_would(model):
    """From early detection the window holds the weak start's rejected samples; a streak of
    confident samples names the class sooner, at a sample ending such a streak, and the
    streaming isolator agrees sample by sample."""
    r = synthetic_residual_run(3, 8100, size=6.0, detect_delay=30)
    slow = EpisodeConfig(window=100, commit=0.8)
    fast = EpisodeConfig(window=100, commit=0.8, streak=5)
    late = isolate_episodes(model, r.residuals, r.detected, r.ready, slow)
    soon = isolate_episodes(model, r.residuals, r.detected, r.ready, fast)
    first = [int(np.argmax(np.isin(d.fault, FAULTS))) for d in (late, soon)]
    assert late.fault[-1] == soon.fault[-1] == 3
    assert first[1] < first[0]
    k = first[1]
    tail = slice(k - 4, k + 1)
    assert soon.detected[tail].all() and soon.accepted[tail].all()
    assert (np.argmax(soon.posterior[tail], axis=1) == FAULTS.index(3)).all()
    assert (soon.posterior[tail, FAULTS.index(3)] >= 0.8).all()
    iso = DirectionIsolator(model, fast)
    got = [iso.push(r.residuals[i], bool(r.detected[i]), bool(r.ready[i]), sample=i).fault
           for i in range(len(r.truth))]
    np.testing.assert_array_equal(got, soon.fault)


def test_a_streak_counts_consecutive_confident_samples_only(model):
    """An undetected, rejected or less certain sample starts the streak again; the window
    (commit 0.99 over 50 samples) never names here."""
    from gt_fdi.isolate.episode import EpisodeState

    cfg = EpisodeConfig(window=50, commit=0.9, streak=4)
    st = EpisodeState(cfg, model, warmup=0)
    sure = np.array([0.02, 0.95, 0.02, 0.01])
    weak = np.array([0.10, 0.85, 0.03, 0.02])
    proj = np.zeros(4)

    def push(post, accepted=True, detected=True):
        return st.step(detected, 100, post, accepted, proj)[0]

    for breaker in (dict(detected=False), dict(accepted=False), dict(post=weak)):
        for _ in range(3):
            assert push(sure) == UNKNOWN
        kw = {"post": sure, **breaker}
        assert push(**kw) in (UNKNOWN, NONE)
    for _ in range(3):
        assert push(sure) == UNKNOWN
    assert push(sure) == FAULTS[1] and st.changes == 1
    assert push(np.array([0.95, 0.02, 0.02, 0.01])) == FAULTS[1]  # held for the episode


def test_a_per_class_streak_names_each_class_after_its_own_length(model):
    """With one length per class, f2's run of sure samples names f2 after f2's length, and
    f1's after f1's: the same run of 4 names f1 but not f2."""
    from gt_fdi.isolate.episode import EpisodeState

    cfg = EpisodeConfig(window=50, commit=0.9, streak=[4, 6, 10, 10])
    assert cfg.streak == (4, 6, 10, 10)  # a list (as in a JSON file) is kept as a tuple
    proj = np.zeros(4)
    for cls, length in ((0, 4), (1, 6)):
        st = EpisodeState(cfg, model, warmup=0)
        sure = np.full(4, 0.02)
        sure[cls] = 0.94
        got = [st.step(True, 100, sure, True, proj)[0] for _ in range(8)]
        assert got == [UNKNOWN] * (length - 1) + [FAULTS[cls]] * (9 - length), cls


def test_a_strong_streak_names_surer_evidence_after_a_shorter_run(model):
    """At the strong level a run of 3 names the class; evidence at the commit level but under
    the strong one needs the streak's 10, and a sample under the strong level starts the
    strong run again without breaking the streak."""
    from gt_fdi.isolate.episode import EpisodeState

    cfg = EpisodeConfig(window=50, commit=0.9, streak=10, strong=0.99, strong_streak=3)
    proj = np.zeros(4)
    sure = np.array([0.02, 0.95, 0.02, 0.01])
    surer = np.array([0.002, 0.995, 0.002, 0.001])

    def names(seq):
        st = EpisodeState(cfg, model, warmup=0)
        got = [st.step(True, 100, p, True, proj)[0] for p in seq]
        return got.index(FAULTS[1]) + 1 if FAULTS[1] in got else None

    assert names([surer] * 5) == 3
    assert names([sure] * 12) == 10
    assert names([surer, surer, sure, surer, surer, sure] + [sure] * 6) == 10
    assert names([surer, surer, sure, surer, surer, surer]) == 6
    st = EpisodeState(cfg, model, warmup=0)
    for p in (surer, surer):
        st.step(True, 100, p, True, proj)
    st.step(True, 100, surer, False, proj)  # a rejected sample ends both runs
    assert (st.run, st.strong_run) == (0, 0)


@pytest.mark.parametrize("kw, message", [
    ({"strong": 0.99}, "strong and strong_streak go together"),
    ({"strong_streak": 3}, "strong and strong_streak go together"),
    ({"strong": 0.9, "strong_streak": 3}, r"strong must be in \(commit, 1\] = \(0.9, 1\]"),
    ({"strong": 1.5, "strong_streak": 3}, r"strong must be in \(commit, 1\]"),
    ({"strong": 0.99, "strong_streak": 0}, "strong_streak must be an integer >= 1"),
    ({"strong": 0.99, "strong_streak": (3, -1, 3, 3)}, "strong_streak must be an integer")])
def test_strong_streak_settings_are_checked(kw, message):
    with pytest.raises(ValueError, match=message):
        EpisodeConfig(commit=0.9, **kw)


def test_a_per_class_strong_streak_must_have_one_length_per_class(model):
    with pytest.raises(ValueError, match="strong_streak has 2 per-class lengths, the model "
                                         "has 4"):
        DirectionIsolator(model, EpisodeConfig(strong=0.99, strong_streak=[3, 3]))


@pytest.mark.parametrize("streak, message", [
    (0, "streak must be an integer >= 1"), ((5, 0, 5, 5), "streak must be an integer >= 1"),
    ((), "streak must be an integer >= 1"), (2.5, "streak must be an integer >= 1"),
    (True, "streak must be an integer >= 1")])
def test_streak_must_be_positive_integers(streak, message):
    with pytest.raises(ValueError, match=message):
        EpisodeConfig(streak=streak)


def test_a_per_class_streak_must_have_one_length_per_class(model):
    with pytest.raises(ValueError, match="streak has 3 per-class lengths, the model has 4"):
        DirectionIsolator(model, EpisodeConfig(streak=(5, 5, 5)))
