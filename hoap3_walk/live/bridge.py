"""What `foxglove_bridge` serves: the graph's topics as Foxglove channels, and client channels back into ROS.

Plain Python: the node feeds it what ROS discovery and the Foxglove server report and does what it says.

- `BridgeTopics.update(offers)`: from the graph's topics (name, types, the QoS its publishers offer),
  the channels to advertise, each with its ROS 2 schema (encoding `ros2msg`: the `.msg` text and its
  dependencies, as rosbag2 and the recorder write them, `hoap3_walk.bag.schema`) and raw CDR messages,
  and the channels to take back when a topic's last publisher went. A topic with several types, or a
  type whose definition is not installed, is skipped with the reason, once.
- `Subscribers`: which topics Foxglove clients subscribe to (the node subscribes ROS topics only
  while some client wants them, as foxglove_bridge does); a client that disconnects unsubscribes all.
- `ClientChannels`: what clients advertise to publish (the Foxglove app's goal tool sends
  geometry_msgs/PoseStamped on `/goal_pose`, CDR), checked: CDR encoding only, a ROS message type name,
  a valid topic name, the type the graph already uses on that topic, a bounded number per client.
- `ServerEvents` queues what the Foxglove server reports from its own threads; `BridgeClients` applies
  those events in the node's thread, in their order, and says what to do: sync the ROS subscriptions,
  have or drop a publisher, publish a client's message (its bytes checked), or tell the clients of a
  refusal (rate-limited per reason).
- Time: messages are logged, and the server's time broadcast, at the graph's (simulated) time
  (`log_time`, `TimeBroadcast`).

QoS: a subscription asks for what every publisher offers (reliable only if all are, transient local only if
all are), as rosbag2 and ros2cli do; see `request_qos`.
"""

from __future__ import annotations

import queue
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from hoap3_walk.bag.errors import SchemaError
from hoap3_walk.bag.qos import QosProfile
from hoap3_walk.bag.schema import MessageDefinitions, full_type_name
from hoap3_walk.diagnostics import Health, Level
from hoap3_walk.parameter_spec import ParameterSpec
from hoap3_walk.throttle import LogThrottle

SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
MAX_CLIENT_CHANNELS = 32
MAX_CLIENT_MESSAGE = 1 << 20  # bytes: larger client messages are refused
_TOPIC = re.compile(r"^/?[A-Za-z_~][A-Za-z0-9_]*(/[A-Za-z0-9_]+)*$")


@dataclass(frozen=True)
class TopicOffer:
    """A topic as discovery reports it: name, types, the QoS of each publisher."""

    name: str
    types: tuple[str, ...]
    offered: tuple[QosProfile, ...]


@dataclass(frozen=True)
class ChannelSpec:
    """A Foxglove channel for one ROS topic: its type, full `ros2msg` schema and the QoS to subscribe with."""

    topic: str
    type: str
    schema: str
    reliable: bool
    transient_local: bool
    depth: int


@dataclass
class Changes:
    """What to advertise and take back after a look at the graph; what was skipped and why."""

    added: list[ChannelSpec] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)


def is_hidden(name: str) -> bool:
    """ROS's hidden names: a part starting with `_`."""
    return any(part.startswith("_") for part in name.split("/"))


def request_qos(offered: Iterable[QosProfile]) -> tuple[bool, bool]:
    """(reliable, transient_local) that match every offer: rosbag2's adapt_request_to_offers."""
    offers = list(offered)
    reliable = bool(offers) and all(q.reliability == "reliable" for q in offers)
    latched = bool(offers) and all(q.durability == "transient_local" for q in offers)
    return reliable, latched


class BridgeTopics:
    """The channels to serve, from the graph's topics."""

    def __init__(
        self,
        definitions: MessageDefinitions,
        *,
        include_hidden: bool = False,
        exclude: Iterable[str] = (),
        depth: int = 10,
    ) -> None:
        self.definitions = definitions
        self.include_hidden = include_hidden
        self.exclude = frozenset(exclude)
        self.depth = depth
        self.channels: dict[str, ChannelSpec] = {}
        self._skipped: dict[str, str] = {}

    def update(self, offers: Iterable[TopicOffer]) -> Changes:
        """Compare the graph (topics with at least one publisher) with the channels served."""
        changes = Changes()
        present: set[str] = set()
        for offer in offers:
            if not offer.offered or offer.name in self.exclude or (is_hidden(offer.name) and not self.include_hidden):
                continue
            present.add(offer.name)
            if offer.name in self.channels:
                if self.channels[offer.name].type in offer.types and len(offer.types) == 1:
                    continue
                changes.removed.append(offer.name)  # its type changed: advertise it again
                del self.channels[offer.name]
            spec, reason = self._spec(offer)
            if spec is None:
                if self._skipped.get(offer.name) != reason:
                    self._skipped[offer.name] = reason
                    changes.skipped.append((offer.name, reason))
                continue
            self._skipped.pop(offer.name, None)
            self.channels[offer.name] = spec
            changes.added.append(spec)
        for name in [n for n in self.channels if n not in present]:
            del self.channels[name]
            changes.removed.append(name)
        return changes

    def _spec(self, offer: TopicOffer) -> tuple[ChannelSpec | None, str]:
        if len(offer.types) != 1:
            return None, f"it has {len(offer.types)} types ({', '.join(offer.types)})"
        try:
            type_name = full_type_name(offer.types[0])
            schema = self.definitions.schema(type_name)
        except SchemaError as error:
            return None, f"no schema for its type: {error}"
        reliable, latched = request_qos(offer.offered)
        return ChannelSpec(offer.name, type_name, schema, reliable, latched, self.depth), ""


