"""Figures of a recorded run: residuals with their threshold bands, and the isolated fault."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gt_fdi import FAULT_LABELS, OUTPUTS
from gt_fdi.runlog import RunLog

UNITS = {"qoc": "N m", "toc": "K", "pocc": "Pa", "pccb": "Pa"}


def plot_run(log: RunLog, out: str | Path, title: str = "") -> Path:
    """Five stacked panels: the four residuals with bands and alarms, then truth vs isolation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r, f, t = log["residuals"], log["faults"], log["truth"]
    fig, axes = plt.subplots(5, 1, figsize=(9, 10), sharex=True, dpi=80)
    k0 = log.inception
    if len(r.get("sample", ())):
        k, ready = r["sample"], r["ready"]
        for i, (ax, name) in enumerate(zip(axes[:4], OUTPUTS, strict=True)):
            res = np.where(ready, r["residual"][:, i], np.nan)
            ax.plot(k, res, lw=0.6, color="tab:blue", label="residual")
            ax.plot(k, np.where(ready, r["upper"][:, i], np.nan), color="k", lw=0.8)
            ax.plot(k, np.where(ready, r["lower"][:, i], np.nan), color="k", lw=0.8,
                    label="threshold band")
            al = ready & r["alarm"][:, i]
            ax.plot(k[al], res[al], ".", ms=2, color="tab:red", label="alarm")
            ax.set_ylabel(f"r {name} [{UNITS[name]}]")
            if k0 is not None:
                ax.axvline(k0, color="tab:gray", ls="--", lw=0.8)
        axes[0].legend(loc="upper left", fontsize=7, ncol=3)
    ax = axes[4]
    if len(t.get("sample", ())):
        ax.step(t["sample"], t["fault"], where="post", color="k", lw=1.2, label="injected")
    if len(f.get("sample", ())):
        iso = np.where(f["fault"] == 255, np.nan, f["fault"])
        ax.step(f["sample"], iso, where="post", color="tab:orange", lw=1.0, label="isolated")
    ax.set_yticks(range(5), [FAULT_LABELS[c].replace("_", " ") for c in range(5)], fontsize=7)
    ax.set_xlabel("sample (Ts = 0.08 s)")
    ax.legend(loc="upper left", fontsize=7)
    fig.suptitle(title or log.path.name, fontsize=10)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out)
    plt.close(fig)
    return out
