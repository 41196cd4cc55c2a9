"""balance_controller's behaviour on fake clocks: the reference by stamp, the CoP placed by FK, the offset, refusals."""

import math

import numpy as np
import pytest

from hoap3_walk.balance.controller import BalanceGains
from hoap3_walk.balance.cop import robot_cop
from hoap3_walk.balance.loop import REFERENCE_WAIT, BalanceLoop, Reference
from hoap3_walk.diagnostics import Level
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.model.joints import JOINT_NAMES
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.resources import urdf_path

MODEL = RobotModel.from_urdf(urdf_path())
JOINTS = dict.fromkeys(JOINT_NAMES, 0.0)
LOAD = np.full(8, 20.0)  # N on every pad: the robot stands on both feet


def quaternion(yaw: float) -> list[float]:
    return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]


def located(loop: BalanceLoop, x: float = 1.0, y: float = 0.5, yaw: float = 0.0) -> dict[str, Pose2D]:
    """Tell the loop the joints and the tracked base; return the soles as forward kinematics places them."""
    assert loop.on_joint_states(list(JOINTS), list(JOINTS.values()), 0.0).warnings == []
    assert loop.on_robot_pose("map", [x, y, 0.3], quaternion(yaw), 0.0).warnings == []
    poses = MODEL.link_poses(JOINTS, loop.base)
    return {side: Pose2D.from_matrix(poses[f"{side}_sole"]) for side in ("l", "r")}


def measured_cop(loop: BalanceLoop, forces=LOAD) -> np.ndarray:
    return robot_cop(forces, MODEL.link_poses(JOINTS, loop.base))


@pytest.fixture
def loop():
    return BalanceLoop(MODEL, BalanceGains())


def test_nothing_is_published_before_the_robot_is_located_then_one_step_per_sample_at_its_stamp(loop):
    assert loop.on_pressure(LOAD, 1.0, 0.0).step is None  # neither joints nor base yet
    loop.on_joint_states(list(JOINTS), list(JOINTS.values()), 0.0)
    assert loop.on_pressure(LOAD, 1.01, 0.0).step is None  # no base yet
    located(loop)
    step = loop.on_pressure(LOAD, 1.02, 0.0).step
    assert step.stamp == 1.02
    assert np.allclose(step.cop, measured_cop(loop))
    assert step.reference is None  # no gait state yet: the offset stays zero
    assert np.array_equal(step.offset, [0.0, 0.0]) and step.offset_frame == "base_footprint"
    assert step.tilt == BalanceGains().max_tilt
    unloaded = loop.on_pressure(np.zeros(8), 1.03, 0.0).step
    assert unloaded.cop is None and unloaded.stamp == 1.03  # feet in the air: no CoP, still an offset and tilt


def test_the_reference_is_that_of_the_newest_state_stamped_no_later_than_the_sample_minus_the_delay(loop):
    soles = located(loop)
    for k in range(5):  # postures reached at 2.00, 2.01, ... with the ZMP 1 cm further each
        zmp = np.array([soles["l"].x + 0.01 * k, soles["l"].y])
        loop.on_reference(2.0 + 0.01 * k, Reference(zmp, None, soles), 0.0)
    # the generator's soles are where forward kinematics measures them: no drift, the reference as planned
    assert loop.on_pressure(LOAD, 1.99, 0.0).step.reference is None  # before the first posture
    assert loop.on_pressure(LOAD, 2.015, 0.0).step.reference[0] == pytest.approx(soles["l"].x + 0.01)
    assert loop.on_pressure(LOAD, 2.02, 0.0).step.reference[0] == pytest.approx(soles["l"].x + 0.02)
    assert loop.on_pressure(LOAD, 9.0, 0.0).step.reference[0] == pytest.approx(soles["l"].x + 0.04)
    assert loop.set_reference_delay(0.02) is None
    assert loop.on_pressure(LOAD, 2.035, 0.0).step.reference[0] == pytest.approx(soles["l"].x + 0.01)


def test_the_reference_is_carried_into_map_by_the_support_sole_where_it_is_measured(loop):
    measured = located(loop, yaw=0.3)
    drift = Pose2D(0.05, -0.02, 0.1)  # the generator believes every foot is here (it drifted)
    believed = {side: drift.compose(pose) for side, pose in measured.items()}
    zmp = believed["r"].compose(Pose2D(0.02, 0.01, 0.0))  # 2 cm ahead, 1 cm inside of the right sole
    loop.on_reference(1.0, Reference(np.array([zmp.x, zmp.y]), "r", believed), 0.0)
    step = loop.on_pressure(LOAD, 1.0, 0.0).step
    expected = measured["r"].compose(Pose2D(0.02, 0.01, 0.0))
    assert step.reference == pytest.approx([expected.x, expected.y], abs=1e-9)
    assert step.offset_frame == "r_sole"


