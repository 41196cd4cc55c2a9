"""QoS profiles the nodes share, and the conversions between rclpy's QoS and the recorded (rosbag2) form."""

from __future__ import annotations

import importlib
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hoap3_walk.bag.qos import QosProfile as RecordedQos
from hoap3_walk.bag.qos import replay_offer
from hoap3_walk.bag.schema import split_type_name

# A state that a late subscriber must still get: the last message is kept for it (transient local).
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def keep_last_qos(depth: int, reliable: bool, latched: bool) -> QoSProfile:
    """A keep-last profile `depth` deep: reliable or best effort, transient local or volatile."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def to_core_qos(profile: QoSProfile) -> RecordedQos:
    """The rosbag2 form of an rclpy QoS profile (as discovery reports a publisher's offer)."""
    return RecordedQos(
        history=profile.history.name.lower(),
        depth=profile.depth,
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=profile.deadline.nanoseconds,
        lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )


def publisher_offers(node: Node, topic: str) -> tuple[list[RecordedQos], str]:
    """What the publishers of `topic` offer (rosbag2's QoS form) and the type hash of the first ("": none)."""
    publishers = node.get_publishers_info_by_topic(topic)
    type_hash = str(publishers[0].topic_type_hash) if publishers else ""
    return [to_core_qos(p.qos_profile) for p in publishers], type_hash


def request_qos(offered: list[RecordedQos], depth: int) -> QoSProfile:
    """The subscription QoS that matches every offer: rosbag2's `adapt_request_to_offers`, deeper queue."""
    reliable = bool(offered) and all(q.reliability == "reliable" for q in offered)
    latched = bool(offered) and all(q.durability == "transient_local" for q in offered)
    return keep_last_qos(depth, reliable, latched)


def message_class(type_name: str) -> Any:
    """The Python class of "pkg/msg/Type"; ImportError/AttributeError if it is not installed."""
    package, base = split_type_name(type_name)
    return getattr(importlib.import_module(f"{package}.msg"), base)


def is_installed(type_name: str) -> bool:
    """Whether the message class of "pkg/msg/Type" can be imported here (`message_class`)."""
    try:
        message_class(type_name)
    except (ImportError, AttributeError, ValueError):
        return False
    return True


def offer_qos(recorded: tuple[RecordedQos, ...]) -> QoSProfile:
    """The QoS to publish a recorded topic with (`hoap3_walk.bag.qos.replay_offer`)."""
    offer = replay_offer(recorded)
    return keep_last_qos(offer.depth, offer.reliability == "reliable", offer.durability == "transient_local")
