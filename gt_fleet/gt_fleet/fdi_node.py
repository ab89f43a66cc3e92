"""fleet_fdi_node: one site's measurement arrays in; residual, isolation and status arrays out.

A thin adapter over :class:`gt_fdi.fleet.monitor.FleetMonitor`: every ``gt/measurement_array``
message is one sample of the site's turbines (those listed; the others are absent for it), and
gives one ``fdi/residual_array`` and one ``fdi/fault_array`` message listing each turbine for
which the single-turbine residual and classifier nodes would have published, with the same
content. ``fleet/status`` carries every turbine's operator state (on each change of a state and
every ``status_period``); ``/diagnostics`` one status per turbine and one for the node.

The node runs in its site's namespace (``-r __ns:=/<site>``, topics relative); ``site``
defaults to the namespace's last part and picks the site's turbines from the ``fleet`` file.
A bad message never stops the site: arrays of unequal length drop that message, unknown or
repeated ids drop those entries, NaN or implausible values are rejected measurements of that
turbine only; each is logged and counted on ``/diagnostics``. A lifecycle node like the
single-turbine FDI nodes (``auto_activate``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from gt_fdi_msgs.msg import (
    FaultIsolationArray,
    FleetStatus,
    GasTurbineMeasurementArray,
    ResidualsArray,
)

from fdi_classifier_node.node import PARAMS as CLASSIFIER
from fdi_residual_node.node import PARAMS as RESIDUAL
from gt_fdi.detect import DetectionRule
from gt_fdi.fleet.isolator_model import load_isolator_model
from gt_fdi.fleet.monitor import FleetMonitor
from gt_fdi.fleet.spec import load_fleet
from gt_fdi.ingest import IngestMonitor, SampleOrder
from gt_fdi.paths import models_dir
from gt_fdi.scheme import load_scheme
from gt_fdi_ros.diagnostics import OK, STEADY, WARN, listened
from gt_fdi_ros.managed import ManagedFdiNode
from gt_fdi_ros.params import Param
from gt_fdi_ros.runner import run_node
from gt_fdi_ros.topics import DATA_QOS, data_publisher, data_subscription, now_ns
from gt_fleet.convert import (
    BadMessage,
    SiteSettings,
    fleet_status,
    isolation_array,
    read_measurements,
    residuals_array,
)
from gt_fleet.fleet_param import FLEET, SITE_NAME, fleet_path
from gt_fleet.site_rows import SiteRows
from gt_fleet.tally import SiteTally

MEASUREMENT_ARRAY = "gt/measurement_array"
RESIDUAL_ARRAY = "fdi/residual_array"
FAULT_ARRAY = "fdi/fault_array"
STATUS = "fleet/status"

_LIVE = ("beta", "false_alarms_per_day")  #: residual settings kept live; isolator ones all are
_ISOLATOR = ("isolator", "window", "commit", "streak", "vote_window", "release")


def _fixed(p: Param) -> Param:
    return dataclasses.replace(p, read_only=True)


PARAMS = {
    "fleet": FLEET,
    "site": dataclasses.replace(SITE_NAME, description="site whose turbines this node "
                                "monitors; empty = the last part of the node's namespace"),
    "status_period": Param(1.0, "fleet/status at least this often, and on every change of a "
                           "turbine's state [s of wall time]", 0.1, 3600.0, read_only=True),
    **{k: (RESIDUAL[k] if k in _LIVE else _fixed(RESIDUAL[k])) for k in (
        "model_dir", "bank", "mode", "beta", "detect_k", "detect_n", "detector",
        "false_alarms_per_day")},
    **{k: CLASSIFIER[k] for k in _ISOLATOR},
}


class FleetFdiNode(ManagedFdiNode):
    def __init__(self, **kwargs) -> None:
        self.monitor = None
        self.pubs: dict[str, object] = {}
        self.bad_messages = self.unknown_entries = self.repeated_entries = 0
        self.problems_seen = 0
        self._statuses: list[DiagnosticStatus] | None = None  #: one per turbine, reused
        super().__init__("fleet_fdi_node", PARAMS, **kwargs)

    # -- configure / activate ------------------------------------------------------------
    def load(self) -> None:
        p = self.p
        if p["detect_k"] > p["detect_n"]:
            raise ValueError(f"invalid parameter detect_k: {p['detect_k']} exceeds detect_n "
                             f"({p['detect_n']}); allowed: 1 to detect_n")
        self.site = p["site"] or self.get_namespace().rstrip("/").rsplit("/", 1)[-1]
        if not self.site:
            raise ValueError("no site: give the parameter site or start the node in the site's "
                             "namespace (-r __ns:=/<site>)")
        fleet = load_fleet(fleet_path(p["fleet"]))  # FleetError (a ValueError) names the field
        try:
            spec = fleet.site(self.site)
        except KeyError as exc:
            raise ValueError(exc.args[0]) from None
        self.ids = spec.ids
        self.rows = SiteRows(self.ids)
        model_dir = p["model_dir"] or models_dir()
        self.scheme = load_scheme(model_dir, bank=p["bank"], mode=p["mode"] or None,
                                  beta=p["beta"], rule=DetectionRule(p["detect_k"],
                                                                     p["detect_n"]),
                                  detector=p["detector"], budget=p["false_alarms_per_day"])
        iso = self._isolator_model(p)
        self.monitor = FleetMonitor(self.scheme, iso, self.ids)
        self.tally = SiteTally(self.ids)
        self.order = SampleOrder()
        self._settings()
        self.pubs = {
            "res": data_publisher(self, ResidualsArray, RESIDUAL_ARRAY, self.diag,
                                  lifecycle=True),
            "iso": data_publisher(self, FaultIsolationArray, FAULT_ARRAY, self.diag,
                                  lifecycle=True),
            "status": data_publisher(self, FleetStatus, STATUS, self.diag, lifecycle=True)}
        self._statuses = None
        self.diag.add_statuses(self._turbine_statuses, len(self.ids))
        self.status_timer = self.create_timer(p["status_period"], self._publish_status,
                                              clock=STEADY)

    def describe(self) -> str:
        return (f"site {self.site}: {len(self.ids)} turbines; "
                f"{self.scheme.summary().splitlines()[0]}; isolator {self.p['isolator']}")

    def open(self) -> None:
        self.ingest = IngestMonitor(DATA_QOS.depth)
        self.subscriptions_.append(data_subscription(
            self, GasTurbineMeasurementArray, MEASUREMENT_ARRAY, self._on_measurements,
            self.diag, self.ingest))

    def unload(self) -> None:
        for pub in self.pubs.values():
            self.destroy_lifecycle_publisher(pub)
        self.pubs, self.monitor = {}, None
        if getattr(self, "status_timer", None) is not None:
            self.destroy_timer(self.status_timer)
            self.status_timer = None

    def _isolator_model(self, p: dict):
        return load_isolator_model(p["model_dir"] or models_dir(), p["isolator"],
                                   window=p["window"], commit=p["commit"],
                                   streak=p["streak"], vote_window=p["vote_window"],
                                   release=p["release"])

    def on_parameters(self, new: dict) -> str | None:
        if self.monitor is not None and set(new) & set(_ISOLATOR):
            # as the classifier node: fresh isolators keeping each turbine's last sample
            try:
                self.monitor.set_isolator(self._isolator_model(dict(self.p, **new)))
            except ValueError as exc:
                return str(exc)
        self.p.update(new)
        if self.monitor is not None and set(new) & set(_LIVE):
            if "beta" in new:
                self.monitor.set_beta(new["beta"])
            if "false_alarms_per_day" in new:
                self.monitor.set_budget(new["false_alarms_per_day"])
            self.scheme = self.monitor.scheme
            self._settings()
            self.get_logger().info(f"now {self.scheme.summary().splitlines()[0]}")
        return None

    def _settings(self) -> None:
        """The site-wide fields of the residual arrays, once per change."""
        s = self.scheme
        band = s.band
        fuel = s.fuel.band(s.beta) if s.fuel is not None else None
        seq = s.sequential is not None
        self.site_fields = SiteSettings(
            lower=band.lower, upper=band.upper,
            ff_lower=float(fuel.lower[0]) if fuel is not None else np.nan,
            ff_upper=float(fuel.upper[0]) if fuel is not None else np.nan,
            beta=float(band.beta), mode=s.mode, detector=s.detector,
            false_alarms_per_day=float(s.budget) if seq else np.nan)

    # -- data ----------------------------------------------------------------------------
    def _on_measurements(self, msg: GasTurbineMeasurementArray, info) -> None:
        t = now_ns()
        try:
            m = read_measurements(msg)
        except BadMessage as exc:
            self.bad_messages += 1
            self.ingest.message_info(t, info)
            self.diag.problem(f"measurement array at {_stamp(msg)}: {exc}")
            return
        placed = self.rows.place(m.ids, m.sample, m.values)
        self._report_left_out(placed)
        if len(m.ids) and placed.site_sample is None:  # only unknown turbines: no site sample
            self.ingest.message_info(t, info)
            return
        jump = 0
        if placed.site_sample is not None and self.order.check(placed.site_sample) not in (
                "duplicate", "late"):
            jump = self.order.jump
        self.ingest.message_info(t, info, jump)
        sample, present = placed.sample, placed.present
        step, dec, states = self.monitor.push(sample, placed.values, present)
        for i in self.tally.update(sample, present, step, dec, states):
            self.diag.problem(f"turbine {self.ids[i]} sample {step.sample[i]}: "
                              f"{step.reason[i]}")
        # the decisions first: nothing downstream of them waits for the residual array
        r_rows, d_rows = np.flatnonzero(step.valid), np.flatnonzero(dec.valid)
        if len(d_rows) and listened(self.pubs["iso"]):
            out = isolation_array(self.ids, d_rows, step.sample, dec, self.p["isolator"])
            out.header = msg.header
            self.pubs["iso"].publish(out)
        if len(r_rows) and listened(self.pubs["res"]):
            out = residuals_array(self.ids, r_rows, step, self.site_fields)
            out.header = msg.header
            self.pubs["res"].publish(out)
        self.header = msg.header
        if self.tally.take_changed():
            self._publish_status()
        self.ingest.done(now_ns())

    def _report_left_out(self, placed) -> None:
        for tid in placed.unknown:
            self.unknown_entries += 1
            self.diag.problem(f"unknown turbine id {tid!r} (site {self.site} has "
                              f"{len(self.ids)} turbines); entry ignored")
        for tid in placed.repeated:
            self.repeated_entries += 1
            self.diag.problem(f"turbine {tid!r} listed twice in one message; the first entry "
                              "is used")

    def _publish_status(self) -> None:
        if self.state != "active" or self.monitor is None or not listened(
                self.pubs["status"]):
            return
        ta = self.tally
        out = fleet_status(self.site, self.ids, ta.state, ta.names, ta.since, ta.last_sample,
                           ta.confidence, ta.size, ta.unit.tolist(), ta.counts())
        if getattr(self, "header", None) is not None:
            out.header = self.header
        else:
            out.header.frame_id = self.site
        self.pubs["status"].publish(out)

    # -- diagnostics ---------------------------------------------------------------------
    def _turbine_statuses(self, start: int, stop: int) -> list[DiagnosticStatus]:
        """The statuses of the site's turbines ``start .. stop - 1``: each turbine's message
        is made once and its fields updated in place (every call overwrites all of them)."""
        if self.monitor is None or self.state != "active":
            return []
        if not self.diag.listened():  # received by nobody: only the period restarts
            self.tally.new_period(start, stop)
            return []
        rows = self.tally.turbine_statuses(self.monitor.counts(), start, stop)
        if self._statuses is None:
            name = self.get_fully_qualified_name()
            self._statuses = [DiagnosticStatus(name=f"{name}/{tid}", hardware_id=tid)
                              for tid in self.ids]
        out = self._statuses[start:start + len(rows.level)]
        keys = [*rows.values, *rows.fault]
        columns = [*rows.values.values(), *rows.fault.values()]
        short = len(rows.values)  # without the fault's confidence, size and unit
        for j, st in enumerate(out):
            st.level, st.message = _LEVEL[rows.level[j]], rows.message[j]
            want = len(keys) if rows.faulted[j] else short
            if len(st.values) != want:
                st.values = [KeyValue(key=k) for k in keys[:want]]
            for kv, col in zip(st.values, columns[:want], strict=True):
                kv.value = col[j]
        return out

    def node_status(self):
        rep = self.ingest.report(now_ns())
        counts = self.tally.counts()
        values = {"site": self.site, "turbines": len(self.ids), **counts,
                  "arrays_processed": int(self.ingest.received_total - self.bad_messages),
                  "bad_messages": self.bad_messages, "unknown_entries": self.unknown_entries,
                  "repeated_entries": self.repeated_entries,
                  "rejected_measurements": int(self.monitor.counts()["rejected"].sum()),
                  "detector": self.scheme.detector, "threshold": float(self.scheme.threshold)
                  if self.scheme.sequential is not None else float(self.scheme.beta),
                  "false_alarms_per_day": self.site_fields.false_alarms_per_day,
                  "isolator": self.p["isolator"], **rep.values}
        bad = self.diag.problems - self.problems_seen
        self.problems_seen = self.diag.problems
        problems = [q for q in (rep.problem, f"{bad} bad input(s) in the last period: "
                                f"{self.diag.last_problem}" if bad else "") if q]
        msg = "; ".join(problems) or (
            f"{len(self.ids)} turbines: {counts['n_ok']} ok, {counts['n_detecting']} "
            f"detecting, {counts['n_fault']} fault, {counts['n_unknown']} unknown, "
            f"{counts['n_no_data']} no data")
        return (WARN if problems else OK), msg, values


_LEVEL = [bytes([level]) for level in range(4)]  #: DiagnosticStatus.level of 0 ok .. 3 stale


def _stamp(msg) -> str:
    return f"{msg.header.stamp.sec}.{msg.header.stamp.nanosec:09d} s"


def main(args=None) -> int:
    return run_node(FleetFdiNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