def test_the_offset_is_the_pd_of_the_cop_error_in_the_measured_support_soles_axes(loop):
    soles = located(loop, yaw=math.pi / 2)  # the robot faces +y in map
    cop = measured_cop(loop)
    ahead_in_x = cop - np.array([0.01, 0.0])  # the reference 1 cm behind the CoP along map x
    loop.on_reference(1.0, Reference(ahead_in_x, "l", soles), 0.0)
    step = loop.on_pressure(LOAD, 1.0, 0.0).step
    # map +x is the l sole's -y: the CoM target follows the CoP (kp per m), the first sample unfiltered
    assert step.offset_frame == "l_sole"
    assert step.offset == pytest.approx([0.0, -loop.gains.kp * 0.01], abs=1e-9)
    # double support: base_footprint's axes, the same heading here
    loop.on_reference(1.01, Reference(ahead_in_x, None, soles), 0.0)
    assert loop.on_pressure(LOAD, 1.01, 0.0).step.offset_frame == "base_footprint"


def test_a_fallen_state_ends_the_reference_and_an_earlier_stamp_forgets_the_states_after_it(loop):
    soles = located(loop)
    cop = measured_cop(loop)
    loop.on_reference(1.0, Reference(cop - [0.02, 0.0], "l", soles), 0.0)
    loop.on_reference(1.5, Reference(cop - [0.04, 0.0], "l", soles), 0.0)
    first = loop.on_pressure(LOAD, 1.0, 0.0).step.offset
    assert np.linalg.norm(first) > 0
    assert loop.on_no_reference(1.01, 0.0).warnings == []  # the robot fell at 1.01 s: the 1.5 s state never comes
    step = loop.on_pressure(LOAD, 1.6, 0.0).step
    assert step.reference is None and step.offset == pytest.approx(0.9 * first)  # the offset decays
    # the generator started again: its first posture is reached at 3 s
    loop.on_reference(3.0, Reference(cop - [0.01, 0.0], "l", soles), 0.0)
    assert loop.on_pressure(LOAD, 2.5, 0.0).step.reference is None
    assert loop.on_pressure(LOAD, 3.0, 0.0).step.reference == pytest.approx(cop - [0.01, 0.0])


def test_bad_inputs_are_refused_with_the_reason_and_change_nothing(loop):
    soles = located(loop)
    loop.on_reference(1.0, Reference(measured_cop(loop) - [0.01, 0.0], "l", soles), 0.0)
    baseline = BalanceLoop(MODEL, BalanceGains())
    located(baseline)
    baseline.on_reference(1.0, Reference(measured_cop(loop) - [0.01, 0.0], "l", soles), 0.0)
    walls = iter(range(10, 100, 2))  # wall times (s) far enough apart for every line to be logged
    bad = [
        (lambda w: loop.on_pressure(np.r_[LOAD[:7], math.nan], 1.0, w), "foot_pressure refused: need 8 finite forces"),
        (lambda w: loop.on_pressure(LOAD[:7], 1.0, w), "got 7 values"),
        (lambda w: loop.on_pressure(LOAD, math.nan, w), "stamp nan s is not a time"),
        (lambda w: loop.on_joint_states(["waist", "r_knee"], [0.0], w), "joint_states refused: 2 names and 1"),
        (lambda w: loop.on_joint_states(["waist"], [math.inf], w), "NaN or infinite positions of ['waist']"),
        (lambda w: loop.on_joint_states(list(JOINTS), list(JOINTS.values()), w, math.nan), "stamp nan s is not"),
        (lambda w: loop.on_robot_pose("odom", [0.0, 0.0, 0.3], quaternion(0.0), w), "frame 'odom', expected 'map'"),
        (lambda w: loop.on_robot_pose("map", [0.0, 0.0, 0.3], [0.0] * 4, w), "a zero quaternion"),
        (lambda w: loop.on_reference(2.0, Reference(np.array([math.nan, 0.0]), "l", soles), w), "is not two finite"),
        (lambda w: loop.on_reference(2.0, Reference(np.zeros(2), "both", soles), w), "support 'both'"),
        (lambda w: loop.on_reference(2.0, Reference(np.zeros(2), "l", {"l": soles["l"]}), w), "must be 'l' and 'r'"),
    ]
    for call, reason in bad:
        out = call(next(walls))
        assert out.step is None and len(out.warnings) == 1 and reason in out.warnings[0], (out, reason)
    assert loop.refused == len(bad)
    # nothing changed: the next sample gives what a loop that never saw them gives
    step, expected = loop.on_pressure(LOAD, 2.5, 10.0).step, baseline.on_pressure(LOAD, 2.5, 10.0).step
    assert np.array_equal(step.cop, expected.cop) and np.array_equal(step.reference, expected.reference)
    assert np.array_equal(step.offset, expected.offset) and step.offset_frame == expected.offset_frame


