"""QoS profiles as rosbag2 stores them: the `offered_qos_profiles` YAML of MCAP channels and metadata.

rosbag2 (Jazzy, metadata version 9; `rosbag2_storage/src/rosbag2_storage/qos.cpp`) writes each profile
as a map with the policies by their rmw names (`keep_last`, `reliable`, `transient_local`, ...) and the
durations as `{sec, nsec}`; an infinite duration is rmw's `{9223372036, 854775807}`. Older bags (version
8 and below) hold the policies as integers; `QosProfile.from_dict` reads both.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from hoap3_walk.bag.errors import CorruptBagError

INFINITE_NS = 2**63 - 1
"""rmw's infinite duration (RMW_DURATION_INFINITE), in ns."""

# Integer values of the rmw enums (rmw/types.h), for version <= 8 metadata.
_HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
_RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
_DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
_LIVELINESS = ("system_default", "automatic", "manual_by_node", "manual_by_topic", "unknown", "best_available")


def _policy(value: Any, names: tuple[str, ...], what: str) -> str:
    if isinstance(value, bool):
        raise ValueError(f"{what}: {value!r} is not a policy")
    if isinstance(value, int):
        if 0 <= value < len(names):
            return names[value]
        raise ValueError(f"{what}: {value} is not one of 0..{len(names) - 1}")
    if isinstance(value, str) and value.lower() in names:
        return value.lower()
    raise ValueError(f"{what}: {value!r} is not one of {', '.join(names)}")


def _duration_to_dict(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _duration_from_dict(value: Any, what: str) -> int:
    if not isinstance(value, Mapping) or not {"sec", "nsec"} <= set(value):
        raise ValueError(f"{what}: expected a map with sec and nsec, got {value!r}")
    sec, nsec = value["sec"], value["nsec"]
    if not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in (sec, nsec)):
        raise ValueError(f"{what}: sec and nsec must be non-negative integers, got {value!r}")
    return min(sec * 1_000_000_000 + nsec, INFINITE_NS)


@dataclass(frozen=True)
class QosProfile:
    """One QoS profile. Durations in ns (`INFINITE_NS` = infinite); policies by their rmw names."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        _policy(self.history, _HISTORY, "history")
        _policy(self.reliability, _RELIABILITY, "reliability")
        _policy(self.durability, _DURABILITY, "durability")
        _policy(self.liveliness, _LIVELINESS, "liveliness")
        if self.depth < 0:
            raise ValueError(f"depth: {self.depth} is negative")
        for name in ("deadline_ns", "lifespan_ns", "liveliness_lease_duration_ns"):
            if not 0 <= getattr(self, name) <= INFINITE_NS:
                raise ValueError(f"{name}: {getattr(self, name)} out of 0..2^63-1")

    def to_dict(self) -> dict[str, Any]:
        """The map rosbag2 writes, keys in its order."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration_to_dict(self.deadline_ns),
            "lifespan": _duration_to_dict(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration_to_dict(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_dict(cls, value: Mapping[str, Any]) -> QosProfile:
        """Read one rosbag2 QoS map (string or integer policies); ValueError names the bad field."""
        if not isinstance(value, Mapping):
            raise ValueError(f"expected a map, got {value!r}")
        missing = {
            "history",
            "depth",
            "reliability",
            "durability",
            "deadline",
            "lifespan",
            "liveliness",
            "liveliness_lease_duration",
        } - set(value)
        if missing:
            raise ValueError(f"missing {', '.join(sorted(missing))}")
        depth = value["depth"]
        if not isinstance(depth, int) or isinstance(depth, bool) or depth < 0:
            raise ValueError(f"depth: {depth!r} is not a non-negative integer")
        avoid = value.get("avoid_ros_namespace_conventions", False)
        if not isinstance(avoid, bool):
            raise ValueError(f"avoid_ros_namespace_conventions: {avoid!r} is not a boolean")
        return cls(
            history=_policy(value["history"], _HISTORY, "history"),
            depth=depth,
            reliability=_policy(value["reliability"], _RELIABILITY, "reliability"),
            durability=_policy(value["durability"], _DURABILITY, "durability"),
            deadline_ns=_duration_from_dict(value["deadline"], "deadline"),
            lifespan_ns=_duration_from_dict(value["lifespan"], "lifespan"),
            liveliness=_policy(value["liveliness"], _LIVELINESS, "liveliness"),
            liveliness_lease_duration_ns=_duration_from_dict(
                value["liveliness_lease_duration"], "liveliness_lease_duration"
            ),
            avoid_ros_namespace_conventions=avoid,
        )


TF_QOS = QosProfile(depth=100)
"""`/tf`: reliable, volatile, depth 100 (tf2_ros' TransformBroadcaster)."""
TF_STATIC_QOS = QosProfile(depth=1, durability="transient_local")
"""`/tf_static`: reliable, transient local, depth 1 (tf2_ros' StaticTransformBroadcaster)."""


def dump_qos_profiles(profiles: Sequence[QosProfile]) -> str:
    """The `offered_qos_profiles` text of an MCAP channel: a YAML block list, like yaml-cpp's Dump."""
    if not profiles:
        return ""
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_qos_profiles(
    text: str | Sequence[Mapping[str, Any]], where: str = "offered_qos_profiles"
) -> list[QosProfile]:
    """Parse `offered_qos_profiles` (YAML text or an already loaded list); CorruptBagError if malformed."""
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            items = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise CorruptBagError(f"{where}: not valid YAML: {error}") from error
    else:
        items = text
    if items is None:
        return []
    if not isinstance(items, list):
        raise CorruptBagError(f"{where}: expected a list of QoS profiles, got {type(items).__name__}")
    profiles = []
    for index, item in enumerate(items):
        try:
            profiles.append(QosProfile.from_dict(item))
        except ValueError as error:
            raise CorruptBagError(f"{where}[{index}]: {error}") from error
    return profiles


def replay_offer(recorded: Sequence[QosProfile]) -> QosProfile:
    """The QoS to publish a recorded topic with: rosbag2's `adapt_offer_to_recorded_offers`.

    The recorded publishers' common reliability and durability; reliable and volatile when they differ
    (or none was recorded). History keep-last, as deep as the deepest recorded keep-last depth, or 100
    (volatile) / 1 (transient local) when the recording does not know one ("unknown", keep-all, 0).
    """
    first = recorded[0] if recorded else None
    same = first is not None and all(
        (q.reliability, q.durability) == (first.reliability, first.durability) for q in recorded
    )
    reliable = not same or first is None or first.reliability != "best_effort"
    latched = same and first is not None and first.durability == "transient_local"
    depths = [q.depth for q in recorded if q.history == "keep_last" and q.depth > 0]
    depth = max(depths) if depths else (1 if latched else 100)
    return QosProfile(
        history="keep_last",
        depth=depth,
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
    )
