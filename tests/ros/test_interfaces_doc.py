"""docs/interfaces.md states the contract the code implements: its parameter and message
tables are the generated ones, its QoS and fault codes are the code's, its executables and
launch arguments exist."""

from __future__ import annotations

from pathlib import Path

from interfaces_tables import message_tables, node_params

from gt_fdi import FAULT_LABELS, ament
from gt_fdi.graph import GRAPH
from gt_fdi.launch import DRAIN_TIMEOUT_S, OUTPUT_SUBSCRIBERS, REACH_TIMEOUT_S
from gt_fdi_ros.diagnostics import SUBSCRIBERS_KEY
from gt_fdi_ros.params import markdown_table
from gt_fdi_ros.topics import DATA_QOS

DOC = (Path(__file__).resolve().parents[2] / "docs" / "interfaces.md").read_text()


def test_parameter_and_message_tables_are_the_generated_ones():
    for name, params in node_params().items():
        assert f"### {name}\n\n{markdown_table(params)}\n" in DOC, \
            f"{name}: parameter table out of date (tests/ros/interfaces_tables.py prints it)"
    for name, table in message_tables().items():
        assert f"### {name}\n\n{table}\n" in DOC, f"{name}: field table out of date"


def test_qos_fault_codes_executables_and_arguments():
    q = DATA_QOS
    assert (q.reliability.name, q.history.name, q.durability.name) == \
        ("RELIABLE", "KEEP_LAST", "VOLATILE")
    assert f"**reliable, keep_last {q.depth}, volatile**" in DOC
    assert f"keep_last {q.depth}** = {q.depth * 0.08:.0f} s of data at 12.5 Hz" in DOC
    assert f"`{SUBSCRIBERS_KEY.format(topic='/gt/measurements')}` = `2`" in DOC
    assert f"`fdi/residuals` and the recorder on `fdi/fault` (one more on each with `--live`,\n" \
        f"the viewer), or after {REACH_TIMEOUT_S:g} s more" in DOC
    assert OUTPUT_SUBSCRIBERS == {"fdi/residuals": 2, "fdi/fault": 1}  # as the doc counts them
    assert f"both outputs, or {DRAIN_TIMEOUT_S:g} s after the simulator's end" in DOC
    from gt_fdi_msgs.msg import FaultIsolation

    for code, label in FAULT_LABELS.items():
        const = next(c for c in dir(FaultIsolation) if c.isupper()
                     and getattr(FaultIsolation, c) == code)
        assert f"| `{const}` | {code} |" in DOC, (const, label)
    for pkg, exes in ament.PACKAGES.items():
        for exe in exes:
            assert f"| `{pkg} {exe}` |" in DOC, (pkg, exe)
    for a in GRAPH.arguments:
        assert f"| `{a.name}` | `{a.default!r}` |" in DOC or \
            f"| `{a.name}` | `{a.default}` |" in DOC, a.name
