"""foxglove_bridge: the graph's topics over the Foxglove WebSocket protocol (ws://localhost:8765), on the Foxglove SDK.

Every topic with a publisher is advertised as a channel with its ROS 2 schema (`ros2msg`: the `.msg` text
and its dependencies, as rosbag2 writes them) and message encoding `cdr`; while a client subscribes to a
channel the node subscribes the ROS topic raw (the CDR bytes as they came off the wire) with the QoS its
publishers offer, and forwards every message, logged at the graph's simulated time. The server's time
(capability `time`) is the graph's `/clock`, so the Foxglove app's plots and 3D panel follow simulated
time. Clients may publish (capability `clientPublish`, CDR only): the app's goal tool sends
geometry_msgs/PoseStamped on `/goal_pose`, which goal_server walks to; each message is checked (size,
CDR header, decodes as its type) before it is published, and a refused one is reported to the clients.

Parameters: `port` (8765; 0: any free port, logged), `address` (127.0.0.1; 0.0.0.0 to serve other hosts),
`discovery_period` (s between looks at the graph), `include_hidden`, `exclude` (topics never served),
`queue_depth` (per ROS subscription), `send_buffer` (messages buffered per client; the oldest data is
dropped for a slow client). What to serve is `hoap3_walk.live.bridge`'s decision.

The Foxglove server calls back from threads of its own: those calls only queue events, which the node
applies in its executor's thread.
"""

from __future__ import annotations

import functools
import sys
import time
from typing import Any

from foxglove import Channel
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from hoap3_walk.bag.schema import MessageDefinitions
from hoap3_walk.live.bridge import (
    BRIDGE_PARAMETERS,
    BridgeClients,
    BridgeTopics,
    ChannelSpec,
    ClientAdvertisement,
    ServerEvents,
    TopicOffer,
    log_time,
    refused_message,
)
from hoap3_walk.live.server import FoxgloveServer
from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare_all
from hoap3_walk.nodes.qos import is_installed, keep_last_qos, message_class, publisher_offers
from hoap3_walk.nodes.run import START_ERRORS, run

EVENTS_PER_TICK = 1000


