"""The block "isolation-choices" of docs/isolation.md: what ``gt-fdi train --isolator-only``
chose on validation runs, rendered from the record in ``models/isolator.json``.

``bench_isolation.py --doc`` writes it (:data:`bench_isolation.RENDER`); a test holds the
document equal to it.
"""

from __future__ import annotations

from gt_fdi import SAMPLE_TIME
from gt_fdi.training.episode_grid import streak_words
from gt_fdi.training.isolator import recorded_noise_gain


def streaks_text(longest: dict[str, int]) -> str:
    """Per-class values keyed by fault number, in words ("f1 21, f2 4, ...")."""
    return ", ".join(f"f{f} {n}" for f, n in longest.items())


def _limits_text(what: str, sh: dict | None, faults: list[int]) -> str:
    """The limits of one sample check in the model record (``variance_share`` or
    ``lag_correlation``), as a clause of the calibration line."""
    if sh is None:
        return ""
    per = [f"f{f} {'none' if lim is None else f'{lim:.3f}'} (its quantile {q:.3f})"
           for f, lim, q in zip(faults, sh["limit"], sh["quantile_own"], strict=True)]
    return (f"; {what} limits {', '.join(per)}, from {sh['samples']} validation "
            f"samples ({sh['rule']})")


def choices_block(meta: dict) -> str:
    """What training chose on validation runs, from models/isolator.json."""
    x = meta["extra"]
    c, rj, ep = x["comparison"], x["reject"], x["episode"]["chosen"]
    size = x["sizes"]
    units = meta["size_units"]
    lines = [
        f"Candidates on {c['validation_samples']} present-and-detected validation samples "
        f"({len(x['validation_scenarios'])} validation runs), per-sample accuracy: nearest "
        f"signature direction {100 * c['nearest_signature_direction']['validation_accuracy']:.2f}"
        f" %, the paper's 25-15-2 coded MLP trained on the same {meta['training']['patterns']} "
        f"patterns {100 * c['paper_mlp_25_15_2']['validation_accuracy']:.2f} % (more "
        f"accurate: {c['more_accurate'].replace('_', ' ')}). Per sample is not what is "
        "published: the candidates for the default are the shares of that MLP in the class "
        "probabilities of the episode decision (0: the signature directions alone; "
        "rejection, episode and size estimate are the direction model's for every share), "
        "each with its best episode setting of the grid, then that setting with one streak "
        "length per class (`class_streaks`, below):", "",
        "| MLP share | wrong final classes | false-alarm samples named | detected runs not "
        "ending right | near misses | worst-suite accuracy | per-class streaks f1, f2, f3, f4 "
        "| their wrong final classes, false-alarm samples named, near misses | their "
        "worst-suite accuracy |", "|---|---|---|---|---|---|---|---|---|",
        *[f"| {a} | {b['final_wrong']} | {b['false_alarm_named'] + b['stand_in_alarm_named']}"
          f" | {b['detected_runs'] - b['final_right']} of {b['detected_runs']} | "
          f"{b['near_misses']} | {100 * b['worst_suite_accuracy']:.2f} % | "
          f"{_per_class_words(r['chosen'], b['window'])} | {r['final_wrong']}, "
          f"{r['false_alarm_named'] + r['stand_in_alarm_named']}, {r['near_misses']} | "
          f"{100 * r['worst_suite_accuracy']:.2f} % |"
          for a, b in x["episode"]["best_per_class_weight"].items()
          for r in [x["episode"]["class_streaks_by_weight"][a]]], "",
        f"Default: {c['default'].replace('_', ' ')} (MLP share {c['class_weight']:g}), the "
        "first by the episode rule (`choose_episode`) with its per-class streaks.", "",
        f"Calibration: temperature {meta['temperature']:.3g} (directions)"
        + (f", {meta['class_model']['temperature']:.3g} (class MLP)"
           if meta.get("class_model") else "") + "; minimum evidence |v| "
        + (f"{rj['min_norm']:.3g} σ (the {rj['min_norm_quantile']:g} {rj['min_norm_rule']})"
           if rj["min_norm_quantile"] > 0 else
           f"none (of the candidate floors, quantiles {_quantiles(x)} of |v| on "
           f"{rj['min_norm_rule'].removeprefix('quantile of |v| on ')}, no floor)")
        + "; maximum distance "
        f"{rj['max_distance']:.3g} ({rj['max_distance_rule']}"
        + (f": {', '.join(rj['unknown_runs'])}" if rj.get("unknown_runs") else "") + ")"
        + _limits_text("variance-share", rj.get("variance_share"), meta["faults"])
        + _limits_text("lag-correlation", rj.get("lag_correlation"), meta["faults"]) + ".", "",
        f"Episode: window {ep['window']} detected samples, commit {ep['commit']:g}, a class "
        "named after at least "
        + (f"{ep['window']} (the full window)" if ep.get("min_samples") is None
           else f"{ep['min_samples']}")
        + " detected samples"
        + ("" if ep.get("streak") is None else
           f" or by a streak of {_lengths(ep['streak'], ep['window'])} detected samples in a "
           f"row accepted for it at {ep['commit']:g} or more")
        + f" (grid {len(x['episode']['grid'])} settings, rule in "
        f"`choose_episode`; on the validation runs: {_chosen_row(x)}). Noise widening of the "
        "class covariances: "
        + (f"on (fault-free validation symptoms, gain {recorded_noise_gain(meta['training']):g})"
           if meta.get("noise_cov") is not None else "off") + ".", "",
        *_gain_rows(x), *_streak_rows(x), *_class_streak_rows(x),
        "| class | size gain | validation relative RMS error | unit |", "|---|---|---|---|"]
    for i, f in enumerate(meta["faults"]):
        e = size["validation_relative_rms"][i]
        lines.append(f"| f{f} | {size['gain'][i]:.4g} per σ | "
                     f"{'—' if e is None else f'{100 * e:.1f} %'} | {units[i]} |")
    return "\n".join(lines)


