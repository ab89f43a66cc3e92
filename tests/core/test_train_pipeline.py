"""Training pipeline: the test-role guard, reproducible data, and a tiny end-to-end run whose
files load back with metadata that matches what training reported."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from gt_fdi import OUTPUTS
from gt_fdi.dataset import (
    TestScenarioError,
    check_not_test,
    content_hash,
    generate,
    ident_dir,
    load_split_scenarios,
)
from gt_fdi.ident import PAPER_ORDERS
from gt_fdi.scenario import load_scenario
from gt_fdi.scheme import load_scheme, residuals_for_run
from gt_fdi.training import Progress, TrainConfig, decide_mode, train

SC = ident_dir()


def _sc(name: str):
    return load_scenario(SC / f"{name}.toml")


@pytest.fixture(scope="module")
def tiny_scenarios():
    return {
        "train": [_sc("train_random_a"), _sc("train_sweep")],
        "validation": [_sc("val_random")],
        "threshold": [_sc("thr_random_a")],
        "modesel": [_sc("modesel_f2_a"), _sc("modesel_f3_a"), _sc("modesel_long")],
        "classifier": [_sc(f"clf_f{f}_a") for f in (1, 2, 3, 4)],
    }


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, tiny_scenarios):
    out = tmp_path_factory.mktemp("models")
    cfg = replace(TrainConfig.quick_run(seed=3), sweep=(1, 2), sweep_seeds=1, max_epochs=6,
                  max_duration=500, classifier_epochs=3, classifier_per_class=40)
    lines: list[str] = []
    rep = train(cfg, scenarios=tiny_scenarios, out_dir=out, progress=Progress(lines.append))
    return out, rep, lines


# ------------------------------------------------------------------ the test-role guard


def test_training_refuses_a_test_role_scenario_naming_it(tiny_scenarios, tmp_path):
    test_run = _sc("test_random")
    assert test_run.role == "test"
    bad = {**tiny_scenarios, "train": [tiny_scenarios["train"][0], test_run]}
    with pytest.raises(TestScenarioError, match="test_random") as exc:
        generate(bad, purpose="training", max_duration=50)
    assert exc.value.split == "train"
    # hidden in another split, and through the whole pipeline: still refused
    bad = {**tiny_scenarios, "threshold": [test_run]}
    with pytest.raises(TestScenarioError, match="'test_random'.*role 'test'"):
        train(TrainConfig.quick_run(), scenarios=bad, out_dir=tmp_path)
    assert not any(tmp_path.iterdir()), "nothing may be written for a refused scenario"
    # evaluation may use it
    d = generate({"test": [test_run]}, purpose="evaluation", max_duration=50)
    assert len(d.runs("test")) == 1


def test_training_refuses_a_relabelled_copy_of_a_test_run(tiny_scenarios, tmp_path):
    from gt_fdi.scenario import builtin_dir

    copy = replace
    test_run = load_scenario(builtin_dir() / "test" / "nominal_f2_steps_b.toml")
    # same content, relabelled as a training run with another name
    relabelled = copy(test_run, name="my_train_run", role="train", suite="ident-train",
                      description="innocent")
    bad = {**tiny_scenarios, "train": [tiny_scenarios["train"][0], relabelled]}
    with pytest.raises(TestScenarioError, match="my_train_run.*seed 37124.*nominal_f2_steps_b"):
        generate(bad, purpose="training", max_duration=50)
    # the labels never enter the content hash; the seed does while it drives the noise
    assert content_hash(relabelled) == content_hash(test_run)
    reseeded = copy(relabelled, seed=1)
    assert content_hash(reseeded) != content_hash(test_run)
    check_not_test({"train": [reseeded]})  # another noise realisation: another run
    # a noise-free test run with a steps profile is the same run whatever its seed: refused
    # by its content
    quiet = copy(test_run, noise=replace(test_run.noise, enabled=False))
    copied = copy(quiet, name="quiet_copy", role="train", seed=5)
    with pytest.raises(TestScenarioError, match="quiet_copy.*content of test scenario"):
        check_not_test({"train": [copied]}, known=[quiet])
    # through the whole pipeline: nothing written
    with pytest.raises(TestScenarioError, match="my_train_run"):
        train(TrainConfig.quick_run(), scenarios={**tiny_scenarios, "threshold": [relabelled]},
              out_dir=tmp_path)
    assert not any(tmp_path.iterdir())


def test_check_not_test_passes_the_shipped_training_splits():
    scen = load_split_scenarios(splits=("train", "validation", "threshold", "modesel",
                                        "classifier"))
    check_not_test(scen)
    assert all(scen[s] for s in scen)
    names = {s.name for v in scen.values() for s in v}
    tests = {s.name for s in load_split_scenarios(splits=("test",))["test"]}
    assert tests and not names & tests


def test_split_role_mismatch_names_the_file(tmp_path):
    src = (SC / "val_random.toml").read_text()
    (tmp_path / "sneaky.toml").write_text(
        src.replace('role = "validation"', 'role = "test"'))
    with pytest.raises(ValueError, match="sneaky.toml.*needs role 'validation'"):
        load_split_scenarios(tmp_path)


# ------------------------------------------------------------------ data


def test_data_is_reproducible_hashed_and_covers_the_valve_range(tiny_scenarios):
    part = {"train": tiny_scenarios["train"], "validation": tiny_scenarios["validation"]}
    a = generate(part, max_duration=300)
    b = generate(part, max_duration=300)
    assert a.hash == b.hash and len(a.hash) == 64
    np.testing.assert_array_equal(a.runs("train")[0].measurements,
                                  b.runs("train")[0].measurements)
    other = dict(part, train=[replace(part["train"][0], seed=part["train"][0].seed + 1)])
    assert generate(other, max_duration=300).hash != a.hash
    # the shipped training split spans the whole useful valve range
    full = generate({"train": load_split_scenarios(splits=("train",))["train"]})
    s = full.summary()["splits"]["train"]
    assert s["av_coverage"] == 1.0
    assert s["av_range_rad"][0] < 0.97 and s["av_range_rad"][1] > 1.48


def test_data_only_command_writes_inspectable_files(tmp_path):
    from gt_fdi.cli import main

    d = tmp_path / "ident"
    (d / "src").mkdir(parents=True)
    for n in ("train_sweep", "val_steps", "test_steps"):
        (d / "src" / f"{n}.toml").write_text((SC / f"{n}.toml").read_text())
    assert main(["train", "--data-only", "--scenarios", str(d / "src"), "--out", str(d),
                 "--max-duration", "120", "--quiet"]) == 0
    meta = json.loads((d / "dataset.json").read_text())
    assert set(meta["splits"]) == {"train", "validation"}  # never the test split
    with np.load(d / "train.npz", allow_pickle=False) as z:
        assert z["train_sweep.measurements"].shape == (120, 6)


# ------------------------------------------------------------------ tiny end-to-end run


def test_tiny_pipeline_writes_loadable_models_matching_the_report(tiny):
    out, rep, lines = tiny
    names = {p.name for p in out.iterdir()}
    assert {"residual_bank.pt", "residual_bank.json", "arx_bank.pt", "arx_bank.json",
            "classifier.npz", "classifier.json"} <= names
    assert any("identification" in ln for ln in lines)
    assert all(ln.startswith("[") and " s] " in ln for ln in lines)  # elapsed-time prefix
    for bank in ("mlp", "arx"):
        sch = load_scheme(out, bank=bank)
        ex = sch.metadata["extra"]
        assert sch.mode == rep.mode_decision["default_mode"] == ex["default_mode"]
        assert ex["training_data_hash"] == rep.data_hash
        assert ex["data"]["splits"]["threshold"]["runs"][0]["name"] == "thr_random_a"
        for i, o in enumerate(OUTPUTS):
            p = sch.predictors[o]
            assert p.orders == PAPER_ORDERS[o]
            assert p.default_mode == sch.mode
            if bank == "mlp":
                assert p.n_hidden == rep.table1[o]["neurons"] in (1, 2)
            np.testing.assert_allclose(sch.stats["free_run"].mu[i],
                                       rep.thresholds[bank]["free_run"]["mu"][i])
        assert ex["beta_default"] == 2.0
        assert "gt-fdi train" in ex["regenerate"]
    # the sweep (Fig. 6 data) is in the MLP metadata with one entry per size
    sw = load_scheme(out).metadata["extra"]["sweep"]["toc"]
    assert sw["hidden"] == [1, 2] and len(sw["val_free_run_mse_norm"]) == 2
    # the fuel-path residual is written by the same run, from the same data
    from gt_fdi.fuel_path import load_fuel_path

    fp = load_fuel_path(out)
    assert str(out / "fuel_path.json") in rep.files
    assert fp.metadata["training_data_hash"] == rep.data_hash
    assert fp.metadata["threshold_runs"] == ["thr_random_a"]
    # and the toc parity relation, its lags chosen on the validation split
    from gt_fdi.toc_parity import load_toc_parity

    tp = load_toc_parity(out)
    assert str(out / "toc_parity.json") in rep.files
    assert tp.metadata["training_data_hash"] == rep.data_hash
    sel = tp.metadata["selection"]
    assert tp.lags == int(min(sel["validation_rms_K"], key=sel["validation_rms_K"].get))


def test_tiny_pipeline_thresholds_come_from_the_threshold_runs(tiny, tiny_scenarios):
    """mu/sigma stored = statistics of the streaming residuals on the threshold run."""
    out, rep, _ = tiny
    sch = load_scheme(out, bank="mlp", mode="one_step")
    d = generate({"threshold": tiny_scenarios["threshold"]}, max_duration=500)
    gen = sch.generator()
    R = []
    for k, row in enumerate(d.runs("threshold")[0].measurements):
        st = gen.push(k, row)
        if st.ready:
            R.append(st.residual)
    R = np.array(R)
    np.testing.assert_allclose(sch.stats["one_step"].mu, R.mean(axis=0), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sch.stats["one_step"].sigma, R.std(axis=0, ddof=1), rtol=1e-9)
    # at beta = 2 the threshold run itself alarms at most at about the Gaussian rate; the
    # 6-epoch tiny models leave a pressure model error that follows the load ramps of this
    # 40 s window (bounded, flatter than Gaussian), so those residuals may not alarm at all
    res = residuals_for_run(sch, d.runs("threshold")[0].measurements)
    rate = res["alarm"][res["ready"]].mean(axis=0)
    assert np.all(rate < 0.15) and rate.max() > 0.005, rate


def test_decide_mode_rule():
    def ev(t1, f1, t2, f2):
        return {"one_step": {"mean_tdr": t1, "fault_free": {"far": f1}},
                "free_run": {"mean_tdr": t2, "fault_free": {"far": f2}}}
    assert decide_mode(ev(0.5, 0.10, 0.7, 0.11))["default_mode"] == "free_run"
    assert decide_mode(ev(0.8, 0.10, 0.7, 0.10))["default_mode"] == "one_step"
    # higher TDR bought with far more false alarms is rejected
    d = decide_mode(ev(0.5, 0.10, 0.7, 0.30))
    assert d["default_mode"] == "one_step" and "FAR" in d["reason"]
