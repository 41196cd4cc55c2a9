"""foxglove_bridge's core: which topics become channels (with rosbag2's schemas), QoS, client channels."""

from types import SimpleNamespace

import pytest

from hoap3_walk.bag.qos import QosProfile
from hoap3_walk.bag.schema import TF_MESSAGE_DEFINITION, MessageDefinitions
from hoap3_walk.diagnostics import Level
from hoap3_walk.live.bridge import (
    MAX_CLIENT_MESSAGE,
    BridgeClients,
    BridgeTopics,
    ClientAdvertisement,
    ClientChannels,
    ServerEvents,
    Subscribers,
    TimeBroadcast,
    TopicOffer,
    client_message_problem,
    log_time,
    request_qos,
)

RELIABLE = QosProfile()
BEST_EFFORT = QosProfile(reliability="best_effort")
LATCHED = QosProfile(durability="transient_local", depth=1)
DEFINITIONS = MessageDefinitions(extra={"tf2_msgs/msg/TFMessage": TF_MESSAGE_DEFINITION})


def offer(name, type_name="sensor_msgs/msg/JointState", *qos):
    return TopicOffer(name, (type_name,), tuple(qos) or (RELIABLE,))


def test_topics_with_publishers_become_channels_with_the_recorders_schema():
    topics = BridgeTopics(DEFINITIONS)
    changes = topics.update(
        [
            offer("/joint_states"),
            offer("/tf", "tf2_msgs/msg/TFMessage"),
            TopicOffer("/nobody_publishes", ("std_msgs/msg/String",), ()),
        ]
    )
    assert [c.topic for c in changes.added] == ["/joint_states", "/tf"]
    joint = changes.added[0]
    assert joint.type == "sensor_msgs/msg/JointState"
    assert joint.schema == DEFINITIONS.schema("sensor_msgs/msg/JointState")
    assert "MSG: std_msgs/Header" in joint.schema and "MSG: builtin_interfaces/Time" in joint.schema
    assert changes.added[1].schema.startswith(TF_MESSAGE_DEFINITION)
    assert topics.update([offer("/joint_states"), offer("/tf", "tf2_msgs/msg/TFMessage")]).added == []  # nothing new
    gone = topics.update([offer("/joint_states")])
    assert gone.removed == ["/tf"] and set(topics.channels) == {"/joint_states"}


def test_the_subscription_asks_for_what_every_publisher_offers():
    assert request_qos([RELIABLE, RELIABLE]) == (True, False)
    assert request_qos([RELIABLE, BEST_EFFORT]) == (False, False)
    assert request_qos([LATCHED]) == (True, True)
    assert request_qos([LATCHED, RELIABLE]) == (True, False)
    spec = BridgeTopics(DEFINITIONS).update([offer("/robot_description", "std_msgs/msg/String", LATCHED)]).added[0]
    assert (spec.reliable, spec.transient_local) == (True, True)


def test_unservable_topics_are_skipped_once_with_the_reason():
    topics = BridgeTopics(DEFINITIONS, exclude=["/secret"])
    offers = [
        TopicOffer("/two", ("std_msgs/msg/String", "std_msgs/msg/Bool"), (RELIABLE,)),
        offer("/unknown", "no_such_msgs/msg/Thing"),
        offer("/_hidden"),
        offer("/secret"),
    ]
    first = topics.update(offers)
    assert dict(first.skipped).keys() == {"/two", "/unknown"}
    assert "2 types" in dict(first.skipped)["/two"] and "no schema" in dict(first.skipped)["/unknown"]
    assert first.added == [] and topics.update(offers).skipped == []  # said once
    assert [c.topic for c in BridgeTopics(DEFINITIONS, include_hidden=True).update(offers).added] == [
        "/_hidden",
        "/secret",
    ]


