"""QoS profiles in the YAML form rosbag2 (Jazzy, metadata version 9) stores them.

MCAP channel metadata ``offered_qos_profiles`` holds a YAML *string* with a list of profiles;
policies are lower-case names (``keep_last``, ``reliable``, ``transient_local``,
``automatic``...), durations are ``{sec, nsec}`` maps, and an unset duration is ROS'
"infinite" (``sec: 9223372036, nsec: 854775807``). Older bags (version <= 8) use the rmw
enum integers instead of names; :func:`parse_qos_yaml` accepts both.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

__all__ = [
    "INFINITE",
    "qos_profile",
    "render_qos_yaml",
    "parse_qos_yaml",
    "normalize_qos",
]

#: ``RMW_DURATION_INFINITE`` as rosbag2 writes it.
INFINITE: dict[str, int] = {"sec": 9223372036, "nsec": 854775807}

# rmw enum values (rmw/types.h) -> names used from metadata version 9 on.
_POLICIES: dict[str, tuple[str, ...]] = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": (
        "system_default", "transient_local", "volatile", "unknown", "best_available",
    ),
    "liveliness": (
        "system_default", "automatic", "deprecated", "manual_by_topic", "unknown",
        "best_available",
    ),
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
_KEYS = (
    "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
    "liveliness_lease_duration", "avoid_ros_namespace_conventions",
)


def _policy(key: str, value: Any) -> str:
    names = _POLICIES[key]
    if isinstance(value, bool):
        raise ValueError(f"QoS {key}: {value!r} is not a policy")
    if isinstance(value, int):
        if not 0 <= value < len(names):
            raise ValueError(f"QoS {key}: rmw enum value {value} out of range")
        return names[value]
    name = str(getattr(value, "name", value)).lower()  # also accepts rclpy enum members
    if name not in names:
        raise ValueError(f"QoS {key}: {value!r} is not one of {', '.join(names)}")
    return name


def _duration(key: str, value: Any) -> dict[str, int]:
    if value is None:
        return dict(INFINITE)
    if isinstance(value, Mapping):
        try:
            sec, nsec = int(value["sec"]), int(value["nsec"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"QoS {key}: expected {{sec, nsec}}, got {value!r}") from None
    elif isinstance(value, int) and not isinstance(value, bool):
        sec, nsec = divmod(value, 1_000_000_000)  # nanoseconds
    elif hasattr(value, "nanoseconds"):  # rclpy.duration.Duration, duck-typed
        sec, nsec = divmod(int(value.nanoseconds), 1_000_000_000)
    else:
        raise ValueError(f"QoS {key}: expected {{sec, nsec}} or int nanoseconds, got {value!r}")
    if sec < 0 or not 0 <= nsec < 2**32:
        raise ValueError(f"QoS {key}: invalid duration sec={sec} nsec={nsec}")
    return {"sec": sec, "nsec": nsec}


def qos_profile(
    history: str | int = "keep_last",
    depth: int = 10,
    reliability: str | int = "reliable",
    durability: str | int = "volatile",
    deadline: Mapping[str, int] | int | None = None,
    lifespan: Mapping[str, int] | int | None = None,
    liveliness: str | int = "automatic",
    liveliness_lease_duration: Mapping[str, int] | int | None = None,
    avoid_ros_namespace_conventions: bool = False,
) -> dict[str, Any]:
    """One QoS description, validated and normalised (durations: ``{sec, nsec}`` or int ns,
    ``None`` = infinite). Defaults match rclpy's default publisher profile."""
    return normalize_qos(
        {
            "history": history,
            "depth": depth,
            "reliability": reliability,
            "durability": durability,
            "deadline": deadline,
            "lifespan": lifespan,
            "liveliness": liveliness,
            "liveliness_lease_duration": liveliness_lease_duration,
            "avoid_ros_namespace_conventions": avoid_ros_namespace_conventions,
        }
    )


def normalize_qos(profile: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a QoS description dict and return it in canonical (version 9) form.

    Missing keys take :func:`qos_profile` defaults; unknown keys raise ``ValueError``.
    """
    unknown = set(profile) - set(_KEYS)
    if unknown:
        raise ValueError(f"unknown QoS keys: {', '.join(sorted(unknown))}")
    defaults: dict[str, Any] = {
        "history": "keep_last", "depth": 10, "reliability": "reliable",
        "durability": "volatile", "liveliness": "automatic",
        "avoid_ros_namespace_conventions": False,
    }
    merged = {**defaults, **profile}
    depth = merged["depth"]
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise ValueError(f"QoS depth: expected a non-negative int, got {depth!r}")
    out: dict[str, Any] = {}
    for key in _KEYS:
        if key in _POLICIES:
            out[key] = _policy(key, merged[key])
        elif key in _DURATIONS:
            out[key] = _duration(key, merged.get(key))
        elif key == "depth":
            out[key] = depth
        else:
            out[key] = bool(merged[key])
    return out


def render_qos_yaml(profiles: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> str:
    """YAML text of a list of QoS profiles, laid out as rosbag2 (yaml-cpp) writes it.

    Accepts one profile dict or a sequence of them; an empty sequence gives ``[]``.
    """
    items = [profiles] if isinstance(profiles, Mapping) else list(profiles)
    if not items:
        return "[]"
    lines: list[str] = []
    for raw in items:
        profile = normalize_qos(raw)
        first = True
        for key in _KEYS:
            lead = "- " if first else "  "
            first = False
            value = profile[key]
            if key in _DURATIONS:
                lines.append(f"{lead}{key}:")
                lines.append(f"    sec: {value['sec']}")
                lines.append(f"    nsec: {value['nsec']}")
            elif isinstance(value, bool):
                lines.append(f"{lead}{key}: {'true' if value else 'false'}")
            else:
                lines.append(f"{lead}{key}: {value}")
    return "\n".join(lines)


def parse_qos_yaml(text: str) -> list[dict[str, Any]]:
    """Parse an ``offered_qos_profiles`` YAML string (version 9 names or older integers).

    Returns canonical profile dicts; an empty string gives ``[]``. Raises ``ValueError``.
    """
    if not text or not text.strip():
        return []
    import yaml  # PyYAML; only needed when QoS text is parsed

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(f"offered_qos_profiles is not valid YAML: {err}") from None
    if data is None:
        return []
    if not isinstance(data, list) or not all(isinstance(p, Mapping) for p in data):
        raise ValueError("offered_qos_profiles is not a YAML list of maps")
    return [normalize_qos(p) for p in data]
