"""Core bag package: schemas, QoS YAML, CDR/TF, writer/reader round trip, bad files. No DDS."""

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from hoap3_walk.bag.errors import (
    BagNotFoundError,
    BagWriteError,
    CorruptBagError,
    NotMcapError,
    SchemaError,
    TruncatedBagError,
)
from hoap3_walk.bag.qos import TF_STATIC_QOS, QosProfile, dump_qos_profiles, parse_qos_profiles, replay_offer
from hoap3_walk.bag.reader import BagReader
from hoap3_walk.bag.schema import (
    SEPARATOR,
    TF_MESSAGE_DEFINITION,
    MessageDefinitions,
    dependencies,
    split_type_name,
)
from hoap3_walk.bag.tf import (
    TF_TYPE,
    TfGenerator,
    Transform,
    decode_tf_message,
    encode_tf_message,
    quaternion_from_matrix,
)
from hoap3_walk.bag.writer import BagWriter
from hoap3_walk.diagnostics import Level

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def definitions() -> MessageDefinitions:
    return MessageDefinitions(extra={TF_TYPE: TF_MESSAGE_DEFINITION})


def cdr(msgtype: str, **fields) -> bytes:
    """Exact CDR bytes of a message, serialised by rosbags (independent of our encoder)."""
    cls = TYPESTORE.types[msgtype]
    return bytes(TYPESTORE.serialize_cdr(cls(**fields), msgtype))


def string_msg(text: str) -> bytes:
    return cdr("std_msgs/msg/String", data=text)


def stamp(sec: int, nanosec: int = 0):
    return TYPESTORE.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def joint_state_msg(i: int) -> bytes:
    header = TYPESTORE.types["std_msgs/msg/Header"](stamp=stamp(i), frame_id="")
    return cdr(
        "sensor_msgs/msg/JointState",
        header=header,
        name=["a", "b"],
        position=np.array([0.1 * i, -0.2 * i]),
        velocity=np.array([], dtype=float),
        effort=np.array([], dtype=float),
    )


# -- schemas ---------------------------------------------------------------------------------------


def test_dependencies_understand_arrays_bounds_constants_comments_and_same_package():
    text = """# comment with Fake/Type words
int32 CONSTANT=3
string<=8 bounded
string<=8[<=4] bounded_list
Point[] points  # same package
geometry_msgs/msg/Pose[3] poses
std_msgs/Header header
float64[<=9] small
builtin_interfaces/Time stamp
"""
    assert dependencies(text, "geometry_msgs") == [
        "builtin_interfaces/Time",
        "geometry_msgs/Point",
        "geometry_msgs/Pose",
        "std_msgs/Header",
    ]


def test_dependencies_reject_a_line_that_is_not_a_field():
    with pytest.raises(SchemaError, match="line 2"):
        dependencies("int32 a\n%%% b\n", "pkg")


