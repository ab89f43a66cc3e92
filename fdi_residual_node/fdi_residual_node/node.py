"""fdi_residual_node: measurements in, residuals with threshold bands and alarms out.

A thin adapter over :class:`gt_fdi.residuals.ResidualGenerator` (built by
:func:`gt_fdi.scheme.load_scheme`): the four NNARX predictors are evaluated per message as one
fused computation, r = y - y_hat is compared with mu +/- beta*sigma, and one ``fdi/residuals``
message is published for every ``gt/measurements`` message. ``ready`` is false while the delay
lines fill, after a gap in ``sample`` and for a rejected (NaN/Inf/impossible) measurement; a
repeated or late ``sample`` is ignored (nothing published) and counted. The input is monitored
(:mod:`gt_fdi.ingest`): rates, backlog and lost messages on ``/diagnostics``, WARN when behind.

``fault_detected`` is, by default (``detector:=sequential``), the latched decision of the
calibrated sequential detector (:mod:`gt_fdi.sequential`) at ``false_alarms_per_day`` (a live
parameter); ``detector:=paper`` keeps the paper's band rule (beta, detect_k of detect_n). Each
message carries the detector's statistic and threshold. After a gap the detector restarts from
zero, and ``/diagnostics`` says so.

A lifecycle node (:class:`gt_fdi_ros.managed.ManagedFdiNode`): the bank loads in configure,
the subscription opens in activate; ``auto_activate`` (default true) does both at start.
"""

from __future__ import annotations

import numpy as np
from gt_fdi_msgs.msg import GasTurbineMeasurement, Residuals

from gt_fdi.detect import DetectionRule
from gt_fdi.detector_model import BUDGET_RANGE, DEFAULT_BUDGET
from gt_fdi.ingest import IngestMonitor
from gt_fdi.paths import models_dir
from gt_fdi.scheme import DETECTORS, load_scheme
from gt_fdi_ros.diagnostics import OK, WARN
from gt_fdi_ros.managed import ManagedFdiNode
from gt_fdi_ros.params import EXISTING_DIR, Param, existing_dir
from gt_fdi_ros.runner import run_node
from gt_fdi_ros.topics import (
    DATA_QOS,
    MEASUREMENTS,
    RESIDUALS,
    data_publisher,
    data_subscription,
    now_ns,
)

PARAMS = {
    "model_dir": Param("", "directory of the residual bank; empty = shipped models",
                       read_only=True, check=existing_dir, allowed=EXISTING_DIR),
    "bank": Param("mlp", "predictor bank: mlp (the paper's) or arx (linear baseline)",
                  choices=("mlp", "arx"), read_only=True),
    "mode": Param("", "prediction mode: one_step, free_run; empty = the model's default",
                  choices=("", "one_step", "free_run")),
    "beta": Param(2.0, "threshold width in sigmas (mu +/- beta*sigma)", 0.1, 10.0),
    "detect_k": Param(1, "fault detected when k of the last n samples alarm", 1, 100),
    "detect_n": Param(1, "window of the detection rule [samples]", 1, 100),
    "detector": Param("sequential", "decision: sequential (the calibrated detector's default "
                      "family), a family (cusum, mewma, chi2) or paper (band rule, beta and "
                      "detect_k of detect_n)", choices=DETECTORS),
    "false_alarms_per_day": Param(DEFAULT_BUDGET, "false-alarm budget of the sequential "
                                  "detector [episodes per day]; sets its threshold",
                                  *BUDGET_RANGE),
}


