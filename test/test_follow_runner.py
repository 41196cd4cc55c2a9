"""path_follower's behaviour on fake clocks: plans refused or taken, landings, falls, the standing timeout, status.

The robot is the kinematic gait generator (no physics): what it reaches is what tracking measures.
"""

import math

import numpy as np
import pytest

from hoap3_walk.diagnostics import Level
from hoap3_walk.follow.follower import FollowState, PathFollower
from hoap3_walk.follow.runner import FollowRunner, GaitView, PlanPose, RunnerSettings, follow_config
from hoap3_walk.gait.footsteps import Footstep
from hoap3_walk.gait.generator import GaitGenerator, Phase
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.model.joints import JOINT_NAMES
from hoap3_walk.model.rotations import quaternion_from_matrix

FRAME_INTERVAL = 0.01  # s between postures (the generator's default)
STATUS_PERIOD = 0.2  # s (simulated): the node's default status_rate of 5 Hz


def plan(*points, heading=None, frame="map"):
    """A plan as path_follower reads it: poses in `frame`, the goal heading on the last one."""
    poses = [PlanPose("", (float(x), float(y), 0.0), (0.0, 0.0, 0.0, 1.0)) for x, y in points]
    if heading is not None and poses:
        poses[-1] = PlanPose("", poses[-1].position, (0.0, 0.0, math.sin(heading / 2), math.cos(heading / 2)))
    return frame, poses


class Walk:
    """The kinematic robot and the runner, on a fake simulated clock; the runner's footsteps go to the generator."""

    def __init__(self, lookahead: int = 2, settings: RunnerSettings | None = None) -> None:
        self.generator = GaitGenerator()
        width = self.generator.params.foot_width
        self.generator.reset(Pose2D(0.0, width / 2, 0.0), Pose2D(0.0, -width / 2, 0.0))
        self.runner = FollowRunner(self.generator.model, PathFollower(lookahead=lookahead), settings)
        self.now, self.wall = 1.0, 100.0
        self.outputs = []
        self.deaf = False  # the generator does not get the footsteps (they are lost)
        q, root = self.generator.standing()
        self.measure(q, root)

    def measure(self, q: np.ndarray, root: np.ndarray) -> None:
        """Tracking and the encoders see the posture: joint_states and tracking/robot_pose."""
        self.take(self.runner.on_joint_states(list(JOINT_NAMES), list(q), self.now, self.wall))
        self.take(
            self.runner.on_robot_pose(
                "map", tuple(root[:3, 3]), quaternion_from_matrix(root[:3, :3]), self.now, self.wall
            )
        )

    def take(self, out):
        """Apply what the runner asks of the generator (a stop, footsteps), keep the output."""
        self.outputs.append(out)
        for frame, steps in [] if self.deaf else out.footsteps:
            assert frame == "map"
            if steps:
                self.generator.add_footsteps(steps)
            else:
                self.generator.request_stop()
        return out

    def frame(self):
        """One posture: measured, reported as a gait state, and the status timer when it is due."""
        posture = self.generator.step()
        self.now = round(self.now + FRAME_INTERVAL, 9)
        self.wall += FRAME_INTERVAL
        self.measure(posture.q, posture.root)
        view = GaitView("map", posture.phase.value, posture.planned, posture.landed)
        self.take(self.runner.on_gait_state(view, self.now, self.wall))
        if round(self.now / FRAME_INTERVAL) % round(STATUS_PERIOD / FRAME_INTERVAL) == 0:
            self.take(self.runner.on_timer(self.now))
        return posture

    def run(self, until, seconds: float):
        """Frames until `until()` or `seconds` of simulated time."""
        end = self.now + seconds
        while not until() and self.now < end:
            self.frame()
        return until()

    def status(self):
        return self.runner.status(self.now).status

    def statuses(self):
        return [s for out in self.outputs for s in out.statuses]

    def sent(self):
        return [steps for out in self.outputs for _, steps in out.footsteps]


@pytest.fixture
def walk():
    return Walk()


