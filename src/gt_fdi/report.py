"""``gt-fdi reproduce``: train, evaluate the test suites and write the reproduction report.

Steps (each prints a progress line; the report ends with the wall time of each):

1. **Models.** By default the whole training pipeline (:func:`gt_fdi.training.train`, the
   same as ``gt-fdi train``) runs in-process into a *temporary* directory, so the shipped
   ``models/`` (what the ROS nodes load) is never touched; ``--write-models`` trains into
   ``models/`` instead, ``--shipped`` skips training and evaluates ``models/`` as shipped.
   The report says whether the retrained banks and classifier are identical to the shipped
   ones (training is deterministic).
2. **Baseline classifiers.** The ARX bank and the perfect-model bound each get their own
   classifier, trained as the shipped one on their own residuals of the classifier runs
   (:func:`gt_fdi.evaluate.train_method_classifiers`).
3. **Evaluation** of the suites in ``scenarios/test`` (role ``test``): nominal faults plus the
   fault-free runs, and small faults (:func:`gt_fdi.evaluate.evaluate`).
4. **Report**: ``docs/REPORT.md`` with the paper's Tables 1-6 side by side with ours, the
   headline comparison, and figures ``docs/figures/report_*.png`` (Figs. 6-13 equivalents,
   confusion heat map, detection trade-off).

``--quick`` uses the quick training mode and the reduced suite (profiles random_a, steps_a,
ramps_a); ``--tiny`` a tiny training run and six test runs (for tests of reproducibility).
The numbers depend only on the inputs: two runs give identical tables and JSON (apart from
the timing section).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import FAULT_LABELS, INPUTS, OUTPUTS
from gt_fdi.detect import DetectionRule
from gt_fdi.evaluate import (
    METHOD_LABELS,
    TABLE_BETAS,
    EvaluationResult,
    evaluate,
    load_models,
    load_scenarios,
    results_digest,
    train_method_classifiers,
)
from gt_fdi.scenario import builtin_dir

# ----------------------------------------------------------------------------- the paper

#: Table 3: (upper, lower) band per residual as printed (units and normalisation unstated).
PAPER_TABLE3 = {"qoc": (5.5812e-4, -0.0047), "toc": (0.0056, -0.0017),
                "pocc": (7.5626e-4, 4.2429e-5), "pccb": (0.0013, 1.2551e-4)}
#: Table 4 (beta = 2): fault -> (inception, detection delay [samples], FAR %, TDR %).
PAPER_TABLE4 = {1: (250, 6, 5.13, 82.32), 2: (250, 3, 3.42, 98.12), 3: (250, 8, 8.55, 90.80),
                4: (250, 7, 6.84, 62.10)}
#: Table 5: residual -> signs for f1..f4. The extracted text of R2 lost one sign; the only
#: non-zero entry of the f2 column is the Toc residual (read as "+", a drift that raises the
#: reading), so R2 = 0 + 0 0.
PAPER_TABLE5 = {"qoc": ("−", "0", "0", "+"), "toc": ("0", "+", "0", "0"),
                "pocc": ("+", "0", "−", "+"), "pccb": ("0", "0", "+", "+")}
#: Table 6: confusion matrix, % of each actual class (rows f1..f4, columns f1..f4).
PAPER_TABLE6 = ((69.30, 9.90, 0.0, 20.79), (0.0, 100.0, 0.0, 0.0), (0.0, 0.0, 100.0, 0.0),
                (0.0, 0.0, 1.98, 98.01))

FULL_PROFILES = ("random_a", "random_b", "steps_a", "steps_b", "ramps_a", "ramps_b")
QUICK_PROFILES = ("random_a", "steps_a", "ramps_a")
FIG_PREFIX = "report_"


# ----------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class ReproduceConfig:
    """What ``gt-fdi reproduce`` does (see the module docstring)."""

    level: str = "full"  #: "full", "quick" or "tiny"
    shipped: bool = False  #: evaluate models/ as shipped, no training
    write_models: bool = False  #: train into models/ (overwrites the shipped models)
    models_out: str | None = None  #: keep the retrained models here (default: temporary)
    out: str = "docs/REPORT.md"
    figures: bool = True
    seed: int = 0
    beta: float = 2.0

    def profiles(self) -> tuple[str, ...]:
        return FULL_PROFILES if self.level == "full" else QUICK_PROFILES


def suite_paths(level: str) -> dict[str, list[Path]]:
    """Scenario files per report suite: ``nominal`` (nominal faults + fault-free runs) and
    ``small`` (small faults)."""
    d = builtin_dir() / "test"
    if level == "tiny":
        return {"nominal": [d / f"nominal_f{f}_random_a.toml" for f in (1, 2, 3, 4)]
                + [d / "ff_random_a.toml"],
                "small": [d / "small_f2_random_a.toml", d / "small_f4_random_a.toml"]}
    prof = FULL_PROFILES if level == "full" else QUICK_PROFILES
    return {"nominal": [d / f"nominal_f{f}_{p}.toml" for f in (1, 2, 3, 4) for p in prof]
            + [d / f"ff_{p}.toml" for p in prof],
            "small": [d / f"small_f{f}_{p}.toml" for f in (1, 2, 3, 4) for p in prof]}


def _train_config(level: str, seed: int) -> Any:
    from gt_fdi.training import TrainConfig

    if level == "full":
        return TrainConfig.full(seed)
    if level == "quick":
        return TrainConfig.quick_run(seed)
    return replace(TrainConfig.quick_run(seed), max_epochs=8, max_duration=600,
                   classifier_epochs=5, classifier_per_class=60)


def _tiny_training_scenarios() -> dict[str, list[Any]]:
    from gt_fdi.dataset import load_split_scenarios

    sp = load_split_scenarios()
    pick = {"train": ("train_random_a", "train_sweep"), "validation": ("val_random",),
            "threshold": ("thr_random_a",), "modesel": ("modesel_f2_a", "modesel_f4_a"),
            "classifier": tuple(f"clf_f{f}_a" for f in (1, 2, 3, 4))}
    return {k: [s for s in sp[k] if s.name in v] for k, v in pick.items()}


# ----------------------------------------------------------------------------- pipeline


@dataclass
class ReproduceResult:
    """Everything the report is written from."""

    config: ReproduceConfig
    model_dir: Path
    models_note: str
    results: dict[str, EvaluationResult]
    metadata: dict[str, Any]  #: MLP bank metadata
    arx_metadata: dict[str, Any]
    identical_to_shipped: dict[str, bool] | None
    steps: dict[str, float] = field(default_factory=dict)
    training_summary: str = ""
    data: dict[str, Any] = field(default_factory=dict)
    #: the MLP scheme re-evaluated with :data:`IMPROVED_RULE` (beyond the paper)
    improved: dict[str, EvaluationResult] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"config": {"level": self.config.level, "shipped": self.config.shipped,
                           "seed": self.config.seed, "beta": self.config.beta},
                "models": self.models_note,
                "identical_to_shipped": self.identical_to_shipped,
                "training_data_hash": self.metadata["extra"].get("training_data_hash"),
                "suites": {k: v.to_json() for k, v in self.results.items()},
                "tables": self.data}


def _same_files(a: Path, b: Path) -> dict[str, bool]:
    out = {}
    for f in ("residual_bank.pt", "arx_bank.pt", "classifier.npz"):
        pa, pb = a / f, b / f
        out[f] = pa.is_file() and pb.is_file() and pa.read_bytes() == pb.read_bytes()
    return out


#: (k, n) of the persistence rule evaluated beyond the paper
IMPROVED_RULE = (3, 5)


def run_reproduce(cfg: ReproduceConfig,
                  progress: Callable[[str], None] = print) -> ReproduceResult:
    """Run the pipeline of the module docstring and write the report; returns its data."""
    from gt_fdi.paths import models_dir
    from gt_fdi.training import Progress, format_summary, train

    t_all = time.perf_counter()
    say = Progress(progress)
    steps: dict[str, float] = {}
    shipped_dir = models_dir()
    tmp = None
    summary = ""
    paths = suite_paths(cfg.level)
    # validate every suite file before any work
    suites = {k: load_scenarios(v) for k, v in paths.items()}
    try:
        t = time.perf_counter()
        if cfg.shipped:
            mdir, note = shipped_dir, "the shipped models/ (not retrained)"
            say("models: evaluating the shipped models/ (no training)")
        else:
            if cfg.write_models:
                mdir, note = shipped_dir, "retrained into models/ (--write-models)"
            elif cfg.models_out:
                mdir = Path(cfg.models_out)
                note = f"retrained by this run into {mdir.name}/ (--models-out)"
            else:
                tmp = Path(tempfile.mkdtemp(prefix="gt_fdi_reproduce_"))
                mdir, note = tmp, "retrained by this run into a temporary directory"
            tc = _train_config(cfg.level, cfg.seed)
            scen = _tiny_training_scenarios() if cfg.level == "tiny" else None
            say(f"training ({cfg.level}): gt-fdi train pipeline in-process -> "
                f"{'models/' if cfg.write_models else 'temporary directory'}")
            rep = train(tc, scenarios=scen, out_dir=mdir, progress=say)
            summary = format_summary(rep)
        steps["training"] = time.perf_counter() - t
        identical = None if cfg.shipped or cfg.write_models else _same_files(mdir, shipped_dir)

        t = time.perf_counter()
        models = load_models(mdir, beta=cfg.beta)
        models.label = "models/" if cfg.shipped or cfg.write_models else \
            (mdir.name if cfg.models_out else "retrained (temporary directory)")
        say("baseline classifiers: ARX bank and perfect-model bound, own residuals of the "
            "classifier runs")
        if cfg.level == "tiny":
            from gt_fdi.dataset import load_split_scenarios
            sp = load_split_scenarios(splits=("classifier", "modesel"))
            train_method_classifiers(models, train_runs=sp["classifier"][::2],
                                     validation_runs=sp["modesel"][::2], epochs=5,
                                     per_class=60, seed=cfg.seed, progress=say)
        else:
            epochs = 300 if cfg.level == "full" else 60
            train_method_classifiers(models, epochs=epochs, seed=cfg.seed, progress=say)
        steps["baseline_classifiers"] = time.perf_counter() - t

        t = time.perf_counter()
        results = {}
        for name, scs in suites.items():
            say(f"evaluation: suite '{name}' ({len(scs)} runs)")
            results[name] = evaluate(models, scs, progress=say)
        steps["evaluation"] = time.perf_counter() - t
        t = time.perf_counter()
        k, n = IMPROVED_RULE
        say(f"evaluation beyond the paper: MLP scheme with a {k}-of-{n} persistence rule")
        better = load_models(mdir, beta=cfg.beta, rule=DetectionRule(k=k, n=n),
                             baselines=False)
        improved = {name: evaluate(better, scs, sweep_betas=None)
                    for name, scs in suites.items()}
        steps["evaluation_improved"] = time.perf_counter() - t
        meta = models.scheme.metadata
        arx_meta = models.schemes["arx"].metadata
        res = ReproduceResult(config=cfg, model_dir=mdir, models_note=note, results=results,
                              metadata=meta, arx_metadata=arx_meta,
                              identical_to_shipped=identical, steps=steps,
                              training_summary=summary, improved=improved)
        t = time.perf_counter()
        out = Path(cfg.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        figdir = out.parent / "figures"
        figs = {}
        if cfg.figures:
            say(f"figures -> {figdir}")
            figs = make_figures(res, models, figdir)
        steps["figures"] = time.perf_counter() - t
        steps["total"] = time.perf_counter() - t_all
        text = write_report(res, figs, out)
        say(f"wrote {out} ({len(text.splitlines())} lines)")
        return res
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


# ----------------------------------------------------------------------------- formatting


def _p(x: Any, d: int = 1) -> str:
    return "—" if x is None else f"{100 * x:.{d}f}"


def _n(x: Any, spec: str = ".0f") -> str:
    return "—" if x is None else format(x, spec)


def _g(x: Any) -> str:
    return "—" if x is None else f"{x:.3g}"


def _suite_note(res: EvaluationResult, title: str) -> str:
    scs = [r.scenario for r in res.runs] + []
    faults = sorted({s.fault.code for s in scs})
    sizes = sorted({s.fault.size for s in scs if s.fault.code})
    seeds = sorted(s.seed for s in scs)
    kinds = sorted({s.profile.kind for s in scs})
    fl = f", {len(res.failed)} failed" if res.failed else ""
    return (f"*Suite {title}: {len(scs)} runs{fl} from `scenarios/test` (role test), faults "
            f"{', '.join('none' if f == 0 else f'f{f}' for f in faults)}, sizes "
            f"{', '.join(f'{z:g}' for z in sizes)} × nominal, seeds {seeds[0]}–{seeds[-1]} "
            f"({len(set(seeds))} distinct), profiles {', '.join(kinds)}; 2000 samples, "
            f"inception 250, ramp 1000; β = {res.models.beta:g}, any-residual rule.*")


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


# ----------------------------------------------------------------------------- report


def _headline(res: EvaluationResult, paper: bool = True) -> tuple[str, dict[str, Any]]:
    methods = res.models.methods
    sums = {m: res.summary(m) for m in methods}
    head = ["fault"] + [METHOD_LABELS[m] for m in methods] + (["paper (MLP)"] if paper else [])
    rows, data = [], {}
    for f in (1, 2, 3, 4):
        key = str(f)
        if key not in sums[methods[0]]:
            continue
        row = [f"f{f}"]
        for m in methods:
            s = sums[m][key]
            row.append(f"{_p(s['tdr'])} / {_p(s['far'])} / {_n(s['delay'])} · "
                       f"{_n(s['confirmed_delay'])} / {_p(s['isolation_accuracy'])}")
            data.setdefault(m, {})[key] = s
        if paper:
            pt = PAPER_TABLE4[f]
            row.append(f"{pt[3]:.1f} / {pt[2]:.1f} / {pt[1]} · — / "
                       f"{PAPER_TABLE6[f - 1][f - 1]:.1f}")
        rows.append(row)
    if "0" in sums[methods[0]]:
        rows.append(["fault-free runs: FAR"] + [_p(sums[m]["0"]["far"]) for m in methods]
                    + (["—"] if paper else []))
        for m in methods:
            data.setdefault(m, {})["0"] = sums[m]["0"]
    return _table(head, rows), data


def _improved(paper_rule: EvaluationResult, better: EvaluationResult) -> tuple[str, dict]:
    """MLP scheme with the paper's any-residual rule against the persistence rule."""
    a, b = paper_rule.summary("mlp"), better.summary("mlp")
    k, n = IMPROVED_RULE
    head = ["fault", "paper's rule (any residual)", f"{k} of the last {n} samples",
            "paper (MLP)"]
    rows, data = [], {}
    for f in ("1", "2", "3", "4", "0"):
        if f not in a or f not in b:
            continue
        cells = [f"{_p(s['tdr'])} / {_p(s['far'])} / {_n(s['confirmed_delay'])} / "
                 f"{_p(s['isolation_accuracy'])}" if f != "0" else f"FAR {_p(s['far'])}"
                 for s in (a[f], b[f])]
        if f == "0":
            rows.append(["fault-free runs", *cells, "—"])
        else:
            pt = PAPER_TABLE4[int(f)]
            rows.append([f"f{f}", *cells, f"{pt[3]:.1f} / {pt[2]:.1f} / — / "
                         f"{PAPER_TABLE6[int(f) - 1][int(f) - 1]:.1f}"])
        data[f] = {"paper_rule": a[f], "persistence": b[f]}
    return _table(head, rows), data


