"""foxglove_bridge's Foxglove side without ROS: a real server on a free port and a WebSocket client by hand."""

import json
import struct
import threading

import pytest
from conftest import wait_until
from websockets.sync.client import connect

from hoap3_walk.live.bridge import ChannelSpec, ServerEvents
from hoap3_walk.live.server import FoxgloveServer

SUBPROTOCOL = "foxglove.sdk.v1"
SPEC = ChannelSpec("/chatter", "std_msgs/msg/String", "string data\n", True, False, 10)


class Client:
    """Collects the server's JSON messages and binary frames (message data, time) in a thread."""

    def __init__(self, url: str) -> None:
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=20).__enter__()
        self.lock = threading.Lock()
        self.json: list[dict] = []
        self.data: list[tuple[int, int, bytes]] = []  # (subscription id, log time, payload)
        self.times: list[int] = []
        threading.Thread(target=self.read, daemon=True).start()

    def read(self) -> None:
        try:
            for message in self.ws:
                with self.lock:
                    if isinstance(message, str):
                        self.json.append(json.loads(message))
                    elif message[0] == 0x01:
                        subscription, log_time = struct.unpack_from("<IQ", message, 1)
                        self.data.append((subscription, log_time, bytes(message[13:])))
                    elif message[0] == 0x02:
                        self.times.append(struct.unpack_from("<Q", message, 1)[0])
        except Exception:  # closed
            pass

    def ops(self, op: str) -> list[dict]:
        with self.lock:
            return [m for m in self.json if m["op"] == op]


@pytest.fixture
def served():
    events = ServerEvents()
    server = FoxgloveServer("127.0.0.1", 0, 100, events)
    client = Client(server.url)
    yield server, events, client
    client.ws.close()
    server.stop()


def test_the_server_offers_client_publishing_and_time_in_cdr_on_the_port_it_got(served):
    server, _, client = served
    assert server.url == f"ws://127.0.0.1:{server.server.port}" and server.server.port > 0
    assert wait_until(lambda: client.ops("serverInfo"), 10), "no serverInfo"
    info = client.ops("serverInfo")[0]
    assert {"clientPublish", "time"} <= set(info["capabilities"]) and info["supportedEncodings"] == ["cdr"]


def test_a_channel_carries_its_schema_its_subscribers_are_reported_and_it_is_taken_back(served):
    server, events, client = served
    channel = server.advertise(SPEC)
    assert wait_until(lambda: client.ops("advertise"), 10), "the channel was not advertised"
    (advertised,) = client.ops("advertise")[0]["channels"]
    assert (advertised["topic"], advertised["schemaName"], advertised["schema"]) == (
        "/chatter",
        "std_msgs/msg/String",
        "string data\n",
    )
    assert (advertised["encoding"], advertised["schemaEncoding"]) == ("cdr", "ros2msg")
    client.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": advertised["id"]}]}))
    seen: list = []
    assert wait_until(lambda: seen.extend(events.take(10)) or seen, 10), "the subscription was not reported"
    assert seen[0][0] == "subscribe" and seen[0][2] == "/chatter"
    channel.log(b"\x00\x01\x00\x00payload", log_time=1_500)
    assert wait_until(lambda: client.data, 10), "the message did not come"
    assert client.data[0] == (7, 1_500, b"\x00\x01\x00\x00payload")
    server.take_back("/chatter")
    server.take_back("/chatter")  # already gone: nothing to do
    assert wait_until(lambda: client.ops("unadvertise"), 10), "the channel was not taken back"
    assert client.ops("unadvertise")[0]["channelIds"] == [advertised["id"]] and server.channels == {}


def test_the_graphs_time_is_broadcast_once_per_new_value_and_warnings_reach_the_clients(served):
    server, _, client = served
    assert wait_until(lambda: client.ops("serverInfo"), 10)
    for graph_ns in (0, 2_000_000, 2_000_000, 3_000_000):
        server.broadcast_time(graph_ns)
    server.warn("client channel '/x': not a valid ROS topic name")
    assert wait_until(lambda: client.ops("status"), 10), "no status"
    status = client.ops("status")[0]
    assert status["message"] == "client channel '/x': not a valid ROS topic name" and status["level"] == 1
    assert wait_until(lambda: len(client.times) >= 2, 10)
    assert client.times == [2_000_000, 3_000_000]
