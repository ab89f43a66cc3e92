"""Write the held-out library-fault runs of ``scenarios/unknown/`` and measure their detection.

    python scenarios/generate_unknown.py             # rewrites scenarios/unknown/*.toml
    python scenarios/generate_unknown.py --measure   # + detection.json and the README table

Faults outside the four presets f1-f4, for isolation that must answer UNKNOWN:

* suite ``validation-unknown`` (role ``validation``): compressor efficiency loss, a toc sensor
  bias and a stuck pocc sensor;
* suite ``test-unknown`` (role ``test``): a turbine rotor bypass leak, a compressor discharge
  (bleed) leak, drifts of the pccb, pocc and qoc (torque-meter) sensors, added noise on the
  toc thermocouple, and three two-fault cases: f1 then a qoc torque-meter bias (staggered),
  f2 with f3 and f1 with f4 (simultaneous: same inception and ramp), and added noise on the
  fuel-flow meter (4 times its white-noise sigma; ``bench/noise_faults.py`` scores 3 times on
  validation-role runs);
* suite ``test-unknown2`` (role ``test``): the same faults again under each of the five profile
  kinds, with other inceptions and ramps and every size times 0.75 to 2 (:data:`VARIANTS`),
  so that each held-out fault is scored on 8 runs;
* suites ``validation-pairs`` and ``validation-pairs2`` (role ``validation``): the three
  two-fault cases on their own seeds, each under the five profile kinds in both variants (10
  runs per case and suite, sizes times 0.75 to 2; the second suite the same runs on seeds
  49000 + 10 case + run): training keeps its per-class streak margin over the streaks they
  build for a class outside their pair (``gt_fdi.training.episode_grid.class_streaks``);
  they are not library faults, so the reject calibration does not read them.

A pure turbine efficiency loss is not among them: the governor's extra fuel explains most of
its effect to the bank's predictors (which take the fuel flow as an input), so the shipped
bank hardly detects it (a 10 % loss was confirmed in 1 of 3 runs).

In the two first suites each fault runs under a random, a steps and a ramps profile (2000
samples), with inception and ramp varied by profile. Seeds: 41000 + 100 suite + 10 fault +
run (none is used elsewhere). ``--measure`` scores every run with the shipped residual bank
(``models/``) under the nodes' default detector (the calibrated sequential one) and the
paper's band rule, and writes ``scenarios/unknown/detection.json``, from which the table in
``scenarios/unknown/README.md`` is generated (a test checks that they agree).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from generate_suites import _fmt, _profiles

HERE = Path(__file__).resolve().parent
OUT = HERE / "unknown"
DURATION = 2000
PROFILES = ("random", "steps", "ramps")
TIMING = ((250, 1000), (600, 300), (400, 0))  # (inception, ramp) per profile index
BEGIN, END = "<!-- unknown-detection:begin -->", "<!-- unknown-detection:end -->"

# suite -> [(run name, [fault tables without inception/ramp, or with their own])]
SUITES = {
    "validation-unknown": ("validation", [
        ("compressor_efficiency_loss", [{"type": "compressor_efficiency_loss", "size": 2.0}]),
        ("toc_bias", [{"type": "bias", "channel": "toc", "size": 4.0}]),
        ("pocc_stuck", [{"type": "stuck", "channel": "pocc", "size": 1.0}]),
    ]),
    "test-unknown": ("test", [
        ("turbine_leak", [{"type": "turbine_leak", "size": 3.0}]),
        ("bleed_leak", [{"type": "bleed_leak", "size": 3.0}]),
        ("pccb_drift", [{"type": "drift", "channel": "pccb", "size": 10_000.0}]),
        ("f1_qoc_bias", [{"type": "f1", "size": 1.0},
                         {"type": "bias", "channel": "qoc", "size": -150.0, "inception": 1000,
                          "ramp": 0}]),
        ("pocc_drift", [{"type": "drift", "channel": "pocc", "size": 10_000.0}]),
        ("qoc_drift", [{"type": "drift", "channel": "qoc", "size": 150.0}]),
        ("toc_noise", [{"type": "noise", "channel": "toc", "size": 2.0}]),
        ("f2_f3", [{"type": "f2", "size": 1.0}, {"type": "f3", "size": 1.0}]),
        ("f1_f4", [{"type": "f1", "size": 1.0}, {"type": "f4", "size": 1.0}]),
        # last, so the seeds of the runs above stay as they were
        ("ff_noise", [{"type": "noise", "channel": "ff", "size": 0.006}]),
    ]),
}
#: the faults of ``test-unknown`` again, each under the five profile kinds with other
#: inceptions, ramps and sizes: more held-out runs to score on (role test)
SUITES["test-unknown2"] = ("test", SUITES["test-unknown"][1])
#: the three two-fault cases of ``test-unknown`` on their own seeds (role validation): the
#: runs training keeps its streak margin over for a class outside the pair
SUITES["validation-pairs"] = ("validation", [
    c for c in SUITES["test-unknown"][1] if c[0] in ("f1_qoc_bias", "f2_f3", "f1_f4")])
#: the same runs on a second set of seeds (:data:`SEEDS`): a validation f1 can lean to f3 for
#: a stretch on one seed and not on another, so the margin rests on both sets
SUITES["validation-pairs2"] = SUITES["validation-pairs"]
#: suites whose seeds do not follow the 41000 scheme: (first seed, the order of its cases)
SEEDS = {"validation-pairs2": (49000, ("f1_f4", "f2_f3", "f1_qoc_bias"))}
#: per suite, its runs of each fault: (profile kind, profile variant, inception, ramp,
#: factor on every size of the fault's tables); the two first suites as they always were
VARIANTS = {
    "validation-unknown": [(k, 0, i, r, 1.0) for k, (i, r) in zip(PROFILES, TIMING)],
    "test-unknown": [(k, 0, i, r, 1.0) for k, (i, r) in zip(PROFILES, TIMING)],
    "test-unknown2": [("constant", 1, 300, 700, 1.5), ("steps", 1, 700, 0, 0.75),
                      ("ramps", 1, 500, 1200, 1.25), ("random", 1, 800, 300, 2.0),
                      ("table", 0, 200, 1500, 1.0)],
    "validation-pairs": [("constant", 0, 300, 700, 1.5), ("steps", 0, 500, 0, 1.0),
                         ("ramps", 0, 250, 1500, 0.75), ("random", 0, 800, 300, 2.0),
                         ("table", 0, 400, 1000, 1.25), ("constant", 1, 600, 1200, 1.0),
                         ("steps", 1, 250, 400, 1.75), ("ramps", 1, 700, 0, 1.25),
                         ("random", 1, 350, 1500, 0.75), ("table", 1, 500, 800, 2.0)],
}
VARIANTS["validation-pairs2"] = VARIANTS["validation-pairs"]
#: file name prefix of a suite's runs
PREFIX = {"validation-unknown": "val", "test-unknown": "test", "test-unknown2": "test2",
          "validation-pairs": "valp", "validation-pairs2": "valp2"}


def runs() -> list[tuple[str, dict, dict, list[dict]]]:
    """(file stem, head, profile, faults) of every run."""
    out = []
    for s_idx, (suite, (role, faults)) in enumerate(SUITES.items()):
        for f_idx, (name, tables) in enumerate(faults, 1):
            for p_idx, (kind, variant, inception, ramp, factor) in enumerate(VARIANTS[suite]):
                seed = 41000 + 100 * (s_idx + 1) + 10 * f_idx + p_idx + 1
                if suite in SEEDS:
                    first, order = SEEDS[suite]
                    seed = first + 10 * order.index(name) + p_idx
                if name.endswith("_drift"):
                    ramp = max(ramp, 500)  # a drift needs a ramp: its rate is size / ramp
                ft = [{"inception": inception, "ramp": ramp, **t,
                       "size": _scaled(t["size"], factor)} for t in tables]
                stem = f"{PREFIX[suite]}_{name}_{kind}"
                if sum(v[0] == kind for v in VARIANTS[suite]) > 1:  # a kind twice: its variant
                    stem += f"_{variant}"
                head = {"name": stem, "description": f"{suite}: {name}, {kind} profile"
                        + ("" if factor == 1.0 else f", sizes x{factor:g}"),
                        "seed": seed, "duration": DURATION, "role": role, "suite": suite}
                out.append((stem, head, _profiles(seed, DURATION, variant)[kind], ft))
    return out


def _scaled(size: float, factor: float) -> float:
    """A fault size times ``factor``, rounded to 4 significant digits."""
    return size if factor == 1.0 else float(f"{size * factor:.4g}")


def write() -> None:
    OUT.mkdir(exist_ok=True)
    for old in OUT.glob("*.toml"):
        old.unlink()
    for stem, head, profile, faults in runs():
        lines = ["# Generated by scenarios/generate_unknown.py; edit that script, not this file."]
        lines += [f"{k} = {_fmt(v)}" for k, v in head.items()]
        lines += ["", "[noise]", "enabled = true", "scale = 1.0", "", "[profile]"]
        lines += [f"{k} = {_fmt(v)}" for k, v in profile.items()]
        for t in faults:
            lines += ["", "[[faults]]"] + [f"{k} = {_fmt(v)}" for k, v in t.items()]
        (OUT / f"{stem}.toml").write_text("\n".join(lines) + "\n")


#: detectors measured: the nodes' default first, then the paper's band rule
DETECTORS = ("sequential", "paper")


def measure() -> dict:
    """Detection of every run by the shipped bank under each of :data:`DETECTORS`."""
    from gt_fdi.metrics import detection_metrics
    from gt_fdi.plant import simulate
    from gt_fdi.scenario import load_scenario
    from gt_fdi.scheme import load_scheme, residuals_for_run

    schemes = {d: load_scheme("models", detector=d) for d in DETECTORS}
    rows = []
    for path in sorted(OUT.glob("*.toml")):
        s = load_scenario(path)
        r = simulate(s)
        row = {"run": s.name, "suite": s.suite, "faults": "+".join(s.fault_labels),
               "spec": describe(s), "seed": s.seed, "duration": s.duration,
               "inception": s.first_inception}
        for d, scheme in schemes.items():
            res = residuals_for_run(scheme, r)
            m = detection_metrics(res["detected"], s.first_inception, res["ready"])
            row[d] = {"tdr": round(m["tdr"], 4), "far": round(m["far"], 4),
                      "confirmed_delay": m["confirmed_delay"]}
        rows.append(row)
    return {"models": "models/ (residual_bank, default mode; detectors: the calibrated "
                      "sequential default and the paper's band rule at its default beta)",
            "command": "python scenarios/generate_unknown.py --measure", "runs": rows}


def describe(s) -> str:
    """Each fault of a scenario: name, size and unit, inception, ramp."""
    from gt_fdi.plant.library import size_unit

    parts = []
    for f in s.faults:
        unit = "x nominal" if f.preset else size_unit(f.kind, f.channel)
        parts.append(f"{f.label} {f.size:+g} {unit}, from {f.inception}, ramp {f.ramp}")
    return "; ".join(parts)


def _cells(m: dict) -> str:
    delay = "missed" if m["confirmed_delay"] is None else str(m["confirmed_delay"])
    return f"{100 * m['tdr']:.1f} | {100 * m['far']:.1f} | {delay}"


def table(data: dict) -> str:
    out = ["| run | suite | faults (size, inception, ramp) | TDR % | FAR before inception % "
           "| confirmed delay [samples] | band rule: TDR % | FAR % | delay |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in data["runs"]:
        out.append(f"| `{r['run']}` | {r['suite']} | {r['spec']} | "
                   f"{_cells(r['sequential'])} | {_cells(r['paper'])} |")
    out.append("")
    for suite in SUITES:
        rr = [r for r in data["runs"] if r["suite"] == suite]
        hit = {d: sum(r[d]["confirmed_delay"] is not None for r in rr) for d in DETECTORS}
        seeds = f"seeds {min(r['seed'] for r in rr)}–{max(r['seed'] for r in rr)}"
        out.append(f"- `{suite}`: confirmed detection (10 alarmed samples in a row) in "
                   f"{hit['sequential']} of {len(rr)} runs by the default detector, "
                   f"{hit['paper']} of {len(rr)} by the band rule ({rr[0]['duration']} "
                   f"samples each, {seeds}).")
    return "\n".join(out)


def write_readme(data: dict) -> None:
    p = OUT / "README.md"
    text = p.read_text()
    block = f"{BEGIN}\n{table(data)}\n{END}"
    new, n = re.subn(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: block, text,
                     flags=re.S)
    if n != 1:
        raise SystemExit(f"{p}: no {BEGIN} ... {END} block")
    p.write_text(new)


def main() -> None:
    write()
    if "--measure" in sys.argv[1:]:
        data = measure()
        (OUT / "detection.json").write_text(json.dumps(data, indent=1) + "\n")
        write_readme(data)


if __name__ == "__main__":
    main()
