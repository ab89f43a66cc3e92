"""gt-fdi evaluate: per-scenario metrics, baselines, the oracle reference, bad input, failing
runs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from gt_fdi import UNKNOWN
from gt_fdi.cli import main
from gt_fdi.evaluate import (
    EvaluationError,
    evaluate,
    evaluate_run,
    load_models,
    load_scenarios,
    resolve_scenarios,
    summarise,
    validation_scenarios,
)
from gt_fdi.plant import simulate
from gt_fdi.scenario import Scenario, builtin_dir

TEST_DIR = builtin_dir() / "test"


def _sc(file: str, **changes) -> Scenario:
    d = load_scenarios([TEST_DIR / f"{file}.toml"])[0].to_dict()
    d.update(changes)
    return Scenario.from_dict(d, source=f"{file} (modified)")


def _write(path: Path, sc: Scenario) -> Path:
    lines: list[str] = []

    def emit(prefix: str, table: dict) -> None:
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {json.dumps(v)}")
        for k, v in table.items():
            if isinstance(v, dict):
                emit(k, v)

    emit("", sc.to_dict())
    path.write_text("\n".join(lines) + "\n")
    return path


def tiny_validation() -> list[Scenario]:
    """Three validation-suite runs cut to 3000 samples (the calibration, kept small)."""
    from dataclasses import replace

    return [replace(s, duration=3000) for s in validation_scenarios()[::4]]


@pytest.fixture(scope="module")
def models():
    return load_models(validation=tiny_validation())


# ------------------------------------------------------------------ per-run metrics


def test_fault_run_record_has_every_field_and_sane_values(models):
    ev = evaluate_run(models, _sc("nominal_f2_random_a"))
    rec = ev.record("mlp")
    for key in ("scenario", "fault", "k0", "far", "tdr", "delay", "confirmed_delay",
                "isolation_accuracy", "isolated_fault", "oracle_tdr", "oracle_confirmed_delay"):
        assert key in rec
    assert rec["fault"] == 2 and rec["k0"] == 250
    # a nominal thermocouple drift is detected and isolated (docs/evaluation.md definitions)
    assert rec["tdr"] > 0.5 and rec["confirmed_delay"] is not None
    assert rec["isolated_fault"] == 2 and rec["isolation_accuracy"] > 0.5
    # on this run the oracle residuals at the same beta detect at least as many samples
    assert rec["oracle_tdr"] >= rec["tdr"]
    assert set(rec["methods"]) == {"mlp", "arx", "raw", "dpca_t2", "dpca_spe", "oracle"}
    assert set(rec["methods"]["mlp"]["by_beta"]) == {"1", "2", "3"}
    # wider bands: fewer alarms before and after inception
    bb = rec["methods"]["mlp"]["by_beta"]
    assert bb["1"]["far"] > bb["2"]["far"] > bb["3"]["far"]
    assert bb["1"]["tdr"] > bb["2"]["tdr"] > bb["3"]["tdr"]
    assert bb["2"]["tdr"] == rec["tdr"]


def test_metrics_follow_the_protocol_on_the_detector_output(models):
    ev = evaluate_run(models, _sc("nominal_f1_steps_a"), sweep_betas=None)
    mr = ev.methods["mlp"]
    k = np.arange(len(mr.detected))
    before, after = mr.ready & (k < 250), mr.ready & (k >= 250)
    assert mr.metrics["far"] == pytest.approx(mr.detected[before].mean())
    assert mr.metrics["tdr"] == pytest.approx(mr.detected[after].mean())
    first = np.flatnonzero(mr.detected & after)[0]
    assert mr.metrics["delay"] == first - 250
    c = 250 + mr.metrics["confirmed_delay"]
    assert mr.detected[c:c + 10].all() and not mr.detected[c - 1] or c == 250
    iso = mr.isolation.fault
    mask = mr.detected & (k >= 250)
    assert mr.metrics["isolation_accuracy"] == pytest.approx((iso[mask] == 1).mean())


def test_fault_free_run_has_no_tdr_delay_or_isolation(models):
    rec = evaluate_run(models, _sc("ff_steps_a"), sweep_betas=None).record("mlp")
    assert rec["fault"] == 0 and rec["k0"] is None
    assert rec["tdr"] is None and rec["delay"] is None and rec["confirmed_delay"] is None
    assert rec["isolation_accuracy"] is None
    assert 0.0 < rec["far"] < 0.4


def test_oracle_is_exactly_zero_without_noise_and_raw_band_is_the_output_spread(models):
    sc = _sc("ff_random_a", noise={"enabled": False, "scale": 1.0})
    ev = evaluate_run(models, sc, sweep_betas=None)
    o = ev.methods["oracle"]
    assert np.all(o.residual == 0.0)
    assert o.metrics["far"] == 0.0
    # the raw baseline's "residual" is the measured output, its band mu_y +- beta*sigma_y
    raw = ev.methods["raw"]
    y = simulate(sc).outputs
    assert np.array_equal(raw.residual, y)
    ref = models.reference_info
    assert ref["runs"] == ["thr_random_a", "thr_random_b", "thr_sweep"]
    # oracle sigma = sensor noise: below the spread of the outputs over the range, far below
    # for toc, pocc, pccb; at constant speed the compressor torque moves only a few noise
    # sigma over the load range (docs/plant.md, steady-state table), so qoc only "below"
    osig, rsig = np.array(ref["oracle"]["sigma"]), np.array(ref["raw"]["sigma"])
    assert osig[0] < rsig[0] and np.all(osig[1:] < 0.5 * rsig[1:])


def test_summary_means_and_medians():
    recs = [
        {"fault": 1, "far": 0.1, "tdr": 0.8, "delay": 2, "confirmed_delay": 100,
         "isolation_accuracy": 0.9, "isolated_fault": 1},
        {"fault": 1, "far": 0.3, "tdr": 0.6, "delay": 4, "confirmed_delay": None,
         "isolation_accuracy": 0.7, "isolated_fault": 4},
        {"fault": 1, "far": 0.2, "tdr": 0.7, "delay": 9, "confirmed_delay": 300,
         "isolation_accuracy": None, "isolated_fault": 1},
        {"fault": 0, "far": 0.05, "tdr": None, "delay": None, "confirmed_delay": None},
    ]
    s = summarise(recs)
    assert set(s) == {"0", "1"}
    assert s["1"]["runs"] == 3 and s["1"]["far"] == pytest.approx(0.2)
    assert s["1"]["tdr"] == pytest.approx(0.7)
    assert s["1"]["delay"] == 4.0 and s["1"]["confirmed_delay"] == 200.0
    assert s["1"]["missed"] == 1
    assert s["1"]["isolation_accuracy"] == pytest.approx(0.8)
    assert s["1"]["isolated_correct"] == pytest.approx(2 / 3)
    assert s["0"] == {"runs": 1, "far": 0.05}


# ------------------------------------------------------------------ command line


def test_cli_json_on_files_and_names(tmp_path, capsys):
    out = tmp_path / "e.json"
    a = _write(tmp_path / "mine.toml", _sc("small_f3_ramps_b", name="my_f3"))
    v = [_write(tmp_path / f"v{i}.toml", sc) for i, sc in enumerate(tiny_validation())]
    rc = main(["evaluate", str(a), "nominal_f4_steps_a", "ff_ramps_b", "--json", str(out),
               "--quiet", "--validation", *map(str, v)])
    assert rc == 0
    data = json.loads(out.read_text())
    names = [r["scenario"] for r in data["scenarios"]]
    assert names == ["my_f3", "nominal_f4_steps_a", "ff_ramps_b"]
    assert data["scenarios"][0]["fault"] == 3
    assert data["scenarios"][0]["fault_size"] == pytest.approx(0.33)
    assert set(data["summary"]) == {"0", "3", "4"}
    assert data["failed"] == []
    assert set(data["sweep"]["mlp"]["tdr"]) == {"3", "4"}
    far = data["sweep"]["mlp"]["far"]
    assert far == sorted(far, reverse=True)  # wider bands never alarm more
    # the operator view and the oracle reference, per method
    assert data["validation"]["runs"] == [s.name for s in tiny_validation()]
    for m in ("mlp", "arx", "raw", "dpca_t2", "dpca_spe"):
        ref = data["oracle_reference"][m]
        # calibrated to the method's own validation FAR
        assert ref["oracle_validation_far"] == pytest.approx(ref["method_validation_far"],
                                                             abs=2e-3)
        assert set(ref["ratio"]) == {"3", "4", "episodes_per_hour"}
    op = data["operator"]["mlp"]
    assert op["3"]["detection_time_s"]["runs"] == 1
    assert set(op) == {"0", "3", "4", "all"}
    assert op["all"]["fault_free_hours"] == pytest.approx(
        (2000 - 5 + 2 * (250 - 5)) * 0.08 / 3600, rel=0.01)
    assert sum(op["all"]["false_alarm_class_share"].values()) == pytest.approx(1.0)
    assert data["matched_far"]["target_far"] == 0.01


def test_cli_bad_scenario_fails_before_any_work(tmp_path, capsys):
    good = _write(tmp_path / "good.toml", _sc("ff_steps_a"))
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace("duration = 2000", "duration = -5"))
    out = tmp_path / "e.json"
    rc = main(["evaluate", str(good), str(bad), "--json", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "bad.toml" in err and "duration" in err
    assert "evaluating" not in err and not out.exists()


def test_cli_bad_model_dir_fails_before_any_work(tmp_path, capsys):
    assert main(["evaluate", "ff_steps_a", "--models", str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err
    # a classifier from another training run does not belong to these banks
    d = tmp_path / "models"
    shutil.copytree(builtin_dir().parent / "models", d)
    meta = json.loads((d / "classifier.json").read_text())
    meta["extra"]["training_data_hash"] = "0" * 64
    (d / "classifier.json").write_text(json.dumps(meta))
    with pytest.raises(EvaluationError, match="do not belong together"):
        load_models(d)
    (d / "arx_bank.json").unlink()
    assert main(["evaluate", "ff_steps_a", "--models", str(d)]) == 2
    assert "arx" in capsys.readouterr().err


def test_cli_failing_run_is_reported_and_the_others_evaluated(tmp_path, capsys):
    surge = _sc("ff_steps_a", name="surges",
                profile={"type": "steps", "initial": 1.2, "steps": [[300, 0.4]]})
    a = _write(tmp_path / "surge.toml", surge)
    out = tmp_path / "e.json"
    rc = main(["evaluate", str(a), "nominal_f1_random_b", "--json", str(out), "--quiet",
               "--no-calibration"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "surges" in err and "PlantEnvelopeError" in err and "surge" in err
    data = json.loads(out.read_text())
    assert [r["scenario"] for r in data["scenarios"]] == ["nominal_f1_random_b"]
    assert data["failed"][0]["scenario"] == "surges"


def test_resolve_directory_and_missing_file(tmp_path):
    assert len(resolve_scenarios([TEST_DIR])) == len(list(TEST_DIR.glob("*.toml")))
    with pytest.raises(EvaluationError, match="does not exist"):
        load_scenarios(resolve_scenarios([tmp_path / "missing.toml"]))
    with pytest.raises(EvaluationError, match="no \\*.toml"):
        resolve_scenarios([tmp_path])


def test_evaluate_keeps_going_and_aggregates(models):
    scs = [_sc("nominal_f3_random_a"), _sc("nominal_f3_steps_b"), _sc("ff_random_b")]
    res = evaluate(models, scs, sweep_betas=(1.0, 2.0))
    s = res.summary()
    assert s["3"]["runs"] == 2 and s["0"]["runs"] == 1
    cm = res.confusion()
    assert cm.classes == (1, 2, 3, 4) and cm.n_rows[2] > 0 and cm.n_rows[0] == 0
    assert res.sweep("mlp")["beta"] == [1.0, 2.0]


def test_faults_declared_only_in_faults_entries_are_scored_as_faults(models):
    # the same nominal f2 as a [[faults]] preset entry: same truth, same record
    table = _sc("nominal_f2_random_a")
    f = table.fault
    entry = _sc("nominal_f2_random_a", fault={"type": "none"},
                faults=[{"type": "f2", "size": f.size, "inception": f.inception,
                         "ramp": f.ramp}])
    a, b = (evaluate_run(models, s, sweep_betas=None).record("mlp") for s in (table, entry))
    assert (b["fault"], b["k0"], b["fault_size"]) == (2, 250, f.size)
    assert b["tdr"] == a["tdr"] and b["isolation_accuracy"] == a["isolation_accuracy"]
    # a library fault is a fault too: scored from its inception, its code UNKNOWN
    leak = _sc("nominal_f2_random_a", fault={"type": "none"},
               faults=[{"type": "bleed_leak", "size": 3.0, "inception": 300, "ramp": 0}])
    c = evaluate_run(models, leak, sweep_betas=None).record("mlp")
    assert c["fault"] == UNKNOWN and c["k0"] == 300 and c["fault_size"] is None
    assert c["tdr"] is not None and c["tdr"] > 0.5


def test_default_isolator_is_scored_beside_the_paper_classifier(models):
    from gt_fdi.evaluate import EvaluationResult
    from gt_fdi.report.tables import isolator_table

    runs = [evaluate_run(models, _sc(n), sweep_betas=None)
            for n in ("nominal_f2_random_a", "ff_steps_a")]
    f2 = runs[0].methods["mlp"]
    assert f2.default_fault is not None and len(f2.default_fault) == len(f2.detected)
    # the default isolator publishes a fault only on the sequential detector's decision, and
    # holds one class per episode
    named = np.isin(f2.default_fault, (1, 2, 3, 4))
    assert not (named & ~f2.seq_detected).any() and set(f2.default_fault[named]) == {2}
    iso = EvaluationResult(models, runs, []).isolator_summary()
    assert set(iso) == {"paper", "default"}
    d = iso["default"]["2"]
    assert d["runs"] == 1 and d["isolation_samples"] == f2.default["isolation_samples"] > 0
    assert d["isolation_accuracy"] == pytest.approx(
        f2.default["isolation_correct"] / f2.default["isolation_samples"])
    tab, _ = isolator_table(EvaluationResult(models, runs, []))
    assert "default isolator" in tab and "paper classifier" in tab
    assert runs[0].record("mlp")["methods"]["mlp"]["default_isolator"]["isolation_samples"] \
        == f2.default["isolation_samples"]


def test_cli_scores_a_library_fault_file_and_prints_both_isolators(tmp_path, capsys):
    from gt_fdi.scenario import load_scenario

    path = builtin_dir() / "unknown" / "val_pocc_stuck_steps.toml"
    out = tmp_path / "e.json"
    assert main(["evaluate", str(path), "--no-baselines", "--no-sweep", "--json",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "isolators on the sequential detector" in text
    lines = [ln for ln in text.splitlines() if ln.startswith(("paper ", "default "))]
    assert len(lines) == 2 and all("unknown " in ln for ln in lines)
    rec = json.loads(out.read_text())["scenarios"][0]
    assert rec["fault"] == UNKNOWN and rec["k0"] == load_scenario(path).first_inception
    d = rec["methods"]["mlp"]["default_isolator"]
    assert d["isolation_samples"] > 0 and 0 <= d["isolation_correct"] <= d["isolation_samples"]


def test_oracle_reference_takes_ff_against_the_fuel_path_twin(models):
    """Under f3 the closed-loop twin's ff shows the governor's answer (it knows the load) and
    confirms far earlier than the reference; under f4 (a fuel-path fault) both are the same."""
    from gt_fdi.evaluate import EvaluationResult

    runs = [evaluate_run(models, _sc(n), sweep_betas=None)
            for n in ("nominal_f3_random_a", "nominal_f4_random_a")]
    f3, f4 = (r.methods["oracle"] for r in runs)
    ref, closed = (f3.sequential["1"]["detection_time_s"],
                   f3.sequential_closed_loop["1"]["detection_time_s"])
    assert ref is not None and closed is not None and closed < 0.6 * ref
    c4 = f4.sequential_closed_loop["1"]
    assert c4 == {k: v for k, v in f4.sequential["1"].items() if k in c4}  # isolation aside
    per = EvaluationResult(models, runs, []).sequential_summary()["budgets"]["1"]
    assert per["oracle"]["3"]["detection_time_s"]["median"] == ref
    assert per["oracle_closed_loop"]["3"]["detection_time_s"]["median"] == closed
    assert per["ratio_closed_loop"]["3"] > per["ratio"]["3"]