class FoxgloveBridge(Node):
    """ROS topics <-> Foxglove WebSocket channels."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        values = declare_all(self, BRIDGE_PARAMETERS)
        self.definitions = MessageDefinitions()  # the installed .msg texts (AMENT_PREFIX_PATH), hoap3_walk_msgs too
        self.topics = BridgeTopics(
            self.definitions,
            include_hidden=values["include_hidden"],
            exclude=[self.resolve_topic_name(t) for t in values["exclude"] or [] if t],
            depth=values["queue_depth"],
        )
        self.client_side = BridgeClients()  # what the clients subscribe to and publish, refusals rate-limited
        self.listener = ServerEvents()
        self.ros_subscriptions: dict[str, Any] = {}
        self.ros_publishers: dict[str, Any] = {}
        self.server = FoxgloveServer(values["address"], values["port"], values["send_buffer"], self.listener)
        self.get_logger().info(
            f"Foxglove WebSocket server on {self.server.url} (Foxglove app: Open connection > Foxglove WebSocket)"
        )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(values["discovery_period"], self.discover, clock=steady)
        self.create_timer(0.02, self.on_events, clock=steady)
        self.create_timer(0.05, self.broadcast_time, clock=steady)
        publish_diagnostics(self, functools.partial(self.client_side.health, self.server.url))
        self.discover()

    # --- the graph ----------------------------------------------------------------------------------

    def discover(self) -> None:
        """Advertise the topics that came, take back those that went."""
        offers = (
            TopicOffer(name, tuple(types), tuple(publisher_offers(self, name)[0]))
            for name, types in self.get_topic_names_and_types()
        )
        changes = self.topics.update(offers)
        for name, reason in changes.skipped:
            self.get_logger().warning(f"not serving {name}: {reason}")
        for name in changes.removed:
            self.unsubscribe(name)
            self.server.take_back(name)
        for spec in changes.added:
            self.server.advertise(spec)
        self.sync_subscriptions()

    def sync_subscriptions(self) -> None:
        """ROS subscriptions for exactly the served topics some client wants."""
        wanted = self.client_side.subscribers.wanted() & set(self.server.channels)
        for name in set(self.ros_subscriptions) - wanted:
            self.unsubscribe(name)
        for name in wanted - set(self.ros_subscriptions):
            self.subscribe(self.topics.channels[name])

    def subscribe(self, spec: ChannelSpec) -> None:
        """Subscribe one topic raw, forwarding every message to its channel."""
        try:
            cls = message_class(spec.type)
        except (ImportError, AttributeError) as error:
            self.get_logger().warning(f"cannot subscribe {spec.topic}: {error}")
            return
        qos = keep_last_qos(spec.depth, spec.reliable, spec.transient_local)
        self.ros_subscriptions[spec.topic] = self.create_subscription(
            cls, spec.topic, functools.partial(self.forward, self.server.channels[spec.topic]), qos, raw=True
        )

    def unsubscribe(self, name: str) -> None:
        """Drop the ROS subscription of a topic no client wants (or that went)."""
        subscription = self.ros_subscriptions.pop(name, None)
        if subscription is not None:
            self.destroy_subscription(subscription)

    def forward(self, channel: Channel, data: bytes) -> None:
        """One ROS message to the channel's subscribers, at the graph's time."""
        channel.log(data, log_time=log_time(self.get_clock().now().nanoseconds, time.time_ns()))

    def broadcast_time(self) -> None:
        """The server's time is the graph's (simulated) time."""
        self.server.broadcast_time(self.get_clock().now().nanoseconds)

    # --- the clients --------------------------------------------------------------------------------

    def on_events(self) -> None:
        """Apply what the server reported since the last turn (see `live.bridge.BridgeClients`)."""

        def graph_types(topic: str) -> list[str]:
            return dict(self.get_topic_names_and_types()).get(topic, [])

        out = self.client_side.apply(self.listener.take(EVENTS_PER_TICK), graph_types, is_installed)
        for kind, *args in out.actions:
            if kind == "publisher":
                self.have_publisher(args[0])
            elif kind == "drop":
                self.drop_publisher(args[0])
            elif kind == "message":
                self.publish_client_message(*args)
            else:
                self.refuse(args[0])
        if out.resubscribe:
            self.sync_subscriptions()

    def refuse(self, reason: str) -> None:
        """A client's input refused: logged (rate-limited) and told to the clients."""
        if self.client_side.admit(reason, time.monotonic()):
            self.get_logger().warning(reason)
            self.server.warn(reason)

    def have_publisher(self, advertisement: ClientAdvertisement) -> None:
        """A publisher for a topic a client advertised, if it has none yet."""
        if advertisement.topic not in self.ros_publishers:
            cls = message_class(advertisement.type)
            self.ros_publishers[advertisement.topic] = self.create_publisher(cls, advertisement.topic, 10)
            self.get_logger().info(
                f"client {advertisement.client} publishes {advertisement.topic} [{advertisement.type}]"
            )

    def drop_publisher(self, topic: str) -> None:
        """Drop the publisher of a topic no client publishes on any more."""
        publisher = self.ros_publishers.pop(topic, None)
        if publisher is not None:
            self.destroy_publisher(publisher)

    def publish_client_message(self, target: ClientAdvertisement, data: bytes) -> None:
        """A client's message (its bytes checked): decoded and published, or refused."""
        try:
            message = deserialize_message(data, message_class(target.type))
        except Exception as error:  # the middleware's decoder raises several types for bad bytes
            self.refuse(refused_message(target.client, target, f"does not decode as {target.type}: {error}"))
            return
        self.ros_publishers[target.topic].publish(message)

    def close(self) -> None:
        """Stop the WebSocket server (the clients are disconnected)."""
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    """Run foxglove_bridge until Ctrl-C or SIGTERM."""
    return run(
        FoxgloveBridge, args, name="foxglove_bridge", finish=FoxgloveBridge.close, errors=(*START_ERRORS, RuntimeError)
    )


if __name__ == "__main__":
    sys.exit(main())
