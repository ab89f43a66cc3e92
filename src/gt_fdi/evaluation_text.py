"""Plain-text tables of an evaluation (``gt-fdi evaluate``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from gt_fdi import FAULT_LABELS, NONE

if TYPE_CHECKING:
    from gt_fdi.evaluate import EvaluationResult

__all__ = ["format_table", "format_operator_table", "format_sequential_table",
           "format_isolator_table",
           "sequential_rows", "fault_label"]


def _f(x: Any, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def _pct(x: Any) -> str:
    return "—" if x is None else f"{100 * x:.1f}"


def format_table(res: EvaluationResult) -> str:
    """Plain-text per-scenario table and per-fault summary (all methods)."""
    p = res.primary
    mdl = res.models
    lines = [f"models {mdl.model_dir} ({mdl.scheme.bank} bank, {mdl.scheme.mode}, beta "
             f"{mdl.beta:g}, rule {mdl.rule.k}-of-{mdl.rule.n}); FAR/TDR/isolation in %, delays "
             "in samples",
             f"{'scenario':26s} {'f':>1s} {'size':>5s} {'FAR':>5s} {'TDR':>5s} {'delay':>5s} "
             f"{'conf':>5s} {'iso%':>5s} {'held':>4s} | {'orTDR':>5s} {'orConf':>6s}"]
    for r in res.records():
        lines.append(
            f"{r['scenario'][:26]:26s} {r['fault']:1d} {_f(r['fault_size'], '5.2f'):>5s} "
            f"{_pct(r['far']):>5s} {_pct(r['tdr']):>5s} {_f(r['delay'], 'd'):>5s} "
            f"{_f(r['confirmed_delay'], 'd'):>5s} {_pct(r['isolation_accuracy']):>5s} "
            f"{_f(r['isolated_fault'], 'd'):>4s} | {_pct(r['oracle_tdr']):>5s} "
            f"{_f(r['oracle_confirmed_delay'], 'd'):>6s}")
    for fl in res.failed:
        lines.append(f"{fl['scenario'][:26]:26s} FAILED: {fl['reason']}")
    lines += ["", "per fault (mean FAR/TDR/isolation %, median delays over detecting runs): "
              "TDR / FAR / confirmed delay / isolation"]
    head = f"{'fault':7s} " + " ".join(f"{m:>26s}" for m in mdl.methods)
    lines.append(head)
    sums = {m: res.summary(m) for m in mdl.methods}
    for f in range(5):
        key = str(f)
        if key not in sums[p]:
            continue
        cells = []
        for m in mdl.methods:
            s = sums[m][key]
            if f == NONE:
                cells.append(f"{'FAR ' + _pct(s['far']):>26s}")
            else:
                cells.append(f"{_pct(s['tdr'])}/{_pct(s['far'])}/"
                             f"{_f(s['confirmed_delay'], '.0f')}/"
                             f"{_pct(s['isolation_accuracy'])}".rjust(26))
        n = sums[p][key]["runs"]
        lines.append(f"{'f' + key if f else 'none'} ({n:2d}) " + " ".join(cells))
    return "\n".join(lines)


def _t(stats: Mapping[str, Any] | None, key: str = "median") -> str:
    """A time statistic over runs in s ("∞" when it lands on a miss)."""
    if not stats:
        return "—"
    v = stats.get(key)
    return "∞" if v is None else f"{v:.1f}"


def format_operator_table(res: EvaluationResult) -> str:
    """Plain-text operator figures per method: false-alarm episodes per hour (all runs'
    fault-free time), per fault the detection time (median, p90, missed k of n), isolation on
    detected-fault samples, class changes per episode, and the ratio to the oracle reference."""
    orc = res.oracle_reference()
    lines = ["operator view (confirmation: 10 consecutive detections; times in s, a miss "
             "counts as infinite)",
             f"{'method':9s} {'FA ep/h':>8s} {'FA h':>6s} | per fault: detect median/p90 "
             "(missed k/n), isolation % on detected, class changes/episode, TDR ratio to oracle"]
    for m in res.models.methods:
        op = res.operator_summary(m)
        a = op.get("all", {})
        eph = a.get("episodes_per_hour")
        cells = []
        for f in range(1, 5):
            s = op.get(str(f))
            if not s:
                continue
            dt = s.get("detection_time_s", {})
            ratio = orc.get(m, {}).get("ratio", {}).get(str(f), {}).get("tdr")
            cells.append(f"f{f} {_t(dt)}/{_t(dt, 'p90')} ({dt.get('missed', 0)}/"
                         f"{dt.get('runs', 0)}) {_pct(s.get('isolation_accuracy'))} "
                         f"{_f(s.get('class_changes_per_episode'), '.1f')} "
                         f"x{_f(ratio, '.2f')}")
        lines.append(f"{m:9s} {_f(eph, '8.1f')} {a.get('fault_free_hours', 0):6.2f} | "
                     + "; ".join(cells))
    share = res.operator_summary().get("all", {}).get("false_alarm_class_share")
    if share:
        lines.append(f"{res.primary} false-alarm samples published as: "
                     + ", ".join(f"{_class_name(int(c))} {100 * v:.1f} %"
                                 for c, v in share.items()))
    return "\n".join(lines)


def sequential_rows(seq: Mapping[str, Any]) -> list[tuple[str, str, Mapping[str, Any]]]:
    """(budget, source, that budget's figures) of a sequential summary: the bank, the oracle
    reference, then the oracle with ``ff`` against the closed-loop twin."""
    from gt_fdi.evaluation_setup import SEQUENTIAL_SOURCES

    return [(b, m, per) for b, per in seq["budgets"].items()
            for m in SEQUENTIAL_SOURCES if m in per]


def format_sequential_table(res: EvaluationResult) -> str:
    """Plain-text figures of the calibrated sequential detector (the nodes' default) for the
    bank and the oracle reference at the same false-alarm budgets."""
    seq = res.sequential_summary()
    if not seq:
        return "sequential detector: none (the model directory has no detector.json)"
    lines = [f"sequential detector ({seq['family']}, the nodes' default) at its false-alarm "
             "budgets; bank vs oracle reference through the same detector",
             f"{'budget/day':>10s} {'source':18s} {'h':>8s} {'FA ep':>6s} {'FA/day':>7s} | "
             "per fault: detected k of n, median detection time s (ratio to oracle)"]
    for b, m, per in sequential_rows(seq):
        s = per[m]
        a = s["all"]
        cells = []
        for f in range(1, 5):
            c = s.get(str(f))
            if not c:
                continue
            r = per.get("ratio", {}).get(str(f)) if m == "mlp" else None
            cells.append(f"f{f} {c['detected']}/{c['runs']} "
                         f"{_t(c.get('detection_time_s'))}"
                         + (f" (x{_f(r, '.2f')})" if m == "mlp" else ""))
        lines.append(f"{b:>10s} {m:18s} {s['threshold']:8.3g} "
                     f"{a.get('false_alarm_episodes', 0):6d} "
                     f"{_f(a.get('episodes_per_day'), '7.2f')} | " + "; ".join(cells))
    return "\n".join(lines)


def format_isolator_table(res: EvaluationResult) -> str:
    """Plain-text figures of both isolators on the nodes' default detector (the bank's
    sequential detector at the default budget): isolation on present-and-detected samples
    per fault class (a library fault's right answer is UNKNOWN) and false-alarm samples
    published with a fault name."""
    iso = res.isolator_summary()
    if not iso:
        return "isolators: none scored (the model directory has no detector.json)"
    lines = ["isolators on the sequential detector's decision at the default budget: isolation "
             "% of present-and-detected samples (samples); false-alarm samples named f1-f4"]
    for kind, s in iso.items():
        cells = []
        for key, c in s.items():
            if key in ("all", str(NONE)) or "isolation_samples" not in c:
                continue
            cells.append(f"{_class_name(int(key))} {_pct(c.get('isolation_accuracy'))} "
                         f"({c['isolation_samples']})")
        share = s["all"].get("false_alarm_class_share") or {}
        named = sum(v for k, v in share.items() if k in ("1", "2", "3", "4"))
        fa = (f"{_pct(named)} % of {s['all'].get('false_alarm_samples', 0)}" if share
              else "none detected")
        lines.append(f"{kind:8s} | " + "; ".join(cells) + f" | false alarms named: {fa}")
    return "\n".join(lines)


def _class_name(code: int) -> str:
    return {0: "none", 255: "unknown"}.get(code, f"f{code}")


def fault_label(code: int) -> str:
    return "fault-free" if code == NONE else f"f{code} {FAULT_LABELS[code].replace('_', ' ')}"