class Subscribers:
    """Which clients subscribe to which topics."""

    def __init__(self) -> None:
        self._by_topic: dict[str, set[int]] = {}

    def subscribe(self, client: int, topic: str) -> None:
        """A client subscribed to a channel."""
        self._by_topic.setdefault(topic, set()).add(client)

    def unsubscribe(self, client: int, topic: str) -> None:
        """A client unsubscribed (or disconnected, or the channel went)."""
        clients = self._by_topic.get(topic)
        if clients is not None:
            clients.discard(client)
            if not clients:
                del self._by_topic[topic]

    def wanted(self) -> set[str]:
        """The topics some client subscribes to."""
        return set(self._by_topic)


@dataclass(frozen=True)
class ClientAdvertisement:
    """A channel a client advertised to publish on: the ROS topic and type."""

    client: int
    channel: int
    topic: str
    type: str


class ClientChannels:
    """Client channels to publish into the graph, checked when advertised."""

    def __init__(self, max_per_client: int = MAX_CLIENT_CHANNELS) -> None:
        self.max_per_client = max_per_client
        self._channels: dict[tuple[int, int], ClientAdvertisement] = {}

    def advertise(
        self,
        client: int,
        channel: int,
        topic: str,
        encoding: str,
        schema_name: str,
        graph_types: Callable[[str], list[str]],
        installed: Callable[[str], bool],
    ) -> ClientAdvertisement | str:
        """The advertisement, or why it is refused. `graph_types(topic)`: the types the graph has on it."""
        if encoding != MESSAGE_ENCODING:
            return f"client channel {topic!r}: encoding {encoding!r} is not supported (only {MESSAGE_ENCODING})"
        if not _TOPIC.match(topic or ""):
            return f"client channel {topic!r}: not a valid ROS topic name"
        try:
            type_name = full_type_name(schema_name or "")
        except SchemaError:
            return f"client channel {topic!r}: schema {schema_name!r} is not a ROS message type (pkg/msg/Type)"
        if not installed(type_name):
            return f"client channel {topic!r}: message type {type_name} is not installed here"
        others = [t for t in graph_types(topic) if full_type_name(t) != type_name]
        if others:
            return f"client channel {topic!r}: the graph has it as {', '.join(others)}, not {type_name}"
        mine = [key for key in self._channels if key[0] == client]
        if (client, channel) not in self._channels and len(mine) >= self.max_per_client:
            return f"client channel {topic!r}: a client may advertise {self.max_per_client} channels at most"
        advertisement = ClientAdvertisement(client, channel, topic, type_name)
        self._channels[(client, channel)] = advertisement
        return advertisement

    def unadvertise(self, client: int, channel: int) -> ClientAdvertisement | None:
        """The client took the channel back."""
        return self._channels.pop((client, channel), None)

    def target(self, client: int, channel: int) -> ClientAdvertisement | None:
        """Where a client's message on `channel` goes, None if it was never (validly) advertised."""
        return self._channels.get((client, channel))

    def topics(self) -> dict[str, str]:
        """Topic -> type of every advertised client channel (publishers to keep)."""
        return {a.topic: a.type for a in self._channels.values()}


def client_message_problem(data: bytes) -> str | None:
    """Why a client's message bytes are not CDR for ROS 2 (size, encapsulation header), or None."""
    if len(data) > MAX_CLIENT_MESSAGE:
        return f"{len(data)} bytes is more than {MAX_CLIENT_MESSAGE}"
    if len(data) < 4:
        return f"{len(data)} bytes cannot hold a CDR encapsulation header"
    if data[0] != 0 or data[1] not in (0, 1):
        return f"the CDR encapsulation header {data[:4].hex()} is not plain CDR (00 00 or 00 01)"
    return None


REFUSAL_LOG_PERIOD = 2.0  # s (wall) between two reports of one refusal reason


class ServerEvents:
    """The Foxglove server's listener: it only queues what happened, for the node's thread to `take`."""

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

    def take(self, limit: int) -> list[tuple[Any, ...]]:
        """The events queued since the last call, oldest first, at most `limit` (the rest stay for the next)."""
        taken: list[tuple[Any, ...]] = []
        while len(taken) < limit:
            try:
                taken.append(self.events.get_nowait())
            except queue.Empty:
                break
        return taken