def _table1(meta: Mapping[str, Any]) -> str:
    t1 = meta["extra"]["table1"]
    head = ["model", "neurons (paper)", "best epoch / run (paper: 150)", "train MSE",
            "val MSE one-step", "val MSE free-run", "ARX train", "ARX val one-step",
            "ARX val free-run", "paper train / val"]
    rows = []
    for o in OUTPUTS:
        t = t1[o]
        m, a = t["mlp"], t["arx"]
        rows.append([f"MLP_{o}", f"{t['neurons']} ({t['paper']['neurons']})",
                     f"{t['best_epoch']} / {t['epochs_run']}",
                     _g(m["train_one_step_mse_norm"]), _g(m["validation_one_step_mse_norm"]),
                     _g(m["validation_free_run_mse_norm"]), _g(a["train_one_step_mse_norm"]),
                     _g(a["validation_one_step_mse_norm"]),
                     _g(a["validation_free_run_mse_norm"]),
                     f"{t['paper']['train_mse']:.2g} / {t['paper']['val_mse']:.2g}"])
    rows2 = [[o, _g(t1[o]["mlp"]["validation_free_run_twin_mse_norm"]),
              _g(t1[o]["arx"]["validation_free_run_twin_mse_norm"]),
              _g(t1[o]["ratio_mlp_over_arx"]["free_run"]),
              _g(t1[o]["ratio_mlp_over_arx_twin"]["free_run"])] for o in OUTPUTS]
    return (_table(head, rows) + "\n\nModel error alone (free-run validation MSE against the "
            "noise-free twin, normalised) and MLP / ARX ratios:\n\n"
            + _table(["output", "MLP vs twin", "ARX vs twin", "MLP/ARX (measured)",
                      "MLP/ARX (vs twin)"], rows2))