def _gain_rows(x: dict) -> list[str]:
    """Every noise gain training tried (``choose_noise_gain``), from the record."""
    ng = x.get("noise_gain")
    if not ng:
        return []
    rows = ["Each noise gain training tried, a whole fit each (the gain's share of the MLP "
            "and episode setting with its per-class streaks), on the same validation runs; "
            f"{ng['rule']}:", "",
            "| noise gain | MLP share | per-class streaks f1, f2, f3, f4 | wrong final "
            "classes | false-alarm samples named | detected runs not ending right | near "
            "misses | worst-suite accuracy |", "|---|---|---|---|---|---|---|---|"]
    for t in sorted(ng["tried"], key=lambda t: t["noise_gain"]):
        mark = " (chosen)" if t["noise_gain"] == ng["chosen"] else ""
        rows.append(
            f"| {t['noise_gain']:g}{mark} | {t['class_weight']:g} | "
            f"{_per_class_words(t['episode']['streak'], t['episode']['window'])} | "
            f"{t['final_wrong']} | {t['false_alarm_named'] + t['stand_in_alarm_named']} | "
            f"{t['detected_runs'] - t['final_right']} of {t['detected_runs']} | "
            f"{t['near_misses']} | {100 * t['worst_suite_accuracy']:.2f} % |")
    return rows + [""]


def _quantiles(x: dict) -> str:
    qs = sorted({g["min_norm_quantile"] for g in x["episode"]["grid"]})
    return ", ".join(f"{q:g}" for q in qs)


def _per_class(values: list) -> str:
    """Values listed in the classes' order (f1 first), in words."""
    return streaks_text({str(i + 1): v for i, v in enumerate(values)})


def _per_class_words(lengths: list[int], window: int) -> str:
    """Per-class streak lengths ("off": the window alone, ``streak_words``)."""
    return ", ".join(streak_words(lengths, window))


def _lengths(streak: int | list[int], window: int) -> str:
    """A streak setting in words: one length, or one per class ("off": the window alone)."""
    if not isinstance(streak, list):
        return f"{streak}"
    return "(per class) " + _per_class(streak_words(streak, window))


def _grid_chosen(x: dict) -> dict:
    """The chosen setting as the grid tried it: with the grid's one streak length (or
    none), before the per-class lengths (``class_streaks``) refined it."""
    ep = x["episode"]
    ch = dict(ep["chosen"])
    ch["streak"] = ep["best_per_class_weight"][f"{ep['class_weight']:g}"]["streak"]
    return ch


def _margin_runs(ep: dict) -> str:
    """The kinds of run the margin of ``class_streaks`` was over, from the episode record
    ``ep``."""
    per = ep["class_streaks"]
    kinds = ["fault runs, unknown faults", "chance alarms"]
    if "alarms" in per["longest_wrong_by"]:
        ma = ep.get("margin_alarms")
        long_runs = len(ma["long_runs"]) if ma else 0
        kinds.append("the detector's false alarms at looser budgets"
                     + (f" (on {ma['runs']} fault-free validation runs, {long_runs} of them "
                        f"the long runs of the detector's suite; {ma['samples']} samples, "
                        f"{ma['samples'] * SAMPLE_TIME / 3600:.1f} h)" if long_runs else ""))
    if "pairs" in per["longest_wrong_by"]:
        kinds.append("the validation two-fault runs, where a class outside the pair is the "
                     "wrong one")
    return ", ".join(kinds[:-1]) + " and " + kinds[-1]


