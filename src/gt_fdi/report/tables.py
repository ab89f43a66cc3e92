"""Markdown tables of the reproduction report: the paper's Tables 1-6 beside ours, the
headline, and the operator view (every number from an evaluation result)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import OUTPUTS, UNKNOWN
from gt_fdi.evaluate import METHOD_LABELS, TABLE_BETAS, EvaluationResult
from gt_fdi.evaluation_setup import CLOSED_LOOP
from gt_fdi.evaluation_text import sequential_rows
from gt_fdi.report.paper import PAPER_TABLE3, PAPER_TABLE4, PAPER_TABLE5, PAPER_TABLE6


def pct(x: Any, d: int = 1) -> str:
    return "—" if x is None else f"{100 * x:.{d}f}"


def num(x: Any, spec: str = ".0f") -> str:
    return "—" if x is None else format(x, spec)


def sig3(x: Any) -> str:
    return "—" if x is None else f"{x:.3g}"


def rule_text(res: EvaluationResult) -> str:
    r = res.models.rule
    return "any-residual rule" if (r.k, r.n) == (1, 1) else f"{r.k}-of-{r.n} rule"


def suite_note(res: EvaluationResult, title: str) -> str:
    """The suite, its seeds, sizes, profiles and durations, written next to every table."""
    scs = [r.scenario for r in res.runs]
    if not scs:
        return f"*Suite {title}: no run evaluated ({len(res.failed)} failed).*"
    faults = sorted({s.fault.code for s in scs})
    sizes = sorted({s.fault.size for s in scs if s.fault.code})
    seeds = sorted(s.seed for s in scs)
    kinds = sorted({s.profile.kind for s in scs})
    durations = sorted({s.duration for s in scs})
    folders = sorted({Path(s.source).parent.name for s in scs if s.source})
    fl = f", {len(res.failed)} failed" if res.failed else ""
    hours = sum(s.duration for s in scs) * 0.08 / 3600
    size_txt = (f", sizes {', '.join(f'{z:g}' for z in sizes)} × nominal, inception 250, "
                "ramp 1000" if sizes else "")
    return (f"*Suite {title}: {len(scs)} runs{fl} from "
            f"{', '.join(f'`scenarios/{f}`' for f in folders)} (role test), faults "
            f"{', '.join('none' if f == 0 else f'f{f}' for f in faults)}{size_txt}; seeds "
            f"{seeds[0]}–{seeds[-1]} ({len(set(seeds))} distinct), profiles "
            f"{', '.join(kinds)}; {'/'.join(f'{d:,}' for d in durations)} samples per run, "
            f"{hours:.1f} h of plant time; β = {res.models.beta:g}, {rule_text(res)}.*")


def md_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def headline(res: EvaluationResult, paper: bool = True) -> tuple[str, dict[str, Any]]:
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
            row.append(f"{pct(s['tdr'])} / {pct(s['far'])} / {num(s['delay'])} · "
                       f"{num(s['confirmed_delay'])} (missed {s['missed']} of {s['runs']}) / "
                       f"{pct(s['isolation_accuracy'])}")
            data.setdefault(m, {})[key] = s
        if paper:
            pt = PAPER_TABLE4[f]
            row.append(f"{pt[3]:.1f} / {pt[2]:.1f} / {pt[1]} · — / "
                       f"{PAPER_TABLE6[f - 1][f - 1]:.1f}")
        rows.append(row)
    if "0" in sums[methods[0]]:
        rows.append(["fault-free runs: FAR"] + [pct(sums[m]["0"]["far"]) for m in methods]
                    + (["—"] if paper else []))
        for m in methods:
            data.setdefault(m, {})["0"] = sums[m]["0"]
    return md_table(head, rows), data


def improved_table(paper_rule: EvaluationResult,
                   better: EvaluationResult) -> tuple[str, dict]:
    """MLP scheme with the paper's any-residual rule against the chosen persistence rule."""
    a, b = paper_rule.summary("mlp"), better.summary("mlp")
    k, n = better.models.rule.k, better.models.rule.n
    head = ["fault", "paper's rule (any residual)", f"{k} of the last {n} samples",
            "paper (MLP)"]
    rows, data = [], {}
    for f in ("1", "2", "3", "4", "0"):
        if f not in a or f not in b:
            continue
        cells = [f"{pct(s['tdr'])} / {pct(s['far'])} / {num(s['confirmed_delay'])} (missed "
                 f"{s['missed']} of {s['runs']}) / {pct(s['isolation_accuracy'])}"
                 if f != "0" else f"FAR {pct(s['far'])}"
                 for s in (a[f], b[f])]
        if f == "0":
            rows.append(["fault-free runs", *cells, "—"])
        else:
            pt = PAPER_TABLE4[int(f)]
            rows.append([f"f{f}", *cells, f"{pt[3]:.1f} / {pt[2]:.1f} / — / "
                         f"{PAPER_TABLE6[int(f) - 1][int(f) - 1]:.1f}"])
        data[f] = {"paper_rule": a[f], "persistence": b[f]}
    return md_table(head, rows), data


