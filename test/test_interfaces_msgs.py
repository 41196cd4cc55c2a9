"""hoap3_walk_msgs and the minimal tf2_msgs as installed by `make install`: they import, round-trip through CDR,
mean what the core means (constants, fields, units), and the conversions refuse malformed messages.

rosbags (an independent implementation of the ROS 2 type system) reads the installed `.msg` texts: it must
compute the same type hashes as rosidl did, and decode the bytes rclpy serialised.
"""

import array
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Point32, Pose, PoseStamped, Quaternion
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from tf2_msgs.msg import TFMessage

from hoap3_walk.bag.tf import Transform, encode_tf_message
from hoap3_walk.balance.cop import FSR_ORDER
from hoap3_walk.follow.follower import FollowState, FollowStatus
from hoap3_walk.gait.commands import Velocity
from hoap3_walk.gait.envelope import SIDEWAYS_FRACTIONS, Limit, VelocityEnvelope, envelope_for
from hoap3_walk.gait.footsteps import Footstep
from hoap3_walk.gait.generator import GaitGenerator, Phase
from hoap3_walk.gait.odometry import WalkOdometry
from hoap3_walk.gait.parameters import RANGES, GaitParameters
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.gait.runner import BalanceMode, StateReport
from hoap3_walk.interfaces import convert
from hoap3_walk.live.goal import GoalReport, GoalState
from hoap3_walk.model.joints import JOINT_NAMES
from hoap3_walk.planning.navmesh import NavMesh
from hoap3_walk.planning.planner import plan
from hoap3_walk.planning.world import load_world
from hoap3_walk.realtime import datalog
from hoap3_walk.resources import config_path
from hoap3_walk_msgs import msg as typed

ROOT = Path(__file__).resolve().parents[1]
PREFIX = Path(os.environ.get("AMENT_PREFIX_PATH", sys.prefix).split(os.pathsep)[0])
SOURCES = sorted((ROOT / "hoap3_walk_msgs" / "msg").glob("*.msg"))
TYPES = [p.stem for p in SOURCES]


def installed_definitions() -> dict[str, str]:
    """Every `.msg` text of the packages the project's messages use, as installed, by rosbags type name."""
    texts = {}
    for package in ("hoap3_walk_msgs", "tf2_msgs", "geometry_msgs", "std_msgs", "builtin_interfaces"):
        for path in (PREFIX / "share" / package / "msg").glob("*.msg"):
            texts[f"{package}/msg/{path.stem}"] = path.read_text()
    return texts


@pytest.fixture(scope="module")
def typestore():
    """A rosbags type store that knows the installed definitions (hoap3_walk_msgs, tf2_msgs and their deps)."""
    store = get_typestore(Stores.EMPTY)
    for name, text in installed_definitions().items():
        store.register(get_types_from_msg(text, name))
    return store


def walking_postures(count: int = 400):
    """Postures of the real gait generator walking forward and turning (the first `count` of them)."""
    generator = GaitGenerator()
    width = generator.params.foot_width
    generator.reset(Pose2D(0.0, width / 2, 0.0), Pose2D(0.0, -width / 2, 0.0))
    generator.set_parameters(generator.params.with_changes(step_length=0.04, turn_angle=0.1))
    return generator, [generator.step() for _ in range(count)]


def test_every_message_of_the_package_is_built_installed_and_imports():
    assert TYPES, "no .msg sources"
    listed = (ROOT / "hoap3_walk_msgs" / "CMakeLists.txt").read_text()
    for source in SOURCES:
        assert f'"msg/{source.name}"' in listed, f"{source.name} is not in rosidl_generate_interfaces"
        installed = PREFIX / "share" / "hoap3_walk_msgs" / "msg" / source.name
        assert installed.read_text() == source.read_text(), f"{installed} differs from its source"
        assert getattr(typed, source.stem).__name__ == source.stem
    assert (PREFIX / "share" / "tf2_msgs" / "msg" / "TFMessage.msg").is_file()


def test_tf_message_is_upstreams_type_so_recordings_and_other_graphs_match():
    upstream = get_typestore(Stores.ROS2_JAZZY)  # rosbags' copy of the Jazzy definitions, tf2_msgs included
    built = json.loads((PREFIX / "share" / "tf2_msgs" / "msg" / "TFMessage.json").read_text())
    assert built["type_hashes"][0]["type_name"] == "tf2_msgs/msg/TFMessage"
    assert built["type_hashes"][0]["hash_string"] == upstream.hash_rihs01("tf2_msgs/msg/TFMessage")
    assert TFMessage.get_fields_and_field_types() == {"transforms": "sequence<geometry_msgs/TransformStamped>"}