def test_refusals_are_logged_once_a_second_per_topic_and_counted_every_time(loop):
    located(loop)
    nan = np.full(8, math.nan)
    lines = [loop.on_pressure(nan, 1.0, wall).warnings for wall in (10.0, 10.5, 10.9, 11.0, 11.2)]
    assert [len(w) for w in lines] == [1, 0, 0, 1, 0]
    assert loop.on_robot_pose("odom", [0.0, 0.0, 0.3], quaternion(0.0), 10.5).warnings  # another topic: its own
    assert loop.refused == 6


def test_gains_and_delays_out_of_range_are_refused_and_good_gains_start_the_pd_again(loop):
    soles = located(loop)
    for stamp in (1.0, 1.01):  # the postures of both samples: each is answered as it comes
        loop.on_reference(stamp, Reference(measured_cop(loop) - [0.01, 0.0], "l", soles), 0.0)
    loop.on_pressure(LOAD, 1.0, 0.0)
    controller = loop.controller
    assert "negative" in loop.set_gains(BalanceGains(kp=-0.1))
    assert "73 mm" in loop.set_gains(BalanceGains(max_offset=0.05))
    assert loop.controller is controller and loop.gains == BalanceGains()
    assert loop.set_gains(BalanceGains(kp=0.3, enable_tilt=False)) is None
    step = loop.on_pressure(LOAD, 1.01, 0.0).step
    assert step.offset == pytest.approx([0.3 * 0.01, 0.0], abs=1e-9) and step.tilt == 0.0
    for delay in (-0.01, 0.6, math.nan):
        assert "reference_delay" in loop.set_reference_delay(delay)
    assert loop.reference_delay == 0.0
    with pytest.raises(ValueError, match="kd"):
        BalanceLoop(MODEL, BalanceGains(kd=2.0))


def test_health_waits_for_the_robot_warns_without_a_gait_reference_and_is_ok_controlling(loop):
    waiting = loop.health()
    assert waiting.level is Level.STALE and waiting.message == "waiting for joint_states, tracking/robot_pose"
    soles = located(loop)
    assert loop.health().message == "waiting for foot_pressure"
    loop.on_pressure(LOAD, 1.0, 0.0)
    assert loop.health().level is Level.WARN  # no gait state yet: nothing to compare the CoP with
    loop.on_reference(1.01, Reference(measured_cop(loop), "l", soles), 0.0)
    loop.on_pressure(LOAD, 1.01, 0.0)
    healthy = loop.health()
    assert healthy.level is Level.OK and healthy.values["control_steps"] == "2"
    for stamp in (1.02, 1.03):  # the robot fell: the generator's states say so
        loop.on_no_reference(stamp, 0.0)
    loop.on_pressure(LOAD, 1.03, 0.0)
    assert loop.health().level is Level.WARN