def test_a_topic_whose_type_changed_is_advertised_again():
    topics = BridgeTopics(DEFINITIONS)
    topics.update([offer("/status", "diagnostic_msgs/msg/DiagnosticArray")])
    changes = topics.update([offer("/status", "std_msgs/msg/String")])
    assert changes.removed == ["/status"] and [c.type for c in changes.added] == ["std_msgs/msg/String"]


def test_subscribers_count_clients_per_topic():
    subscribers = Subscribers()
    subscribers.subscribe(1, "/tf")
    subscribers.subscribe(2, "/tf")
    subscribers.subscribe(2, "/joint_states")
    subscribers.unsubscribe(1, "/tf")
    assert subscribers.wanted() == {"/tf", "/joint_states"}
    subscribers.unsubscribe(2, "/tf")
    subscribers.unsubscribe(2, "/never")
    assert subscribers.wanted() == {"/joint_states"}


def graph(topic):
    return {"/goal_pose": ["geometry_msgs/msg/PoseStamped"]}.get(topic, [])


def installed(type_name):
    return type_name.startswith(("geometry_msgs/", "std_msgs/"))


def test_client_channels_are_checked_when_advertised():
    channels = ClientChannels(max_per_client=2)
    ok = channels.advertise(1, 5, "/goal_pose", "cdr", "geometry_msgs/PoseStamped", graph, installed)
    assert ok == ClientAdvertisement(1, 5, "/goal_pose", "geometry_msgs/msg/PoseStamped")
    assert channels.target(1, 5) == ok and channels.target(2, 5) is None
    refusals = {
        ("/x", "json", "std_msgs/msg/String"): "encoding 'json' is not supported",
        ("not a topic", "cdr", "std_msgs/msg/String"): "not a valid ROS topic name",
        ("/x", "cdr", "String"): "is not a ROS message type",
        ("/x", "cdr", "no_such_msgs/msg/Thing"): "no_such_msgs/msg/Thing is not installed",
        ("/goal_pose", "cdr", "std_msgs/msg/String"): "the graph has it as geometry_msgs/msg/PoseStamped",
    }
    for (topic, encoding, schema), reason in refusals.items():
        result = channels.advertise(1, 6, topic, encoding, schema, graph, installed)
        assert isinstance(result, str) and reason in result, (topic, result)
    channels.advertise(1, 6, "/cmd_vel", "cdr", "geometry_msgs/msg/Twist", graph, installed)
    assert "2 channels at most" in channels.advertise(1, 7, "/a", "cdr", "std_msgs/msg/String", graph, installed)
    assert channels.topics() == {"/goal_pose": "geometry_msgs/msg/PoseStamped", "/cmd_vel": "geometry_msgs/msg/Twist"}
    assert channels.unadvertise(1, 5) == ok and channels.target(1, 5) is None


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"", "cannot hold a CDR encapsulation header"),
        (b"\x00\x01", "cannot hold"),
        (b'{"x": 1}', "is not plain CDR"),
        (b"\x00\x02\x00\x00", "is not plain CDR"),
        (b"\x00\x01\x00\x00" + b"\x00" * MAX_CLIENT_MESSAGE, "is more than"),
    ],
)
def test_client_message_bytes_are_checked(data, reason):
    assert reason in client_message_problem(data)


def test_plain_cdr_passes_the_byte_check():
    assert client_message_problem(b"\x00\x01\x00\x00\x01\x00\x00\x00") is None
    assert client_message_problem(b"\x00\x00\x00\x00") is None


# -- the clients' side: the server's events, applied in order -------------------------------------------

CDR = b"\x00\x01\x00\x00" + bytes(8)
GOAL = ClientAdvertisement(1, 5, "/goal_pose", "geometry_msgs/msg/PoseStamped")


def client(number: int) -> SimpleNamespace:
    return SimpleNamespace(id=number)


