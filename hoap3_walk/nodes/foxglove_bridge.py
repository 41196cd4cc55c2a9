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
import queue
import sys
import time
from typing import Any

import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import Capability
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from hoap3_walk.bag.schema import MessageDefinitions
from hoap3_walk.diagnostics import Health, Level
from hoap3_walk.live.bridge import (
    BRIDGE_PARAMETERS,
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    BridgeTopics,
    ChannelSpec,
    ClientChannels,
    Subscribers,
    TopicOffer,
    client_message_problem,
)
from hoap3_walk.nodes.diagnostics import publish_diagnostics
from hoap3_walk.nodes.params import declare_all
from hoap3_walk.nodes.qos import message_class, to_core_qos
from hoap3_walk.nodes.run import START_ERRORS, run
from hoap3_walk.throttle import LogThrottle

EVENTS_PER_TICK = 1000


class ServerEvents:
    """The Foxglove server's listener: it only queues what happened, for the node's thread."""

    def __init__(self) -> None:
        self.events: queue.SimpleQueue[tuple[Any, ...]] = queue.SimpleQueue()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        """A client subscribed to a channel."""
        self.events.put(("subscribe", client.id, channel.topic))

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        """A client unsubscribed, disconnected, or the channel was removed."""
        self.events.put(("unsubscribe", client.id, channel.topic))

    def on_client_advertise(self, client: Any, channel: Any) -> None:
        """A client advertised a channel to publish on."""
        self.events.put(("advertise", client.id, channel.id, channel.topic, channel.encoding, channel.schema_name))

    def on_client_unadvertise(self, client: Any, client_channel_id: int) -> None:
        """A client took a channel back (or disconnected)."""
        self.events.put(("unadvertise", client.id, client_channel_id))

    def on_message_data(self, client: Any, client_channel_id: int, data: bytes) -> None:
        """A client sent a message."""
        self.events.put(("message", client.id, client_channel_id, bytes(data)))