class FdiResidualNode(ManagedFdiNode):
    def __init__(self, **kwargs) -> None:
        self.scheme = None
        self.pub = None
        self.recent_rejects = 0
        self.recent_restarts = 0
        super().__init__("fdi_residual_node", PARAMS, **kwargs)

    def load(self) -> None:
        if self.p["detect_k"] > self.p["detect_n"]:
            raise ValueError(f"invalid parameter detect_k: {self.p['detect_k']} exceeds "
                             f"detect_n ({self.p['detect_n']}); allowed: 1 to detect_n")
        self.scheme = self._load(self.p)  # ModelFileError (a ValueError): configure fails
        self.gen = self.scheme.generator()
        self._band_fields()
        self.pub = data_publisher(self, Residuals, RESIDUALS, self.diag, lifecycle=True)

    def describe(self) -> str:
        return f"residual scheme: {self.scheme.summary()}"

    def open(self) -> None:
        self.ingest = IngestMonitor(DATA_QOS.depth)
        self.subscriptions_.append(data_subscription(
            self, GasTurbineMeasurement, MEASUREMENTS, self._on_measurement, self.diag,
            self.ingest))

    def unload(self) -> None:
        if self.pub is not None:
            self.destroy_lifecycle_publisher(self.pub)
        self.pub, self.scheme = None, None

    def _load(self, p: dict):
        rule = DetectionRule(p["detect_k"], p["detect_n"])
        scheme = load_scheme(p["model_dir"] or models_dir(), bank=p["bank"],
                             mode=p["mode"] or None, beta=p["beta"], rule=rule,
                             detector=p["detector"], budget=p["false_alarms_per_day"])
        return scheme

    def on_parameters(self, new: dict) -> str | None:
        p = dict(self.p, **new)
        if p["detect_k"] > p["detect_n"]:
            return f"detect_k ({p['detect_k']}) must not exceed detect_n ({p['detect_n']})"
        if self.scheme is None:  # not configured: the new values apply at configure
            self.p = p
            return None
        if set(new) <= {"beta", "false_alarms_per_day"}:  # the statistic's state is kept
            self.scheme = self.scheme.with_beta(p["beta"]).with_budget(
                p["false_alarms_per_day"])
            self.gen.set_beta(p["beta"])
            if self.gen.sequential is not None:
                self.gen.sequential.set_threshold(self.scheme.threshold)
        else:  # a new mode, rule or detector: fresh delay lines, they refill first
            try:
                scheme = self._load(p)
            except ValueError as exc:  # e.g. no calibrated detector for this mode or bank
                return str(exc)
            self.scheme = scheme
            old = self.gen
            self.gen = self.scheme.generator()
            self.gen.count, self.gen.order = old.count, old.order  # counts, last sample kept
        self.p = p
        self._band_fields()
        self.get_logger().info(f"now {self.scheme.summary().splitlines()[0]}")
        return None

    def _band_fields(self) -> None:
        """The band as message fields, computed once per change rather than per message."""
        b = self.gen.band
        self.lower, self.upper, self.beta = b.lower.tolist(), b.upper.tolist(), float(b.beta)
        fb = self.gen.fuel.band if self.gen.fuel is not None else None
        self.ff_band = (float(fb.lower[0]), float(fb.upper[0])) if fb else (np.nan, np.nan)
        seq = self.scheme.sequential is not None
        self.det_name = self.scheme.detector
        self.budget = float(self.scheme.budget) if seq else float("nan")
        # the fields that change only with a parameter, set once; rclpy serialises a message
        # when it is published, so one message object is refilled per sample
        self._msg = Residuals(lower=self.lower, upper=self.upper, beta=self.beta,
                              mode=self.scheme.mode, ff_lower=self.ff_band[0],
                              ff_upper=self.ff_band[1], detector=self.det_name,
                              false_alarms_per_day=self.budget)

    def _on_measurement(self, m: GasTurbineMeasurement, info) -> None:
        t = now_ns()
        values = np.array([m.av, m.ff, m.qoc, m.toc, m.pocc, m.pccb])
        step = self.gen.push(int(m.sample), values)
        self.ingest.message_info(t, info, self.gen.order.jump)
        if step is None:  # duplicate or late sample: ignored, counted
            return
        if step.reason.startswith("rejected"):
            self.recent_rejects += 1
            self.diag.problem(f"sample {m.sample}: {step.reason}")
        if step.restarted:
            self.recent_restarts += 1
        out = self._msg
        out.header, out.sample = m.header, m.sample
        out.residual, out.alarm = step.residual.tolist(), step.alarm.tolist()
        out.fault_detected, out.ready = step.detected, step.ready
        out.ff_residual, out.ff_alarm, out.ff_ready = step.ff_residual, step.ff_alarm, step.ff_ready
        out.toc_parity_residual, out.toc_parity_ready = step.parity_residual, step.parity_ready
        out.statistic, out.threshold = step.statistic, step.threshold
        self.pub.publish(out)
        self.ingest.done(now_ns())

    def node_status(self):
        c, o = self.gen.count, self.gen.order.count
        rep = self.ingest.report(now_ns())
        values = {"processed": c.processed, "rejected": c.rejected, "gaps": c.gaps,
                  "duplicates": o.duplicates, "late": o.late, "restarts": o.restarts,
                  "alarm_samples": c.alarms, "detected_samples": c.detections,
                  "mode": self.scheme.mode, "beta": self.scheme.beta, "bank": self.scheme.bank,
                  "fuel_path": "loaded" if self.gen.fuel is not None else "absent",
                  "toc_parity": "in the detector" if self.gen.parity is not None else "not used",
                  "detector": self.scheme.detector, "threshold": self.gen.threshold,
                  "false_alarms_per_day": self.budget,
                  "detector_restarts": (self.gen.sequential.restarts
                                        if self.gen.sequential is not None else 0),
                  **rep.values}
        problems = [p for p in (
            rep.problem,
            f"{self.recent_rejects} rejected measurement(s) in the last period"
            if self.recent_rejects else "",
            f"detector restarted {self.recent_restarts} time(s) after a gap or rejected sample "
            "in the last period (statistic from zero)" if self.recent_restarts else "") if p]
        msg = "; ".join(problems) or f"{c.processed} measurements processed"
        self.recent_rejects = self.recent_restarts = 0
        return (WARN if problems else OK), msg, values


def main(args=None) -> int:
    return run_node(FdiResidualNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