def test_the_servers_reports_are_queued_and_taken_in_order_at_most_a_limit_at_a_time():
    events = ServerEvents()
    events.on_subscribe(client(1), SimpleNamespace(topic="/tf"))
    events.on_client_advertise(
        client(1), SimpleNamespace(id=5, topic="/goal_pose", encoding="cdr", schema_name="geometry_msgs/PoseStamped")
    )
    events.on_message_data(client(1), 5, memoryview(CDR))
    events.on_client_unadvertise(client(1), 5)
    events.on_unsubscribe(client(1), SimpleNamespace(topic="/tf"))
    first = events.take(3)
    assert first == [
        ("subscribe", 1, "/tf"),
        ("advertise", 1, 5, "/goal_pose", "cdr", "geometry_msgs/PoseStamped"),
        ("message", 1, 5, CDR),
    ]
    assert type(first[2][3]) is bytes  # copied out of the server's buffer
    assert events.take(10) == [("unadvertise", 1, 5), ("unsubscribe", 1, "/tf")] and events.take(10) == []


def test_client_events_say_what_to_do_in_their_order():
    clients = BridgeClients()
    out = clients.apply(
        [
            ("subscribe", 1, "/tf"),
            ("advertise", 1, 5, "/goal_pose", "cdr", "geometry_msgs/PoseStamped"),
            ("message", 1, 5, CDR),
            ("message", 1, 5, b"{}"),
            ("message", 2, 5, CDR),
            ("advertise", 1, 6, "/x", "json", "std_msgs/msg/String"),
            ("unadvertise", 1, 5),
        ],
        graph,
        installed,
    )
    assert out.resubscribe and clients.subscribers.wanted() == {"/tf"}
    assert out.actions == [
        ("publisher", GOAL),
        ("message", GOAL, CDR),
        ("refuse", f"client 1's message on /goal_pose refused: {client_message_problem(b'{}')}"),
        ("refuse", "client 2 sent on channel 5, which it did not advertise (or was refused)"),
        ("refuse", "client channel '/x': encoding 'json' is not supported (only cdr)"),
        ("drop", "/goal_pose"),
    ]
    # only advertisements and messages: the subscriptions did not change
    assert not clients.apply(
        [("advertise", 1, 7, "/goal_pose", "cdr", "geometry_msgs/PoseStamped")], graph, installed
    ).resubscribe


def test_a_publisher_is_dropped_only_when_no_client_channel_publishes_on_its_topic():
    clients = BridgeClients()
    both = [("advertise", c, 5, "/goal_pose", "cdr", "geometry_msgs/PoseStamped") for c in (1, 2)]
    assert [kind for kind, _ in clients.apply(both, graph, installed).actions] == ["publisher", "publisher"]
    assert clients.apply([("unadvertise", 1, 5)], graph, installed).actions == []  # client 2 still publishes
    assert clients.apply([("unadvertise", 2, 5)], graph, installed).actions == [("drop", "/goal_pose")]
    assert clients.apply([("unadvertise", 2, 5)], graph, installed).actions == []  # already gone


def test_refusals_are_reported_once_per_period_per_reason_and_the_health_counts_the_subscribed_topics():
    clients = BridgeClients(refusal_period=2.0)
    assert clients.admit("bad", 10.0) and not clients.admit("bad", 11.0) and clients.admit("other", 11.0)
    assert clients.admit("bad", 12.0)
    clients.apply([("subscribe", 1, "/tf"), ("subscribe", 2, "/tf"), ("subscribe", 2, "/clock")], graph, installed)
    health = clients.health("ws://127.0.0.1:8765")
    assert health.level is Level.OK and health.message == "serving ws://127.0.0.1:8765"
    assert health.values == {"topics_subscribed": "2"}


def test_messages_go_out_at_the_graphs_time_and_the_server_time_is_said_once_per_value():
    assert log_time(5_000, 99) == 5_000 and log_time(0, 99) == 99  # before /clock: the wall clock
    broadcast = TimeBroadcast()
    assert not broadcast.due(0)  # the graph has no time yet
    assert broadcast.due(1_000) and not broadcast.due(1_000) and broadcast.due(2_000) and broadcast.last == 2_000
