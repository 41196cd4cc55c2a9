"""The latest robot sensor messages for a node that reads them seldom: kept as bytes, decoded on demand.

The interpolator reads the sensors once per posture taken from its queue (for the §VI data log), while
robot_sim publishes them at up to 1 kHz. Deserializing every message would cost most of that process's
time, so the subscriptions are raw: each keeps the last bytes, and `read` decodes and checks only those
that came since the last call.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState

from hoap3_walk.interfaces import convert
from hoap3_walk.model.joints import NUM_JOINTS, angles_to_encoder
from hoap3_walk.nodes.convert import seconds
from hoap3_walk_msgs.msg import FootPressure

NUM_FSR = 8
TOPICS = {"joint_states": JointState, "imu/data_raw": Imu, "foot_pressure": FootPressure}


class LatestSensors:
    """joint_states, imu/data_raw and foot_pressure as their latest checked values (NaN until received).

    `refuse(topic, reason)` is told of a message that cannot be read; `on_joint_states(angles, stamp)` of
    every joint measurement read (rad in device order, s), and while `eager()` is true each one is read
    as it comes (the interpolator's start waits for them).
    """

    def __init__(
        self,
        node: Node,
        refuse: Callable[[str, str], None],
        on_joint_states: Callable[[np.ndarray, float], None],
        eager: Callable[[], bool],
    ) -> None:
        self.refuse = refuse
        self.on_joint_states = on_joint_states
        self.eager = eager
        self.fsr = np.full(NUM_FSR, math.nan)  # N, l then r: front outer, front inner, back outer, back inner
        self.accel = np.full(3, math.nan)  # m/s^2
        self.gyro = np.full(3, math.nan)  # rad/s
        self.encoder = np.full(NUM_JOINTS, math.nan)  # encoder counts of the measured joints
        self.raw: dict[str, bytes | None] = dict.fromkeys(TOPICS)
        self.decoded: dict[str, bytes | None] = dict.fromkeys(TOPICS)
        # Best effort (the sensor data QoS) matches any publisher, so these need no QoS event handlers,
        # which would cost every turn of the executor.
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        for topic, msg_type in TOPICS.items():
            # joint_states may be wanted at once; the others only keep their bytes, by a C-level call per message
            keep = (
                self.on_raw_joint_states if topic == "joint_states" else functools.partial(self.raw.__setitem__, topic)
            )
            node.create_subscription(
                msg_type,
                topic,
                keep,
                qos_profile_sensor_data,
                raw=True,
                event_callbacks=quiet,
            )

    def on_raw_joint_states(self, data: bytes) -> None:
        """Keep the latest joint_states bytes; while `eager()` they are read at once."""
        self.raw["joint_states"] = data
        if self.eager():
            self.read()

    def read(self) -> None:
        """Deserialize and check the messages that came since the last call."""
        for topic, msg_type in TOPICS.items():
            data = self.raw[topic]
            if data is None or data is self.decoded[topic]:
                continue
            self.decoded[topic] = data
            try:
                msg = deserialize_message(data, msg_type)
            except Exception as error:  # the bytes are outside input: never let them end the node
                self.refuse(topic, f"cannot deserialize: {error}")
                continue
            try:
                if topic == "joint_states":
                    angles = convert.joint_angles_of(msg)
                elif topic == "imu/data_raw":
                    self.accel, self.gyro = convert.imu_of(msg)
                else:
                    self.fsr = convert.foot_pressure_of(msg)
            except ValueError as error:
                self.refuse(topic, str(error))
                continue
            if topic == "joint_states":
                self.encoder = angles_to_encoder(angles)
                self.on_joint_states(angles, seconds(msg.header.stamp))
