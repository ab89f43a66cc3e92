"""The sequential detector: whitening, statistics, latch; batch equals streaming sample by
sample; calibration to a false-alarm budget; the shipped detector file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gt_fdi.detector_model import (
    BUDGET_RANGE,
    DetectorModel,
    ThresholdCurve,
    check_budget,
    fit_detector,
    load_detector,
    save_detectors,
)
from gt_fdi.ident.io import ModelFileError
from gt_fdi.paths import models_dir
from gt_fdi.sequential import (
    FAMILIES,
    DetectorConfig,
    Latch,
    SequentialDetector,
    Whitening,
    detect_run,
    latch_run,
)


def _ar_noise(n: int, m: int, seed: int, phi: float = 0.9) -> np.ndarray:
    """Correlated AR(1) channels with different scales (like free-run residuals)."""
    rng = np.random.default_rng(seed)
    mix = np.eye(m) + 0.5 * np.tril(np.ones((m, m)), -1)
    e = rng.standard_normal((n, m)) @ mix.T
    x = np.zeros((n, m))
    for k in range(1, n):
        x[k] = phi * x[k - 1] + e[k]
    return x * np.arange(1, m + 1) + 3.0


@pytest.mark.parametrize("m", [4, 5])
def test_whitening_makes_fault_free_residuals_white_and_uncorrelated(m):
    R = _ar_noise(20000, m, 1)
    w = Whitening.fit([R[:10000]], order=2)
    V = w.whiten(R[10000:])
    assert V.shape == (9998, m)
    np.testing.assert_allclose(np.cov(V.T), np.eye(m), atol=0.06)
    lag1 = [np.corrcoef(V[1:, i], V[:-1, i])[0, 1] for i in range(m)]
    assert max(abs(c) for c in lag1) < 0.05
    raw_lag1 = np.corrcoef(R[1:, 0], R[:-1, 0])[0, 1]
    assert raw_lag1 > 0.8  # the input was strongly autocorrelated


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("m", [4, 5])
def test_batch_equals_streaming_sample_by_sample_with_gaps_and_nan(family, m):
    R = _ar_noise(3000, m, 2)
    w = Whitening.fit([R[:1500]], order=2)
    R = R.copy()
    R[1800:, 0] += 4.0  # a bias: the detector latches
    ready = np.ones(len(R), bool)
    ready[:7] = False  # delay lines filling
    ready[1000:1004] = False  # a gap
    R[2200, 1] = np.nan  # a rejected sample
    cfg = DetectorConfig(family=family, clear_samples=40)
    stream = SequentialDetector(w, cfg, threshold=0.0)
    h = {"cusum": 8.0, "mewma": 12.0, "chi2": 20.0}[family]
    stream.set_threshold(h)
    out = [stream.push(r, bool(rd)) for r, rd in zip(R, ready, strict=True)]
    batch = detect_run(R, ready, w, cfg, h)
    s_stat = np.array([o.statistic for o in out])
    np.testing.assert_array_equal(s_stat, batch["statistic"])  # bit-identical, NaN included
    np.testing.assert_array_equal([o.detected for o in out], batch["detected"])
    assert batch["detected"][1800:].any()
    # a gap restarts: NaN while refilling the AR history, then from a zero state
    assert np.all(np.isnan(batch["statistic"][1000:1006]))
    assert not batch["detected"][1000:1006].any()
    assert [o.restarted for o in out].count(True) == 2  # the gap and the rejected sample
    assert stream.restarts == 2


def test_latch_batch_equals_streaming_and_hysteresis():
    rng = np.random.default_rng(3)
    s = np.abs(rng.standard_normal(5000)).cumsum() % 7.0
    cfg = DetectorConfig(clear_ratio=0.5, clear_samples=5)
    for h in (2.0, 4.5, 6.9, 8.0):
        lt = Latch(cfg)
        np.testing.assert_array_equal([lt.push(x, h) for x in s], latch_run(s, h, cfg))
    # rises above h, holds through a dip above h/2, clears after 5 samples below h/2
    x = np.array([0, 3, 1.5, 1.2, 0.9, 0.9, 0.9, 0.9, 0.9, 0, 0, 2.1])
    d = latch_run(x, 2.0, cfg)
    assert d.tolist() == [False, True, True, True, True, True, True, True, False, False,
                          False, True]


def test_cusum_detects_a_bias_sooner_than_the_memoryless_statistic_at_equal_budget():
    R = _ar_noise(200000, 4, 4)
    hours = len(R) * 0.08 / 3600
    ready = np.ones(len(R), bool)
    cfgs = {f: DetectorConfig(family=f) for f in ("cusum", "chi2")}
    model = fit_detector([(R, ready)], hours, configs=cfgs)
    F = _ar_noise(3000, 4, 5)
    F[1000:, 2] += 0.03 * np.arange(2000)  # a slow drift on one channel
    first = {}
    for f in cfgs:
        det = model.run(F, np.ones(len(F), bool), budget=24.0, family=f)["detected"]
        assert not det[:1000].any()
        hits = np.flatnonzero(det)
        first[f] = int(hits[0]) if len(hits) else np.inf  # never: infinite
    assert first["cusum"] < first["chi2"] and np.isfinite(first["cusum"])


def test_variance_side_batch_equals_streaming_and_round_trips():
    R = _ar_noise(3000, 5, 11)
    w = Whitening.fit([R[:1500]], order=2)
    R = R.copy()
    R[1800:, 4] += np.random.default_rng(1).standard_normal(1200) * 30.0  # spread, no mean
    ready = np.ones(len(R), bool)
    ready[1000:1004] = False
    R[2200, 1] = np.nan
    cfg = DetectorConfig("cusum", clear_samples=40, var_allowance=2.0,
                         var_scale=(1.0, 2.0, 3.0, 4.0, 5.0))
    stream = SequentialDetector(w, cfg, threshold=8.0)
    out = [stream.push(r, bool(rd)) for r, rd in zip(R, ready, strict=True)]
    batch = detect_run(R, ready, w, cfg, 8.0)
    np.testing.assert_array_equal([o.statistic for o in out], batch["statistic"])
    np.testing.assert_array_equal([o.detected for o in out], batch["detected"])
    assert DetectorConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    plain = detect_run(R, ready, w, DetectorConfig("cusum", clear_samples=40), 8.0)
    assert np.all(batch["statistic"][7:1000] >= plain["statistic"][7:1000])
    with pytest.raises(ValueError, match="var_allowance is for the cusum family"):
        DetectorConfig("mewma", var_allowance=2.0)
    with pytest.raises(ValueError, match="var_allowance must be > 0"):
        DetectorConfig("cusum", var_allowance=0.0)


def test_variance_side_sees_a_spread_change_the_mean_cusum_misses_at_equal_budget():
    R = _ar_noise(200000, 4, 12)
    hours = len(R) * 0.08 / 3600
    ready = np.ones(len(R), bool)
    cfgs = {"mean": DetectorConfig("cusum"),
            "var": DetectorConfig("cusum", var_allowance=2.0)}
    models = {k: fit_detector([(R, ready)], hours, configs={"cusum": c}) for k, c in cfgs.items()}
    assert models["var"].config().var_scale is not None  # fitted like the mean side's scale
    F = _ar_noise(3000, 4, 13)
    # zero-mean stick-slip on one channel: alternating +-3 sigma of its innovations
    F[1000:, 3] += 3.0 * 4 * np.where(np.arange(2000) % 2 == 0, 1.0, -1.0)
    first = {}
    for k, model in models.items():
        det = model.run(F, np.ones(len(F), bool), budget=24.0)["detected"]
        assert not det[:1000].any()
        hits = np.flatnonzero(det)
        first[k] = int(hits[0]) if len(hits) else np.inf
    assert first["var"] < min(first["mean"], 1100)


def test_the_threshold_meets_the_budget_on_fresh_fault_free_data():
    # calibrated on 11 h of synthetic residuals, checked on 11 h of other ones
    n = 500_000
    cal = _ar_noise(n, 4, 6)
    hours = n * 0.08 / 3600
    model = fit_detector([(cal, np.ones(n, bool))], hours,
                         configs={"cusum": DetectorConfig("cusum")})
    fresh = _ar_noise(n, 4, 7)
    det = model.run(fresh, np.ones(n, bool), budget=48.0)["detected"]
    from gt_fdi.metrics import operator_metrics

    eps = operator_metrics(det, None)["false_alarm_episodes"]
    per_day = eps / hours * 24
    assert 24.0 <= per_day <= 96.0  # within 2x of 48 per day
    # the curve is monotone: a smaller budget needs a higher threshold
    hs = [model.threshold(b) for b in (0.1, 1.0, 48.0, 240.0)]
    assert hs == sorted(hs, reverse=True)


def test_budget_validation_names_the_range():
    assert check_budget(1) == 1.0
    for bad in (0.0, -1, float("nan"), float("inf"), True, "1", BUDGET_RANGE[1] * 2):
        with pytest.raises(ValueError, match="false_alarms_per_day must be a number in"):
            check_budget(bad)


def test_detector_file_round_trip_and_corruption(tmp_path):
    R = _ar_noise(60000, 4, 8)
    model = fit_detector([(R, np.ones(len(R), bool))], 60000 * 0.08 / 3600,
                         configs={"cusum": DetectorConfig("cusum")})
    save_detectors(tmp_path / "detector.json", {"mlp": model}, {"bank": "mlp"})
    back = load_detector(tmp_path, "mlp")
    assert back.threshold(3.0) == model.threshold(3.0)
    np.testing.assert_array_equal(back.whitening.W, model.whitening.W)
    with pytest.raises(ModelFileError, match="no detector for 'oracle'"):
        load_detector(tmp_path, "oracle")
    doc = json.loads((tmp_path / "detector.json").read_text())
    doc["sources"]["mlp"]["whitening"]["sigma"][0] = -1.0
    (tmp_path / "detector.json").write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match="sigma, innov > 0"):
        load_detector(tmp_path, "mlp")
    with pytest.raises(ModelFileError, match="detector file not found"):
        load_detector(tmp_path / "nowhere")


def test_curve_rejects_a_law_that_does_not_fall():
    with pytest.raises(ValueError, match="b < 0"):
        ThresholdCurve.from_dict({"threshold": [1, 2], "episodes": [5, 1], "hours": 1.0,
                                  "tail": {"a": 0.0, "b": 0.5}})


def test_shipped_detector_loads_for_the_bank_and_the_oracle():
    for src in ("mlp", "oracle"):
        m = load_detector(models_dir(), src)
        assert isinstance(m, DetectorModel)
        assert m.whitening.width == len(m.channels)
        assert m.threshold(1.0) > m.threshold(24.0) > 0


def test_shipped_scheme_offline_equals_the_node_stream_and_detects_f1():
    from gt_fdi.plant import simulate
    from gt_fdi.scenario import builtin_dir, load_scenario
    from gt_fdi.scheme import load_scheme, residuals_for_run

    sc = load_scenario(builtin_dir() / "f1_nominal.toml")
    run = simulate(sc).measurements[:1500]
    sch = load_scheme(models_dir(), detector="sequential")
    fast = residuals_for_run(sch, run)
    slow = residuals_for_run(sch, run, streaming=True)  # the node's computation
    # the residuals of the two paths agree to rounding (the detector itself is bit-identical
    # on equal input: test above), the decisions exactly
    np.testing.assert_allclose(fast["statistic"], slow["statistic"], rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(fast["detected"], slow["detected"])
    k0 = sc.fault.inception
    assert not fast["detected"][:k0].any() and fast["detected"][k0:].any()
    with pytest.raises(ValueError, match="calibrated for"):
        load_scheme(models_dir(), mode="one_step", detector="sequential")
    with pytest.raises(ValueError, match="unknown detector"):
        load_scheme(models_dir(), detector="cusumx")


def test_docs_state_the_shipped_clear_rule():
    from gt_fdi.metrics import SAMPLE_TIME
    from gt_fdi.paths import project_root

    c = load_detector(models_dir(), "mlp").config()
    doc = (project_root() / "docs" / "evaluation.md").read_text()
    want = (f"clear_ratio = {c.clear_ratio:g}, clear_samples = {c.clear_samples}, i.e. "
            f"{c.clear_samples * SAMPLE_TIME:g} s")
    assert want in " ".join(doc.split()), want


def test_node_readme_states_the_budget_range_and_default():
    from gt_fdi.detector_model import DEFAULT_BUDGET
    from gt_fdi.paths import project_root

    text = " ".join((project_root() / "fdi_residual_node" / "README.md").read_text().split())
    lo, hi = BUDGET_RANGE
    assert f"(default {DEFAULT_BUDGET:g}, live" in text
    assert f"outside {lo:g}–{hi:g} is refused" in text
