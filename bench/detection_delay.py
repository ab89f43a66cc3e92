"""Why the bank's sequential detector confirms a fault later than the oracle reference, and
which detector settings would close the gap: on the validation-role runs only.

For every validation fault run (suite ``validation-faults``) and both residual sources of the
shipped ``models/detector.json`` (``mlp``: the bank's four free-run residuals and the fuel-path
residual; ``oracle``: measurement minus the noise-free twin, same channels, ``ff`` against the
fuel-path twin since the committed JSON was measured), each through its own whitening:

* per channel, the fault's shift: the mean over the first ``--window`` samples after inception
  of the standardised residual (r - mu) / sigma ("raw", in fault-free sigmas) and of the
  whitened, clipped component v ("whitened", what the CUSUM accumulates against d); per fault
  and size the median over runs of |shift| of the channel that moves most, bank and oracle,
  and the step gain of the AR prewhitening, (1 - sum a_j) / innovation sigma, which turns a
  lasting raw shift into a whitened one;
* the channel whose CUSUM side reaches the threshold first (the one that fires), and the
  median time to confirmed detection of both sources at the default budget.

Then candidates, each fitted and calibrated on the fault-free validation runs exactly as the
shipped training path does (``fit_detector``, the same budget) and scored on the same
validation fault runs: runs detected and the median time to detection per fault. Baseline in
the same run: the shipped settings refitted the same way.

Usage: ./gt run python bench/detection_delay.py [--window N] [--json FILE] [--no-candidates]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gt_fdi import OUTPUTS
from gt_fdi.detector_calibration import SOURCES, source_residuals
from gt_fdi.detector_model import DEFAULT_BUDGET, fit_detector, load_detector
from gt_fdi.evaluation_setup import validation_fault_scenarios, validation_scenarios
from gt_fdi.fuel_path import load_fuel_path
from gt_fdi.metrics import SAMPLE_TIME, operator_metrics, run_statistics
from gt_fdi.paths import models_dir
from gt_fdi.scheme import load_scheme
from gt_fdi.sequential import Whitening, _segments, cusum_channels


def _shifts(R: np.ndarray, ready: np.ndarray, w: Whitening, clip: float, k0: int,
            n: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean standardised and whitened residual per channel over [k0, k0 + n)."""
    ok = ready & np.all(np.isfinite(R), axis=1)
    V = np.full(R.shape, np.nan)
    for a, b in _segments(ok):
        if b - a > w.order:
            V[a + w.order:b] = np.clip(w.whiten(R[a:b]), -clip, clip)
    E = (R - w.mu) / w.sigma
    sl = slice(k0, k0 + n)
    return np.nanmean(E[sl], axis=0), np.nanmean(V[sl], axis=0)


def _firing_channel(R: np.ndarray, ready: np.ndarray, model, budget: float) -> int | None:
    """Index of the channel whose scaled CUSUM first exceeds the threshold (None: never)."""
    c, w = model.config(), model.whitening
    if c.family != "cusum":
        return None
    h = model.threshold(budget)
    sc = c.scales(w.width)
    ok = ready & np.all(np.isfinite(R), axis=1)
    for a, b in _segments(ok):
        if b - a <= w.order:
            continue
        G = cusum_channels(np.clip(w.whiten(R[a:b]), -c.clip, c.clip), c.drift) / sc
        hit = np.flatnonzero(G.max(axis=1) > h)
        if len(hit):
            return int(np.argmax(G[hit[0]]))
    return None


def _groups(faults: list) -> dict[str, list[int]]:
    g: dict[str, list[int]] = {}
    for i, (_, _, _, f, size) in enumerate(faults):
        g.setdefault(f"f{f} {'nominal' if size >= 0.99 else 'small'}", []).append(i)
    return dict(sorted(g.items(), key=lambda kv: (kv[0].split()[1] != "nominal", kv[0])))


def _times(model, runs: list, budget: float, family: str | None = None) -> list:
    return [operator_metrics(model.run(R, rd, budget, family)["detected"], k0, rd)
            ["detection_time_s"] for R, rd, k0, _f, _s in runs]