def _table2(meta: Mapping[str, Any]) -> str:
    from gt_fdi.ident import PAPER_ORDERS

    orders = meta["extra"]["orders"]
    rows = []
    for o in OUTPUTS:
        d, p = orders[o], PAPER_ORDERS[o].to_dict()
        rows.append([o, f"{d['nu'][0]} ({p['nu'][0]})", f"{d['nu'][1]} ({p['nu'][1]})",
                     f"{d['ny']} ({p['ny']})", ", ".join(str(v) for v in d.get("delay", []))])
    return _table(["output", "av taps (paper)", "ff taps (paper)", "y taps (paper)",
                   "input delay [samples]"], rows)


def _table3(meta: Mapping[str, Any], arx: Mapping[str, Any], ref: Mapping[str, Any],
            beta: float) -> str:
    mode = meta["extra"]["default_mode"]
    th, ta = meta["extra"]["thresholds"][mode], arx["extra"]["thresholds"][mode]
    units = meta["extra"]["units"]
    rows = []
    for i, o in enumerate(OUTPUTS):
        mu, sd = th["mu"][i], th["sigma"][i]
        ys = meta["extra"]["table1"][o]["y_std"]
        pu, pl = PAPER_TABLE3[o]
        rows.append([f"R{i + 1} {o} [{units[o]}]", f"{mu - beta * sd:.4g}", f"{mu + beta * sd:.4g}",
                     f"±{beta * sd / ys:.3g}",
                     f"±{beta * ta['sigma'][i]:.4g}", f"±{beta * ref['oracle']['sigma'][i]:.4g}",
                     f"{ref['raw']['mu'][i] - beta * ref['raw']['sigma'][i]:.4g} … "
                     f"{ref['raw']['mu'][i] + beta * ref['raw']['sigma'][i]:.4g}",
                     f"{pl:.4g} / {pu:.4g}"])
    return _table(["residual", "lower", "upper", "half-width / σ_y", "ARX half-width",
                   "bound half-width", "raw band (on y)", "paper lower / upper"], rows)


