"""No hand-typed numbers: every figure in README.md, the docs and models/README.md is
generated, or checked here against the JSON (or code constant) it comes from."""

from __future__ import annotations

import json
import math
import re

import numpy as np

from gt_fdi.paths import models_dir, project_root

ROOT = project_root()
#: a number as written: thousands separators, decimals, exponent, Unicode minus
NUMBER = re.compile(r"(?<![\w.\-−`§])([−-]?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?:e[−-]?\d+)?)"
                    r"(?![\w`])")


def _values(tree) -> list[float]:
    out: list[float] = []

    def walk(x):
        if isinstance(x, bool):
            return
        if isinstance(x, int | float):
            out.append(float(x))
        elif isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)

    walk(tree)
    return out


def _unchecked(text: str, values: list[float]) -> list[str]:
    """Numbers in ``text`` that no source value gives at the printed precision (the value,
    ×100 for percentages, ÷1000 for kilo units; exponent forms to 5 %). Headings and
    section references (§N) are skipped."""
    v = np.array([x for x in values if np.isfinite(x)])
    cand = np.concatenate([v, 100 * v, v / 1000])
    cand = np.concatenate([cand, -cand])
    bad = []
    # section numbers of headings are not figures
    text = "\n".join("" if line.startswith("#") else line for line in text.split("\n"))
    for m in NUMBER.finditer(text):
        t = m.group(1).replace("−", "-").replace(",", "")
        x = float(t)
        if "e" in t:
            ok = np.any(np.isclose(cand, x, rtol=0.05))
        else:
            dec = len(t.split(".")[1]) if "." in t else 0
            ok = np.any(np.abs(cand - x) <= 0.5 * 10 ** -dec + 1e-12)
        if not ok:
            bad.append(f"line {text[:m.start()].count(chr(10)) + 1}: {m.group(1)}")
    return bad


def _model_values() -> list[float]:
    vals: list[float] = []
    for f in ("residual_bank.json", "arx_bank.json", "classifier.json"):
        meta = json.loads((models_dir() / f).read_text())
        vals += _values(meta)
        th = meta.get("extra", {}).get("thresholds", {})
        for band in th.values():  # the printed band limits mu +- 2 sigma
            for mu, sd in zip(band["mu"], band["sigma"], strict=True):
                vals += [mu - 2 * sd, mu + 2 * sd]
        splits = meta.get("extra", {}).get("data", {}).get("splits", {})
        if splits:  # the fault-free validation runs of the mode decision
            runs = splits["modesel"]["runs"] + splits["validation"]["runs"]
            vals.append(sum(r["samples"] for r in runs if not r.get("fault")))
        for t in meta.get("extra", {}).get("table1", {}).values():  # RMS of the printed MSEs
            vals += [math.sqrt(v) for k, v in t["mlp"].items() if k.endswith("_mse")]
    # the scenario files the data come from (inceptions, ramps, durations, split sizes)
    from gt_fdi.dataset import load_split_scenarios

    for scs in load_split_scenarios().values():
        vals.append(sum(s.duration for s in scs))
        for sc in scs:
            vals += _values(sc.to_dict())
    vals.append(100 * (1 - math.erf(2 / math.sqrt(2))))  # the two-sided 2-sigma tail
    return vals


def test_method_doc_numbers_come_from_the_shipped_models():
    """The generated blocks are what the generator writes from models/*.json now; the prose
    outside them quotes only figures the JSON (or the scenario files) hold."""
    from gt_fdi.training.method_doc import blocks, render, strip_blocks

    text = (ROOT / "docs" / "method.md").read_text()
    assert render(text, blocks(models_dir())) == text, (
        "docs/method.md is stale: run ./gt run python -m gt_fdi.training.method_doc")
    bad = _unchecked(strip_blocks(text), _model_values())
    assert not bad, f"docs/method.md numbers outside generated blocks not in models/*.json: {bad}"


def test_a_stale_method_doc_block_is_caught(tmp_path):
    import shutil

    from gt_fdi.training.method_doc import blocks, render, strip_blocks

    text = (ROOT / "docs" / "method.md").read_text()
    for f in ("residual_bank.json", "arx_bank.json", "classifier.json"):
        shutil.copy(models_dir() / f, tmp_path / f)
    meta = json.loads((tmp_path / "residual_bank.json").read_text())
    meta["extra"]["table1"]["toc"]["mlp"]["validation_one_step_mse_norm"] *= 1.5
    meta["extra"]["thresholds"]["free_run"]["sigma"][1] *= 1.5
    (tmp_path / "residual_bank.json").write_text(json.dumps(meta))
    assert render(text, blocks(tmp_path)) != text  # retrained models, doc not regenerated
    # a hand-typed figure outside the blocks, and a block edited by hand
    assert _unchecked(strip_blocks(text + "\nThe MLP wins by 12.3456 %.\n"), _model_values())
    edited = text.replace("<!-- generated: table1 -->\n", "<!-- generated: table1 -->\nx ")
    assert render(edited, blocks(models_dir())) != edited