def test_bad_plans_and_plans_before_the_robot_is_located_are_refused_each_on_a_status_at_once(walk):
    unlocated = FollowRunner(walk.generator.model, PathFollower())
    out = unlocated.on_plan(*plan((0.0, 0.0), (0.3, 0.0)), 1.0, 0.0)
    assert "not located" in out.warnings[0] and out.statuses[0].refused == (out.warnings[0],)
    bad = [
        (plan((0.0, 0.0), (0.3, 0.0), frame="odom"), "frame 'odom', expected 'map'"),
        (
            ("map", [PlanPose("odom", (0.0, 0.0, 0.0), (0, 0, 0, 1)), PlanPose("", (0.3, 0.0, 0.0), (0, 0, 0, 1))]),
            "pose 0 is in frame 'odom'",
        ),
        (plan((0.0, 0.0), (math.nan, 0.0)), "pose 1 has NaN"),
        (plan((0.3, 0.0)), "one pose is not a path"),
        (
            ("map", [PlanPose("", (0.0, 0.0, 0.0), (0, 0, 0, 1)), PlanPose("", (0.3, 0.0, 0.0), (0, 0, math.inf, 1))]),
            "pose 1 has NaN or infinite",
        ),
    ]
    for k, ((frame, poses), reason) in enumerate(bad):
        out = walk.runner.on_plan(frame, poses, walk.now, walk.wall + 2.0 * k)
        (status,) = out.statuses
        assert len(status.refused) == 1 and reason in status.refused[0], (status.refused, reason)
        assert out.warnings == list(status.refused) and out.footsteps == []
        assert status.status.state is FollowState.IDLE
    # the same kind of refusal is logged at most once a second, and reported every time
    out = [walk.runner.on_plan(*plan((0.3, 0.0)), walk.now, 200.0 + dt) for dt in (0.0, 0.5)]
    assert [len(o.warnings) for o in out] == [1, 0] and all(len(o.statuses[0].refused) == 1 for o in out)
    assert walk.runner.on_timer(walk.now).statuses[0].refused == ()  # taken by the statuses already


def test_a_plan_is_walked_a_few_steps_ahead_replanned_at_each_landing_and_reached_after_standing(walk):
    out = walk.take(walk.runner.on_plan(*plan((0.0, 0.0), (0.3, 0.0), heading=0.3), walk.now, walk.wall))
    assert out.infos and len(out.footsteps) == 1 and len(out.footsteps[0][1]) == 2  # lookahead 2
    assert out.statuses[0].status.state is FollowState.WALKING
    assert out.statuses[0].path_length == pytest.approx(0.3) and out.statuses[0].in_flight == 2
    assert walk.run(lambda: walk.status().state is not FollowState.WALKING, 60.0)
    assert walk.status().state is FollowState.REACHED, walk.status()
    status = walk.status()
    assert status.goal_distance < 0.02 and abs(status.heading_error) < math.radians(5)
    # every landing was followed by a status and footsteps topping the queue up to two in flight, never more
    landings = [o for o in walk.outputs if o.statuses and o.footsteps and not o.infos]
    assert len(landings) >= 4
    assert all(s.in_flight <= 2 for s in walk.statuses())
    # "reached" came from the standing timeout: a status timer 0.3 s or more after the generator stood
    reached = next(
        k for k, o in enumerate(walk.outputs) if o.statuses and o.statuses[-1].status.state is FollowState.REACHED
    )
    assert walk.outputs[reached].statuses[-1].time >= walk.runner.busy_time + 0.3


def test_standing_with_the_walk_unfinished_is_given_the_rest_of_it_after_the_timeout_only(walk):
    walk.take(walk.runner.on_plan(*plan((0.0, 0.0), (0.6, 0.0)), walk.now, walk.wall))
    assert walk.run(lambda: walk.status().steps_landed >= 2, 20.0)
    # the generator's queue is emptied under the follower (another node stopped the walk, footsteps got lost)
    walk.generator.request_stop()
    walk.deaf = True
    assert walk.run(lambda: walk.generator.plan[0].phase is Phase.STANDING and walk.runner.phase == "standing", 20.0)
    stood, last_sign_of_life = walk.now, walk.runner.busy_time  # the last state that was not standing
    walk.deaf = False
    sent = len(walk.sent())
    while walk.now < stood + 0.25:  # short of the 0.3 s timeout: nothing sent
        walk.frame()
    assert len(walk.sent()) == sent and walk.status().state is FollowState.WALKING
    assert walk.run(lambda: len(walk.sent()) > sent, 1.0)  # the next status timer after the timeout
    assert walk.now >= last_sign_of_life + 0.3 and len(walk.sent()[-1]) == 2
    assert walk.run(lambda: walk.status().state is not FollowState.WALKING, 60.0)
    assert walk.status().state is FollowState.REACHED


