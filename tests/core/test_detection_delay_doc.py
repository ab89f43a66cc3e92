"""docs/detector_figures.md's account of why the bank's detector confirms later than the oracle
reference is the text the committed bench/results/detection_delay.json gives."""

from __future__ import annotations

import json
import textwrap

from gt_fdi.paths import project_root


def _t(x: float | None) -> str:
    return "never" if x is None else f"{x:.1f} s"


def paragraph(d: dict) -> str:
    """The paragraph, from the figures of ``bench/detection_delay.py --json``."""
    ch = d["channels"]
    toc, ff = ch.index("toc"), ch.index("ff")
    f = d["faults"]
    c = {r["candidate"]: r["per_fault"] for r in d["candidates"]}
    f2, f3 = f["f2 nominal"], f["f3 nominal"]
    base, var = c["shipped settings (refitted)"], c["mean + variance CUSUM, k=2"]
    og = c["oracle, gas-path channels only"]
    h = {r["candidate"]: r["threshold"] for r in d["candidates"]}
    n = f2["mlp"]["runs"]
    fires = sum(x == "ff" for x in f3["oracle"]["firing"] + f["f4 nominal"]["oracle"]["firing"])
    return (
        f"On the validation fault runs (`{d['command']}`; {n} runs per fault and size, "
        f"median times to confirmed detection at {d['budget_per_day']:g} per day, the settings "
        f"shipped before the variance side): f2 (thermocouple drift) moves toc alike in both "
        f"sources ({f2['mlp']['raw_shift'][toc]:.2f} σ for the bank, "
        f"{f2['oracle']['raw_shift'][toc]:.2f} σ for the oracle, mean over "
        f"{d['window_samples']} samples after inception), but the bank's free-run toc error is "
        f"autocorrelated, and its AR whitening passes a lasting shift with gain "
        f"{d['step_gain']['mlp'][toc]:.2f} against {d['step_gain']['oracle'][toc]:.2f} for the "
        f"oracle: {f2['mlp']['whitened_shift'][toc]:.2f} against "
        f"{f2['oracle']['whitened_shift'][toc]:.2f} whitened, "
        f"{_t(f2['mlp']['median_s'])} against {_t(f2['oracle']['median_s'])}. Lower AR orders "
        f"do not help (AR(0) {_t(c['AR(0)']['f2 nominal']['median_s'])}, AR(1) "
        f"{_t(c['AR(1)']['f2 nominal']['median_s'])}: the fault-free CUSUM of the "
        f"autocorrelated channel grows, and so do its scale and threshold), nor do other "
        f"allowances: the free-run model error is the limit. Under nominal f3 and f4 the oracle "
        f"fires on its ff channel ({fires} of {2 * n} runs), the measured fuel flow minus the "
        f"noise-free twin's, which knows the unmeasured generator load; the bank's fuel-path "
        f"residual predicts ff from ff's own past and cannot see a level the governor "
        f"settles to (f3: {f3['mlp']['whitened_shift'][ff]:.2f} against "
        f"{f3['oracle']['whitened_shift'][ff]:.2f} whitened). The oracle on the four gas-path "
        f"channels alone confirms nominal f3 in {_t(og['f3 nominal']['median_s'])} against "
        f"the bank's {_t(base['f3 nominal']['median_s'])}, small f3 in "
        f"{_t(og['f3 small']['median_s'])} against {_t(base['f3 small']['median_s'])}. "
        f"Friction makes the fuel-path residual stick and slip about zero, a change of spread "
        f"that the mean CUSUM hardly accumulates: with the variance side (k = 2) nominal f4 "
        f"is confirmed in {_t(var['f4 nominal']['median_s'])} instead of "
        f"{_t(base['f4 nominal']['median_s'])} "
        f"(oracle {_t(f['f4 nominal']['oracle']['median_s'])}), "
        f"small f4 in {var['f4 small']['detected']} of {n} runs "
        f"({_t(var['f4 small']['median_s'])}) instead of {base['f4 small']['detected']} of "
        f"{n}, every other fault as fast or faster, at a threshold calibrated to the same "
        f"budget ({h['mean + variance CUSUM, k=2']:.2f} against "
        f"{h['shipped settings (refitted)']:.2f}).")


def test_the_docs_give_the_committed_figures():
    root = project_root()
    d = json.loads((root / "bench" / "results" / "detection_delay.json").read_text())
    text = " ".join((root / "docs" / "detector_figures.md").read_text().split())
    want = paragraph(d)
    assert want in text, textwrap.fill(want, 96)
    # "every other fault as fast or faster", as the paragraph says
    c = {r["candidate"]: r["per_fault"] for r in d["candidates"]}
    var, base = c["mean + variance CUSUM, k=2"], c["shipped settings (refitted)"]
    for g in var:
        if not g.startswith("f4"):
            assert var[g]["detected"] >= base[g]["detected"], g
            assert var[g]["median_s"] <= base[g]["median_s"], g