def test_models_readme_numbers_come_from_the_shipped_models():
    bad = _unchecked((ROOT / "models" / "README.md").read_text(), _model_values())
    assert not bad, f"models/README.md numbers not in models/*.json: {bad}"


def test_a_hand_typed_number_is_caught():
    assert _unchecked("TDR 97.4 % and 12.3 kPa", [0.974, 12_300.0]) == []
    assert _unchecked("isolation 97 %", [0.977]) == ["line 1: 97"]


def test_evaluation_doc_numbers_are_the_code_constants():
    import inspect

    from gt_fdi.calibration import choose_rule
    from gt_fdi.evaluate import MATCHED_FAR
    from gt_fdi.metrics import CONFIRM_SAMPLES, SAMPLE_TIME
    from gt_fdi.scenario import builtin_dir, load_scenario

    d = builtin_dir()
    long = [load_scenario(p) for p in sorted((d / "long").glob("*.toml"))]
    val = [load_scenario(p) for p in sorted((d / "validation").glob("val_ff_*.toml"))]
    tests = [load_scenario(p) for p in sorted((d / "test").glob("*.toml"))]
    hours = SAMPLE_TIME / 3600
    constants = [CONFIRM_SAMPLES, CONFIRM_SAMPLES * SAMPLE_TIME, SAMPLE_TIME, MATCHED_FAR,
                 len(long), long[0].duration, sum(s.duration for s in long) * hours,
                 len(val), val[0].duration, sum(s.duration for s in val) * hours,
                 inspect.signature(choose_rule).parameters["tdr_keep"].default,
                 tests[0].duration, 1, 2, 4, 6]  # 1 of 1, T², f1-f4, Eq. 4, "Tables 1-6"
    # the sequential detector (section 10): budgets, curve rules, the shipped clear rule
    from gt_fdi import detector_model as dm
    from gt_fdi.evaluation_setup import DETECTOR_BUDGETS

    cfg = dm.load_detector(models_dir(), "mlp").config()
    constants += [dm.DEFAULT_BUDGET, *DETECTOR_BUDGETS, dm.MIN_INTERP, dm.MIN_FIT, dm.MAX_FIT,
                  dm.SCALE_QUANTILE, cfg.clear_ratio, cfg.clear_samples,
                  cfg.clear_samples * SAMPLE_TIME]
    from gt_fdi import UNKNOWN

    constants.append(UNKNOWN)  # the library faults' code
    assert {s.duration for s in long} == {long[0].duration}
    assert {s.duration for s in val} == {val[0].duration}
    text = (ROOT / "docs" / "evaluation.md").read_text()
    bad = _unchecked(text, constants)
    assert not bad, f"docs/evaluation.md numbers that are not the code's: {bad}"


def test_readme_results_are_generated_from_the_report_summary():
    from gt_fdi.report.summary import README_BEGIN, README_END, readme_block, wrap

    text = (ROOT / "README.md").read_text()
    block = text.split(README_BEGIN, 1)[1].split(README_END, 1)[0].strip()
    summary = json.loads((ROOT / "docs" / "report_summary.json").read_text())
    # the full suites (with or without retraining first)
    assert summary["generated_by"] in ("gt-fdi reproduce", "gt-fdi reproduce --shipped")
    assert block == wrap(readme_block(summary))
    # and the summary is the report's: the same digest of numbers as docs/REPORT.md
    report = (ROOT / "docs" / "REPORT.md").read_text()
    for f, d in summary["mlp"]["1/1"]["nominal"]["faults"].items():
        # the summary keeps 4 digits, the report rounds the full value: allow for a tie
        shown = {f"| f{f} | {100 * (d['tdr'] + e):.1f} / " for e in (-5e-5, 0, 5e-5)}
        assert any(s in report for s in shown), (f, d["tdr"])
    # nothing else in README.md outside the generated block quotes a percentage
    outside = text.replace(text.split(README_BEGIN, 1)[1].split(README_END, 1)[0], "")
    assert not re.findall(r"\d+(?:\.\d+)? ?%", outside)
