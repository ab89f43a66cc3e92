"""bench/isolation_bound.py: the oracle's accuracy and the level a goal needs, on runs made
by hand, and its published JSON holds together (docs/isolation.md's block is checked against
that JSON with the other isolation blocks, in test_isolation_suites.py)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from gt_fdi.paths import project_root

ROOT = project_root()
sys.path.insert(0, str(ROOT / "bench"))
import isolation_bound as ib  # noqa: E402


def _runs() -> list[np.ndarray]:
    # running maxima of |v| over two runs of 10 and 30 detected samples
    a = np.maximum.accumulate(np.r_[0.2, 0.5, 0.4, 1.0, np.full(6, 2.0)])
    b = np.maximum.accumulate(np.r_[np.full(10, 0.3), np.full(20, 1.5)])
    return [a, b]


def test_oracle_names_at_the_first_sample_reaching_the_level():
    runs = _runs()
    assert ib.bound(runs, 0.0) == 1.0
    # level 1.0: run a from its 4th sample (7 right), run b from its 11th (20 right)
    assert ib.bound(runs, 1.0) == pytest.approx(27 / 40)
    # a level never reached leaves every sample UNKNOWN
    assert ib.bound(runs, 5.0) == 0.0


def test_level_for_a_goal_is_the_highest_level_that_still_meets_it():
    runs = _runs()
    # 0.8 of 40 samples right allows 8 UNKNOWN: up to level 0.3 run a loses 1 sample and
    # run b none; any level above 0.3 costs run b its first 10
    L = ib.level_for(runs, 0.8)
    assert L == pytest.approx(0.3, abs=1e-9)
    assert ib.bound(runs, L) >= 0.8 > ib.bound(runs, L + 1e-6)


def test_episodes_are_the_stretches_of_true():
    assert ib._episodes(np.array([0, 1, 1, 0, 1, 0, 0, 1, 1, 1], bool)) == [2, 1, 3]
    assert ib._episodes(np.zeros(4, bool)) == []


def test_published_bound_is_consistent():
    res = json.loads((ROOT / "bench" / "results" / "isolation_bound.json").read_text())
    for f, v in res["faults"].items():
        assert v["goal"] == ib.GOALS[int(f)]
        # a higher level can only name later
        b = v["bound"]
        assert b["detector_false_alarm_0.5"] >= b["detector_false_alarm_1"]
        # the oracle is an upper bound of the shipped isolator on the same samples
        assert v["shipped"] <= v["bound_accepted_right"] + 1e-9
    assert sum(res["stand_in"]["lean"].values()) == res["stand_in"]["samples"]
    assert [float(b) for b in res["budgets"]] == list(ib.BUDGETS)
    for v in res["budgets"].values():
        assert 0 <= v["named"] <= v["samples"]
        assert all(f in ib.GOALS for _, f in v["runs_ending_named"])


def test_longest_streaks_count_confident_samples_in_a_row_per_class():
    from types import SimpleNamespace

    from gt_fdi.isolate.direction import Evidence

    model = SimpleNamespace(faults=(1, 2, 3, 4))
    # samples: f2 sure x3, f2 unsure, f2 sure x2, f3 sure, masked-out f3 sure, f3 sure, f1 rejected
    post = np.zeros((10, 4))
    top = [1, 1, 1, 1, 1, 1, 2, 2, 2, 0]
    post[np.arange(10), top] = [0.95, 0.95, 0.95, 0.5, 0.95, 0.95, 0.95, 0.95, 0.95, 0.99]
    accepted = np.r_[np.ones(9, bool), False]
    ev = Evidence(posterior=post, distance=np.zeros(10), norm=np.ones(10), accepted=accepted,
                  projection=np.zeros((10, 4)))
    mask = np.r_[np.ones(7, bool), False, True, True]
    run = SimpleNamespace(mask=mask)
    got = ib.longest_streaks(model, [run], [ev], lambda r: r.mask, 0.9)
    assert got == {"1": 0, "2": 3, "3": 1, "4": 0}


def test_published_streaks_are_under_the_shipped_streak_at_the_default_budget():
    """Each class's shipped streak length is longer than any streak of that class in the
    default detector's false alarms and in the chance alarms on the validation runs (what
    training's near-miss key keeps)."""
    res = json.loads((ROOT / "bench" / "results" / "isolation_bound.json").read_text())
    if res.get("streak") is None:
        pytest.skip("the shipped isolator names by the window alone")
    for d in (res["detector_false_alarm"], res["stand_in"], res["budgets"]["1"]):
        assert d["longest_streak"].keys() == res["streak"].keys()
        for f, n in d["longest_streak"].items():
            assert n < res["streak"][f], f
