"""The generated tables of docs/interfaces.md: node parameters and message fields.

``./gt run python tests/ros/interfaces_tables.py`` prints them; ``test_interfaces_doc.py``
checks that the document holds them unchanged.
"""

from __future__ import annotations

from pathlib import Path

from rosidl_adapter.parser import parse_message_string

ROOT = Path(__file__).resolve().parents[2]


def node_params() -> dict[str, dict]:
    from fdi_classifier_node.node import PARAMS as CLASSIFIER
    from fdi_residual_node.node import PARAMS as RESIDUAL
    from gt_fdi_ros.managed import AUTO_ACTIVATE
    from gt_fleet.fdi_node import PARAMS as FLEET_FDI
    from gt_fleet.sim_node import PARAMS as FLEET_SIM
    from gt_sim_node.node import PARAMS as SIM

    return {"gt_sim_node": SIM, "fdi_residual_node": {**RESIDUAL, "auto_activate": AUTO_ACTIVATE},
            "fdi_classifier_node": {**CLASSIFIER, "auto_activate": AUTO_ACTIVATE},
            "fleet_sim_node": FLEET_SIM,
            "fleet_fdi_node": {**FLEET_FDI, "auto_activate": AUTO_ACTIVATE}}


def message_table(path: Path) -> str:
    spec = parse_message_string("gt_fdi_msgs", path.stem, path.read_text())
    rows = ["| field | type | unit | meaning |", "|---|---|---|---|"]
    for f in spec.fields:
        rows.append(f"| `{f.name}` | `{f.type}` | {f.annotations.get('unit', '—')} | "
                    f"{' '.join(f.annotations.get('comment', []))} |")
    return "\n".join(rows)


def message_tables() -> dict[str, str]:
    return {f.stem: message_table(f) for f in sorted((ROOT / "msgs" / "msg").glob("*.msg"))}


if __name__ == "__main__":
    from gt_fdi_ros.params import markdown_table

    for name, params in node_params().items():
        print(f"### {name}\n\n{markdown_table(params)}\n")
    for name, table in message_tables().items():
        print(f"### {name}\n\n{table}\n")
