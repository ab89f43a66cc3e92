"""Read a recorded gt-fdi run (MCAP bag) into per-sample arrays, without ROS.

Messages are decoded from the bag's own ``ros2msg`` schemas (mcap-ros2-support), and found
by type, so a graph recorded inside any namespace reads the same. Used by the main job's
summary and plot, by evaluation from bags, and by the replay tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from gt_fdi.bag import BagReader

TYPES = {
    "gt_fdi_msgs/msg/GasTurbineMeasurement": "measurements",
    "gt_fdi_msgs/msg/FaultTruth": "truth",
    "gt_fdi_msgs/msg/Residuals": "residuals",
    "gt_fdi_msgs/msg/FaultIsolation": "faults",
}


def _stamp(h) -> int:
    return int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)


def _row(kind: str, m) -> dict:
    base = {"sample": int(m.sample), "stamp": _stamp(m.header)}
    if kind == "measurements":
        base["values"] = [m.av, m.ff, m.qoc, m.toc, m.pocc, m.pccb]
    elif kind == "truth":
        base.update(fault=int(m.fault), severity=float(m.severity), size=float(m.size),
                    inception=int(m.inception))
    elif kind == "residuals":
        base.update(residual=list(m.residual), lower=list(m.lower), upper=list(m.upper),
                    alarm=list(m.alarm), detected=bool(m.fault_detected), ready=bool(m.ready))
    else:
        base.update(fault=int(m.fault), distance=float(m.distance), detected=bool(m.detected),
                    output=list(m.output))
    return base


@dataclass
class RunLog:
    """Arrays per message kind, each sorted by sample; ``topics`` maps kind -> topic name."""

    path: Path
    topics: dict[str, str] = field(default_factory=dict)
    data: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)

    def __getitem__(self, kind: str) -> dict[str, np.ndarray]:
        return self.data.get(kind, {})

    def count(self, kind: str) -> int:
        return len(self[kind].get("sample", ()))

    @property
    def inception(self) -> int | None:
        t = self["truth"]
        if not len(t.get("sample", ())):
            return None
        on = t["fault"] != 0
        return int(t["inception"][on][0]) if on.any() else None

    @property
    def fault(self) -> int:
        t = self["truth"]
        on = t.get("fault", np.zeros(0, int))
        return int(on[on != 0][0]) if (on != 0).any() else 0


def load_run(path: str | Path, *, allow_partial: bool = False) -> RunLog:
    """Decode every gt_fdi_msgs message of a bag into arrays (see :class:`RunLog`)."""
    path = Path(path)
    rows: dict[str, list[dict]] = {k: [] for k in TYPES.values()}
    log = RunLog(path)
    factory = DecoderFactory()
    with BagReader(path, allow_partial=allow_partial) as bag:
        decoders = {}
        for i, t in enumerate(bag.topics):
            kind = TYPES.get(t.type_name)
            if kind is None:
                continue
            log.topics.setdefault(kind, t.name)
            schema = Schema(id=i + 1, name=t.type_name, encoding=t.definition_encoding,
                            data=t.definition.encode())
            decoders[t.name] = (kind, factory.decoder_for("cdr", schema))
        for msg in bag.messages(topics=list(decoders)):
            kind, dec = decoders[msg.topic]
            rows[kind].append(_row(kind, dec(msg.data)))
    for kind, rs in rows.items():
        if not rs:
            continue
        rs.sort(key=lambda r: r["sample"])
        log.data[kind] = {k: np.array([r[k] for r in rs]) for k in rs[0]}
    return log