def test_schema_is_msg_text_then_each_dependency_once_depth_first():
    defs = definitions()
    schema = defs.schema("geometry_msgs/msg/PoseStamped")
    blocks = schema.split(f"\n{SEPARATOR}\n")
    assert blocks[0] == defs.text("geometry_msgs/PoseStamped")
    names = [b.split("\n", 1)[0] for b in blocks[1:]]
    # PoseStamped: Header, Pose (sorted: geometry_msgs/Pose < std_msgs/Header); Pose: Point, Quaternion.
    assert names == [
        "MSG: geometry_msgs/Pose",
        "MSG: geometry_msgs/Point",
        "MSG: geometry_msgs/Quaternion",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    for block in blocks[1:]:
        header, body = block.split("\n", 1)
        assert body == defs.text(header.removeprefix("MSG: "))


def test_schema_of_tf_message_uses_the_written_definition_and_parses_in_rosbags():
    from rosbags.typesys import get_types_from_msg

    schema = definitions().schema(TF_TYPE)
    assert schema.startswith("geometry_msgs/TransformStamped[] transforms\n")
    types = get_types_from_msg(schema, TF_TYPE)
    assert TF_TYPE in types and "geometry_msgs/msg/TransformStamped" in types


def test_schema_errors_name_the_type():
    with pytest.raises(SchemaError, match="nope_msgs/Thing"):
        definitions().schema("nope_msgs/msg/Thing")
    with pytest.raises(SchemaError, match="not a message type name"):
        split_type_name("just_a_name")


# -- QoS ----------------------------------------------------------------------------------------

ROSBAG2_DEFAULT_QOS_TEXT = """- history: keep_last
  depth: 10
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""


def test_qos_yaml_is_rosbag2s_format_and_round_trips():
    assert dump_qos_profiles([QosProfile()]) == ROSBAG2_DEFAULT_QOS_TEXT
    profiles = [
        QosProfile(),
        TF_STATIC_QOS,
        QosProfile(history="unknown", depth=0, reliability="best_effort", deadline_ns=1_500_000_000),
    ]
    assert parse_qos_profiles(dump_qos_profiles(profiles)) == profiles
    assert dump_qos_profiles([]) == "" and parse_qos_profiles("") == []


def test_qos_reads_version_8_integer_policies():
    old = yaml.safe_dump(
        [
            {
                "history": 1,
                "depth": 5,
                "reliability": 2,
                "durability": 1,
                "deadline": {"sec": 0, "nsec": 0},
                "lifespan": {"sec": 0, "nsec": 0},
                "liveliness": 1,
                "liveliness_lease_duration": {"sec": 0, "nsec": 0},
                "avoid_ros_namespace_conventions": False,
            }
        ]
    )
    (profile,) = parse_qos_profiles(old)
    assert (profile.history, profile.depth, profile.reliability, profile.durability) == (
        "keep_last",
        5,
        "best_effort",
        "transient_local",
    )
    assert profile.deadline_ns == 0


@pytest.mark.parametrize(
    "text",
    [
        "[{history: keep_last}]",
        "not: [a list",
        "- {history: sideways, depth: 1, "
        "reliability: reliable, durability: volatile, deadline: {sec: 0, nsec: 0}, "
        "lifespan: {sec: 0, nsec: 0}, liveliness: automatic, "
        "liveliness_lease_duration: {sec: 0, nsec: 0}}",
        "42",
    ],
)
def test_bad_qos_text_is_a_clear_error(text):
    with pytest.raises(CorruptBagError, match="offered_qos_profiles"):
        parse_qos_profiles(text)


# -- CDR and TF -------------------------------------------------------------------------------------


def test_a_replayed_topic_is_offered_its_publishers_common_reliability_and_durability():
    latched = QosProfile(depth=1, durability="transient_local")
    offer = replay_offer([latched, dataclasses.replace(latched, depth=5)])
    assert (offer.reliability, offer.durability, offer.depth, offer.history) == (
        "reliable",
        "transient_local",
        5,
        "keep_last",
    )
    best_effort = QosProfile(reliability="best_effort", depth=7)
    assert replay_offer([best_effort]) == QosProfile(reliability="best_effort", depth=7)
    # publishers that differ (or none recorded): the default, reliable and volatile
    mixed = replay_offer([best_effort, latched])
    assert (mixed.reliability, mixed.durability, mixed.depth) == ("reliable", "volatile", 7)
    assert replay_offer([]) == QosProfile(depth=100)
    # no known depth (keep-all, or "unknown" recorded as 0): 1 for a latched topic, 100 for a stream
    unknown = QosProfile(history="keep_all", depth=0, durability="transient_local")
    assert replay_offer([unknown]).depth == 1
    assert replay_offer([QosProfile(history="unknown", depth=0)]).depth == 100


def test_tf_message_cdr_is_what_rosbags_decodes():
    transforms = [
        Transform("base_link", "torso", (12, 345), (0.035, 0.0, 0.055), (0.0, 0.2, 0.0, math.sqrt(0.96))),
        Transform("odom", "base_link", (-1, 999_999_999), (1.5, -2.0, 0.25), (0.0, 0.0, 0.0, 1.0)),
    ]
    data = encode_tf_message(transforms)
    assert data[:4] == b"\x00\x01\x00\x00"
    message = TYPESTORE.deserialize_cdr(data, TF_TYPE)
    assert len(message.transforms) == 2
    for got, want in zip(message.transforms, transforms, strict=True):
        assert (got.header.frame_id, got.child_frame_id) == (want.parent, want.child)
        assert (got.header.stamp.sec, got.header.stamp.nanosec) == want.stamp
        t, r = got.transform.translation, got.transform.rotation
        assert (t.x, t.y, t.z) == want.translation and (r.x, r.y, r.z, r.w) == want.rotation
    # And the same bytes as rosbags' own serializer.
    assert data == bytes(TYPESTORE.serialize_cdr(message, TF_TYPE))
    assert decode_tf_message(data) == transforms


def test_decode_tf_message_rejects_garbage():
    with pytest.raises(ValueError):
        decode_tf_message(b"\x00\x01\x00\x00\xff\xff\xff\x00")
    with pytest.raises(ValueError):
        decode_tf_message(b"{}")


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(lambda q: sum(c * c for c in q) > 1e-3))
def test_quaternion_from_matrix_inverts_the_rotation_matrix(q):
    x, y, z, w = np.array(q) / np.linalg.norm(q)
    matrix = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    got = np.array(quaternion_from_matrix(matrix))
    want = np.array([x, y, z, w]) * (1.0 if w >= 0 else -1.0)
    assert np.allclose(got, want, atol=1e-9) or (abs(w) < 1e-9 and np.allclose(got, -want, atol=1e-9))


def fake_joint_transforms(q):
    """A three-joint chain: base_link -(revolute z)- arm -(fixed)- tool, base_link -(revolute y)- leg."""

    def rot_z(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0, 0.1], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def rot_y(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, -0.2], [0, 0, 0, 1.0]])

    tool = np.eye(4)
    tool[2, 3] = 0.05
    return [
        ("base_link", "arm", rot_z(q.get("shoulder", 0.0))),
        ("arm", "tool", tool),
        ("base_link", "leg", rot_y(q.get("hip", 0.0))),
    ]


def test_tf_generator_splits_fixed_and_movable_joints():
    tf = TfGenerator(fake_joint_transforms, fixed_children={"tool"}, joint_names=["shoulder", "hip"])
    static = tf.static_transforms((0, 0))
    assert [(t.parent, t.child) for t in static] == [("arm", "tool"), ("map", "odom")]
    assert static[0].translation == (0.0, 0.0, 0.05) and static[1].rotation == (0.0, 0.0, 0.0, 1.0)
    moving = tf.joint_state(["shoulder", "elbow"], [math.pi / 2, 0.3], (5, 10))
    assert [(t.parent, t.child, t.stamp) for t in moving] == [
        ("base_link", "arm", (5, 10)),
        ("base_link", "leg", (5, 10)),
    ]
    assert np.allclose(moving[0].rotation, (0, 0, math.sqrt(0.5), math.sqrt(0.5)))
    assert tf.unknown_joints == {"elbow"}
    # A later partial message keeps the shoulder where it was.
    moving = tf.joint_state(["hip"], [0.1], (6, 0))
    assert np.allclose(moving[0].rotation, (0, 0, math.sqrt(0.5), math.sqrt(0.5)))


@pytest.mark.parametrize(
    ("names", "positions", "reason"),
    [
        (["shoulder"], [float("nan")], "NaN"),
        (["shoulder", "hip"], [0.0], "2 names but 1 positions"),
        (["hip"], [float("inf")], "infinite"),
    ],
)
def test_tf_generator_refuses_bad_joint_states_and_keeps_the_old_positions(names, positions, reason):
    tf = TfGenerator(fake_joint_transforms, fixed_children={"tool"})
    tf.joint_state(["shoulder"], [0.5], (0, 0))
    with pytest.raises(ValueError, match=reason):
        tf.joint_state(names, positions, (1, 0))
    assert tf.positions == {"shoulder": 0.5}


def test_tf_generator_robot_pose_is_odom_to_base_link():
    tf = TfGenerator(fake_joint_transforms, fixed_children=set())
    pose = tf.robot_pose("map", (1.0, 2.0, 0.3), (0.0, 0.0, 0.0, 2.0), (3, 4))
    assert (pose.parent, pose.child, pose.translation, pose.rotation) == (
        "odom",
        "base_link",
        (1.0, 2.0, 0.3),
        (0.0, 0.0, 0.0, 1.0),
    )
    with pytest.raises(ValueError, match="frame 'odom'"):
        tf.robot_pose("odom", (0, 0, 0), (0, 0, 0, 1), (0, 0))
    with pytest.raises(ValueError, match="zero quaternion"):
        tf.robot_pose("map", (0, 0, 0), (0, 0, 0, 0), (0, 0))
    with pytest.raises(ValueError, match="NaN"):
        tf.robot_pose("map", (float("nan"), 0, 0), (0, 0, 0, 1), (0, 0))


def test_transform_from_matrix_of_the_real_model():
    from hoap3_walk.model.kinematics import RobotModel
    from hoap3_walk.resources import urdf_path

    model = RobotModel.from_urdf(urdf_path())
    fixed = {j.child for j in model.joints.values() if j.kind == "fixed"}
    tf = TfGenerator(model.joint_transforms, fixed, root=model.root, joint_names=model.joint_names)
    static = tf.static_transforms((0, 0))
    moving = tf.joint_state(model.joint_names, [0.1] * len(model.joint_names), (1, 0))
    children = {t.child for t in static} | {t.child for t in moving}
    assert children == set(model.link_names) - {model.root} | {"odom"}
    assert len(moving) == len(model.joint_names)
    by_child = {t.child: t for t in static} | {t.child: t for t in moving}
    for parent, child, matrix in model.joint_transforms(dict.fromkeys(model.joint_names, 0.1)):
        got = by_child[child]
        assert got.parent == parent and all(isinstance(c, float) for c in got.rotation)
        back = np.eye(4)
        x, y, z, w = got.rotation
        back[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
        back[:3, 3] = got.translation
        assert np.allclose(back, matrix, atol=1e-12)


# -- writer and reader ---------------------------------------------------------------------------------


def write_sample(path: Path, **writer_options) -> list[tuple[str, int, bytes]]:
    """A small bag with three topics, written partly out of log-time order. Returns (topic, log_time, data)."""
    written = []
    with BagWriter(path, definitions=definitions(), **writer_options) as writer:
        writer.add_topic("/chatter", "std_msgs/msg/String", [QosProfile()], type_hash="RIHS01_abc")
        writer.add_topic("/joint_states", "sensor_msgs/msg/JointState", [QosProfile(history="unknown", depth=0)])
        writer.add_topic("/tf_static", TF_TYPE, [TF_STATIC_QOS])
        t0 = 1_700_000_000_000_000_000
        tf = encode_tf_message([Transform("map", "odom", (0, 0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))])
        writer.write("/tf_static", tf, t0 + 5, t0)
        written.append(("/tf_static", t0 + 5, tf))
        for i in range(50):
            log_time = t0 + 1_000_000 * i + (500_000 if i % 7 == 3 else 0)
            data = string_msg(f"hello {i}")
            writer.write("/chatter", data, log_time, log_time - 100)
            written.append(("/chatter", log_time, data))
            data = joint_state_msg(i)
            writer.write("/joint_states", data, log_time - 1, log_time - 200)
            written.append(("/joint_states", log_time - 1, data))
    return written


def test_round_trip_in_log_time_order(tmp_path):
    path = tmp_path / "run.mcap"
    written = write_sample(path)
    reader = BagReader(path)
    assert not reader.truncated and reader.warnings == [] and reader.skipped == {}
    assert reader.profile == "ros2"
    assert {n: (t.type, t.message_count) for n, t in reader.topics.items()} == {
        "/chatter": ("std_msgs/msg/String", 50),
        "/joint_states": ("sensor_msgs/msg/JointState", 50),
        "/tf_static": (TF_TYPE, 1),
    }
    assert reader.topics["/chatter"].type_hash == "RIHS01_abc"
    assert reader.topics["/tf_static"].qos == (TF_STATIC_QOS,)
    got = list(reader.messages())
    assert [m.log_time for m in got] == sorted(m.log_time for m in got)
    assert sorted((m.topic, m.log_time, m.data) for m in got) == sorted(written)
    chatter = [m for m in got if m.topic == "/chatter"]
    assert all(m.publish_time == m.log_time - 100 for m in chatter)
    assert all(m.qos == (QosProfile(),) for m in chatter)
    # Filters: topics and start time.
    late = list(reader.messages(topics=["/chatter"], start_time=chatter[40].log_time))
    assert [m.data for m in late] == [m.data for m in chatter[40:]]
    assert list(reader.messages(topics=["/nothing"])) == []


def test_file_is_what_rosbag2_writes(tmp_path):
    path = tmp_path / "run.mcap"
    write_sample(path)
    with path.open("rb") as stream:
        mcap = make_reader(stream)
        assert mcap.get_header().profile == "ros2"
        summary = mcap.get_summary()
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            "std_msgs/msg/String": "ros2msg",
            "sensor_msgs/msg/JointState": "ros2msg",
            TF_TYPE: "ros2msg",
        }
        assert all(c.message_encoding == "cdr" for c in summary.channels.values())
        for channel in summary.channels.values():
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert parse_qos_profiles(channel.metadata["offered_qos_profiles"])
        assert summary.chunk_indexes and all(c.compression in {"lz4", "zstd"} for c in summary.chunk_indexes)
        (record,) = [m for m in mcap.iter_metadata() if m.name == "rosbag2"]
    meta = yaml.safe_load(record.metadata["serialized_metadata"])
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap" and meta["ros_distro"] == "jazzy"
    assert meta["message_count"] == 101
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {"/chatter": 50, "/joint_states": 50, "/tf_static": 1}
    tf_meta = next(
        t["topic_metadata"] for t in meta["topics_with_message_count"] if t["topic_metadata"]["name"] == "/tf_static"
    )
    assert tf_meta["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert meta["relative_file_paths"] == ["run.mcap"]


def test_rosbags_reads_every_message(tmp_path):
    path = tmp_path / "run.mcap"
    written = write_sample(path)
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            "/chatter": "std_msgs/msg/String",
            "/joint_states": "sensor_msgs/msg/JointState",
            "/tf_static": TF_TYPE,
        }
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert qos["/tf_static"][0].durability.name == "TRANSIENT_LOCAL" and qos["/tf_static"][0].depth == 1
        texts = []
        count = 0
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            count += 1
            if connection.topic == "/chatter":
                texts.append(message.data)
    assert count == len(written)
    assert texts == [f"hello {i}" for i in range(50)]


def test_killed_writer_leaves_a_file_with_every_flushed_message(tmp_path):
    path = tmp_path / "run.mcap"
    now = [0.0]
    writer = BagWriter(path, definitions=definitions(), flush_period=0.5, clock=lambda: now[0])
    writer.add_topic("/chatter", "std_msgs/msg/String", [QosProfile()])
    for i in range(30):
        now[0] = i * 0.1  # 10 messages a second of the clock: flushes every 0.5 s
        writer.write("/chatter", string_msg(f"m{i}"), 1_000 + i)
    killed = tmp_path / "killed.mcap"
    shutil.copyfile(path, killed)  # what is on disk now is what a SIGKILL leaves
    writer.close()
    with pytest.raises(TruncatedBagError, match=r"truncated .* no footer"):
        BagReader(killed)
    reader = BagReader(killed, allow_truncated=True)
    assert reader.truncated
    got = [m.data for m in reader.messages()]
    # Flushed at t = 0.5, 1.0, 1.5, 2.0, 2.5: everything up to message 25 is there, at most 0.5 s lost.
    assert got == [string_msg(f"m{i}") for i in range(len(got))]
    assert len(got) >= 25
    # Cut anywhere: what is read is always a prefix of what was written, never garbage or a crash.
    data = killed.read_bytes()
    counts = []
    for end in range(len(data), 7, -13):
        cut = tmp_path / "cut.mcap"
        cut.write_bytes(data[:end])
        reader = BagReader(cut, allow_truncated=True)
        messages = [m.data for m in reader.messages()]
        assert messages == got[: len(messages)] and reader.message_count == len(messages)
        counts.append(len(messages))
    assert counts == sorted(counts, reverse=True) and counts[-1] == 0 and len(set(counts)) > 2


def test_reader_sorts_a_truncated_file_that_is_out_of_order(tmp_path):
    path = tmp_path / "run.mcap"
    writer = BagWriter(path, definitions=definitions())
    writer.add_topic("/chatter", "std_msgs/msg/String")
    for t in (30, 10, 20):
        writer.write("/chatter", string_msg(str(t)), t)
    writer.flush()
    reader = BagReader(path, allow_truncated=True)
    assert [m.log_time for m in reader.messages()] == [10, 20, 30]
    writer.close()


@pytest.mark.parametrize(
    ("content", "error", "match"),
    [
        (None, BagNotFoundError, "no such file"),
        (b"", NotMcapError, "empty"),
        (b"rosbag2_bagfile_information:\n  version: 9\n", NotMcapError, "not an MCAP file"),
        (b"\x89MCAP0\r\n", TruncatedBagError, "truncated"),
        (b"\x89MCAP0\r\n\x03" + b"\x00" * 8, CorruptBagError, "first record"),
    ],
)
def test_bad_files_are_clear_errors(tmp_path, content, error, match):
    path = tmp_path / "bad.mcap"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(error, match=match):
        BagReader(path)


def test_a_directory_is_not_a_bag(tmp_path):
    with pytest.raises(BagNotFoundError, match="directory"):
        BagReader(tmp_path)


def test_a_flipped_byte_in_a_chunk_is_corruption(tmp_path):
    path = tmp_path / "run.mcap"
    write_sample(path, compression="")  # uncompressed: the flip is caught by the CRC, not by lz4
    with path.open("rb") as stream:
        chunk = make_reader(stream).get_summary().chunk_indexes[0]
    data = bytearray(path.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(CorruptBagError, match="corrupt record"):
        BagReader(path)


def test_writer_refuses_to_overwrite_and_reports_unwritable_paths(tmp_path):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(BagWriteError, match="exists"):
        BagWriter(path)
    assert path.read_bytes() == b"precious"
    with pytest.raises(BagWriteError, match="cannot create the folder"):
        BagWriter(path / "sub" / "run.mcap")
    with pytest.raises(BagWriteError, match="directory"):
        BagWriter(tmp_path, overwrite=True)


def test_full_disk_is_a_clear_error():
    writer = BagWriter("/dev/full", overwrite=True, chunk_size=1024, definitions=definitions())
    with pytest.raises(BagWriteError, match="No space left on device"):
        writer.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(10_000):
            writer.write("/chatter", string_msg(f"message number {i}"), i)
        writer.close()
    with pytest.raises(BagWriteError, match="failed earlier"):
        writer.write("/chatter", string_msg("more"), 10**6)
    with pytest.raises(BagWriteError):
        writer.close()


def test_writer_refuses_unknown_topics_and_bad_times(tmp_path):
    with BagWriter(tmp_path / "run.mcap", definitions=definitions()) as writer:
        with pytest.raises(KeyError, match="/nope"):
            writer.write("/nope", b"", 0)
        writer.add_topic("/chatter", "std_msgs/msg/String")
        with pytest.raises(ValueError, match="negative"):
            writer.write("/chatter", string_msg("x"), -1)
        with pytest.raises(SchemaError):
            writer.add_topic("/thing", "nope_msgs/msg/Thing")
    assert BagReader(tmp_path / "run.mcap").message_count == 0


def test_writer_health_counts_what_it_wrote_and_is_a_warning_once_closed(tmp_path):
    writer = BagWriter(tmp_path / "health.mcap", definitions=definitions())
    writer.add_topic("/chatter", "std_msgs/msg/String", [QosProfile()])
    for i in range(3):
        writer.write("/chatter", string_msg(f"hello {i}"), 1_000 + i)
    recording = writer.health()
    assert recording.level is Level.OK and recording.message == "recording to health.mcap"
    assert (recording.values["messages"], recording.values["topics"]) == ("3", "1")
    writer.close()
    assert writer.health().level is Level.WARN
