"""Message-definition assembly (rosbag2 ``ros2msg`` form) and QoS YAML of the bag core."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from gt_fdi.bag import (
    INFINITE,
    DefinitionNotFoundError,
    parse_qos_yaml,
    qos_profile,
    render_qos_yaml,
    resolve_definition,
)
from gt_fdi.bag.msgdef import msg_dependencies

SEP = "=" * 80

TIME_MSG = "# Time since epoch\nint32 sec\nuint32 nanosec\n"
HEADER_MSG = "# Standard metadata\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
FAULT_TRUTH_MSG = (
    "uint8 NONE=0\nuint8 THERMOCOUPLE_DRIFT=2\n"
    "std_msgs/Header header\nuint64 sample\nuint8 fault\nfloat64 size  # [-]\n"
)
RESIDUALS_MSG = (
    "# Residuals of the predictor bank, order qoc, toc, pocc, pccb\n"
    "std_msgs/Header header\n"
    "uint64 sample  # index since the start of the run\n"
    "float64[4] residual\nfloat64[4] lower\nfloat64[4] upper\nbool[4] alarm\n"
    "bool fault_detected\nbool ready\n"
    "FaultTruth[] truth  # same-package reference, for the dependency test\n"
)


def make_share(root: Path, extra: dict[str, str] | None = None) -> Path:
    """A fake install prefix: ``root/share/<pkg>/msg/<Type>.msg``."""
    files = {
        "builtin_interfaces/Time": TIME_MSG,
        "std_msgs/Header": HEADER_MSG,
        "gt_fdi_msgs/FaultTruth": FAULT_TRUTH_MSG,
        "gt_fdi_msgs/Residuals": RESIDUALS_MSG,
        **(extra or {}),
    }
    for name, text in files.items():
        pkg, typ = name.split("/")
        path = root / "share" / pkg / "msg" / f"{typ}.msg"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_definition_appends_dependencies_in_rosbag2_form(tmp_path: Path) -> None:
    prefix = make_share(tmp_path)
    text = resolve_definition("gt_fdi_msgs/msg/Residuals", [prefix])
    # Top level first, then each dependency once: sorted names, depth first, as rosbag2 does.
    expected = (
        RESIDUALS_MSG
        + f"\n{SEP}\nMSG: gt_fdi_msgs/FaultTruth\n" + FAULT_TRUTH_MSG
        + f"\n{SEP}\nMSG: std_msgs/Header\n" + HEADER_MSG
        + f"\n{SEP}\nMSG: builtin_interfaces/Time\n" + TIME_MSG
    )
    assert text == expected
    assert text.count("MSG: std_msgs/Header") == 1  # reached twice, written once


def test_definition_accepts_short_type_name_and_ament_prefix_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    prefix = make_share(tmp_path / "ws")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path / 'missing'}:{prefix}")
    assert resolve_definition("std_msgs/Header") == resolve_definition(
        "std_msgs/msg/Header", [prefix]
    )
    assert resolve_definition("builtin_interfaces/msg/Time") == TIME_MSG


def test_bare_header_falls_back_to_std_msgs(tmp_path: Path) -> None:
    prefix = make_share(tmp_path, {"legacy_msgs/Stamped": "Header header\nfloat64 value\n"})
    text = resolve_definition("legacy_msgs/msg/Stamped", [prefix])
    assert f"\n{SEP}\nMSG: std_msgs/Header\n{HEADER_MSG}" in text


def test_dependencies_sorted_by_full_name_like_rosbag2(tmp_path: Path) -> None:
    prefix = make_share(tmp_path, {
        "zz_msgs/Thing": "Alpha a\nbuiltin_interfaces/Time t\n",
        "zz_msgs/Alpha": "float64 x\n",
    })
    text = resolve_definition("zz_msgs/msg/Thing", [prefix])
    # 'builtin_interfaces/Time' < 'zz_msgs/Alpha' although 'Alpha' < 'builtin...' as written.
    assert text.index("MSG: builtin_interfaces/Time") < text.index("MSG: zz_msgs/Alpha")


def test_missing_dependency_names_type_and_prefixes(tmp_path: Path) -> None:
    prefix = make_share(tmp_path, {"pkg_a/Broken": "pkg_b/Missing thing\n"})
    with pytest.raises(DefinitionNotFoundError) as info:
        resolve_definition("pkg_a/msg/Broken", [prefix])
    message = str(info.value)
    assert "pkg_b/Missing" in message and "pkg_a/msg/Broken" in message
    assert str(prefix) in message
    with pytest.raises(DefinitionNotFoundError, match="gt_fdi_msgs/msg/Nope"):
        resolve_definition("gt_fdi_msgs/msg/Nope", [prefix])
    with pytest.raises(ValueError, match="invalid ROS type name"):
        resolve_definition("not a type", [prefix])


def test_dependency_parser_skips_primitives_comments_and_bounded_strings() -> None:
    text = (
        "# geometry_msgs/Point in a comment\n"
        "int32[] values\nstring<=10 name\nfloat64[<=3] bounded\n"
        "  geometry_msgs/Point[2] points\nPose pose  # same package\nuint8 X=3\n"
        "wstring w\n"
    )
    assert msg_dependencies(text) == ["Pose", "geometry_msgs/Point"]


# ------------------------------------------------------------------------------ QoS


def test_qos_yaml_has_rosbag2_v9_layout_and_round_trips() -> None:
    text = render_qos_yaml(
        qos_profile(depth=50, durability="transient_local", deadline=1_500_000_000)
    )
    assert text.startswith("- history: keep_last\n  depth: 50\n  reliability: reliable\n")
    assert "  deadline:\n    sec: 1\n    nsec: 500000000\n" in text
    assert text.endswith("avoid_ros_namespace_conventions: false")
    data = yaml.safe_load(text)
    assert isinstance(data, list) and len(data) == 1
    assert list(data[0]) == [
        "history", "depth", "reliability", "durability", "deadline", "lifespan",
        "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
    ]
    assert data[0]["lifespan"] == INFINITE
    assert parse_qos_yaml(text) == data


def test_qos_accepts_rmw_integers_and_rejects_nonsense() -> None:
    # Metadata version <= 8 stored rmw enum integers.
    old = yaml.safe_dump([{**qos_profile(), "history": 1, "reliability": 2,
                           "durability": 1, "liveliness": 1}])
    (profile,) = parse_qos_yaml(old)
    assert (profile["reliability"], profile["durability"]) == ("best_effort", "transient_local")
    assert render_qos_yaml([]) == "[]" and parse_qos_yaml("[]") == []
    with pytest.raises(ValueError, match="reliability"):
        qos_profile(reliability="sometimes")
    with pytest.raises(ValueError, match="unknown QoS keys"):
        render_qos_yaml({"colour": "red"})
    with pytest.raises(ValueError, match="depth"):
        qos_profile(depth=-1)


def test_rosbags_parses_our_qos_yaml() -> None:
    from rosbags.rosbag2.metadata import parse_qos

    (qos,) = parse_qos(render_qos_yaml(qos_profile(depth=7, reliability="best_effort")))
    assert qos.depth == 7
    assert qos.reliability.name == "BEST_EFFORT"
    assert (qos.deadline.sec, qos.deadline.nsec) == (INFINITE["sec"], INFINITE["nsec"])
