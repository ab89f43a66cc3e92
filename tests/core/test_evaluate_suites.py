"""The test suites in scenarios/test: content as documented, and refused by training."""

from __future__ import annotations

from collections import defaultdict

import pytest

from gt_fdi.dataset import TestScenarioError, generate
from gt_fdi.evaluate import load_scenarios, resolve_scenarios
from gt_fdi.scenario import builtin_dir
from gt_fdi.training import TrainConfig, train

SUITES = {"test-nominal": 1.0, "test-small": 0.33, "test-fault-free": None}


@pytest.fixture(scope="module")
def suite():
    return load_scenarios(resolve_scenarios([builtin_dir() / "test"]))


def test_every_run_is_a_test_run_of_2000_samples(suite):
    assert len(suite) >= 54
    for sc in suite:
        assert sc.role == "test", sc.name
        assert sc.suite in SUITES, sc.name
        assert sc.duration == 2000
        assert sc.noise.enabled
        if sc.fault.code:
            assert sc.fault.inception == 250 and sc.fault.ramp == 1000
            assert sc.fault.size == SUITES[sc.suite]
        else:
            assert sc.suite == "test-fault-free"


def test_each_fault_and_size_has_five_seeds_and_three_profile_kinds(suite):
    groups = defaultdict(list)
    for sc in suite:
        groups[(sc.suite, sc.fault.code)].append(sc)
    for (name, size) in SUITES.items():
        for f in ((1, 2, 3, 4) if size else (0,)):
            runs = groups[(name, f)]
            assert len({s.seed for s in runs}) >= 5, (name, f)
            assert {s.profile.kind for s in runs} >= {"random", "steps", "ramps"}, (name, f)
    # seeds never shared with the identification runs (31xxx-36xxx) or between runs
    seeds = [s.seed for s in suite]
    assert len(set(seeds)) == len(seeds)
    assert all(37000 <= s < 38000 for s in seeds)


def test_training_refuses_the_test_suites(suite, tmp_path):
    sc = next(s for s in suite if s.name == "nominal_f1_random_a")
    with pytest.raises(TestScenarioError, match="nominal_f1_random_a"):
        generate({"classifier": [sc]}, purpose="training", max_duration=50)
    ff = next(s for s in suite if s.name == "ff_steps_a")
    with pytest.raises(TestScenarioError, match="ff_steps_a"):
        train(TrainConfig.quick_run(), scenarios={"train": [ff], "validation": [ff],
                                                  "threshold": [ff]}, out_dir=tmp_path)
    assert not any(tmp_path.iterdir())