@pytest.mark.parametrize("name", TYPES)
def test_rosbags_computes_the_type_hash_rosidl_generated(typestore, name):
    built = json.loads((PREFIX / "share" / "hoap3_walk_msgs" / "msg" / f"{name}.json").read_text())
    hashes = {h["type_name"]: h["hash_string"] for h in built["type_hashes"]}
    assert typestore.hash_rihs01(f"hoap3_walk_msgs/msg/{name}") == hashes[f"hoap3_walk_msgs/msg/{name}"]


def sample_messages():
    """One filled message of every type, built through the conversions from real core values."""
    generator, postures = walking_postures()
    swing = next(p for p in postures if p.phase is Phase.SWING and p.clips == [])
    landed = next(p for p in postures if p.landed is not None)
    envelope = envelope_for(generator, generator.params)
    state = convert.gait_state_msg(
        swing,
        time=12.34,
        frame_id="map",
        steps_taken=3,
        parameters=generator.params,
        balance=typed.GaitState.BALANCE_OPEN_LATE,
        late_offsets_dropped=2,
        refused=["footsteps refused: footstep 0 has side NONE"],
        command=envelope.limit(Velocity(0.5, 0.0, 0.3)),
    )
    state.clips = [typed.GaitParameterClip(parameter="step_length", asked=0.09, given=0.07, reason="beyond the range")]
    state.adjustments = [
        typed.GaitAdjustment(kind=typed.GaitAdjustment.LIFT, amount=0.5, reason="the frame's IK failed")
    ]
    record = datalog.make_record(
        time=3.5,
        start_time=3.52,
        sequence=7,
        steps=10,
        step_size=12.5,
        fsr=np.linspace(0, 7, 8),
        accel=[0.1, 0.2, 9.8],
        encoder=np.arange(21.0),
        command=np.arange(21.0) + 0.5,
    )
    status = FollowStatus(FollowState.WALKING, "following", 0.5, 1.2, -0.01, 0.02, 1.3, 4, 6)
    world = load_world(config_path("world.yaml"))
    obstacles = convert.obstacle_array(world.obstacles, "map", 0.5)
    planned = plan(
        NavMesh([o.footprint() for o in world.obstacles], world.bounds), world.start[:2], world.goal[:2], 0.22
    )
    goal = PoseStamped()
    goal.header.frame_id, goal.header.stamp.sec = "map", 7
    goal.pose.position.x, goal.pose.orientation.w = 1.5, 1.0
    return {
        "Obstacle": obstacles.obstacles[0],
        "ObstacleArray": obstacles,
        "Footstep": convert.footstep_msg(landed.landed),
        "FootstepArray": convert.footstep_array(
            [Footstep("l", Pose2D(0.1, 0.04, 0.2)), Footstep("r", Pose2D(0.2, -0.04, 0.3))], "map", 5.0
        ),
        "GaitParameters": convert.gait_parameters_msg(generator.params),
        "GaitParameterClip": state.clips[0],
        "GaitAdjustment": state.adjustments[0],
        "GaitState": state,
        "PostureTarget": convert.posture_target_msg(JOINT_NAMES, np.linspace(-0.1, 0.1, 21), start=2.0, duration=0.01),
        "FootPressure": convert.foot_pressure_msg(np.arange(8.0), 1.25),
        "DataLog": convert.data_log_msg(record),
        "PathFollowerStatus": convert.follower_status_msg(
            status, time=9.0, path_length=2.5, in_flight=2, refused=["plan refused: NaN"]
        ),
        "VelocityEnvelope": convert.velocity_envelope_msg(envelope, 3.25),
        "PlannerStatus": convert.planner_status_msg(planned, (0.1, 0.2), (1.5, -0.3), 0.22, 4.0),
        "GoalStatus": convert.goal_status_msg(
            GoalReport(
                3,
                goal,
                GoalState.WALKING,
                "walking: 1.20 m left",
                path_length=2.0,
                remaining=1.2,
                distance=1.1,
                heading_error=0.05,
                steps_landed=4,
            ),
            7.5,
        ),
    }