@dataclass
class ClientsOut:
    """What a turn of the server's events asks of the node, `actions` in order.

    ("publisher", ClientAdvertisement): have a ROS publisher for its topic and type; ("drop", topic):
    nobody publishes on it any more, drop its publisher; ("message", ClientAdvertisement, data): decode
    the checked CDR bytes as its type and publish them; ("refuse", reason): log it and tell the clients
    (if `BridgeClients.admit` lets it through).
    `resubscribe`: the topics clients subscribe to may have changed.
    """

    actions: list[tuple[Any, ...]] = field(default_factory=list)
    resubscribe: bool = False


class BridgeClients:
    """The Foxglove clients' side of the bridge: what they subscribe to and publish, and what is refused."""

    def __init__(self, max_per_client: int = MAX_CLIENT_CHANNELS, refusal_period: float = REFUSAL_LOG_PERIOD) -> None:
        self.subscribers = Subscribers()
        self.channels = ClientChannels(max_per_client)
        self.throttle = LogThrottle(period=refusal_period)

    def health(self, url: str) -> Health:
        """The bridge's status: serving `url`, with how many topics clients subscribe to."""
        return Health(Level.OK, f"serving {url}", {"topics_subscribed": str(len(self.subscribers.wanted()))})

    def admit(self, reason: str, wall: float) -> bool:
        """Whether to report refusal `reason` at wall time `wall` (s): once per period per reason."""
        return self.throttle.admit(reason, wall)

    def apply(
        self,
        events: Iterable[tuple[Any, ...]],
        graph_types: Callable[[str], list[str]],
        installed: Callable[[str], bool],
    ) -> ClientsOut:
        """Apply `ServerEvents` events in order; see `ClientChannels.advertise` for the two look-ups.

        A refusal is reported only if `admit` lets it through when the node comes to it (with the
        refusals the node makes itself, a message that does not decode, in their order).
        """
        out = ClientsOut()
        for kind, client, *rest in events:
            if kind == "subscribe":
                self.subscribers.subscribe(client, rest[0])
                out.resubscribe = True
            elif kind == "unsubscribe":
                self.subscribers.unsubscribe(client, rest[0])
                out.resubscribe = True
            elif kind == "advertise":
                result = self.channels.advertise(client, *rest, graph_types, installed)
                out.actions.append(("publisher", result) if not isinstance(result, str) else ("refuse", result))
            elif kind == "unadvertise":
                gone = self.channels.unadvertise(client, rest[0])
                if gone is not None and gone.topic not in self.channels.topics():
                    out.actions.append(("drop", gone.topic))
            elif kind == "message":
                self._message(client, rest[0], rest[1], out)
        return out

    def _message(self, client: int, channel: int, data: bytes, out: ClientsOut) -> None:
        target = self.channels.target(client, channel)
        if target is None:
            reason = f"client {client} sent on channel {channel}, which it did not advertise (or was refused)"
            out.actions.append(("refuse", reason))
            return
        problem = client_message_problem(data)
        if problem is not None:
            out.actions.append(("refuse", refused_message(client, target, problem)))
            return
        out.actions.append(("message", target, data))


def refused_message(client: int, target: ClientAdvertisement, problem: str) -> str:
    """The refusal of client `client`'s message on `target`'s topic, for `problem`."""
    return f"client {client}'s message on {target.topic} refused: {problem}"


def log_time(graph_ns: int, wall_ns: int) -> int:
    """The log time (ns) of a forwarded message: the graph's time, or the wall clock before it has one."""
    return graph_ns if graph_ns > 0 else wall_ns


@dataclass
class TimeBroadcast:
    """The server's time follows the graph's: broadcast each new time, none before the graph has one."""

    last: int = -1  # ns

    def due(self, graph_ns: int) -> bool:
        """Whether to broadcast `graph_ns` (ns) now; it then counts as said."""
        if graph_ns > 0 and graph_ns != self.last:
            self.last = graph_ns
            return True
        return False


BRIDGE_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("port", 8765, "TCP port of the WebSocket server (0: any free port)", 0, 65535, True),
    ParameterSpec("address", "127.0.0.1", "address to listen on (0.0.0.0: every interface)", read_only=True),
    ParameterSpec("discovery_period", 1.0, "s (wall) between looks for new topics", 0.1, 30.0, True),
    ParameterSpec("include_hidden", False, "also serve hidden topics (a name part starting with _)", read_only=True),
    ParameterSpec("exclude", None, "topics never served", read_only=True, string_array=True),
    ParameterSpec(
        "queue_depth",
        100,
        "depth of each ROS subscription (messages): 1 s of a 100 Hz topic for a bridge that stalls on a busy machine",
        1,
        1000,
        True,
    ),
    ParameterSpec(
        "send_buffer", 1024, "messages buffered per client; a slow client loses the oldest data", 16, 100000, True
    ),
)
