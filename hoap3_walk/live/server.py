"""The Foxglove side of `foxglove_bridge`, without ROS: the WebSocket server, its channels, time and status.

The server (Foxglove SDK) speaks the Foxglove WebSocket protocol with capabilities `clientPublish` (CDR
only) and `time`; each served ROS topic is one channel with its ROS 2 schema (`ros2msg`) and message
encoding `cdr` (`hoap3_walk.live.bridge.ChannelSpec`). What the server reports from its own threads
goes to a `ServerEvents` queue. The server's time is the graph's: broadcast at each new value only
(`TimeBroadcast`). The node subscribes ROS topics and feeds the channels.
"""

from __future__ import annotations

import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import Capability

from hoap3_walk.live.bridge import MESSAGE_ENCODING, SCHEMA_ENCODING, ChannelSpec, ServerEvents, TimeBroadcast


class FoxgloveServer:
    """A Foxglove WebSocket server on `address`:`port` (0: any free port), `send_buffer` messages per client.

    A slow client's oldest data is dropped beyond `send_buffer`. RuntimeError when it cannot listen.
    """

    def __init__(self, address: str, port: int, send_buffer: int, listener: ServerEvents) -> None:
        self.context = foxglove.Context()
        self.channels: dict[str, Channel] = {}
        self.time = TimeBroadcast()
        self.server = foxglove.start_server(
            name="hoap3_walk",
            host=address,
            port=port,
            context=self.context,
            server_listener=listener,
            capabilities=[Capability.ClientPublish, Capability.Time],
            supported_encodings=[MESSAGE_ENCODING],
            message_backlog_size=send_buffer,
        )
        self.url = f"ws://{address}:{self.server.port}"

    def advertise(self, spec: ChannelSpec) -> Channel:
        """A channel for `spec`'s topic with its schema, advertised to the clients."""
        channel = Channel(
            spec.topic,
            schema=Schema(name=spec.type, encoding=SCHEMA_ENCODING, data=spec.schema.encode()),
            message_encoding=MESSAGE_ENCODING,
            context=self.context,
        )
        self.channels[spec.topic] = channel
        return channel

    def take_back(self, topic: str) -> None:
        """Close the channel of `topic` (the clients are told), if there is one."""
        channel = self.channels.pop(topic, None)
        if channel is not None:
            channel.close()

    def broadcast_time(self, graph_ns: int) -> None:
        """Tell the clients the graph's time (ns), when it has one and it changed."""
        if self.time.due(graph_ns):
            self.server.broadcast_time(graph_ns)

    def warn(self, text: str) -> None:
        """A warning status to every client."""
        self.server.publish_status(text, foxglove.StatusLevel.Warning)

    def stop(self) -> None:
        """Stop the server (the clients are disconnected)."""
        self.server.stop()