@pytest.fixture(scope="module")
def samples():
    return sample_messages()


def test_there_is_a_sample_of_every_type(samples):
    assert sorted(samples) == sorted(TYPES)


@pytest.mark.parametrize("name", TYPES)
def test_messages_round_trip_through_cdr_and_rosbags_decodes_the_same_bytes(samples, typestore, name):
    msg = samples[name]
    data = serialize_message(msg)
    assert_same(msg, deserialize_message(data, type(msg)), name)  # == would fail on DataLog's NaN sensors
    assert_same(msg, typestore.deserialize_cdr(data, f"hoap3_walk_msgs/msg/{name}"), name)


def assert_same(ours, theirs, where: str) -> None:
    """An rclpy message equals rosbags' decoding of it, field by field (NaN equals NaN)."""
    if hasattr(ours, "get_fields_and_field_types"):
        for field in ours.get_fields_and_field_types():
            assert_same(getattr(ours, field), getattr(theirs, field), f"{where}.{field}")
    elif isinstance(ours, (np.ndarray, array.array)):  # fixed-size and unbounded float64 arrays
        assert np.array_equal(np.asarray(ours), np.asarray(theirs), equal_nan=True), where
    elif isinstance(ours, list):
        assert len(ours) == len(theirs), where
        for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            assert_same(a, b, f"{where}[{i}]")
    elif isinstance(ours, float) and math.isnan(ours):
        assert math.isnan(theirs), where
    else:
        assert ours == theirs, where