def table1(meta: Mapping[str, Any]) -> str:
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
                     sig3(m["train_one_step_mse_norm"]), sig3(m["validation_one_step_mse_norm"]),
                     sig3(m["validation_free_run_mse_norm"]), sig3(a["train_one_step_mse_norm"]),
                     sig3(a["validation_one_step_mse_norm"]),
                     sig3(a["validation_free_run_mse_norm"]),
                     f"{t['paper']['train_mse']:.2g} / {t['paper']['val_mse']:.2g}"])
    rows2 = [[o, sig3(t1[o]["mlp"]["validation_free_run_twin_mse_norm"]),
              sig3(t1[o]["arx"]["validation_free_run_twin_mse_norm"]),
              sig3(t1[o]["ratio_mlp_over_arx"]["free_run"]),
              sig3(t1[o]["ratio_mlp_over_arx_twin"]["free_run"])] for o in OUTPUTS]
    return (md_table(head, rows) + "\n\nModel error alone (free-run validation MSE against the "
            "noise-free twin, normalised) and MLP / ARX ratios:\n\n"
            + md_table(["output", "MLP vs twin", "ARX vs twin", "MLP/ARX (measured)",
                      "MLP/ARX (vs twin)"], rows2))


def table2(meta: Mapping[str, Any]) -> str:
    from gt_fdi.ident import PAPER_ORDERS

    orders = meta["extra"]["orders"]
    rows = []
    for o in OUTPUTS:
        d, p = orders[o], PAPER_ORDERS[o].to_dict()
        rows.append([o, f"{d['nu'][0]} ({p['nu'][0]})", f"{d['nu'][1]} ({p['nu'][1]})",
                     f"{d['ny']} ({p['ny']})", ", ".join(str(v) for v in d.get("delay", []))])
    return md_table(["output", "av taps (paper)", "ff taps (paper)", "y taps (paper)",
                   "input delay [samples]"], rows)


