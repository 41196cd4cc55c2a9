"""The recorder's core without ROS: which topics it records, and the /tf it writes from what it records."""

import math
from pathlib import Path

import pytest

from hoap3_walk.bag.recording import (
    RECORDER_PARAMETERS,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    RecordedTf,
    TopicChoice,
    compression_of,
    tf_generator,
)
from hoap3_walk.model.joints import JOINT_NAMES
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.urdf import parse_urdf
from hoap3_walk.resources import urdf_path


def choice(**changes) -> TopicChoice:
    settings = dict(selected=set(), excluded=set(), include_hidden=False, writes_tf=True, is_hidden=lambda n: "/_" in n)
    return TopicChoice(**{**settings, **changes})


def test_every_topic_but_excluded_hidden_and_its_own_tf_is_recorded_once():
    topics = choice(excluded={"/camera"})
    assert topics.wanted("/joint_states") and not topics.wanted("/camera") and not topics.wanted("/_hidden/x")
    assert (
        topics.reason_to_ignore("/tf", ["tf2_msgs/msg/TFMessage"]) == "the recorder writes it itself from joint_states"
    )
    assert topics.reason_to_ignore("/odd", ["a/msg/A", "b/msg/B"]) == "it has 2 types (a/msg/A, b/msg/B)"
    assert topics.reason_to_ignore("/joint_states", ["sensor_msgs/msg/JointState"]) is None
    topics.recording.add("/joint_states")
    assert not topics.wanted("/joint_states")  # subscribed once
    assert topics.ignore("/odd", "it has 2 types") == "not recording /odd: it has 2 types"
    assert not topics.wanted("/odd")  # for good
    assert choice(writes_tf=False).reason_to_ignore("/tf", ["tf2_msgs/msg/TFMessage"]) is None
    assert choice(include_hidden=True).wanted("/_hidden/x")
    selected = choice(selected={"/clock"})
    assert selected.wanted("/clock") and not selected.wanted("/joint_states")


@pytest.fixture
def recorded_tf():
    return RecordedTf(tf_generator(RobotModel.from_urdf(urdf_path())))


def test_tf_static_comes_once_before_the_first_tf_and_every_joint_states_makes_a_tf(recorded_tf):
    first = recorded_tf.on_joint_states(list(JOINT_NAMES), [0.1] * 21, (5, 0))
    assert [w.topic for w in first] == [TF_STATIC_TOPIC, TF_TOPIC]
    assert {t.parent for t in first[0].transforms} >= {"map"}  # map -> odom among the fixed ones
    assert all(t.stamp == (5, 0) for w in first for t in w.transforms)
    second = recorded_tf.on_joint_states(list(JOINT_NAMES), [0.2] * 21, (5, 10))
    assert [w.topic for w in second] == [TF_TOPIC] and len(second[0].transforms) == len(first[1].transforms)
    pose = recorded_tf.on_robot_pose("map", (1.0, 2.0, 0.25), (0.0, 0.0, 0.0, 1.0), (5, 20))
    assert [w.topic for w in pose] == [TF_TOPIC] and pose[0].transforms[0].parent == "odom"


def test_bad_joint_states_and_poses_make_no_tf_and_say_why_once_a_period(recorded_tf):
    assert recorded_tf.on_joint_states(list(JOINT_NAMES), [math.nan] * 21, (1, 0))[0].topic == TF_STATIC_TOPIC
    assert recorded_tf.on_robot_pose("odom", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (1, 0)) == []
    assert recorded_tf.on_robot_pose("map", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (1, 0)) == []
    keys = [key for key, _, _ in recorded_tf.take_warnings()]
    assert keys == ["joint_states", "pose", "pose"] and recorded_tf.take_warnings() == []
    recorded_tf.on_joint_states(["no_such_joint"], [0.0], (1, 1))
    assert [(key, period) for key, _, period in recorded_tf.take_warnings()] == [("unknown", 60.0)]


def make(text: str):
    model = RobotModel(parse_urdf(text, "robot_description"))
    return tf_generator(model), model.urdf.name


def test_a_new_description_brings_its_model_and_tf_static_again_and_a_bad_one_keeps_the_old(recorded_tf):
    urdf = Path(urdf_path()).read_text()
    recorded_tf.on_joint_states(list(JOINT_NAMES), [0.1] * 21, (1, 0))
    assert recorded_tf.on_description(urdf, make).startswith("/tf now from robot_description (robot ")
    assert recorded_tf.on_description(urdf, make) is None  # the same text: nothing to do
    again = recorded_tf.on_joint_states(list(JOINT_NAMES), [0.1] * 21, (2, 0))
    assert again[0].topic == TF_STATIC_TOPIC
    before = recorded_tf.generator
    assert recorded_tf.on_description("<robot", make) is None and recorded_tf.generator is before
    assert [key for key, _, _ in recorded_tf.take_warnings()] == ["description"]


def test_the_parameters_are_fixed_for_the_recording_and_compression_is_checked():
    assert all(spec.fixed_because for spec in RECORDER_PARAMETERS if spec.name != "drain_period")
    assert {spec.name for spec in RECORDER_PARAMETERS if spec.string_array} == {"topics", "exclude"}
    assert (compression_of("auto"), compression_of("lz4"), compression_of("none")) == (None, "lz4", "")
    with pytest.raises(ValueError, match="not one of auto, lz4, zstd, none"):
        compression_of("gzip")