def _class_streak_rows(x: dict) -> list[str]:
    """Every per-class streak setting tried from the grid's choice, from the record."""
    per = x["episode"].get("class_streaks")
    if not per:
        return []
    longest = _per_class(per["longest_wrong"])
    allowed = "; ".join(f"f{i + 1} {', '.join(map(str, a))}"
                        for i, a in enumerate(per["allowed"]))
    pairs = "pairs_named_wrong" in per["tried"][0]
    start = _grid_chosen(x)["streak"]
    start = (f"the grid's {start}" if start is not None else
             f"{per['start'][0]}, twice the window, since the grid's choice has the streak "
             "off and a streak that long names nothing the window would not")
    return [f"Then the streak length of each class in turn, the others held, from {start} "
            f"(rule in `class_streaks`). A class may take any of the lengths "
            f"{', '.join(map(str, per['lengths']))} above that, and one below it only if it "
            "is more than twice the "
            "longest streak the validation runs build for that class as the wrong class "
            f"({_margin_runs(x['episode'])}: {longest}"
            + (f"; the two-fault runs alone {_per_class(per['longest_wrong_by']['pairs'])}"
               if "pairs" in per["longest_wrong_by"] else "")
            + f"), which allows {allowed}; among those the grid's "
            "order of settings"
            + (", a validation two-fault run ever published as a class outside its pair "
               "counting as a wrong final class" if pairs else "")
            + ", a tie keeping the current length. Every setting tried, on the same "
            "validation runs:", "",
            "| streak f1, f2, f3, f4 | wrong final classes | false-alarm samples named | "
            + ("two-fault runs named outside their pair | " if pairs else "")
            + "near misses | worst-suite accuracy |",
            "|---|---|---|---|---|" + ("---|" if pairs else ""),
            *[f"| {_per_class_words(g['streak'], x['episode']['chosen']['window'])}"
              + (" (chosen)" if g["streak"] == per["chosen"] else "")
              + f" | {g['final_wrong']} | {g['false_alarm_named'] + g['stand_in_alarm_named']} "
              + (f"| {g['pairs_named_wrong']} of {per['pair_runs']} " if pairs else "")
              + f"| {g['near_misses']} | {100 * g['worst_suite_accuracy']:.2f} % |"
              for g in per["tried"]], ""]


def _streak_rows(x: dict) -> list[str]:
    """Each streak of the grid with the other chosen settings, from the grid record."""
    ch, rj = _grid_chosen(x), x["reject"]
    rows = [g for g in x["episode"]["grid"] if g["min_norm"] == rj["min_norm"]
            and g.get("class_weight", 0.0) == x["episode"].get("class_weight", 0.0)
            and all(g.get(k) == ch.get(k) for k in ("window", "commit", "min_samples"))
            and "streak" in g]
    if len(rows) < 2:
        return []
    return ["Each streak with the other chosen settings, on the same validation runs:", "",
            "| streak | wrong final classes | false-alarm samples named | near misses | "
            "worst-suite accuracy |", "|---|---|---|---|---|",
            *[f"| {'off' if g['streak'] is None else g['streak']} | {g['final_wrong']} | "
              f"{g['false_alarm_named'] + g['stand_in_alarm_named']} | {g['near_misses']} | "
              f"{100 * g['worst_suite_accuracy']:.2f} % |"
              for g in sorted(rows, key=lambda g: g["streak"] or 0)], ""]


def _chosen_row(x: dict) -> str:
    """What the chosen setting did on the validation runs, from the grid record (or the
    per-class streak record)."""
    ch, rj, per = x["episode"]["chosen"], x["reject"], x["episode"].get("class_streaks")
    if per:
        g = next(g for g in per["tried"] if g["streak"] == per["chosen"])
    else:
        g = next(g for g in x["episode"]["grid"] if g["min_norm"] == rj["min_norm"]
                 and g.get("class_weight", 0.0) == x["episode"].get("class_weight", 0.0)
                 and all(g.get(k) == ch.get(k) for k in ("window", "commit", "min_samples",
                                                         "streak")))
    acc = ", ".join(f"{s.removeprefix('isolation-')} {100 * a:.1f} %"
                    for s, a in sorted(g["suite_accuracy"].items()))
    return (f"{g['final_right']} of {g['detected_runs']} detected runs end on the right class "
            f"(unknown-fault runs right when UNKNOWN), {g['final_wrong']} on a wrong one; "
            f"{g['false_alarm_named'] + g['stand_in_alarm_named']} false-alarm samples named, "
            f"of {g['stand_in_alarm_samples']} band-rule chance alarms on the fault-free runs "
            f"and the detector's own; {g['near_misses']} near misses; mean "
            f"per-class accuracy {acc}")