def _table4(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
    rows, data = [], {}
    for f in (1, 2, 3, 4):
        pt = PAPER_TABLE4[f]
        row = [f"f{f}", "250"]
        for b in TABLE_BETAS:
            s = res.summary(res.primary, b).get(str(f))
            if s is None:
                row.append("—")
                continue
            data.setdefault(f"{b:g}", {})[str(f)] = s
            row.append(f"{_n(s['delay'])} / {_n(s['confirmed_delay'])} / {_p(s['far'])} / "
                       f"{_p(s['tdr'])}")
        o = res.summary("oracle", 2.0).get(str(f)) if "oracle" in res.models.methods else None
        row.append("—" if o is None else f"{_n(o['delay'])} / {_n(o['confirmed_delay'])} / "
                   f"{_p(o['far'])} / {_p(o['tdr'])}")
        row.append(f"{pt[1]} / — / {pt[2]:.2f} / {pt[3]:.2f}")
        rows.append(row)
    head = ["fault", "inception"] + [f"MLP β = {b:g}" for b in TABLE_BETAS] + \
        ["bound β = 2", "paper (β = 2)"]
    return _table(head, rows), data


def _table5(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
    sig = res.signature()
    if sig is None:
        return "(no fault runs)", {}
    rows, agree, total = [], 0, 0
    for i, o in enumerate(OUTPUTS):
        ours = []
        for f in sig.faults:
            s = sig.signs[f][i]
            mark = "~" if sig.dynamic(f, o) else ""
            ours.append(f"{s}{mark} ({sig.mean_change[sig.faults.index(f), i]:+.1f})")
            agree += int(s == PAPER_TABLE5[o][f - 1])
            total += 1
        rows.append([f"R{i + 1} {o}"] + ours + [" ".join(PAPER_TABLE5[o])])
    head = ["residual"] + [f"f{f}" for f in sig.faults] + ["paper f1 f2 f3 f4"]
    return _table(head, rows), {"signs": {str(f): list(v) for f, v in sig.signs.items()},
                                "agree": agree, "total": total, "isolable": sig.isolable()}


def _table6(res: EvaluationResult, method: str | None = None) -> tuple[str, Any]:
    cm = res.confusion(method)
    if cm is None:
        return "(no fault runs)", None
    pct = cm.percent
    other = bool(cm.counts[:, -1].any())
    rows = []
    for i, c in enumerate(cm.classes):
        cells = [_n(v, ".1f") for v in (pct[i] if other else pct[i, :-1])]
        paper = " / ".join(f"{v:g}" for v in PAPER_TABLE6[c - 1])
        rows.append([f"f{c}"] + cells + [str(int(cm.n_rows[i])), paper])
    head = ["actual \\ isolated"] + [f"f{c}" for c in cm.classes] + \
        (["unknown"] if other else []) + ["patterns", "paper f1 / f2 / f3 / f4"]
    return _table(head, rows), cm


def _fig(figs: Mapping[str, str], key: str, caption: str) -> str:
    return f"![{caption}](figures/{figs[key]})\n\n*{caption}*\n" if key in figs else ""


def _runs(ex: Mapping[str, Any], split: str) -> str:
    runs = ex.get("data", {}).get("splits", {}).get(split, {}).get("runs", [])
    return ", ".join(str(r["name"] if isinstance(r, Mapping) else r) for r in runs)


def write_report(r: ReproduceResult, figs: Mapping[str, str], out: Path) -> str:
    nom, small = r.results["nominal"], r.results.get("small")
    meta = r.metadata
    ex = meta["extra"]
    cfg = r.config
    beta = cfg.beta
    note_nom = _suite_note(nom, "nominal faults + fault-free")
    note_small = _suite_note(small, "small faults") if small is not None else ""
    head_nom, d_head = _headline(nom)
    head_small, d_head_small = _headline(small, paper=False) if small is not None else ("", {})
    t4, d4 = _table4(nom)
    t4s, d4s = _table4(small) if small is not None else ("", {})
    t5, d5 = _table5(nom)
    t6, cm = _table6(nom)
    t6s, cms = _table6(small) if small is not None else ("", None)
    r.data = {"headline_nominal": d_head, "headline_small": d_head_small, "table4": d4,
              "table4_small": d4s, "table5": d5,
              "table6": None if cm is None else np.round(cm.percent, 2).tolist(),
              "table6_small": None if cms is None else np.round(cms.percent, 2).tolist()}
    level = {"full": "", "quick": " --quick", "tiny": " --tiny"}[cfg.level]
    ident = ""
    if r.identical_to_shipped is not None:
        same = all(r.identical_to_shipped.values())
        ident = ("The retrained weight files are byte-identical to the shipped `models/` ones "
                 "(training is deterministic)." if same else
                 "The retrained weight files differ from the shipped `models/` ones ("
                 + ", ".join(f"{k}: {'same' if v else 'differs'}"
                             for k, v in r.identical_to_shipped.items())
                 + "); the tables are for the retrained models.")
    L: list[str] = []
    L += ["# Reproduction report: MLP-based FDI of an industrial gas turbine", "",
          f"Generated by `./gt run gt-fdi reproduce{level}`; do not edit by hand. The paper is "
          "Abbasi Nozari et al., ICSEng 2011 (DESIGN.md). Methods and definitions: "
          "`docs/method.md`, `src/gt_fdi/evaluate.py`; test suites: `scenarios/test/README.md`.",
          "",
          f"- **Models**: {r.models_note}; MLP bank in {ex['default_mode']} mode, "
          f"β = {beta:g}, training data hash `{str(ex.get('training_data_hash'))[:16]}`. "
          + ident,
          "- **Methods** (same runs, same β, same any-residual rule): the paper's recipe (NNARX "
          "MLP bank + MLP classifier, as the ROS nodes run it); the linear ARX bank with the "
          "same orders; plain thresholds μ ± βσ on the raw measurements; and the perfect-model "
          "bound, r = y − y_twin with the plant's fault-free, noise-free twin (same seed and "
          "profile), whose thresholds are the σ of pure sensor noise on the fault-free "
          "threshold runs of `scenarios/ident`.",
          "- **Isolation** of the ARX bank and the bound uses a classifier trained the same way "
          "on their own residuals of the classifier runs; raw thresholds do not isolate.",
          "- **Metrics** (DESIGN §7): FAR over fault-free samples (k < 250 in fault runs), TDR "
          "over k ≥ 250, delay = first alarm at k ≥ 250 minus 250, confirmed delay = first "
          "k ≥ 250 from which the alarm holds 10 samples, minus 250; isolation accuracy = "
          "share of detected samples at k ≥ 250 whose published isolated fault is the true "
          "one. Per fault: mean FAR, TDR and isolation accuracy, median delays, over the "
          "fault's runs. Delays in samples (Ts = 0.08 s).", ""]
    L += ["## Headline: the paper's recipe against the baselines and the bound", "",
          "Cells: TDR % / FAR % / delay · confirmed delay [samples] / isolation accuracy %. "
          "The paper gives a single detection delay and, for isolation, its Table 6 diagonal.",
          "", note_nom, "", head_nom, ""]
    if small is not None:
        L += ["Small faults (0.33 × nominal; the paper has no such suite):", "", note_small, "",
              head_small, ""]
    L += [_fig(figs, "tradeoff", "Detection trade-off per fault: TDR against FAR as β goes "
               "from 0.5 to 5 (pooled samples of the nominal suite; dots at β = 2)."), ""]
    if r.improved.get("nominal") is not None:
        k, n = IMPROVED_RULE
        t_imp, r.data["improved"] = _improved(nom, r.improved["nominal"])
        L += ["## Beyond the paper: a persistence rule", "",
              f"The same models and classifier; a fault is detected when any residual alarmed "
              f"on at least {k} of the last {n} samples instead of on the current one (the "
              f"residual node's `detect_k:={k} detect_n:={n}`, `gt-fdi evaluate --persistence "
              f"{k}/{n}`). Cells: TDR % / FAR % / confirmed delay / isolation accuracy %.", "",
              note_nom.replace("any-residual rule", f"{k}-of-{n} rule in the third column"), "",
              t_imp, ""]
    L += ["## Table 1 — predictors: neurons, epochs, MSE", "",
          "MSE normalised by the variance of each output over the training runs; the paper "
          "does not state its normalisation. Identification data: `scenarios/ident` "
          f"(train {_runs(ex, 'train')}; validation {_runs(ex, 'validation')}), noisy "
          "measurements.", "",
          _table1(meta), "",
          _fig(figs, "fig06", "Fig. 6 equivalent: validation MSE against the number of hidden "
               "neurons (neuron sweep stored with the models)."),
          _fig(figs, "fig07", "Figs. 7–8 equivalent: measured compressor torque and the MLP "
               "model output (free-run) on a training and a validation run."), ""]
    L += ["## Table 2 — orders of the predictors", "", _table2(meta), ""]
    L += [f"## Table 3 — thresholds (β = {beta:g})", "",
          f"MLP bank, {ex['default_mode']} residuals, μ ± βσ from the fault-free threshold "
          f"runs ({', '.join(ex['thresholds'][ex['default_mode']]['runs'])}); physical units. "
          "The paper's values are as printed (units unstated).", "",
          _table3(meta, r.arx_metadata, nom.models.reference_info, beta), ""]
    L += ["## Table 4 — detection per fault at β = 1, 2, 3 (MLP bank)", "",
          "Cells: delay / confirmed delay [samples] / FAR % / TDR %; the paper's Table 4 "
          "(β = 2) beside.", "", note_nom, "", t4, ""]
    if small is not None:
        L += ["Small faults:", "", note_small, "", t4s, ""]
    for f in (1, 2, 3, 4):
        L.append(_fig(figs, f"res_f{f}", f"Figs. 9–12 equivalent, f{f}: the four MLP "
                      f"residuals of run nominal_f{f}_random_a with the β = {beta:g} band "
                      "(grey: the fault-free run ff_random_a)."))
    L += [_fig(figs, "fig13", "Fig. 13 equivalent: (A) the Toc residual of a thermocouple-drift "
               "run against a fault-free run, with the band; (B) the fault indicator: injected "
               "and isolated fault."), ""]
    L += ["## Table 5 — fault signatures", "",
          "Ours from data: mean post-filtered normalised change of each residual over the "
          f"detected samples after inception (in σ), `+`/`−` beyond ±β = ±{beta:g}, `0` "
          "inside, `0~` no mean shift but raised dynamic energy. The paper's R2 row lost a "
          "sign in the extracted text; the only non-zero entry of its f2 column is the Toc "
          "residual, read here as `+`.", "", note_nom, "", t5, "",
          f"{d5.get('agree', 0)} of {d5.get('total', 0)} entries agree in sign with the "
          f"paper's; all four signatures distinct (isolable): "
          f"{'yes' if d5.get('isolable') else 'no'}.", ""]
    L += ["## Table 6 — isolation confusion matrix (MLP classifier)", "",
          "Rows = actual fault, columns = the published isolated fault (after the node's "
          "vote), % of the detected samples at k ≥ 250 of the test runs; `unknown` = the "
          "isolator's warm-up after a gap.", "", note_nom, "", t6, ""]
    if small is not None:
        L += ["Small faults:", "", t6s, ""]
    L += [_fig(figs, "confusion", "Confusion matrices (MLP classifier), nominal and small "
               "faults."), ""]
    L += ["## Where the reproduction agrees with the paper, and where not", "",
          honest_paragraph(r), ""]
    text = "\n".join(L).replace("\n\n\n", "\n\n")
    digest = results_digest(r.to_json())
    text += ("\n## Run\n\n" + f"Results digest (SHA-256 of every number above): `{digest[:16]}`."
             "\n\nWall time: " + ", ".join(f"{k.replace('_', ' ')} {v:.1f} s"
                                           for k, v in r.steps.items()) + ".\n")
    if r.training_summary:
        text += ("\nTraining summary (`gt-fdi train` output of this run):\n\n```\n"
                 + r.training_summary.strip() + "\n```\n")
    out.write_text(text)
    return text


def strip_timing(report: str) -> str:
    """The report without its wall-time section (for comparing two runs)."""
    return report.split("\n## Run\n")[0]


def honest_paragraph(r: ReproduceResult) -> str:
    """The agreement / disagreement discussion, with every number taken from the results."""
    nom = r.results["nominal"]
    small = r.results.get("small")
    ex = r.metadata["extra"]
    s = {m: nom.summary(m) for m in nom.models.methods}
    mlp, arx, raw, orc = (s.get(k, {}) for k in ("mlp", "arx", "raw", "oracle"))
    faults = [f for f in ("1", "2", "3", "4") if f in mlp]
    if not faults:
        return "(no fault runs evaluated)"
    tdr = {f: mlp[f]["tdr"] or 0.0 for f in faults}
    hardest = min(tdr, key=tdr.get)
    far_ff = mlp.get("0", {}).get("far")
    far_all = float(np.mean([mlp[f]["far"] for f in faults]))
    gauss = 1 - (1 - 0.0455) ** 4
    beats_arx = [f for f in faults if arx and (mlp[f]["tdr"] or 0) > (arx[f]["tdr"] or 0)]
    frac = {f: (mlp[f]["tdr"] or 0) / max(orc[f]["tdr"] or 1e-9, 1e-9) for f in faults} \
        if orc else {}
    t1 = ex["table1"]
    mse = [t1[o]["mlp"]["validation_one_step_mse_norm"] for o in OUTPUTS]
    twin = [t1[o]["mlp"]["validation_free_run_twin_mse_norm"] for o in OUTPUTS]
    cm = nom.confusion()
    diag = np.diag(cm.percent[:, :4]) if cm is not None else np.full(4, np.nan)
    off = None
    if cm is not None:
        p = np.nan_to_num(cm.percent[:, :4]).copy()
        np.fill_diagonal(p, -1)
        i, j = np.unravel_index(int(np.argmax(p)), p.shape)
        off = (cm.classes[i], cm.classes[j], p[i, j])
    d5 = r.data.get("table5", {})
    conf = [mlp[f]["confirmed_delay"] for f in faults]
    first = [mlp[f]["delay"] for f in faults]
    slower_bound = [f for f in faults if orc and orc[f]["confirmed_delay"] is not None
                    and mlp[f]["confirmed_delay"] is not None
                    and orc[f]["confirmed_delay"] > mlp[f]["confirmed_delay"]]
    arx_txt = ""
    if arx:
        which = ("every fault" if len(beats_arx) == len(faults) else
                 ", ".join("f" + f for f in beats_arx) or "no fault")
        arx_txt = (f"The MLP bank detects more than the linear ARX baseline for {which} at the "
                   "same β (TDR " + ", ".join(f"{_p(mlp[f]['tdr'])} vs {_p(arx[f]['tdr'])}"
                                             for f in faults) + " %). ")
    iso_ok = bool(np.nanmean(diag) >= 85)
    agree = [
        "**Agreements.** All four faults are detected and isolated on runs that training, "
        "threshold setting and model selection never saw. "
        + (f"The actuator fault f4 is the hardest to detect (lowest TDR, {_p(tdr['4'])} %), "
           "as in the paper (62.1 %): its effect is dynamic, since the governor hides any "
           "steady offset. " if hardest == "4" else
           f"f{hardest} has the lowest TDR ({_p(tdr[hardest])} %), whereas in the paper f4 "
           "does (62.1 %). ") + arx_txt
        + "Plain thresholds on the raw measurements are useless for these faults (TDR "
        + (", ".join(_p(raw[f]["tdr"]) for f in faults) if raw else "—")
        + " %). The faults amount to a few σ of noise, while the operating point moves the "
          "outputs by tens of σ, so a fixed band on y only flags the ends of the range. "
        + (f"Isolation is {'good' if iso_ok else 'weaker than the paper’s'}: the diagonal "
           f"of our Table 6 is {', '.join(_n(v, '.1f') for v in diag)} % (paper 69.3, 100, "
           "100, 98.0). " if cm is not None else "")
        + f"{d5.get('agree', 0)} of {d5.get('total', 0)} entries of the signature table "
          "agree in sign with the paper's; the thermocouple drift is a Toc-only signature in "
          "both.",
    ]
    dis = [
        f"**Disagreements, and why.** (1) Our Table 1 MSEs ({min(mse):.2g}–{max(mse):.2g} "
        "normalised, one-step validation) are orders of magnitude above the paper's "
        "(1e-6–1e-3). Our runs carry realistic sensor noise, and the MSE is dominated by it. "
        f"Against the noise-free twin, the model error alone is {min(twin):.2g}–"
        f"{max(twin):.2g} (Table 1, second part).",
        f"(2) Our FAR is much higher: {_p(far_ff)} % on fault-free runs and {_p(far_all)} % "
        "before inception, against 3.4–8.6 % in the paper. Each residual lies outside its "
        "β = 2 band 4.55 % of the time, so with four residuals the paper's plain any-of-four "
        f"rule must alarm on about {100 * gauss:.0f} % of fault-free samples. The paper's "
        "numbers imply wider bands or much less noise than ours. "
        + (f"The perfect-model bound, which sees pure sensor noise, has about the same FAR "
           f"({_p(orc.get('0', {}).get('far'))} %), so this is a property of the rule and "
           "not of our models; a persistence rule (`--persistence K/N`) is the remedy. "
           if orc and "0" in orc else ""),
        f"(3) Our first-alarm delays ({', '.join(_n(v) for v in first)} samples, median) "
        "look like the paper's 3–8 samples. At this FAR, though, a false alarm within a few "
        "samples of inception is likely by chance. The confirmed delays "
        f"({', '.join(_n(v) for v in conf)} samples) are the honest measure of how fast a "
        "ramp that starts at zero rises out of the noise.",
        f"(4) Our TDRs are {', '.join(_p(tdr[f]) for f in faults)} %, against the paper's "
        "82.3, 98.1, 90.8 and 62.1 %. Our faults ramp from zero over 1000 samples, so the "
        "first samples after inception are undetectable by any method. "
        + ("The bound caps every TDR: "
           + ", ".join(_p(orc[f]["tdr"]) for f in faults) + " %. "
           + "The MLP bank reaches " + ", ".join(f"{100 * frac[f]:.0f}" for f in faults)
           + " % of the bound's TDR; model error accounts for the rest. "
           + ("Even a perfect model stays below the paper's f4 TDR, so our actuator fault "
              "is smaller, relative to the noise, than the paper's. "
              if "4" in orc and (orc["4"]["tdr"] or 0) < 0.621 else "")
           + (f"The bound holds for TDR only. Its confirmed delay is longer than the "
              f"model's for {', '.join('f' + f for f in slower_bound)}. The model-based "
              "residuals take the measured fuel flow as an input, and the governor has moved "
              "it to compensate the fault. That enlarges, or even flips, some residual "
              "shifts relative to y − y_twin (e.g. Toc in f3), and model error adds "
              "correlated alarms. " if slower_bound else "")
           if orc else ""),
    ]
    if off is not None:
        dis.append(f"(5) Isolation confuses different classes than the paper's. The paper "
                   f"mixes up f1 and f4 (20.8 % of f1 isolated as f4). Our largest "
                   f"confusion is f{off[0]} isolated as f{off[1]} ({off[2]:.1f} %).")
    if small is not None:
        ss = small.summary("mlp")
        so = small.summary("oracle") if "oracle" in small.models.methods else {}
        sf = [f for f in faults if f in ss]
        if sf:
            dis.append("(6) Small faults (0.33 × nominal) are where the methods separate. "
                       "TDR " + ", ".join(f"f{f} {_p(ss[f]['tdr'])}" for f in sf) + " %"
                       + (" (bound " + ", ".join(_p(so[f]["tdr"]) for f in sf if f in so)
                          + " %)" if so else "") + ". The paper reports no such suite.")
    return "\n\n".join(p.strip() for p in agree + dis)


# ----------------------------------------------------------------------------- figures


def make_figures(r: ReproduceResult, models: Any, figdir: Path) -> dict[str, str]:
    """Write the report figures (PNG, dpi 80) and return ``{key: file name}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figdir.mkdir(parents=True, exist_ok=True)
    out: dict[str, str] = {}
    nom = r.results["nominal"]
    colors = {"mlp": "tab:blue", "arx": "tab:orange", "raw": "tab:gray", "oracle": "tab:green"}
    units = {"qoc": "N m", "toc": "K", "pocc": "Pa", "pccb": "Pa"}

    def save(fig: Any, key: str, name: str) -> None:
        fig.tight_layout()
        fig.savefig(figdir / f"{FIG_PREFIX}{name}.png", dpi=80)
        plt.close(fig)
        out[key] = f"{FIG_PREFIX}{name}.png"

    # trade-off
    fig, axes = plt.subplots(2, 2, figsize=(9, 7))
    sw = {m: nom.sweep(m) for m in nom.models.methods}
    for ax, f in zip(axes.flat, ("1", "2", "3", "4"), strict=True):
        for m, d in sw.items():
            if f not in d["tdr"]:
                continue
            far, tdr = np.array(d["far"], float) * 100, np.array(d["tdr"][f], float) * 100
            ax.plot(far, tdr, "-", color=colors[m], label=METHOD_LABELS[m], lw=1.3)
            i2 = d["beta"].index(2.0) if 2.0 in d["beta"] else None
            if i2 is not None:
                ax.plot(far[i2], tdr[i2], "o", color=colors[m], ms=5)
        pt = PAPER_TABLE4[int(f)]
        ax.plot(pt[2], pt[3], "*", color="k", ms=10, label="paper (β = 2)")
        ax.set_title(f"f{f} {FAULT_LABELS[int(f)].replace('_', ' ')}", fontsize=9)
        ax.set_xlabel("FAR [%]")
        ax.set_ylabel("TDR [%]")
        ax.set_xlim(0, 60)
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="lower right")
    save(fig, "tradeoff", "tradeoff")

    # Fig. 6: neuron sweep
    sweep = r.metadata["extra"].get("sweep")
    src = "models evaluated"
    if not sweep:
        from gt_fdi.scheme import scheme_paths
        p = scheme_paths(bank="mlp")[1]
        sweep = json.loads(p.read_text())["extra"].get("sweep") if p.is_file() else None
        src = "shipped models/ (this run trained without a sweep)"
    if sweep:
        fig, axes = plt.subplots(1, 4, figsize=(12, 3))
        for ax, o in zip(axes, OUTPUTS, strict=True):
            sw_o = sweep[o]
            h = sw_o["hidden"]
            ax.semilogy(h, sw_o["val_free_run_mse_norm"], "o-", ms=3, label="val free-run")
            ax.semilogy(h, sw_o["val_one_step_mse_norm"], "s--", ms=3, label="val one-step")
            ax.semilogy(h, sw_o["train_mse_norm"], "^:", ms=3, label="train")
            ax.axvline(sw_o["selected"], color="tab:red", lw=0.8, label="selected")
            from gt_fdi.ident import PAPER_HIDDEN
            ax.axvline(PAPER_HIDDEN[o], color="k", ls=":", lw=0.8, label="paper")
            ax.set_title(f"MLP_{o}", fontsize=9)
            ax.set_xlabel("hidden neurons")
        axes[0].set_ylabel("MSE (normalised)")
        axes[0].legend(fontsize=6)
        fig.suptitle(f"neuron sweep ({src})", fontsize=9)
        save(fig, "fig06", "fig06_neuron_sweep")

    # Figs. 7-8: model vs plant output
    from gt_fdi.dataset import load_split_scenarios
    from gt_fdi.plant import simulate

    sp = load_split_scenarios(splits=("train", "validation"))
    sch = models.scheme
    fig, axes = plt.subplots(2, 1, figsize=(9, 5))
    for ax, (split, title) in zip(axes, (("train", "training run"),
                                         ("validation", "validation run")), strict=True):
        sc = sp[split][0]
        run = simulate(sc)
        m = run.measurements[:1000]
        yq = m[:, len(INPUTS)]
        pred = sch.predictors["qoc"].predict(m[:, :len(INPUTS)], yq, sch.mode,
                                             warmup=sch.warmup)
        ax.plot(yq, lw=0.6, color="tab:gray", label="plant (measured)", antialiased=False)
        ax.plot(pred, lw=1.0, color="tab:blue", label=f"MLP ({sch.mode})")
        ax.set_title(f"compressor torque, {title} {sc.name}", fontsize=9)
        ax.set_ylabel("qoc [N m]")
    axes[0].legend(fontsize=7)
    axes[1].set_xlabel("sample")
    save(fig, "fig07", "fig07_model_output")

    # Figs. 9-12: residuals with bands
    by_name = {ev.name: ev for ev in nom.runs}
    ff = by_name.get("ff_random_a")
    for f in (1, 2, 3, 4):
        ev = by_name.get(f"nominal_f{f}_random_a")
        if ev is None:
            continue
        mr = ev.methods["mlp"]
        fig, axes = plt.subplots(4, 1, figsize=(8, 6.5), sharex=True)
        for i, (ax, o) in enumerate(zip(axes, OUTPUTS, strict=True)):
            if ff is not None:
                ax.plot(ff.methods["mlp"].residual[:, i], lw=0.5, color="0.7",
                        label="fault-free run", antialiased=False)
            ax.plot(mr.residual[:, i], lw=0.5, color="tab:purple", label=f"f{f} run",
                    antialiased=False)
            ax.axhline(mr.band.upper[i], color="k", lw=0.8)
            ax.axhline(mr.band.lower[i], color="k", lw=0.8, label=f"band β = {mr.band.beta:g}")
            ax.axvline(250, color="tab:red", ls="--", lw=0.8)
            ax.set_ylabel(f"R{i + 1} {o} [{units[o]}]", fontsize=8)
        axes[0].legend(fontsize=7, ncol=3, loc="upper left")
        axes[0].set_title(f"f{f} {FAULT_LABELS[f].replace('_', ' ')}: residuals", fontsize=9)
        axes[-1].set_xlabel("sample")
        save(fig, f"res_f{f}", f"fig{8 + f:02d}_residuals_f{f}")

    # Fig. 13: Toc residual for f2 and the fault indicator
    ev = by_name.get("nominal_f2_random_a")
    if ev is not None:
        mr = ev.methods["mlp"]
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
        if ff is not None:
            a1.plot(ff.methods["mlp"].residual[:, 1], color="tab:green", lw=0.6,
                    label="fault-free", antialiased=False)
        a1.plot(mr.residual[:, 1], color="tab:purple", lw=0.6, label="f2 thermocouple drift",
                antialiased=False)
        a1.axhline(mr.band.upper[1], color="k", lw=0.9)
        a1.axhline(mr.band.lower[1], color="k", lw=0.9)
        a1.set_ylabel("R2 toc [K]")
        a1.set_title("(A) Toc residual and thresholds", fontsize=9)
        a1.legend(fontsize=7)
        k = np.arange(len(mr.detected))
        iso = np.where(mr.isolation.fault == 255, np.nan, mr.isolation.fault).astype(float)
        a2.step(k, np.where(k >= 250, 2, 0), where="post", color="k", label="injected")
        a2.step(k, iso, where="post", color="tab:orange", lw=0.8, label="isolated")
        a2.set_yticks(range(5), ["none", "f1", "f2", "f3", "f4"])
        a2.set_title("(B) fault indicator", fontsize=9)
        a2.set_xlabel("sample")
        a2.legend(fontsize=7)
        save(fig, "fig13", "fig13_toc_f2_indicator")

    # confusion heat maps
    mats = [("nominal", nom.confusion())]
    if "small" in r.results:
        mats.append(("small", r.results["small"].confusion()))
    mats = [(n, c) for n, c in mats if c is not None]
    if mats:
        fig, axes = plt.subplots(1, len(mats), figsize=(4.2 * len(mats), 3.6))
        axes = np.atleast_1d(axes)
        for ax, (name, cm) in zip(axes, mats, strict=True):
            pct = np.nan_to_num(cm.percent[:, :4])
            ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
            for i in range(4):
                for j in range(4):
                    ax.text(j, i, f"{pct[i, j]:.1f}", ha="center", va="center", fontsize=8,
                            color="white" if pct[i, j] > 60 else "black")
            ax.set_xticks(range(4), [f"f{c}" for c in cm.classes])
            ax.set_yticks(range(4), [f"f{c}" for c in cm.classes])
            ax.set_xlabel("isolated")
            ax.set_ylabel("actual")
            ax.set_title(f"{name} faults [%]", fontsize=9)
        save(fig, "confusion", "confusion")
    return out