def test_an_empty_plan_stops_and_a_new_plan_takes_over_after_the_steps_in_flight(walk):
    walk.take(walk.runner.on_plan(*plan((0.0, 0.0), (1.0, 0.0)), walk.now, walk.wall))
    assert walk.run(lambda: walk.status().steps_landed >= 2, 20.0)
    out = walk.take(walk.runner.on_plan("map", [], walk.now, walk.wall))
    assert out.footsteps == [("map", [])] and "empty" in out.statuses[0].status.reason
    assert out.statuses[0].status.state is FollowState.IDLE and math.isnan(out.statuses[0].path_length)
    assert walk.run(lambda: walk.generator.plan[0].phase is Phase.STANDING, 20.0)
    # walk again, then a plan to the left from where the robot stands is walked to its end
    feet = walk.runner.measured_feet()
    middle = Pose2D((feet["l"].x + feet["r"].x) / 2, (feet["l"].y + feet["r"].y) / 2, 0.0)
    walk.take(walk.runner.on_plan(*plan((middle.x, middle.y), (middle.x + 0.15, middle.y + 0.05)), walk.now, walk.wall))
    assert walk.run(lambda: walk.status().state is not FollowState.WALKING, 60.0)
    assert walk.status().state is FollowState.REACHED and walk.status().goal_distance < 0.02


def test_a_fall_seen_by_tracking_or_said_by_the_generator_ends_the_walk(walk):
    walk.take(walk.runner.on_plan(*plan((0.0, 0.0), (1.0, 0.0)), walk.now, walk.wall))
    assert walk.run(lambda: walk.status().steps_landed >= 1, 20.0)
    low = walk.runner.on_robot_pose("map", (0.3, 0.0, 0.1), (0.0, 0.0, 0.0, 1.0), walk.now, walk.wall)
    assert low.errors == ["the robot fell: the walk is over"] and low.footsteps == [("map", [])]
    assert low.statuses[0].status.state is FollowState.FAILED and "fell" in low.statuses[0].status.reason
    # lying on its side, with the base high enough: the tilt says it
    walk2 = Walk()
    walk2.take(walk2.runner.on_plan(*plan((0.0, 0.0), (1.0, 0.0)), walk2.now, walk2.wall))
    side = (math.sin(math.radians(30)), 0.0, 0.0, math.cos(math.radians(30)))  # 60 degrees about x
    assert walk2.runner.on_robot_pose("map", (0.0, 0.0, 0.2), side, walk2.now, walk2.wall).errors
    # the generator says it fell: the walk fails, and its frame is map again when it starts over
    walk3 = Walk()
    walk3.take(walk3.runner.on_plan(*plan((0.0, 0.0), (1.0, 0.0)), walk3.now, walk3.wall))
    walk3.runner.follower.to_generator = Pose2D(0.1, 0.0, 0.0)
    fallen = walk3.runner.on_gait_state(
        GaitView("map", "fallen", fall_reason="base tilted 60 deg"), walk3.now, walk3.wall
    )
    assert fallen.errors == ["gait_generator says the robot fell (base tilted 60 deg)"]
    assert fallen.statuses[0].status.state is FollowState.FAILED
    assert walk3.runner.follower.to_generator == Pose2D()
    # not walking: a fall changes nothing and says nothing
    idle = Walk()
    assert idle.runner.on_robot_pose("map", (0.0, 0.0, 0.1), (0.0, 0.0, 0.0, 1.0), idle.now, idle.wall).errors == []


def test_footsteps_go_out_in_the_frame_the_generators_states_are_in(walk):
    walk.runner.on_gait_state(GaitView("gait_world", "standing"), walk.now, walk.wall)
    out = walk.runner.on_plan(*plan((0.0, 0.0), (0.3, 0.0)), walk.now, walk.wall)
    assert [frame for frame, _ in out.footsteps] == ["gait_world"]


