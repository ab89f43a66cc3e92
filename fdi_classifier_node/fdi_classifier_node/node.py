"""fdi_classifier_node: residuals in, isolated fault out (one ``fdi/fault`` per ``fdi/residuals``).

A thin adapter over two isolators of the core, chosen by the live parameter ``isolator``:

* ``default``: as chosen on validation -- the nearest signature direction's class
  probabilities, mixed with the coded MLP's at the share chosen (0: the directions alone),
  the direction model's reject option and one decision per fault episode
  (:class:`gt_fdi.isolate.episode.DirectionIsolator`, ``models/isolator.json``;
  ``direction``: the signature directions alone): UNKNOWN
  until the evidence names a class, then that class until the episode ends; a calibrated
  ``confidence`` and, once named, a size estimate with its uncertainty (docs/isolation.md);
  a model of five residual channels also takes the message's fuel-path residual
  (``ff_residual``; a sample is ready for it only with ``ff_ready``), a model of six the toc
  parity residual after it (``toc_parity_residual``, ready with ``toc_parity_ready``);
* ``paper``: the paper's 25-15-2 coded MLP with a majority vote (:class:`gt_fdi.isolate.Isolator`,
  ``models/classifier.json``); confidence and size are NaN.

NONE is published while no fault is detected; UNKNOWN while the symptom filters settle after a
gap. Residuals that are not ready or hold NaN never produce a fault class. A repeated or late
``sample`` is ignored (nothing published) and counted; only a forward jump is a gap. The input
is monitored (:mod:`gt_fdi.ingest`): rates, backlog and lost messages on ``/diagnostics``.

A lifecycle node (:class:`gt_fdi_ros.managed.ManagedFdiNode`): the classifier loads in
configure, the subscription opens in activate; ``auto_activate`` (default true) does both at
start.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gt_fdi_msgs.msg import FaultIsolation, Residuals

from gt_fdi.fleet.isolator_model import direction_settings
from gt_fdi.ingest import IngestMonitor
from gt_fdi.isolate import Isolator, IsolatorConfig, load_classifier
from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.isolate.episode import DirectionIsolator, message_input
from gt_fdi.paths import models_dir
from gt_fdi_ros.diagnostics import OK, WARN
from gt_fdi_ros.managed import ManagedFdiNode
from gt_fdi_ros.params import EXISTING_DIR, Param, existing_dir
from gt_fdi_ros.runner import run_node
from gt_fdi_ros.topics import (
    DATA_QOS,
    FAULT,
    RESIDUALS,
    data_publisher,
    data_subscription,
    now_ns,
)

CLASSIFIER_FILE = "classifier.json"
ISOLATOR_FILE = "isolator.json"
ISOLATORS = ("default", "direction", "paper")

PARAMS = {
    "model_dir": Param("", "directory holding isolator.json and classifier.json/.npz; empty = "
                       "shipped models", read_only=True, check=existing_dir,
                       allowed=EXISTING_DIR),
    "isolator": Param("default", "default = the signature directions with the share of the "
                      "coded MLP's class probabilities chosen on validation, rejection and one "
                      "decision per episode; direction = signature directions alone; "
                      "paper = the paper's 25-15-2 coded MLP with a vote",
                      choices=ISOLATORS),
    "window": Param(0, "default isolator: detected samples of evidence before naming a class "
                    "(0 = the value chosen on validation, stored in isolator.json)", 0, 5000),
    "commit": Param(0.0, "default isolator: score needed to name a class (0 = the value chosen "
                    "on validation)", 0.0, 1.0),
    "streak": Param(0, "default isolator: detected samples in a row, each accepted for one "
                    "class at the commit score or more, that name it at once (0 = the lengths "
                    "chosen on validation, one per class; N = N for every class; -1 = never)",
                    -1, 5000),
    "vote_window": Param(15, "paper isolator: majority vote over the last N detected samples",
                         1, 500),
    "release": Param(25, "undetected samples that end an episode (default) or clear the vote "
                     "(paper)", 1, 10_000),
}


class FdiClassifierNode(ManagedFdiNode):
    def __init__(self, **kwargs) -> None:
        self.isolator = None
        self.pub = None
        self.counts = {"processed": 0, "not_ready": 0, "invalid": 0, "isolated": 0,
                       "mode_mismatch": 0, "no_fuel_path": 0, "no_parity": 0}
        self._parity_missing = 0  # bank and fuel path ready, parity not, samples in a row
        self.last = FaultIsolation.NONE
        super().__init__("fdi_classifier_node", PARAMS, **kwargs)

    def load(self) -> None:
        path = Path(self.p["model_dir"] or models_dir()) / CLASSIFIER_FILE
        self.classifier, self.meta = load_classifier(path)  # ModelFileError: configure fails
        self.mode = self.meta.get("extra", {}).get("residual_mode", "")
        self.direction, self.dmeta = load_direction_model(path.with_name(ISOLATOR_FILE))
        self.isolator = self._isolator()
        self.pub = data_publisher(self, FaultIsolation, FAULT, self.diag, lifecycle=True)
        self.path = path

    def describe(self) -> str:
        return (f"isolator {self.p['isolator']}; {self.path.with_name(ISOLATOR_FILE)} and "
                f"paper classifier {self.path} ({self.classifier.n_in} symptoms, hidden "
                f"{self.classifier.hidden}, codes {self.classifier.codes.words.tolist()})")

    def open(self) -> None:
        self.isolator = self._isolator()  # a new activation starts a new sequence
        self.ingest = IngestMonitor(DATA_QOS.depth)
        self.subscriptions_.append(data_subscription(
            self, Residuals, RESIDUALS, self._on_residuals, self.diag, self.ingest))

    def unload(self) -> None:
        if self.pub is not None:
            self.destroy_lifecycle_publisher(self.pub)
        self.pub, self.isolator = None, None

    def _isolator(self) -> Isolator | DirectionIsolator:
        if self.p["isolator"] == "paper":
            cfg = IsolatorConfig(vote_window=self.p["vote_window"], release=self.p["release"])
            return Isolator.from_classifier(self.classifier, cfg)
        model, ep = direction_settings(self.direction, self.dmeta, self.p["isolator"],
                                       window=self.p["window"], commit=self.p["commit"],
                                       streak=self.p["streak"], release=self.p["release"])
        return DirectionIsolator(model, ep)

    def on_parameters(self, new: dict) -> str | None:
        old = dict(self.p)
        self.p.update(new)
        if self.isolator is not None:
            try:
                iso = self._isolator()
            except ValueError as e:  # e.g. a model file without the chosen preset's record
                self.p.clear()
                self.p.update(old)
                return str(e)
            iso.order = self.isolator.order  # keep the last sample and the order counts
            self.isolator = iso
        return None

    def _on_residuals(self, msg: Residuals, info) -> None:
        t = now_ns()
        k = int(msg.sample)
        r = np.asarray(msg.residual, dtype=float)
        ready = bool(msg.ready)
        size, bad_shape = r.size, r.shape != (4,)
        if bad_shape:
            r, ready = np.full(4, np.nan), False
        bank_ready = ready
        r, ready = message_input(self.isolator, r, ready, float(msg.ff_residual),
                                 bool(msg.ff_ready), float(msg.toc_parity_residual),
                                 bool(msg.toc_parity_ready))
        d = self.isolator.push(r, bool(msg.fault_detected) and ready, ready, sample=k)
        self.ingest.message_info(t, info, self.isolator.order.jump)
        if d is None:  # duplicate or late sample: ignored, counted
            return
        if bad_shape:
            self.diag.problem(f"sample {k}: residual has {size} values, expected 4")
        elif ready and not np.all(np.isfinite(r)):
            self.counts["invalid"] += 1
            self.diag.problem(f"sample {k}: non-finite residual {r.tolist()}")
        if not ready:
            self.counts["not_ready"] += 1
        if bank_ready and not ready and not msg.ff_ready:  # the residuals are, ff is not
            self.counts["no_fuel_path"] += 1
            self.diag.problem(f"sample {k}: ff_ready is false; the default isolator takes the "
                              "fuel-path residual (isolator:=paper takes the four residuals "
                              "alone)")
        elif bank_ready and not ready:  # the toc parity channel is not (filling, or absent)
            self.counts["no_parity"] += 1
            self._parity_missing += 1
            if self._parity_missing > PARITY_FILL:
                self.diag.problem(f"sample {k}: toc_parity_ready has been false for "
                                  f"{self._parity_missing} samples; the default isolator "
                                  "takes the toc parity residual (models/toc_parity.json of "
                                  "the residual node; isolator:=paper takes the four "
                                  "residuals alone)")
        else:
            self._parity_missing = 0
        if ready and self.mode and msg.mode and msg.mode != self.mode:
            self.counts["mode_mismatch"] += 1
            self.diag.problem(f"residuals in mode '{msg.mode}', classifier trained on "
                              f"'{self.mode}' residuals")
        self.counts["processed"] += 1
        self.counts["isolated"] += int(d.fault not in (FaultIsolation.NONE,
                                                       FaultIsolation.UNKNOWN))
        out = FaultIsolation(sample=k, fault=int(d.fault), label=d.label,
                             output=[float(x) for x in d.output], distance=float(d.distance),
                             detected=bool(d.detected), confidence=float(d.confidence),
                             size=float(d.size), size_uncertainty=float(d.size_sd),
                             size_unit=d.size_unit, isolator=self.p["isolator"])
        out.header = msg.header
        if d.fault != self.last:
            self.get_logger().info(f"sample {k}: isolated fault {d.label}")
            self.last = d.fault
        self.pub.publish(out)
        self.ingest.done(now_ns())

    def node_status(self):
        c = self.counts
        o = self.isolator.order.count
        rep = self.ingest.report(now_ns())
        values = {**c, "gaps": o.gaps, "duplicates": o.duplicates, "late": o.late,
                  "restarts": o.restarts, **rep.values}
        bad = (c["invalid"] or c["mode_mismatch"] or c["no_fuel_path"]
               or self._parity_missing > PARITY_FILL or rep.problem)
        level = WARN if bad else OK
        return level, rep.problem or f"last decision {self.last}", values


#: samples in a row the toc parity channel may be not ready while the others are (its delay
#: line filling after a start or a gap) before the node WARNs that it is missing
PARITY_FILL = 100


def main(args=None) -> int:
    return run_node(FdiClassifierNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