def test_gait_state_carries_what_the_balance_controller_and_the_follower_read_back():
    generator, postures = walking_postures()
    seen_phases, landings = set(), 0
    for i, posture in enumerate(postures):
        msg = deserialize_message(
            serialize_message(
                convert.gait_state_msg(
                    posture, time=1.0 + 0.01 * i, frame_id="map", steps_taken=i, parameters=generator.params
                )
            ),
            typed.GaitState,
        )
        reference = convert.gait_reference_of(msg)
        assert reference is not None
        assert reference.time == pytest.approx(1.0 + 0.01 * i, abs=1e-9)
        assert np.allclose(reference.zmp, posture.zmp_reference, atol=1e-12)
        assert reference.support == (posture.support if posture.support in ("l", "r") else None)
        for side in ("l", "r"):
            got, want = reference.soles[side], posture.feet[side]
            assert (got.x, got.y) == pytest.approx((want.x, want.y), abs=1e-12)
            assert math.remainder(got.yaw - want.yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        assert convert.phase_name(msg) == posture.phase.value
        assert convert.planned_of(msg) == (
            None if posture.planned is None else convert.footstep_of(convert.footstep_msg(posture.planned))
        )
        landed = convert.landed_of(msg)
        assert (landed is None) == (posture.landed is None)
        if landed is not None:
            landings += 1
            assert landed.side == posture.landed.side
            assert landed.pose.distance(posture.landed.pose) < 1e-12
        assert convert.gait_parameters_of(msg.parameters) == generator.params
        seen_phases.add(posture.phase)
    assert {Phase.START, Phase.TRANSFER, Phase.SWING} <= seen_phases and landings >= 2


def test_a_fallen_gait_state_has_no_reference_and_says_why():
    msg = deserialize_message(
        serialize_message(
            convert.fallen_gait_state(time=4.0, frame_id="map", steps_taken=5, reason="base tilted 60 deg")
        ),
        typed.GaitState,
    )
    assert convert.phase_name(msg) == "fallen" and msg.fall_reason == "base tilted 60 deg"
    assert convert.gait_reference_of(msg) is None and convert.landed_of(msg) is None


def test_the_gait_runners_reports_become_gait_states():
    generator, postures = walking_postures(100)
    posture = postures[-1]
    report = StateReport(
        stamp=2.5,
        posture=posture,
        balance=BalanceMode.OPEN_LATE,
        late_offsets=3,
        steps_taken=1,
        refused=("footsteps refused: footstep 0 has side NONE",),
    )
    msg = convert.gait_state_of_report(report, generator.params, "map")
    assert (msg.balance, msg.late_offsets_dropped, msg.steps_taken) == (typed.GaitState.BALANCE_OPEN_LATE, 3, 1)
    assert list(msg.refused) == list(report.refused) and convert.phase_name(msg) == posture.phase.value
    assert convert.seconds_of(msg.header.stamp) == pytest.approx(2.5) and msg.header.frame_id == "map"
    fallen = convert.gait_state_of_report(
        StateReport(
            stamp=3.0,
            posture=None,
            balance=BalanceMode.CLOSED_LOOP,
            late_offsets=0,
            steps_taken=4,
            fall_reason="tilted 70 deg",
        ),
        generator.params,
        "map",
    )
    assert convert.phase_name(fallen) == "fallen" and fallen.fall_reason == "tilted 70 deg"
    assert convert.gait_reference_of(fallen) is None
    assert set(convert.BALANCE_MODES) == set(BalanceMode)


def test_the_messages_constants_are_the_cores_values():
    assert list(typed.GaitParameters.get_fields_and_field_types()) == list(RANGES)
    assert set(convert.PHASES) == set(Phase)
    assert len(set(convert.PHASE_NAMES)) == len(Phase) + 1
    assert set(convert.FOLLOW_STATES) == set(FollowState)
    assert set(convert.FOLLOW_STATES.values()) == {
        typed.PathFollowerStatus.STATE_IDLE,
        typed.PathFollowerStatus.STATE_WALKING,
        typed.PathFollowerStatus.STATE_REACHED,
        typed.PathFollowerStatus.STATE_FAILED,
    }
    assert (typed.GaitState.SUPPORT_LEFT, typed.GaitState.SUPPORT_RIGHT) == (typed.Footstep.LEFT, typed.Footstep.RIGHT)
    # FootPressure's index constants name the FSR sites in the core's order (l then r)
    for i, name in enumerate(FSR_ORDER):
        side, site = name.split("_fsr_")
        assert getattr(typed.FootPressure, site.upper()) == i % 4 and side == ("l" if i < 4 else "r")


def test_footsteps_round_trip_and_bad_ones_refuse_the_whole_array():
    steps = [Footstep("l", Pose2D(0.1, 0.05, 0.3)), Footstep("r", Pose2D(0.2, -0.05, -3.0))]
    msg = deserialize_message(serialize_message(convert.footstep_array(steps, "map", 7.5)), typed.FootstepArray)
    got = convert.footsteps_of(msg, "map")
    assert [s.side for s in got] == ["l", "r"]
    for a, b in zip(got, steps, strict=True):
        assert a.pose.distance(b.pose) < 1e-12 and abs(math.remainder(a.pose.yaw - b.pose.yaw, 2 * math.pi)) < 1e-12
    assert convert.footsteps_of(convert.footstep_array([], "map", 0.0)) == []
    with pytest.raises(ValueError, match="not 'odom'"):
        convert.footsteps_of(msg, "odom")

    def refused(change) -> str:
        bad = deserialize_message(serialize_message(msg), typed.FootstepArray)
        change(bad.footsteps[1])
        with pytest.raises(ValueError) as error:
            convert.footsteps_of(bad)
        return str(error.value)

    assert "footstep 1 has side NONE" in refused(lambda f: setattr(f, "side", typed.Footstep.NONE))
    assert "side 7" in refused(lambda f: setattr(f, "side", 7))
    assert "NaN" in refused(lambda f: setattr(f.pose.position, "x", math.nan))
    zero = Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)
    assert "zero quaternion" in refused(lambda f: setattr(f.pose, "orientation", zero))
    assert "tilted by 10.00 deg" in refused(
        lambda f: setattr(
            f.pose,
            "orientation",
            Quaternion(x=math.sin(math.radians(5.0)), y=0.0, z=0.0, w=math.cos(math.radians(5.0))),
        )
    )


def test_a_flat_pose_with_an_unnormalised_quaternion_is_read_as_its_heading():
    pose = Pose(orientation=Quaternion(x=0.0, y=0.0, z=2.0 * math.sin(0.4), w=2.0 * math.cos(0.4)))
    assert convert.floor_pose_of(pose).yaw == pytest.approx(0.8, abs=1e-12)


