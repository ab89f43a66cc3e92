"""BatchedResidualGenerator equals one ResidualGenerator per turbine, sample by sample.

Every flag (alarm, detected, ready, restarted, ff_alarm, ff_ready, valid), reason, sample and
counter is identical; residuals, statistics and thresholds agree to the rounding of the
predictor products (matrix-matrix in the batch, matrix-vector per turbine)."""

from __future__ import annotations

import numpy as np
import pytest
from fleet_streams import mishaps, site_runs

from gt_fdi.fleet.batch import ABSENT, DROPPED_REASON
from gt_fdi.fleet.generator import BatchedResidualGenerator
from gt_fdi.scheme import load_scheme

FLAGS = ("alarm", "detected", "ready", "restarted", "ff_alarm", "ff_ready")
#: absolute tolerance per float field: a few ulp of the measured value (pccb ~ 1e6 Pa, so its
#: residual y - yhat carries ~1e-10 Pa of rounding), far below any band
FLOATS = {"residual": 1e-8, "statistic": 1e-9, "threshold": 0.0, "ff_residual": 1e-12}


@pytest.fixture(scope="module", params=["sequential", "paper"])
def scheme(request):
    return load_scheme("models", detector=request.param)


@pytest.fixture(scope="module")
def runs():
    return site_runs(7, 700)


def _close(a, b, atol: float = 0.0) -> None:
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=atol)


def _compare(scheme, k, v, p) -> dict[str, int]:
    T, n = p.shape
    gen = BatchedResidualGenerator(scheme, n)
    singles = [scheme.generator() for _ in range(n)]
    seen = {"valid": 0, "detected": 0, "dropped": 0, "rejected": 0, "restarted": 0}
    for t in range(T):
        step = gen.push(k[t], v[t], p[t])
        assert step.sample.tolist() == k[t].tolist()
        steps = [singles[i].push(int(k[t, i]), v[t, i, :6]) if p[t, i] else None
                 for i in range(n)]
        ok = np.array([st is not None for st in steps])
        for i in np.flatnonzero(~ok):
            assert step.reason[i] == (DROPPED_REASON if p[t, i] else ABSENT), (t, i)
        assert np.array_equal(step.valid, ok), t
        assert np.all(np.isnan(step.residual[~ok])) and not step.detected[~ok].any(), t
        seen["dropped"] += int((p[t] & ~ok).sum())
        got = [st for st in steps if st is not None]
        if not got:
            continue
        assert [step.reason[i] for i in np.flatnonzero(ok)] == [st.reason for st in got], t
        for f in FLAGS:
            assert np.array_equal(getattr(step, f)[ok],
                                  np.array([getattr(st, f) for st in got])), (t, f)
        for f, atol in FLOATS.items():
            _close(getattr(step, f)[ok], [getattr(st, f) for st in got], atol)
        seen["valid"] += len(got)
        seen["detected"] += sum(bool(st.detected) for st in got)
        seen["rejected"] += sum(st.reason.startswith("rejected") for st in got)
        seen["restarted"] += sum(bool(st.restarted) for st in got)
    for i, s in enumerate(singles):
        got = {name: int(c[i]) for name, c in gen.counts.items()}
        assert got == {"processed": s.count.processed, "rejected": s.count.rejected,
                       "gaps": s.count.gaps, "alarms": s.count.alarms,
                       "detections": s.count.detections}
        assert {name: int(c[i]) for name, c in gen.order.counts.items()} == \
            s.order.count.as_dict()
    return seen


def test_one_turbine(scheme, runs) -> None:
    v = runs[:, :1]
    T = len(v)
    k = np.arange(T)[:, None]
    seen = _compare(scheme, k, v, np.ones((T, 1), bool))
    assert seen["valid"] == T


def test_seven_turbines_with_one_turbines_mishaps(scheme, runs) -> None:
    k, v, p = mishaps(runs, turbine=1)
    seen = _compare(scheme, k, v, p)
    assert seen["dropped"] == 2 and seen["rejected"] == 2
    assert seen["detected"] > 100  # the fault runs are detected
    if scheme.sequential is not None:
        assert seen["restarted"] >= 3  # gap, NaN, impossible value, restart


def test_three_hundred_turbines(runs) -> None:
    scheme = load_scheme("models", detector="sequential")
    T, n = 320, 300
    base = np.stack([runs[(i // 7) % 300: (i // 7) % 300 + T, i % 7] for i in range(n)], axis=1)
    k, v, p = mishaps(base, turbine=5, start=100)
    for j in (150, 299):
        kj, vj, pj = mishaps(base, turbine=j, start=100)
        k[:, j], v[:, j], p[:, j] = kj[:, j], vj[:, j], pj[:, j]
    seen = _compare(scheme, k, v, p)
    assert seen["dropped"] == 3 * 2 and seen["rejected"] == 3 * 2


def test_live_parameters_keep_equality(runs) -> None:
    scheme = load_scheme("models", detector="sequential")
    gen = BatchedResidualGenerator(scheme, 2)
    singles = [scheme.generator() for _ in range(2)]
    for t in range(400):
        if t == 200:
            gen.set_beta(3.0)
            gen.set_budget(20.0)
            h = scheme.with_beta(3.0).with_budget(20.0).threshold
            for s in singles:
                s.set_beta(3.0)
                s.sequential.set_threshold(h)
        step = gen.push(np.full(2, t), runs[t, :2], np.ones(2, bool))
        for i, s in enumerate(singles):
            st = s.push(t, runs[t, i, :6])
            for f in FLAGS:
                assert np.array_equal(getattr(step, f)[i], getattr(st, f)), (t, i, f)
            _close(step.threshold[i], st.threshold)
    assert step.threshold[0] == scheme.with_budget(20.0).threshold
    assert gen.band.beta == 3.0


def test_no_turbine_rejected() -> None:
    with pytest.raises(ValueError, match="at least one turbine"):
        BatchedResidualGenerator(load_scheme("models"), 0)