class FoxgloveBridge(Node):
    """ROS topics <-> Foxglove WebSocket channels."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        values = declare_all(self, BRIDGE_PARAMETERS)
        self.throttle = LogThrottle(period=2.0)
        self.definitions = MessageDefinitions()  # the installed .msg texts (AMENT_PREFIX_PATH), hoap3_walk_msgs too
        self.topics = BridgeTopics(
            self.definitions,
            include_hidden=values["include_hidden"],
            exclude=[self.resolve_topic_name(t) for t in values["exclude"] or [] if t],
            depth=values["queue_depth"],
        )
        self.subscribers = Subscribers()
        self.client_channels = ClientChannels()
        self.listener = ServerEvents()
        self.context_fg = foxglove.Context()
        self.channels: dict[str, Channel] = {}
        self.ros_subscriptions: dict[str, Any] = {}
        self.ros_publishers: dict[str, Any] = {}
        self.last_time = -1
        self.server = foxglove.start_server(
            name="hoap3_walk",
            host=values["address"],
            port=values["port"],
            context=self.context_fg,
            server_listener=self.listener,
            capabilities=[Capability.ClientPublish, Capability.Time],
            supported_encodings=[MESSAGE_ENCODING],
            message_backlog_size=values["send_buffer"],
        )
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{values['address']}:{self.server.port} "
            "(Foxglove app: Open connection > Foxglove WebSocket)"
        )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(values["discovery_period"], self.discover, clock=steady)
        self.create_timer(0.02, self.on_events, clock=steady)
        self.create_timer(0.05, self.broadcast_time, clock=steady)
        url = f"ws://{values['address']}:{self.server.port}"
        publish_diagnostics(
            self, lambda: Health(Level.OK, f"serving {url}", {"topics_subscribed": str(len(self.subscribers.wanted()))})
        )
        self.discover()

    # --- the graph ----------------------------------------------------------------------------------

    def discover(self) -> None:
        """Advertise the topics that came, take back those that went."""
        offers = []
        for name, types in self.get_topic_names_and_types():
            publishers = self.get_publishers_info_by_topic(name)
            offers.append(TopicOffer(name, tuple(types), tuple(to_core_qos(p.qos_profile) for p in publishers)))
        changes = self.topics.update(offers)
        for name, reason in changes.skipped:
            self.get_logger().warning(f"not serving {name}: {reason}")
        for name in changes.removed:
            self.unsubscribe(name)
            channel = self.channels.pop(name, None)
            if channel is not None:
                channel.close()
        for spec in changes.added:
            self.channels[spec.topic] = Channel(
                spec.topic,
                schema=Schema(name=spec.type, encoding=SCHEMA_ENCODING, data=spec.schema.encode()),
                message_encoding=MESSAGE_ENCODING,
                context=self.context_fg,
            )
        self.sync_subscriptions()

    def sync_subscriptions(self) -> None:
        """ROS subscriptions for exactly the served topics some client wants."""
        wanted = self.subscribers.wanted() & set(self.channels)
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
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=spec.depth,
            reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
        )
        self.ros_subscriptions[spec.topic] = self.create_subscription(
            cls, spec.topic, functools.partial(self.forward, self.channels[spec.topic]), qos, raw=True
        )

    def unsubscribe(self, name: str) -> None:
        """Drop the ROS subscription of a topic no client wants (or that went)."""
        subscription = self.ros_subscriptions.pop(name, None)
        if subscription is not None:
            self.destroy_subscription(subscription)

    def forward(self, channel: Channel, data: bytes) -> None:
        """One ROS message to the channel's subscribers, at the graph's time."""
        now = self.get_clock().now().nanoseconds
        channel.log(data, log_time=now if now > 0 else time.time_ns())

    def broadcast_time(self) -> None:
        """The server's time is the graph's (simulated) time."""
        now = self.get_clock().now().nanoseconds
        if now > 0 and now != self.last_time:
            self.last_time = now
            self.server.broadcast_time(now)

    # --- the clients --------------------------------------------------------------------------------

    def on_events(self) -> None:
        """Apply what the server reported since the last turn."""
        changed = False
        for _ in range(EVENTS_PER_TICK):
            try:
                event = self.listener.events.get_nowait()
            except queue.Empty:
                break
            kind = event[0]
            if kind == "subscribe":
                self.subscribers.subscribe(event[1], event[2])
                changed = True
            elif kind == "unsubscribe":
                self.subscribers.unsubscribe(event[1], event[2])
                changed = True
            elif kind == "advertise":
                self.on_advertise(*event[1:])
            elif kind == "unadvertise":
                self.on_unadvertise(*event[1:])
            elif kind == "message":
                self.on_client_message(*event[1:])
        if changed:
            self.sync_subscriptions()

    def refuse(self, reason: str) -> None:
        """A client's input refused: logged (rate-limited) and told to the clients."""
        if self.throttle.admit(reason, time.monotonic()):
            self.get_logger().warning(reason)
            self.server.publish_status(reason, foxglove.StatusLevel.Warning)

    def on_advertise(self, client: int, channel: int, topic: str, encoding: str, schema_name: str) -> None:
        """A client wants to publish: check it, and have a publisher for its topic."""
        graph = dict(self.get_topic_names_and_types())

        def installed(type_name: str) -> bool:
            try:
                message_class(type_name)
            except (ImportError, AttributeError, ValueError):
                return False
            return True

        result = self.client_channels.advertise(
            client, channel, topic, encoding, schema_name, lambda name: graph.get(name, []), installed
        )
        if isinstance(result, str):
            self.refuse(result)
            return
        if result.topic not in self.ros_publishers:
            self.ros_publishers[result.topic] = self.create_publisher(message_class(result.type), result.topic, 10)
            self.get_logger().info(f"client {client} publishes {result.topic} [{result.type}]")

    def on_unadvertise(self, client: int, channel: int) -> None:
        """Drop the publisher of a topic no client publishes on any more."""
        gone = self.client_channels.unadvertise(client, channel)
        if gone is not None and gone.topic not in self.client_channels.topics():
            publisher = self.ros_publishers.pop(gone.topic, None)
            if publisher is not None:
                self.destroy_publisher(publisher)

    def on_client_message(self, client: int, channel: int, data: bytes) -> None:
        """A client's message: checked, decoded, published."""
        target = self.client_channels.target(client, channel)
        if target is None:
            self.refuse(f"client {client} sent on channel {channel}, which it did not advertise (or was refused)")
            return
        problem = client_message_problem(data)
        message = None
        if problem is None:
            try:
                message = deserialize_message(data, message_class(target.type))
            except Exception as error:  # the middleware's decoder raises several types for bad bytes
                problem = f"does not decode as {target.type}: {error}"
        if message is None:
            self.refuse(f"client {client}'s message on {target.topic} refused: {problem}")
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
