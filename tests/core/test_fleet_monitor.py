"""ReferenceFleetMonitor / FleetMonitor: every turbine equals the single-turbine classes."""

from __future__ import annotations

import numpy as np
import pytest
from fleet_streams import mishaps, site_runs

from gt_fdi import OUTPUTS
from gt_fdi.fleet import status
from gt_fdi.fleet.batch import ABSENT, DROPPED_REASON
from gt_fdi.fleet.isolator_model import load_isolator_model
from gt_fdi.fleet.monitor import COUNTERS, FleetMonitor, ReferenceFleetMonitor
from gt_fdi.isolate.episode import message_input
from gt_fdi.scheme import load_scheme

STEP_FIELDS = ("residual", "alarm", "detected", "ready", "statistic", "threshold", "restarted",
               "ff_residual", "ff_alarm", "ff_ready", "parity_residual", "parity_ready")
DEC_FIELDS = ("fault", "confidence", "size", "size_sd", "distance", "detected", "output")
T = 700


@pytest.fixture(scope="module")
def scheme():
    return load_scheme("models", detector="sequential")


@pytest.fixture(scope="module", params=["default", "paper"])
def model(request):
    return load_isolator_model(None, request.param)


@pytest.fixture(scope="module")
def streams():
    return site_runs(3, T)


def _eq(a, b) -> bool:
    return bool(np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True))


def test_reference_equals_single_classes(scheme, model, streams) -> None:
    k, v, p = mishaps(streams, turbine=1)
    n = v.shape[1]
    mon = ReferenceFleetMonitor(scheme, model, ["a", "b", "c"])
    gens = [scheme.generator() for _ in range(n)]
    isos = [model.single() for _ in range(n)]
    seen = {"dropped": 0, "absent": 0, "rejected": 0, "decided": 0}
    for t in range(T):
        step, dec, states = mon.push(k[t], v[t], p[t])
        assert states.dtype == np.uint8 and states.shape == (n,)
        for i in range(n):
            if not p[t, i]:
                assert not step.valid[i] and step.reason[i] == ABSENT and not dec.valid[i]
                assert states[i] == status.NO_DATA
                seen["absent"] += 1
                continue
            st = gens[i].push(int(k[t, i]), v[t, i, :6])
            if st is None:
                assert not step.valid[i] and step.reason[i] == DROPPED_REASON
                assert not dec.valid[i]
                seen["dropped"] += 1
                continue
            assert step.valid[i] and step.reason[i] == st.reason and step.sample[i] == st.sample
            seen["rejected"] += st.reason.startswith("rejected")
            for f in STEP_FIELDS:
                assert _eq(getattr(step, f)[i], getattr(st, f)), (t, i, f)
            r, rd = message_input(isos[i], st.residual, st.ready, st.ff_residual, st.ff_ready,
                                  st.parity_residual, st.parity_ready)
            d = isos[i].push(r, st.detected and rd, rd, sample=int(k[t, i]))
            assert dec.valid[i]
            seen["decided"] += 1
            for f in DEC_FIELDS:
                assert _eq(getattr(dec, f)[i], getattr(d, f)), (t, i, f)
            assert dec.labels[i] == d.label and dec.size_units[i] == d.size_unit
    assert seen["absent"] == 12 and seen["dropped"] == 2 and seen["rejected"] == 2
    assert seen["decided"] == 3 * T - 14


def test_one_turbines_mishaps_leave_the_others_untouched(scheme, model, streams) -> None:
    k, v, p = mishaps(streams, turbine=1)
    clean = ReferenceFleetMonitor(scheme, model, ["a", "b", "c"])
    hurt = ReferenceFleetMonitor(scheme, model, ["a", "b", "c"])
    for t in range(T):
        s0, d0, st0 = clean.push(t, streams[t], None)
        s1, d1, st1 = hurt.push(k[t], v[t], p[t])
        for i in (0, 2):
            for f in STEP_FIELDS:
                assert _eq(getattr(s0, f)[i], getattr(s1, f)[i]), (t, i, f)
            for f in DEC_FIELDS:
                assert _eq(getattr(d0, f)[i], getattr(d1, f)[i]), (t, i, f)
            assert st0[i] == st1[i]


def test_states_follow_the_decisions(scheme, streams) -> None:
    model = load_isolator_model(None, "default")
    mon = FleetMonitor(scheme, model, ["f1", "ok", "f3"])
    history = np.array([mon.push(t, streams[t])[2] for t in range(T)])
    assert history[0].tolist() == [status.NO_DATA] * 3  # delay lines filling
    assert set(history[:, 1].tolist()) <= {status.OK, status.NO_DATA, status.DETECTING,
                                           status.UNKNOWN}
    assert status.OK in history[:, 1]
    assert history[-1, 0] == 1  # f1 named by the end of the run
    first = int(np.argmax(history[:, 0] == 1))
    assert status.DETECTING in history[:first, 0]  # evidence gathered before naming