def test_posture_targets_round_trip_and_malformed_ones_are_refused():
    positions = np.linspace(-0.2, 0.2, 21)
    names = list(reversed(JOINT_NAMES))
    msg = deserialize_message(
        serialize_message(convert.posture_target_msg(names, positions, start=3.0, duration=0.05)), typed.PostureTarget
    )
    angles, step_size, duration, start = convert.posture_target_of(msg)
    assert np.array_equal(angles, positions[::-1]) and step_size is None
    assert duration == pytest.approx(0.05, abs=1e-9) and start == pytest.approx(3.0, abs=1e-9)
    by_step = convert.posture_target_of(convert.posture_target_msg(JOINT_NAMES, positions, step_size=12.0))
    assert by_step[1:] == (12.0, None, None)
    with pytest.raises(ValueError, match="not both"):
        convert.posture_target_msg(JOINT_NAMES, positions, duration=0.1, step_size=3.0)
    both = convert.posture_target_msg(JOINT_NAMES, positions, duration=0.1)
    both.step_size = 3.0
    with pytest.raises(ValueError, match="both given"):
        convert.posture_target_of(both)
    with pytest.raises(ValueError, match="missing \\['r_hip_yaw'\\]"):
        convert.posture_target_of(convert.posture_target_msg(JOINT_NAMES[1:], positions[1:]))
    with pytest.raises(ValueError, match="20 positions for 21"):
        convert.posture_target_of(convert.posture_target_msg(JOINT_NAMES, positions[1:]))
    negative = convert.posture_target_msg(JOINT_NAMES, positions)
    negative.duration.sec = -1
    with pytest.raises(ValueError, match="negative"):
        convert.posture_target_of(negative)
    nan_step = convert.posture_target_msg(JOINT_NAMES, positions)
    nan_step.step_size = math.nan
    with pytest.raises(ValueError, match="step_size nan"):
        convert.posture_target_of(nan_step)


def test_foot_pressure_keeps_the_fsr_order_and_refuses_nan():
    forces = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    msg = deserialize_message(serialize_message(convert.foot_pressure_msg(forces, 2.5)), typed.FootPressure)
    assert np.array_equal(convert.foot_pressure_of(msg), forces)
    assert msg.left[typed.FootPressure.BACK_INNER] == forces[FSR_ORDER.index("l_fsr_back_inner")]
    assert msg.right[typed.FootPressure.FRONT_OUTER] == forces[FSR_ORDER.index("r_fsr_front_outer")]
    msg.right[2] = math.nan
    with pytest.raises(ValueError, match="NaN"):
        convert.foot_pressure_of(msg)
    with pytest.raises(ValueError, match="7 forces"):
        convert.foot_pressure_msg(forces[:7], 0.0)


def test_a_data_log_record_round_trips_with_its_nan_sensors():
    record = datalog.make_record(
        time=3.5,
        start_time=3.52,
        sequence=7,
        steps=10,
        step_size=12.5,
        fsr=np.linspace(0, 7, 8),
        gyro=[0.01, -0.02, 0.03],
        encoder=np.arange(21.0) * 209,
        command=np.arange(21.0) - 4.5,
    )  # accel never received: NaN
    msg = deserialize_message(serialize_message(convert.data_log_msg(record)), typed.DataLog)
    back = convert.data_log_record(msg)
    assert np.array_equal(back, record, equal_nan=True)
    assert math.isnan(msg.linear_acceleration.x) and msg.angular_velocity.y == -0.02
    with pytest.raises(ValueError, match=r"sequence 1\.5"):
        convert.data_log_msg(datalog.make_record(time=1.0, start_time=1.0, sequence=1.5, steps=1, step_size=1.0))


def test_follower_status_round_trips_and_unknown_states_are_refused():
    status = FollowStatus(FollowState.REACHED, "reached the goal", 2.4, 0.0, 0.01, -0.03, 0.02, 12, 0)
    msg = deserialize_message(
        serialize_message(convert.follower_status_msg(status, time=30.0, path_length=2.4, in_flight=0)),
        typed.PathFollowerStatus,
    )
    assert convert.follow_state_of(msg) is FollowState.REACHED
    assert (msg.reason, msg.steps_landed, msg.cross_track, msg.header.frame_id) == ("reached the goal", 12, 0.01, "map")
    msg.state = 9
    with pytest.raises(ValueError, match="state 9"):
        convert.follow_state_of(msg)