def _summary(times: list, groups: dict[str, list[int]]) -> dict[str, dict]:
    out = {}
    for g, idx in groups.items():
        st = run_statistics([times[i] for i in idx])
        out[g] = {"detected": st["runs"] - st["missed"], "runs": st["runs"],
                  "median_s": st["median"]}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--window", type=int, default=250,
                    help="samples after inception the shift is averaged over (default 20 s)")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    ap.add_argument("--no-candidates", action="store_true")
    a = ap.parse_args()
    t0 = time.time()
    md = models_dir()
    scheme = load_scheme(md)
    fuel = load_fuel_path(md)
    shipped = {s: load_detector(md, s) for s in SOURCES}
    channels = shipped["mlp"].channels
    budget = DEFAULT_BUDGET
    fr = {s: [] for s in SOURCES}
    for sc in validation_fault_scenarios():
        for src, (R, rd) in source_residuals(scheme, sc, fuel).items():
            fr[src].append((R, rd, int(sc.fault.inception), int(sc.fault.code),
                            float(sc.fault.size)))
    groups = _groups(fr["mlp"])
    res: dict = {"command": "./gt run python bench/detection_delay.py " + " ".join(sys.argv[1:]),
                 "budget_per_day": budget, "window_samples": a.window, "channels": channels,
                 "sample_time_s": SAMPLE_TIME}
    # step gain of the prewhitening per channel and source
    gain = {s: ((1.0 - shipped[s].whitening.ar.sum(axis=1)) / shipped[s].whitening.innov)
            .tolist() for s in SOURCES}
    res["step_gain"] = gain
    res["ar"] = {s: shipped[s].whitening.ar.tolist() for s in SOURCES}
    print(f"validation fault runs: {len(fr['mlp'])}; channels {', '.join(channels)}; budget "
          f"{budget:g}/day; shipped {shipped['mlp'].config().family} "
          f"d={shipped['mlp'].config().drift:g} AR({shipped['mlp'].whitening.order})")
    print("step gain of the AR prewhitening (1 - sum a) / innov, bank | oracle:")
    for i, ch in enumerate(channels):
        print(f"  {ch:5s} {gain['mlp'][i]:7.3f} | {gain['oracle'][i]:7.3f}")
    rows = {}
    times = {s: _times(shipped[s], fr[s], budget) for s in SOURCES}
    for g, idx in groups.items():
        row = {}
        for s in SOURCES:
            raw, wh, fire = [], [], []
            for i in idx:
                R, rd, k0, _f, _s = fr[s][i]
                e, v = _shifts(R, rd, shipped[s].whitening, shipped[s].config().clip, k0,
                               a.window)
                raw.append(np.abs(e))
                wh.append(np.abs(v))
                fire.append(_firing_channel(R, rd, shipped[s], budget))
            raw_m, wh_m = np.median(raw, axis=0), np.median(wh, axis=0)
            st = run_statistics([times[s][i] for i in idx])
            row[s] = {"raw_shift": raw_m.tolist(), "whitened_shift": wh_m.tolist(),
                      "firing": [None if f is None else channels[f] for f in fire],
                      "detected": st["runs"] - st["missed"], "runs": st["runs"],
                      "median_s": st["median"]}
        rows[g] = row
        m, o = row["mlp"], row["oracle"]
        ratio = (m["median_s"] / o["median_s"]
                 if m["median_s"] is not None and o["median_s"] else None)
        print(f"{g}: bank {m['detected']} of {m['runs']}, median {m['median_s']} s; oracle "
              f"{o['detected']} of {o['runs']}, median {o['median_s']} s; ratio "
              + ("—" if ratio is None else f"{ratio:.2f}"))
        for key, label in (("raw_shift", "raw |shift| [sigma]"),
                           ("whitened_shift", "whitened |shift|")):
            print(f"    {label:22s} " + "  ".join(
                f"{ch} {m[key][i]:5.2f}|{o[key][i]:5.2f}" for i, ch in enumerate(channels)))
        print(f"    firing channel: bank {m['firing']}; oracle {o['firing']}")
    res["faults"] = rows
    if not a.no_candidates:
        res["candidates"] = candidates(scheme, fuel, fr, groups, channels, budget,
                                       shipped["mlp"])
    res["seconds"] = round(time.time() - t0, 1)
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(res, indent=1) + "\n")