def walk_events(soles: dict[str, Pose2D], cop: np.ndarray, sample_first: bool) -> list[tuple]:
    """A walk's gait states and FSR samples at 100 Hz, the ZMP 1 mm further a posture, the support foot changing
    every 0.1 s; each sample either after the state of its posture or just before it."""
    events: list[tuple] = [("state", 0.99, Reference(cop, None, soles))]  # standing, before the walk
    for k in range(40):
        stamp = 1.0 + 0.01 * k
        support = ("l", None, "r", None)[(k // 10) % 4]
        state = ("state", stamp, Reference(cop - [0.02 - 0.001 * k, 0.0], support, soles))
        events.extend([("sample", stamp), state] if sample_first else [state, ("sample", stamp)])
    return events


def replay(events: list[tuple]) -> list[tuple]:
    """The steps a located loop answers the events with: stamp, reference, offset and its frame."""
    loop = BalanceLoop(MODEL, BalanceGains())
    located(loop)
    steps = []
    for kind, stamp, *reference in events:
        out = loop.on_reference(stamp, reference[0], 0.0) if kind == "state" else loop.on_pressure(LOAD, stamp, 0.0)
        steps.extend(out.steps)
    return [(s.stamp, tuple(s.reference), tuple(s.offset), s.offset_frame) for s in steps]


def test_which_reference_a_sample_takes_depends_on_the_stamps_not_on_which_message_came_first():
    # Each sample at t answers the posture reached at t. Whether the state of that posture comes before the
    # sample (the generator sends it ahead) or just after it (a loaded machine), the steps are the same.
    probe = BalanceLoop(MODEL, BalanceGains())
    soles = located(probe)
    cop = measured_cop(probe)
    in_order = replay(walk_events(soles, cop, sample_first=False))
    assert [s[0] for s in in_order] == [1.0 + 0.01 * k for k in range(40)]
    assert {s[3] for s in in_order} == {"l_sole", "r_sole", "base_footprint"}  # support changes were in it
    assert replay(walk_events(soles, cop, sample_first=True)) == in_order


def test_a_silent_gait_is_not_waited_for_and_no_sample_is_lost():
    loop = BalanceLoop(MODEL, BalanceGains())
    soles = located(loop)
    loop.on_reference(1.0, Reference(measured_cop(loop), "l", soles), 0.0)  # the gait's last state
    stamps = [1.0 + 0.01 * k for k in range(1, 31)]
    outputs = [loop.on_pressure(LOAD, t, 0.0) for t in stamps]
    # the samples within REFERENCE_WAIT of the last state wait for theirs; a later one says the gait is silent
    waited = next(i for i, out in enumerate(outputs) if out.steps)
    assert stamps[waited] - 1.0 == pytest.approx(REFERENCE_WAIT, abs=0.011)
    assert all(not out.steps for out in outputs[:waited])
    assert [step.stamp for out in outputs for step in out.steps] == stamps  # all of them, in order
    assert all(len(out.steps) == 1 for out in outputs[waited + 1 :])  # from then on each at once
    assert all(step.reference is not None for out in outputs for step in out.steps)  # the last state's, as before


def test_a_clock_gone_back_answers_the_samples_of_the_old_timeline_first():
    loop = BalanceLoop(MODEL, BalanceGains())
    soles = located(loop)
    loop.on_reference(5.0, Reference(measured_cop(loop), "l", soles), 0.0)
    assert loop.on_pressure(LOAD, 5.05, 0.0).steps == []  # waits for the state of 5.05
    out = loop.on_pressure(LOAD, 0.5, 0.0)  # robot_sim was reset: its clock starts again
    assert [step.stamp for step in out.steps] == [5.05, 0.5]


def swaying(k: int) -> dict[str, float]:
    """The joints at tick k of a sway: both hips roll 1 mrad further a tick, so the FSR sites move under the base."""
    return {**JOINTS, "l_hip_roll": 0.001 * k, "r_hip_roll": 0.001 * k}


def replay_joints(sample_first: bool) -> list[tuple]:
    """A located loop's steps (stamp, CoP) for joint states and FSR samples at the same 100 Hz ticks, each sample
    either after the joint state of its tick (measured together) or just before it (a loaded machine)."""
    loop = BalanceLoop(MODEL, BalanceGains())
    located(loop)
    steps = []
    for k in range(30):
        stamp = 1.0 + 0.01 * k
        joints = swaying(k)
        for kind in ("sample", "joints") if sample_first else ("joints", "sample"):
            if kind == "joints":
                out = loop.on_joint_states(list(joints), list(joints.values()), 0.0, stamp)
            else:
                out = loop.on_pressure(LOAD, stamp, 0.0)
            steps.extend(out.steps)
    return [(s.stamp, tuple(s.cop)) for s in steps]


def test_the_joints_that_place_the_sites_are_those_of_the_samples_tick_whichever_message_came_first():
    in_order = replay_joints(sample_first=False)
    assert [s[0] for s in in_order] == pytest.approx([1.0 + 0.01 * k for k in range(30)])
    # each sample's CoP is that of its own tick's joints, and the sway moves it from tick to tick
    base = BalanceLoop(MODEL, BalanceGains())
    located(base)
    for k, (_, cop) in enumerate(in_order):
        assert np.allclose(cop, robot_cop(LOAD, MODEL.link_poses(swaying(k), base.base)), atol=1e-12)
    assert len({round(s[1][1], 9) for s in in_order}) == 30
    assert replay_joints(sample_first=True) == in_order


def test_a_silent_joint_state_stream_is_not_waited_for_and_no_sample_is_lost():
    loop = BalanceLoop(MODEL, BalanceGains())
    located(loop)
    last = swaying(3)
    loop.on_joint_states(list(last), list(last.values()), 0.0, 1.0)  # the last joint state that comes
    stamps = [1.0 + 0.01 * k for k in range(1, 31)]
    outputs = [loop.on_pressure(LOAD, t, 0.0) for t in stamps]
    waited = next(i for i, out in enumerate(outputs) if out.steps)
    assert stamps[waited] - 1.0 == pytest.approx(REFERENCE_WAIT, abs=0.011)
    assert [step.stamp for out in outputs for step in out.steps] == stamps  # all of them, in order
    cop = robot_cop(LOAD, MODEL.link_poses(last, loop.base))
    assert all(np.allclose(step.cop, cop) for out in outputs for step in out.steps)  # with the last joints
    # unstamped joint states (0) apply to every sample at once, as they come
    assert loop.on_joint_states(list(JOINTS), list(JOINTS.values()), 0.0).warnings == []
    assert np.allclose(loop.on_pressure(LOAD, 2.0, 0.0).step.cop, measured_cop(loop))
