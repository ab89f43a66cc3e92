"""A site's per-turbine accounting: operator state, units and the /diagnostics columns."""

import numpy as np

from gt_fdi.fleet.batch import BatchDecision, BatchStep
from gt_fdi.fleet.status import NO_DATA, OK
from gt_fleet.tally import SiteTally


def _sample(k: int, states, fault, confidence, reasons=None):
    n = len(states)
    step = BatchStep.empty(np.full(n, k))
    step.valid[:] = True
    step.reason = tuple(reasons or [""] * n)
    dec = BatchDecision.empty(n, 2, {1: "%", 2: "K"})
    dec.valid[:] = True
    dec.fault[:] = fault
    dec.confidence[:] = confidence
    dec.size[:] = 1.25
    return step, dec, np.array(states, np.uint8)


def test_columns_follow_each_turbines_state_and_the_period_restarts():
    t = SiteTally(["a", "b", "c", "d"])
    present = np.array([True, True, True, False])
    counts = {"processed": np.array([5, 6, 7, 0]), "rejected": np.array([0, 0, 1, 0])}
    step, dec, states = _sample(7, [OK, 2, OK, NO_DATA], [0, 2, 0, 0], [0.1, 0.875, 0.2, 0.3],
                                ["", "", "rejected: toc is nan", "absent"])
    assert t.update(np.full(4, 7), present, step, dec, states).tolist() == [2]
    assert t.names[0] == "ok" and t.names[1] not in ("ok", "no_data") and t.names[3] == "no_data"
    assert t.unit.tolist() == ["", "K", "", ""]
    rows = t.turbine_statuses(counts, 1, 4)
    assert rows.level == [2, 1, 3] and rows.faulted == [True, False, False]
    assert rows.message[0] == f"{t.names[1]} (confidence 0.88)"
    assert rows.message[1] == "ok; 1 rejected measurement(s) in the last period"
    assert rows.message[2] == "no sample received yet"
    assert list(rows.values) == ["state", "since_sample", "last_sample", "processed",
                                 "rejected", "absent"]
    assert rows.values["last_sample"] == ["7", "7", "0"]
    assert rows.values["processed"] == ["6", "7", "0"] and rows.values["absent"] == ["0", "0", "1"]
    assert rows.fault == {"confidence": ["0.875", "", ""], "size": ["1.25", "", ""],
                          "size_unit": ["K", "", ""]}
    # a new period: the rejected measurement no longer warns; the fault clears with its unit
    assert t.turbine_statuses(counts, 1, 4).message[1] == "ok"
    t.update(np.full(4, 7), present, step, dec, states)  # rejected again, then a period passes
    t.new_period(2, 3)  # unreported (nobody listens)
    assert t.turbine_statuses(counts, 2, 3).message == ["ok"]
    step, dec, states = _sample(8, [OK] * 3 + [NO_DATA], [0] * 4, [0.1] * 4)
    t.update(np.full(4, 8), present, step, dec, states)
    assert t.unit.tolist() == [""] * 4 and np.isnan(t.confidence[1])
    assert t.turbine_statuses(counts, 0, 2).level == [0, 0]