def test_bad_measurements_are_refused_reported_and_change_nothing(walk):
    feet = walk.runner.measured_feet()
    bad = [
        walk.runner.on_joint_states(["waist", "r_knee"], [0.0], walk.now, walk.wall),
        walk.runner.on_joint_states(["waist"], [math.nan], walk.now, walk.wall + 2),
        walk.runner.on_robot_pose("odom", (0.0, 0.0, 0.2), (0.0, 0.0, 0.0, 1.0), walk.now, walk.wall),
        walk.runner.on_robot_pose("map", (0.0, 0.0, 0.2), (0.0, 0.0, 0.0, 0.0), walk.now, walk.wall + 2),
        walk.runner.refuse("gait/state refused: footstep has side 7", walk.now, walk.wall, "gait/state"),
    ]
    reasons = [
        "joint_states refused: 2 names and 1 positions",
        "NaN or infinite positions of ['waist']",
        "tracking/robot_pose refused: frame 'odom'",
        "a zero quaternion",
        "side 7",
    ]
    for out, reason in zip(bad, reasons, strict=True):
        assert reason in out.statuses[0].refused[0] and out.warnings, (out, reason)
    assert walk.runner.measured_feet() == feet


def test_parameters_become_follower_settings_and_bad_ones_are_refused():
    config = follow_config(
        goal_tolerance=0.03, goal_heading_tolerance=0.1, max_step_length=0.04, max_turn=0.2, max_offset=0.5
    )
    assert (config.goal_tolerance, config.limits.forward, config.limits.turn, config.max_offset) == (
        0.03,
        0.04,
        0.2,
        0.5,
    )
    assert config.limits.turning_forward <= 0.04 and config.limits.turn_knee <= 0.2
    with pytest.raises(ValueError):
        follow_config(
            goal_tolerance=math.nan, goal_heading_tolerance=0.1, max_step_length=0.04, max_turn=0.2, max_offset=0.5
        )


def test_a_landing_reported_in_the_generators_frame_is_what_the_follower_replans_from(walk):
    walk.take(walk.runner.on_plan(*plan((0.0, 0.0), (0.5, 0.0)), walk.now, walk.wall))
    first = walk.sent()[0][0]
    view = GaitView("map", "transfer", landed=Footstep(first.side, first.pose))
    out = walk.runner.on_gait_state(view, walk.now, walk.wall)
    assert out.statuses and out.statuses[0].status.steps_landed == 1
    assert sum(len(s) for s in out.footsteps and [out.footsteps[0][1]]) == 1  # one more to keep two in flight


def test_health_is_ok_while_walking_a_warning_when_the_walk_failed_and_an_error_after_a_fall(walk):
    assert walk.runner.health().level is Level.OK and walk.runner.health().message == "idle"
    walk.take(walk.runner.on_plan(*plan((0.0, 0.0), (1.0, 0.0)), walk.now, walk.wall))
    assert walk.runner.health().message == "walking"
    walk.runner.on_gait_state(GaitView("map", "fallen", fall_reason="base tilted 60 deg"), walk.now, walk.wall)
    fallen = walk.runner.health()
    assert fallen.level is Level.ERROR and fallen.values["state"] == "failed"
    failed = Walk()
    failed.runner.on_plan(*plan((0.0, 0.0), (1.0, 0.0)), failed.now, failed.wall)
    low = (0.3, 0.0, 0.1)
    failed.runner.on_robot_pose("map", low, (0.0, 0.0, 0.0, 1.0), failed.now, failed.wall)  # tracking saw the fall
    assert failed.runner.health().level is Level.WARN and "fell" in failed.runner.health().message


def test_the_nodes_parameters_make_the_follower_and_set_while_running_reach_it():
    from hoap3_walk.follow.node_parameters import PATH_FOLLOWER_PARAMETERS, apply, config_of, make_follower
    from hoap3_walk.follow.runner import RunnerSettings

    values = {spec.name: spec.default for spec in PATH_FOLLOWER_PARAMETERS}
    follower, settings = make_follower(values)
    assert settings == RunnerSettings() and (follower.lookahead, follower.stuck_steps) == (2, 8)
    changed = {**values, "goal_tolerance": 0.05, "lookahead_steps": 4, "fall_height": 0.1, "max_step_length": 0.03}
    apply(changed, follower, settings)
    assert follower.config.goal_tolerance == 0.05 and follower.config.limits.forward == 0.03
    assert follower.lookahead == 4 and settings.fall_height == 0.1
    with pytest.raises(ValueError):
        config_of({**values, "goal_tolerance": -1.0})
