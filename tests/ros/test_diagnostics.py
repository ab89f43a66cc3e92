"""Component statuses on /diagnostics: each once per period, split into arrays of bounded size
(a fleet site's turbines must not be built and published all in one executor callback)."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from gt_fdi_ros.diagnostics import OK, Diagnostics


def _names(arr: DiagnosticArray) -> list[str]:
    return [s.name for s in arr.status]


def _setup(ros, count: int, per_array: int):
    node = ros.node("many")
    name = node.get_fully_qualified_name()
    seen: list[DiagnosticArray] = []
    ros.node("io").create_subscription(DiagnosticArray, "/diagnostics", seen.append, 50)
    diag = Diagnostics(node, lambda: (OK, "fine", {"k": 1}), period=0.4)

    def source(start: int, stop: int) -> list[DiagnosticStatus]:
        return [DiagnosticStatus(name=f"{name}/c{i}", message="ok") for i in range(start, stop)]

    diag.add_statuses(source, count, per_array)
    mine = lambda: [a for a in seen if any(n.startswith(name) for n in _names(a))]  # noqa: E731
    return name, mine


def test_many_components_go_out_in_arrays_of_at_most_per_array(ros):
    name, mine = _setup(ros, 120, 50)
    assert ros.spin_until(lambda: len(mine()) >= 8, timeout=15)
    arrays = [_names(a) for a in mine()]
    start = next(i for i, a in enumerate(arrays) if a[0] == name)
    period = arrays[start:start + 3]
    assert [len(a) for a in period] == [51, 50, 20]
    assert sum(period, []) == [name] + [f"{name}/c{i}" for i in range(120)]
    assert sum(a.count(name) for a in arrays) <= len(arrays) // 3 + 1  # the node's: once a period


def test_few_components_share_the_nodes_array(ros):
    name, mine = _setup(ros, 3, 50)
    assert ros.spin_until(lambda: len(mine()) >= 2, timeout=10)
    assert all(_names(a) == [name, f"{name}/c0", f"{name}/c1", f"{name}/c2"] for a in mine())


def test_docs_state_the_array_size():
    from pathlib import Path

    from gt_fdi_ros.diagnostics import STATUSES_PER_ARRAY

    root = Path(__file__).resolve().parents[2]
    for doc in ("docs/interfaces.md", "gt_fleet/README.md"):
        assert f"at most {STATUSES_PER_ARRAY}" in (root / doc).read_text(), doc