def test_the_planners_status_carries_its_reason_and_goal_server_reads_it_back():
    world = load_world(config_path("world.yaml"))
    mesh = NavMesh([o.footprint() for o in world.obstacles], world.bounds)
    found = plan(mesh, world.start[:2], world.goal[:2], 0.22)
    msg = deserialize_message(
        serialize_message(convert.planner_status_msg(found, world.start[:2], world.goal[:2], 0.22, 3.0)),
        typed.PlannerStatus,
    )
    assert (msg.ok, msg.failure, msg.points, msg.header.frame_id) == (True, "NONE", len(found.path), "map")
    assert msg.length == pytest.approx(found.length) and msg.path_clearance >= 0.22
    inside = world.obstacles[0].footprint().mean(axis=0)
    refused = plan(mesh, world.start[:2], inside, 0.22)
    msg = convert.planner_status_msg(refused, world.start[:2], inside, 0.22, 3.5)
    report = convert.planner_report_of(msg)
    assert (report.ok, report.reason, report.message) == (False, "GOAL_IN_OBSTACLE", refused.message)
    assert report.goal == (float(inside[0]), float(inside[1])) and math.isnan(msg.length) and msg.points == 0
    msg.goal.x = math.nan
    with pytest.raises(ValueError, match="not finite"):
        convert.planner_report_of(msg)


def test_goal_status_keeps_the_goal_as_it_came_and_the_states_are_the_cores():
    goal = PoseStamped()
    goal.header.frame_id, goal.header.stamp.sec, goal.pose.position.y = "map", 12, 0.7
    msg = deserialize_message(
        serialize_message(
            convert.goal_status_msg(
                GoalReport(2, goal, GoalState.REFUSED, "in an obstacle", planner_reason="GOAL_IN_OBSTACLE"), 1.0
            )
        ),
        typed.GoalStatus,
    )
    assert (msg.goal_id, msg.state, msg.planner_reason) == (2, typed.GoalStatus.STATE_REFUSED, "GOAL_IN_OBSTACLE")
    assert msg.goal == goal and math.isnan(msg.path_length) and msg.header.stamp.sec == 1
    assert sorted(convert.GOAL_STATES.values()) == sorted(
        getattr(typed.GoalStatus, n) for n in dir(typed.GoalStatus) if n.startswith("STATE_")
    )
    assert set(convert.GOAL_STATES) == set(GoalState)
    follower = convert.follower_status_msg(
        FollowStatus(FollowState.REACHED, "at the goal", 2.0, 0.0, 0.0, 0.01, 0.02, 9, 0),
        time=2.0,
        path_length=2.0,
        in_flight=0,
    )
    report = convert.follower_report_of(follower)
    assert (report.state, report.steps_landed, report.goal_distance) == ("reached", 9, 0.02)


def test_gait_parameters_round_trip_and_non_finite_ones_are_refused():
    params = GaitParameters(step_length=0.03, turn_angle=-0.1, step_duration=0.9)
    msg = deserialize_message(serialize_message(convert.gait_parameters_msg(params)), typed.GaitParameters)
    assert convert.gait_parameters_of(msg) == params
    msg.step_height = math.inf
    with pytest.raises(ValueError, match="step_height"):
        convert.gait_parameters_of(msg)