def candidates(scheme, fuel, fr: dict, groups: dict, channels: list, budget: float,
               shipped) -> list[dict]:
    """Fit and score detector candidates on the validation runs (the shipped path's way);
    last, both sources on the four gas-path channels only (without ``ff``)."""
    src = [source_residuals(scheme, sc, fuel) for sc in validation_scenarios()]
    ffs = {s: [r[s] for r in src] for s in SOURCES}
    ff = ffs["mlp"]
    hours = float(sum(len(R) for R, _ in ff) * SAMPLE_TIME / 3600)
    base = replace(shipped.config(), scale=None)
    cands = [("shipped settings (refitted)", base)]
    cands += [(f"AR({p})", replace(base, ar_order=p)) for p in (0, 1, 4, 8)
              if p != base.ar_order]
    cands += [(f"d={d:g}", replace(base, drift=d)) for d in (0.25, 0.5, 1.0)
              if d != base.drift]
    cands += [(f"clip={c:g}", replace(base, clip=c)) for c in (8.0,) if c != base.clip]
    four = len(OUTPUTS)
    runs = [(name, c, "mlp", None) for name, c in cands]
    runs += [("oracle, all channels (refitted)", base, "oracle", None),
             ("bank, gas-path channels only", base, "mlp", four),
             ("oracle, gas-path channels only", base, "oracle", four)]
    out = []
    print(f"candidates (fitted on {len(ff)} fault-free validation runs, {hours:.1f} h; "
          f"scored at {budget:g}/day):")
    for k in (2.0, 4.0):
        row = _variance_candidate(k, base, ffs["mlp"], fr["mlp"], hours, groups, budget)
        out.append(row)
        print(f"  {row['candidate']:28s} h={row['threshold']:.3g} " + "  ".join(
            f"{g} {v['detected']}/{v['runs']} {v['median_s']}"
            for g, v in row["per_fault"].items()))
    for name, c, source, width in runs:
        cut = slice(None, width)
        m = fit_detector([(R[:, cut], rd) for R, rd in ffs[source]], hours,
                         configs={c.family: c}, family=c.family, channels=channels[cut])
        t = _times(m, [(R[:, cut], rd, *rest) for R, rd, *rest in fr[source]], budget)
        s = _summary(t, groups)
        row = {"candidate": name, "source": source, "channels": channels[cut],
               "config": m.config().to_dict(),
               "threshold": m.threshold(budget), "per_fault": s}
        out.append(row)
        print(f"  {name:28s} h={row['threshold']:.3g} " + "  ".join(
            f"{g} {v['detected']}/{v['runs']} {v['median_s']}" for g, v in s.items()))
    return out


def _combined_stat(R: np.ndarray, rd: np.ndarray, w: Whitening, c, k: float,
                   scale: np.ndarray | None, vscale: np.ndarray | None
                   ) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """Per sample max(mean CUSUM / scale, variance CUSUM / vscale) over channels, where the
    variance CUSUM is g = max(0, g + v^2 - k) on the clipped whitened v; also the raw
    per-channel series of both (for fitting the scales)."""
    ok = rd & np.all(np.isfinite(R), axis=1)
    stat = np.full(len(R), np.nan)
    raw = []
    for a, b in _segments(ok):
        if b - a <= w.order:
            continue
        V = np.clip(w.whiten(R[a:b]), -c.clip, c.clip)
        G = cusum_channels(V, c.drift)
        S = np.zeros_like(V)
        for i in range(V.shape[1]):
            acc = 0.0
            x = V[:, i] ** 2 - k
            for j in range(len(x)):
                acc = max(0.0, acc + x[j])
                S[j, i] = acc
        raw.append((G, S))
        if scale is not None:
            stat[a + w.order:b] = np.maximum((G / scale).max(axis=1), (S / vscale).max(axis=1))
    return stat, raw


def _variance_candidate(k: float, base, ff: list, faults: list, hours: float, groups: dict,
                        budget: float) -> dict:
    """The shipped mean CUSUM plus a variance CUSUM per channel (same whitening; each
    side scaled by its fault-free 99.99 % quantile), calibrated on the same fault-free runs."""
    from gt_fdi.detector_model import SCALE_QUANTILE, ThresholdCurve
    from gt_fdi.sequential import latch_run

    m = fit_detector(ff, hours, configs={base.family: base}, family=base.family)
    w, c = m.whitening, m.config()
    raws = [r for R, rd in ff for r in _combined_stat(R, rd, w, c, k, None, None)[1]]
    scale = np.quantile(np.concatenate([g for g, _ in raws]), SCALE_QUANTILE, axis=0)
    vscale = np.quantile(np.concatenate([s for _, s in raws]), SCALE_QUANTILE, axis=0)
    stats = [_combined_stat(R, rd, w, c, k, scale, vscale)[0] for R, rd in ff]
    h = ThresholdCurve.measure(stats, hours, c).threshold_for(budget)
    times = []
    for R, rd, k0, _f, _s in faults:
        st = _combined_stat(R, rd, w, c, k, scale, vscale)[0]
        det = np.zeros(len(st), bool)
        for a, b in _segments(np.isfinite(st)):
            det[a:b] = latch_run(st[a:b], h, c)
        times.append(operator_metrics(det, k0, rd)["detection_time_s"])
    return {"candidate": f"mean + variance CUSUM, k={k:g}", "source": "mlp",
            "config": {**c.to_dict(), "variance_k": k, "variance_scale": vscale.tolist()},
            "threshold": h, "per_fault": _summary(times, groups)}


if __name__ == "__main__":
    main()