def test_live_parameters_match_the_node_rule(scheme, streams) -> None:
    model = load_isolator_model(None, "default")
    mon = ReferenceFleetMonitor(scheme, model, ["a"])
    gen = scheme.generator()
    for t in range(200):
        if t == 100:
            mon.set_budget(50.0)
            mon.set_beta(2.5)
            s2 = scheme.with_beta(2.5).with_budget(50.0)
            gen.set_beta(2.5)
            gen.sequential.set_threshold(s2.threshold)
        step = mon.push(t, streams[t, :1])[0]
        st = gen.push(t, streams[t, 0, :6])
        assert _eq(step.threshold[0], st.threshold) and _eq(step.statistic[0], st.statistic)
        assert _eq(step.alarm[0], st.alarm)
    assert step.threshold[0] == pytest.approx(scheme.with_budget(50.0).threshold)


def test_bad_shapes_rejected(scheme) -> None:
    mon = ReferenceFleetMonitor(scheme, load_isolator_model(None, "default"), ["a", "b"])
    with pytest.raises(ValueError, match="values must be"):
        mon.push(0, np.zeros((3, 8)))
    with pytest.raises(ValueError, match="sample must be"):
        mon.push(np.arange(3), np.zeros((2, 8)))
    with pytest.raises(ValueError, match="unique"):
        ReferenceFleetMonitor(scheme, load_isolator_model(None, "default"), ["a", "a"])
    assert len(OUTPUTS) == mon.push(0, np.zeros((2, 8)))[0].residual.shape[1]


def test_state_names() -> None:
    assert status.state_name(status.OK) == "ok"
    assert status.state_name(3) == "turbine_seal_damage"
    assert status.state_name(status.NO_DATA) == "no_data"
    with pytest.raises(ValueError, match="unknown operator state"):
        status.state_name(99)


def test_fleet_monitor_equals_reference(scheme, model, streams) -> None:
    """The vectorised monitor: every flag, reason, fault and state identical; floats to the
    rounding of the predictor products."""
    k, v, p = mishaps(streams, turbine=2)
    ref = ReferenceFleetMonitor(scheme, model, ["a", "b", "c"])
    fast = FleetMonitor(scheme, model, ["a", "b", "c"])
    named = 0
    for t in range(T):
        s0, d0, st0 = ref.push(k[t], v[t], p[t])
        s1, d1, st1 = fast.push(k[t], v[t], p[t])
        assert s0.reason == s1.reason and np.array_equal(st0, st1), t
        for f in ("alarm", "detected", "ready", "restarted", "ff_alarm", "ff_ready", "valid"):
            assert np.array_equal(getattr(s0, f), getattr(s1, f)), (t, f)
        for f in ("residual", "statistic", "threshold", "ff_residual"):
            np.testing.assert_allclose(getattr(s1, f), getattr(s0, f), rtol=1e-12, atol=1e-8)
        for f in ("fault", "detected", "valid"):
            assert np.array_equal(getattr(d0, f), getattr(d1, f)), (t, f)
        for f in ("confidence", "size", "size_sd", "distance", "output"):
            np.testing.assert_allclose(getattr(d1, f), getattr(d0, f), rtol=1e-9, atol=1e-9)
        named += int(np.isin(d0.fault, (1, 2, 3, 4)).sum())
    assert named > 50
    c0, c1 = ref.counts(), fast.counts()
    assert set(c0) == set(COUNTERS) and all(np.array_equal(c0[k], c1[k]) for k in COUNTERS)
    assert c0["rejected"].tolist() == [0, 0, 2] and c0["late"].tolist() == [0, 0, 1]
    assert c0["duplicates"].tolist() == [0, 0, 1] and c0["restarts"].tolist() == [0, 0, 1]


def test_live_isolator_change_keeps_equality(scheme, streams) -> None:
    ref = ReferenceFleetMonitor(scheme, load_isolator_model(None, "default"), ["a", "b", "c"])
    fast = FleetMonitor(scheme, load_isolator_model(None, "default"), ["a", "b", "c"])
    changes = {300: load_isolator_model(None, "default", window=20, commit=0.8),
               500: load_isolator_model(None, "paper", vote_window=5)}
    for t in range(T):
        if t in changes:
            ref.set_isolator(changes[t])
            fast.set_isolator(changes[t])
        _, d0, st0 = ref.push(t, streams[t])
        _, d1, st1 = fast.push(t, streams[t])
        assert np.array_equal(d0.fault, d1.fault) and np.array_equal(st0, st1), t
        assert np.array_equal(d0.valid, d1.valid)
    assert d1.output.shape == (3, changes[500].width)