def test_the_recorders_hand_written_tf_encoding_decodes_as_the_generated_tf_message():
    transforms = [
        Transform("map", "odom", (5, 6), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
        Transform("base_link", "l_hip_yaw_link", (5, 6), (0.01, 0.039, -0.05), (0.0, 0.0, 0.247, 0.969)),
    ]
    decoded = deserialize_message(encode_tf_message(transforms), TFMessage)
    assert decoded == convert.tf_message(transforms)
    assert [t.child_frame_id for t in decoded.transforms] == ["odom", "l_hip_yaw_link"]


def test_the_worlds_obstacles_round_trip_as_footprints_and_bad_ones_refuse_the_array():
    obstacles = load_world(config_path("world.yaml")).obstacles
    assert {o.kind for o in obstacles} >= {"box"}
    msg = deserialize_message(serialize_message(convert.obstacle_array(obstacles, "map", 1.0)), typed.ObstacleArray)
    back = convert.obstacles_of(msg, "map")
    assert [o.name for o in back] == [o.name for o in obstacles]
    for got, want in zip(back, obstacles, strict=True):
        assert got.height == want.height
        assert np.allclose(got.footprint(), want.footprint(), atol=1e-6)  # Point32: float32 coordinates

    def refused(change) -> str:
        bad = deserialize_message(serialize_message(msg), typed.ObstacleArray)
        change(bad.obstacles[-1])
        with pytest.raises(ValueError) as error:
            convert.obstacles_of(bad)
        return str(error.value)

    last = f"obstacle {len(obstacles) - 1} ({obstacles[-1].name!r})"
    assert refused(lambda o: setattr(o.footprint, "points", o.footprint.points[:2])).startswith(last)
    assert "3" in refused(lambda o: setattr(o.footprint, "points", o.footprint.points[:2]))
    bow_tie = [Point32(x=0.0, y=0.0), Point32(x=2.0, y=2.0), Point32(x=2.0, y=0.0), Point32(x=0.0, y=1.0)]
    assert "is not simple" in refused(lambda o: setattr(o.footprint, "points", bow_tie))
    assert "NaN" in refused(lambda o: setattr(o.footprint.points[0], "x", math.nan))
    assert "height 0.0" in refused(lambda o: setattr(o, "height", 0.0))
    with pytest.raises(ValueError, match="not 'map'"):
        convert.obstacles_of(convert.obstacle_array(obstacles, "odom", 1.0), "map")


def test_gait_state_reports_the_velocity_command_and_what_the_envelope_made_of_it():
    generator, postures = walking_postures(100)
    envelope = envelope_for(generator, generator.params)
    command = envelope.limit(Velocity(2.0 * envelope.forward, 0.0, 0.0))
    report = StateReport(
        stamp=2.5, posture=postures[-1], balance=BalanceMode.CLOSED_LOOP, late_offsets=0, steps_taken=1, command=command
    )
    msg = deserialize_message(
        serialize_message(convert.gait_state_of_report(report, generator.params, "map")), typed.GaitState
    )
    assert msg.velocity_limit == typed.GaitState.LIMIT_FORWARD and msg.velocity_scale == pytest.approx(0.5)
    assert msg.velocity_requested.linear.x == pytest.approx(2.0 * envelope.forward)
    assert msg.velocity_walked.linear.x == pytest.approx(envelope.forward)
    assert convert.velocity_command_of(msg) == command
    # without a command (and when fallen): zero, scale 1, no limit
    still = convert.gait_state_of_report(
        StateReport(
            stamp=3.0,
            posture=None,
            balance=BalanceMode.CLOSED_LOOP,
            late_offsets=0,
            steps_taken=4,
            fall_reason="tilted",
        ),
        generator.params,
        "map",
    )
    assert convert.velocity_command_of(still).applied.is_zero and still.velocity_scale == 1.0
    assert set(convert.LIMITS) == set(Limit) and len(set(convert.LIMITS.values())) == len(Limit)
    msg.velocity_limit = 9
    with pytest.raises(ValueError, match="velocity_limit 9"):
        convert.velocity_command_of(msg)
    msg.velocity_limit, msg.velocity_scale = typed.GaitState.LIMIT_NONE, 0.0
    with pytest.raises(ValueError, match="velocity_scale"):
        convert.velocity_command_of(msg)


def test_the_velocity_envelope_round_trips_and_bad_ones_are_refused():
    envelope = VelocityEnvelope(
        0.4, forward=0.15, backward=0.09, lateral=0.035, turn=0.4, sideways_turning=(0.95, 0.9, 0.85, 0.8, 0.8, 1.0)
    )
    msg = deserialize_message(serialize_message(convert.velocity_envelope_msg(envelope, 1.5)), typed.VelocityEnvelope)
    assert convert.velocity_envelope_of(msg) == envelope
    assert list(msg.sideways_turning_fractions) == list(SIDEWAYS_FRACTIONS)
    assert msg.header.frame_id == "base_link" and convert.seconds_of(msg.header.stamp) == 1.5

    def refused(change) -> str:
        bad = deserialize_message(serialize_message(msg), typed.VelocityEnvelope)
        change(bad)
        with pytest.raises(ValueError) as error:
            convert.velocity_envelope_of(bad)
        return str(error.value)

    assert "lateral" in refused(lambda m: setattr(m, "lateral", math.nan))
    assert "turn" in refused(lambda m: setattr(m, "turn", -0.1))
    assert "reaches" in refused(lambda m: setattr(m, "sideways_turning_reach", [0.9]))
    assert "not the gait's" in refused(
        lambda m: setattr(m, "sideways_turning_fractions", [0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    )
    assert "(0, 1]" in refused(lambda m: setattr(m, "sideways_turning_reach", [1.5, 0.9, 0.9, 0.9, 0.9, 0.9]))


def test_the_walk_odometry_becomes_nav_msgs_odometry_with_its_frames_stamp_and_covariance():
    generator, postures = walking_postures(300)
    odometry = WalkOdometry(generator.model)
    odometry.reset(0.0, generator.standing_posture())
    for posture in postures:
        estimate = odometry.update(posture.time, posture.q, posture.support)
    msg = convert.odometry_msg(estimate)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_footprint")
    assert convert.seconds_of(msg.header.stamp) == pytest.approx(postures[-1].time, abs=1e-9)
    assert convert.floor_pose_of(msg.pose.pose).distance(estimate.footprint) < 1e-12
    assert np.array_equal(np.reshape(msg.pose.covariance, (6, 6)), estimate.pose_covariance)
    assert np.array_equal(np.reshape(msg.twist.covariance, (6, 6)), estimate.twist_covariance)
    assert msg.pose.covariance[0] > 0 and msg.pose.covariance[35] > 0 and msg.twist.covariance[0] > 0
    assert (msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z) == estimate.twist


def test_joint_commands_are_read_in_device_order_with_their_planned_start_and_bad_names_are_refused():
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    positions = np.linspace(-0.2, 0.2, 21)
    msg = JointTrajectory(joint_names=list(reversed(JOINT_NAMES)))
    msg.points = [JointTrajectoryPoint(positions=list(positions + k)) for k in range(3)]
    msg.points.append(JointTrajectoryPoint(positions=[0.0] * 5))  # passed on: the buffer refuses it with its reason
    msg.header.stamp.sec, msg.header.stamp.nanosec = 2, 500_000_000
    postures, start = convert.joint_commands_of(msg)
    assert [p.tolist() for p in postures[:3]] == [(positions + k)[::-1].tolist() for k in range(3)]
    assert postures[3].shape == (5,) and start == pytest.approx(2.5)
    msg.header.stamp.sec = msg.header.stamp.nanosec = 0
    assert convert.joint_commands_of(msg)[1] is None  # unstamped: right after what is queued
    for names, reason in (
        (list(JOINT_NAMES[:20]), "missing"),
        ([*JOINT_NAMES[:20], JOINT_NAMES[0]], "repeated"),
        ([*JOINT_NAMES[:20], "tail"], "unknown \\['tail'\\]"),
    ):
        with pytest.raises(ValueError, match=reason):
            convert.joint_commands_of(JointTrajectory(joint_names=names))


def test_joint_states_and_imu_samples_are_read_and_bad_ones_refused_with_the_reason():
    from sensor_msgs.msg import Imu, JointState

    positions = np.linspace(-0.3, 0.3, 21)
    msg = JointState(name=list(reversed(JOINT_NAMES)), position=list(positions))
    assert np.array_equal(convert.joint_angles_of(msg), positions[::-1])
    for bad, reason in (
        (JointState(name=list(JOINT_NAMES[:20]), position=list(positions[:20])), "missing"),
        (JointState(name=list(JOINT_NAMES), position=list(positions[:5])), "5 positions for 21 names"),
        (JointState(name=list(JOINT_NAMES), position=[math.nan, *positions[1:]]), "NaN or infinite positions"),
    ):
        with pytest.raises(ValueError, match=reason):
            convert.joint_angles_of(bad)
    # by name, unchecked (the gait runner ignores what is not finite); names and positions unpaired: None
    joints = convert.joint_positions_of(JointState(name=["r_knee", "l_knee"], position=[0.5, math.nan]))
    assert list(joints) == ["r_knee", "l_knee"] and joints["r_knee"] == 0.5 and math.isnan(joints["l_knee"])
    assert convert.joint_positions_of(JointState(name=list(JOINT_NAMES), position=list(positions[:5]))) is None
    assert convert.joint_positions_of(JointState(name=[], position=[0.1])) is None
    assert convert.joint_positions_of(JointState()) == {}
    imu = Imu()
    imu.linear_acceleration.z, imu.angular_velocity.x = 9.81, 0.2
    accel, gyro = convert.imu_of(imu)
    assert accel.tolist() == [0.0, 0.0, 9.81] and gyro.tolist() == [0.2, 0.0, 0.0]
    imu.angular_velocity.y = math.inf
    with pytest.raises(ValueError, match="NaN or infinite values"):
        convert.imu_of(imu)
