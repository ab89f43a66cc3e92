"""Symptoms (signed change + dynamic energy) and the signature table (Table 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gt_fdi import OUTPUTS
from gt_fdi.isolate import (
    MINUS,
    PLUS,
    ZERO,
    LabelledRun,
    SymptomConfig,
    SymptomFilter,
    compute_symptoms,
    signature_table,
)
from gt_fdi.isolate.symptoms import (
    lag_correlation,
    symptom_names,
    variance_share,
    white_lag_correlation,
    white_share,
)
from gt_fdi.isolate.synthetic import MU, SIGMA, SIGNATURES, labelled_runs, synthetic_residual_run


def test_streaming_equals_batch_with_gaps_and_invalid_rows():
    r = synthetic_residual_run(1, seed=3, n=400)
    R = r.residuals.copy()
    R[120, 2] = np.nan  # a gap inside the run
    valid = np.ones(len(R), bool)
    valid[200:204] = False
    S = compute_symptoms(R, MU, SIGMA, valid=valid)
    f = SymptomFilter(MU, SIGMA)
    rows = []
    for k in range(len(R)):
        if not valid[k]:
            f.reset()
            rows.append(np.full(8, np.nan))
        else:
            rows.append(f.push(R[k]))
    S2 = np.array(rows)
    np.testing.assert_array_equal(np.isnan(S), np.isnan(S2))
    np.testing.assert_allclose(S[~np.isnan(S)], S2[~np.isnan(S2)], rtol=1e-12, atol=1e-12)
    assert np.isnan(S[:5]).all() and np.isnan(S[120]).all() and np.isnan(S[200:204]).all()
    # after each gap the filters restart from the fault-free state
    z = (R[121] - MU) / SIGMA
    a = SymptomConfig().alpha_signed
    np.testing.assert_allclose(S[121, :4], a * z, rtol=1e-12)


def test_filter_constants_and_step_response():
    cfg = SymptomConfig(tau_signed=2.0, tau_energy=5.0, sample_time=0.08)
    assert cfg.alpha_signed == pytest.approx(1 - math.exp(-0.04))
    assert cfg.alpha_energy == pytest.approx(1 - math.exp(-0.016))
    mu, sigma = np.zeros(4), np.ones(4) * 2.0
    R = np.tile([6.0, 0.0, -6.0, 0.0], (400, 1))  # a +3 / -3 sigma step
    S = compute_symptoms(R, mu, sigma, cfg)
    k_tau = 25  # one time constant: 63 % of the step
    assert S[k_tau - 1, 0] == pytest.approx(3.0 * (1 - math.exp(-1)), rel=1e-9)
    np.testing.assert_allclose(S[-1, :4], [3.0, 0.0, -3.0, 0.0], atol=1e-6)
    # energy: sqrt(LPF(z^2)) - 1 from the fault-free state LPF = 1, z^2 = 9 or 0
    decay = (1 - cfg.alpha_energy) ** 400
    ms = np.array([9.0, 0.0, 9.0, 0.0]) * (1 - decay) + decay
    np.testing.assert_allclose(S[-1, 4:], np.sqrt(ms) - 1.0, rtol=1e-9)
    assert compute_symptoms(R, mu, sigma, SymptomConfig(energy=False)).shape == (400, 4)


def test_fault_free_symptoms_are_near_zero_and_f4_raises_only_energy():
    free = synthetic_residual_run(0, seed=11, n=3000)
    S0 = compute_symptoms(free.residuals, MU, SIGMA, valid=free.ready)[100:]
    assert np.all(np.abs(S0[:, :4].mean(axis=0)) < 0.15)
    assert np.all(np.abs(S0[:, 4:].mean(axis=0)) < 0.1)
    f4 = synthetic_residual_run(4, seed=12, n=700, size=6.0)
    S4 = compute_symptoms(f4.residuals, MU, SIGMA, valid=f4.ready)[500:]
    e, s = S4[:, 4:].mean(axis=0), S4[:, :4].mean(axis=0)
    assert e[0] > 1.0 and e[2] > 1.0  # qoc, pocc dynamics grew
    assert abs(e[1]) < 0.2 and abs(e[3]) < 0.2
    assert np.all(np.abs(s) < 1.0)  # no mean shift


def test_energy_about_the_signed_change_holds_a_change_of_variance_not_of_mean():
    cfg = SymptomConfig(energy_about="signed")
    rng = np.random.default_rng(5)
    z = rng.standard_normal((4000, 4))
    z[:, 0] += 4.0  # an offset of 4 sigma
    z[:, 1] *= 3.0  # the variance nine times its fault-free value, no offset
    mu, sigma = np.zeros(4), np.ones(4)
    about_s = compute_symptoms(z, mu, sigma, cfg)[2000:, 4:].mean(axis=0)
    about_0 = compute_symptoms(z, mu, sigma)[2000:, 4:].mean(axis=0)
    assert about_0[0] > 2.5 and abs(about_s[0]) < 0.1  # the offset: only about normal
    assert about_0[1] > 1.5 and about_s[1] > 1.5  # the variance: about either
    assert abs(about_s[2]) < 0.1 and abs(about_s[3]) < 0.1
    # streaming and batch agree, and the setting round-trips (old files: about normal)
    f = SymptomFilter(mu, sigma, cfg)
    np.testing.assert_allclose(np.array([f.push(r) for r in z[:300]]),
                               compute_symptoms(z[:300], mu, sigma, cfg), rtol=1e-12, atol=1e-12)
    assert SymptomConfig.from_dict(cfg.to_dict()) == cfg
    old = {k: v for k, v in cfg.to_dict().items() if k != "energy_about"}
    assert SymptomConfig.from_dict(old).energy_about == "normal"
    with pytest.raises(ValueError, match="energy_about must be one of"):
        SymptomConfig(energy_about="mean")


def test_variance_share_tells_a_noisier_residual_from_an_offset():
    cfg = SymptomConfig(variance_share=True)
    rng = np.random.default_rng(6)
    mu, sigma = np.zeros(4), np.ones(4)
    offset, noisier = rng.standard_normal((2, 4000, 4))
    offset[:, 0] += 4.0  # an offset of 4 sigma on the first channel
    noisier[:, 1] *= 3.0  # the variance nine times its fault-free value on the second
    S_off, S_noise = (compute_symptoms(z, mu, sigma, cfg) for z in (offset, noisier))
    assert S_off.shape == (4000, 12) and cfg.n_symptoms(4) == 12 and cfg.n_features(4) == 8
    # the first 8 columns are the plain symptoms, the last 4 the energies about the signed
    # change
    np.testing.assert_array_equal(S_off[:, :8], compute_symptoms(offset, mu, sigma))
    np.testing.assert_allclose(S_off[:, 8:], compute_symptoms(
        offset, mu, sigma, SymptomConfig(energy_about="signed"))[:, 4:], atol=1e-12)
    assert white_share(cfg) == pytest.approx(0.9416, abs=1e-4)  # 2 (1 - a)^2 / (2 - a)
    share_off = variance_share(S_off, cfg, 4)[2000:]
    share_noise = variance_share(S_noise, cfg, 4)[2000:]
    assert np.all(np.abs(share_off) < 0.1)  # a change of mean: the signed change follows it
    assert abs(np.median(share_noise) - 1.0) < 0.05  # a change of variance: 1 at any size
    weak = rng.standard_normal((4000, 4))
    weak[:, 1] *= 1.5  # a variance 2.25 times its fault-free value: still about 1
    assert abs(np.median(variance_share(compute_symptoms(weak, mu, sigma, cfg), cfg, 4)[2000:])
               - 1.0) < 0.1
    # streaming equals batch; the setting round-trips (old files: no variance share)
    f = SymptomFilter(mu, sigma, cfg)
    np.testing.assert_allclose(np.array([f.push(r) for r in noisier[:300]]), S_noise[:300],
                               rtol=1e-12, atol=1e-12)
    assert SymptomConfig.from_dict(cfg.to_dict()) == cfg
    old = {k: v for k, v in cfg.to_dict().items() if k != "variance_share"}
    assert SymptomConfig.from_dict(old).variance_share is False
    with pytest.raises(ValueError, match="variance_share needs the energies about normal"):
        SymptomConfig(variance_share=True, energy_about="signed")
    with pytest.raises(ValueError, match="variance share needs 12 symptom columns, got 8"):
        variance_share(S_off[:, :8], cfg, 4)
    assert np.isnan(variance_share(np.full((1, 12), np.nan), cfg, 4)).all()


def test_lag_correlation_tells_a_slow_wander_from_added_white_noise():
    cfg = SymptomConfig(variance_share=True, lag_correlation=True)
    rng = np.random.default_rng(7)
    mu, sigma = np.zeros(4), np.ones(4)
    noisier = rng.standard_normal((6000, 4))
    noisier[:, 3] *= 3.0  # white noise, nine times the fault-free variance, on the fourth
    wander = rng.standard_normal((6000, 4))
    # a deviation that moves on a scale of a few samples, faster than the signed change
    # follows (as friction's slips do): a first-order process of pole 0.8 and 3 sigma
    slow = np.zeros(6000)
    for k in range(1, 6000):
        slow[k] = 0.8 * slow[k - 1] + 1.8 * rng.standard_normal()
    wander[:, 3] += slow
    S_noise, S_wander = (compute_symptoms(z, mu, sigma, cfg) for z in (noisier, wander))
    assert S_noise.shape == (6000, 16) and cfg.n_symptoms(4) == 16
    # the first 12 columns are the variance-share config's
    share_cfg = SymptomConfig(variance_share=True)
    np.testing.assert_array_equal(S_noise[:, :12], compute_symptoms(noisier, mu, sigma,
                                                                    share_cfg))
    assert white_lag_correlation(cfg) == pytest.approx(-0.5 * cfg.alpha_signed)
    white = lag_correlation(S_noise, cfg, 4)[2000:]
    assert abs(np.median(white) - white_lag_correlation(cfg)) < 0.03  # white at any size
    assert np.median(lag_correlation(S_wander, cfg, 4)[2000:]) > 0.6
    # fault-free white residuals read the same level
    free = compute_symptoms(rng.standard_normal((200000, 4)), mu, sigma, cfg)
    c = free[1000:, 12:] / (free[1000:, 8:12] + 1.0) ** 2
    assert np.mean(c) == pytest.approx(white_lag_correlation(cfg), abs=0.003)
    # streaming equals batch, after a reset too; the setting round-trips (old files: none)
    f = SymptomFilter(mu, sigma, cfg)
    rows = np.concatenate([wander[:200], np.full((1, 4), np.nan), wander[201:400]])
    np.testing.assert_allclose(np.array([f.push(r) for r in rows]),
                               compute_symptoms(rows, mu, sigma, cfg), rtol=1e-12, atol=1e-12)
    assert SymptomConfig.from_dict(cfg.to_dict()) == cfg
    old = {k: v for k, v in cfg.to_dict().items() if k != "lag_correlation"}
    assert SymptomConfig.from_dict(old).lag_correlation is False
    names = symptom_names(cfg, OUTPUTS[:4])
    assert len(names) == 16 and names[-4:] == tuple(f"c_{o}" for o in OUTPUTS[:4])
    with pytest.raises(ValueError, match="lag_correlation needs variance_share=True"):
        SymptomConfig(lag_correlation=True)
    with pytest.raises(ValueError, match="lag correlation needs the symptoms of a "
                                         "lag_correlation config"):
        lag_correlation(S_noise[:, :12], share_cfg, 4)
    with pytest.raises(ValueError, match="lag correlation needs 16 symptom columns, got 12"):
        lag_correlation(S_noise[:, :12], cfg, 4)
    assert np.isnan(lag_correlation(np.full((1, 16), np.nan), cfg, 4)).all()


def test_bad_inputs_are_rejected():
    with pytest.raises(ValueError, match="sigma"):
        compute_symptoms(np.zeros((3, 4)), np.zeros(4), np.array([1, 0, 1, 1.0]))
    with pytest.raises(ValueError, match="residuals"):
        compute_symptoms(np.zeros((3, 3)), np.zeros(4), np.ones(4))
    with pytest.raises(ValueError, match="tau_signed"):
        SymptomConfig(tau_signed=0.0)
    f = SymptomFilter(np.zeros(4), np.ones(4))
    f.push(np.ones(4))
    assert np.isnan(f.push(np.array([1.0, np.nan, 0, 0]))).all()
    assert f.n_samples == 0  # reset by the non-finite sample


def test_signature_table_matches_the_synthetic_design():
    runs = [lab for _, lab in labelled_runs(seeds=(0, 1))]
    table = signature_table(runs, beta=2.0)
    sym = {"+": PLUS, "-": MINUS, "0": ZERO}
    for f, expected in SIGNATURES.items():
        assert table.signs[f] == tuple(sym[c] for c in expected), f
    assert table.dynamic(4, "qoc") and table.dynamic(4, "pocc")
    assert not table.dynamic(4, "toc") and not table.dynamic(2, "qoc")
    assert table.isolable()
    md = table.markdown()
    assert md.splitlines()[0].startswith("| fault | R(qoc) | R(toc) | R(pocc) | R(pccb)")
    assert "| f3 turbine_seal_damage | 0 | 0 | \u2212 | + |" in md
    assert "0~" in md
    assert table.sign(1, "qoc") == MINUS and table.outputs == OUTPUTS
    # a larger beta turns small shifts into 0
    assert signature_table(runs, beta=50.0).signs[1] == (ZERO,) * 4
    with pytest.raises(ValueError, match="no sample of fault 3"):
        signature_table([lab for lab in runs if lab.truth.max() != 3])


def test_signature_uses_only_detected_samples():
    n = 100
    S = np.zeros((n, 8))
    S[60:, 1] = 5.0
    truth = np.r_[np.zeros(50, int), np.full(50, 2)]
    det = np.zeros(n, bool)
    det[60:] = True
    t = signature_table([LabelledRun(S, truth, det)], faults=(2,))
    assert t.signs[2] == (ZERO, PLUS, ZERO, ZERO) and t.n_samples[0] == 40
    t_all = signature_table([LabelledRun(S, truth, det)], faults=(2,), beta=4.5,
                            require_detected=False)
    assert t_all.signs[2][1] == ZERO  # mean over all 50 faulty samples is 4.0