def table3(meta: Mapping[str, Any], arx: Mapping[str, Any], ref: Mapping[str, Any],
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
    return md_table(["residual", "lower", "upper", "half-width / σ_y", "ARX half-width",
                   "bound half-width", "raw band (on y)", "paper lower / upper"], rows)


def table4(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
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
            row.append(f"{num(s['delay'])} / {num(s['confirmed_delay'])} (missed {s['missed']} "
                       f"of {s['runs']}) / {pct(s['far'])} / "
                       f"{pct(s['tdr'])}")
        o = res.summary("oracle", 2.0).get(str(f)) if "oracle" in res.models.methods else None
        row.append("—" if o is None else f"{num(o['delay'])} / {num(o['confirmed_delay'])} "
                   f"(missed {o['missed']} of {o['runs']}) / "
                   f"{pct(o['far'])} / {pct(o['tdr'])}")
        row.append(f"{pt[1]} / — / {pt[2]:.2f} / {pt[3]:.2f}")
        rows.append(row)
    head = ["fault", "inception"] + [f"MLP β = {b:g}" for b in TABLE_BETAS] + \
        ["oracle residuals β = 2", "paper (β = 2)"]
    return md_table(head, rows), data


def table5(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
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
    return md_table(head, rows), {"signs": {str(f): list(v) for f, v in sig.signs.items()},
                                "agree": agree, "total": total, "isolable": sig.isolable()}


def table6(res: EvaluationResult, method: str | None = None) -> tuple[str, Any]:
    cm = res.confusion(method)
    if cm is None:
        return "(no fault runs)", None
    pct = cm.percent
    other = bool(cm.counts[:, -1].any())
    rows = []
    for i, c in enumerate(cm.classes):
        cells = [num(v, ".1f") for v in (pct[i] if other else pct[i, :-1])]
        paper = " / ".join(f"{v:g}" for v in PAPER_TABLE6[c - 1])
        rows.append([f"f{c}"] + cells + [str(int(cm.n_rows[i])), paper])
    head = ["actual \\ isolated"] + [f"f{c}" for c in cm.classes] + \
        (["unknown"] if other else []) + ["patterns", "paper f1 / f2 / f3 / f4"]
    return md_table(head, rows), cm


def fig(figs: Mapping[str, str], key: str, caption: str) -> str:
    return f"![{caption}](figures/{figs[key]})\n\n*{caption}*\n" if key in figs else ""


def split_runs(ex: Mapping[str, Any], split: str) -> str:
    runs = ex.get("data", {}).get("splits", {}).get(split, {}).get("runs", [])
    return ", ".join(str(r["name"] if isinstance(r, Mapping) else r) for r in runs)


# ----------------------------------------------------------------------------- operator view


def tstat(stats: Mapping[str, Any] | None, key: str = "median") -> str:
    """A time statistic over runs in s ("∞" when it lands on a miss)."""
    if not stats:
        return "—"
    v = stats.get(key)
    return "∞" if v is None else f"{v:.1f}"


def missed_text(stats: Mapping[str, Any] | None) -> str:
    return "—" if not stats else f"missed {stats['missed']} of {stats['runs']}"


def times(v: Any) -> str:
    return "—" if v is None else f"{v:.2f}"


def episodes_cell(s: Mapping[str, Any]) -> str:
    """False-alarm episodes per hour with their count and denominator."""
    eph = s.get("episodes_per_hour")
    if eph is None:
        return "—"
    return (f"{eph:.2f} ({s['false_alarm_episodes']} in {s['fault_free_hours']:.2f} h)")


def operator_table(res: EvaluationResult,
                   methods: Sequence[str] | None = None) -> tuple[str, dict[str, Any]]:
    """Per method: false-alarm episodes per hour (all runs' fault-free time), and per fault
    the time to detection (median / p90, missed k of n), isolation on present-and-detected
    samples, class changes per fault episode, and the TDR ratio to the oracle reference."""
    methods = tuple(methods or res.models.methods)
    orc = res.oracle_reference()
    faults = [f for f in ("1", "2", "3", "4") if any(r.fault == int(f) for r in res.runs)]
    head = ["method", "false-alarm episodes / h"] + [f"f{f}: detection s (median / p90), "
                                                     "isolation %, changes / episode, "
                                                     "TDR ÷ oracle" for f in faults]
    rows, data = [], {}
    for m in methods:
        op = res.operator_summary(m)
        data[m] = op
        row = [METHOD_LABELS[m], episodes_cell(op.get("all", {}))]
        for f in faults:
            s = op.get(f, {})
            dt = s.get("detection_time_s")
            iso = "—" if "isolation_accuracy" not in s else pct(s["isolation_accuracy"])
            ch = s.get("class_changes_per_episode")
            ratio = orc.get(m, {}).get("ratio", {}).get(f, {}).get("tdr")
            row.append(f"{tstat(dt)} / {tstat(dt, 'p90')} ({missed_text(dt)}), {iso}, "
                       f"{num(ch, '.1f')}, ×{times(ratio)}")
        rows.append(row)
    return md_table(head, rows), data


def oracle_table(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
    """Each method against its oracle reference (oracle residuals at the beta giving the
    method's own per-sample FAR on the validation runs)."""
    orc = res.oracle_reference()
    faults = [f for f in ("1", "2", "3", "4") if any(r.fault == int(f) for r in res.runs)]
    head = (["method", "validation FAR % (method / oracle at β)"]
            + [f"f{f} TDR % method / oracle (ratio)" for f in faults]
            + ["median detection s ratio, " + ", ".join(f"f{f}" for f in faults)])
    rows = []
    for m, ref in orc.items():
        mine = res.summary(m)
        row = [METHOD_LABELS[m], f"{pct(ref['method_validation_far'])} / "
               f"{pct(ref['oracle_validation_far'])} at {ref['beta']:.2f}"]
        for f in faults:
            row.append(f"{pct(mine.get(f, {}).get('tdr'))} / "
                       f"{pct(ref['summary'].get(f, {}).get('tdr'))} "
                       f"(×{times(ref['ratio'].get(f, {}).get('tdr'))})")
        row.append(", ".join(times(ref["ratio"].get(f, {}).get("detection_time_median"))
                             for f in faults))
        rows.append(row)
    return md_table(head, rows), orc


def matched_table(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
    """Every method at the beta giving the matched per-sample FAR on the validation runs."""
    mf = res.matched_far()
    if not mf:
        return "(not calibrated)", {}
    faults = [f for f in ("1", "2", "3", "4") if any(r.fault == int(f) for r in res.runs)]
    head = (["method", "β (validation FAR %)", "test FAR %, fault-free runs"]
            + [f"f{f} TDR % / detection s (missed)" for f in faults]
            + ["false-alarm episodes / h"])
    rows = []
    for m, d in mf["methods"].items():
        s = d["summary"]
        row = [METHOD_LABELS[m], f"{d['beta']:.2f} ({pct(d['validation_far'], 2)})",
               pct(s.get("0", {}).get("far"), 2)]
        for f in faults:
            sf = s.get(f, {})
            dt = sf.get("detection_time_s")
            row.append(f"{pct(sf.get('tdr'))} / {tstat(dt)} ({missed_text(dt)})")
        row.append(episodes_cell(s.get("all", {})))
        rows.append(row)
    return md_table(head, rows), mf


def class_mix_table(res: EvaluationResult,
                    methods: Sequence[str] | None = None) -> tuple[str, dict[str, Any]]:
    """What each isolating method publishes on detected fault-free samples (share per class,
    over every run's fault-free time)."""
    names = {"0": "none", "1": "f1", "2": "f2", "3": "f3", "4": "f4", "255": "unknown"}
    head = ["method", "false-alarm samples"] + list(names.values())
    rows, data = [], {}
    for m in methods or res.models.methods:
        a = res.operator_summary(m).get("all", {})
        share = a.get("false_alarm_class_share")
        if share is None:
            continue
        data[m] = {"samples": a["false_alarm_samples"], "share": share}
        rows.append([METHOD_LABELS[m], str(a["false_alarm_samples"])]
                    + [pct(share.get(c, 0.0)) for c in names])
    return md_table(head, rows), data


def rule_choice_table(choice: Mapping[str, Any]) -> str:
    """The persistence-rule candidates on the validation runs."""
    rows = [[f"{r['k']} of {r['n']}" + (" (chosen)" if (r["k"], r["n"]) ==
                                         (choice["k"], choice["n"]) else ""),
             f"{num(r['episodes_per_hour'], '.2f')} ({r['episodes']} in {r['hours']:.2f} h)",
             pct(r["far"], 2), pct(r["tdr"]), f"{r['confirmed']} of {r['runs']}"]
            for r in choice["candidates"]]
    return md_table(["rule", "validation false-alarm episodes / h",
                     "validation FAR % (fault-free runs)", "mean validation TDR % (fault runs)",
                     "fault runs confirmed"], rows)


def np_round(a: Any, d: int = 2) -> Any:
    return None if a is None else np.round(a, d).tolist()


def long_table(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
    """Per method on fault-free runs: per-sample FAR and confirmed false-alarm episodes."""
    rows, data = [], {}
    for m in res.models.methods:
        s = res.summary(m).get("0", {})
        a = res.operator_summary(m).get("all", {})
        data[m] = {"far": s.get("far"), **a}
        rows.append([METHOD_LABELS[m], pct(s.get("far"), 2), episodes_cell(a),
                     num(a.get("episodes_per_day"), ".0f")])
    return md_table(["method", "per-sample FAR %", "false-alarm episodes / h",
                     "episodes / day"], rows), data


ISOLATOR_LABELS = {"paper": "paper classifier (25-15-2 MLP, majority vote)",
                   "default": "default isolator (signature directions with the coded MLP's "
                              "class probabilities, one decision per episode)"}


def isolator_table(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
    """Both isolators on the nodes' default detector: per fault the isolation on
    present-and-detected samples (x of n; UNKNOWN counts as not right, except for a library
    fault, whose right answer it is) and class changes per fault episode; over the fault-free
    time the detected samples published with a fault name f1-f4."""
    iso = res.isolator_summary()
    if not iso:
        return "(no calibrated sequential detector in the model directory)", {}
    faults = [f for f in ("1", "2", "3", "4", str(UNKNOWN))
              if any(r.fault == int(f) for r in res.runs)]
    head = (["isolator"] + [f"{'library faults' if f == str(UNKNOWN) else 'f' + f}: "
                            "isolation % (of samples), changes / episode" for f in faults]
            + ["false-alarm samples named f1-f4"])
    rows = []
    for kind, s in iso.items():
        row = [ISOLATOR_LABELS[kind]]
        for f in faults:
            c = s.get(f, {})
            n = c.get("isolation_samples", 0)
            row.append(f"{pct(c.get('isolation_accuracy'))} (of {n}), "
                       f"{num(c.get('class_changes_per_episode'), '.1f')}")
        a = s["all"]
        share = a.get("false_alarm_class_share") or {}
        named = sum(v for k, v in share.items() if k in ("1", "2", "3", "4"))
        row.append(f"{pct(named) if share else '—'} (of {a.get('false_alarm_samples', 0)})")
        rows.append(row)
    return md_table(head, rows), iso


def sequential_table(res: EvaluationResult) -> tuple[str, dict[str, Any]]:
    """The calibrated sequential detector (the nodes' default) per budget, the bank beside
    its oracle reference at the same budget: false-alarm episodes (count, hours, per day) and
    per fault the runs confirmed and the median detection time (ratio to the oracle)."""
    seq = res.sequential_summary()
    if not seq:
        return "(no calibrated sequential detector in the model directory)", {}
    faults = [f for f in ("1", "2", "3", "4") if any(r.fault == int(f) for r in res.runs)]
    head = ["budget / day", "residuals", "threshold", "false-alarm episodes"] + [
        f"f{f}: confirmed runs, median detection s (÷ oracle)" for f in faults]
    rows = []
    for b, m, per in sequential_rows(seq):
        s = per[m]
        a = s["all"]
        fa = (f"{a['false_alarm_episodes']} in {a['fault_free_hours']:.1f} h "
              f"({num(a.get('episodes_per_day'), '.2f')} / day)")
        row = [b, METHOD_LABELS[m], sig3(s["threshold"]), fa]
        for f in faults:
            c = s.get(f, {})
            dt = c.get("detection_time_s")
            cell = f"{c.get('detected', 0)} of {c.get('runs', 0)}, {tstat(dt)}"
            if m == "mlp":
                cell += f" (×{times(per.get('ratio', {}).get(f))})"
            elif m == CLOSED_LOOP:
                cell += f" (bank ÷ this ×{times(per.get('ratio_closed_loop', {}).get(f))})"
            row.append(cell)
        rows.append(row)
    return md_table(head, rows), seq
