"""The velocity envelope in the core: measured with the generator's step check, commands inside walked as
they are, commands beyond scaled onto the boundary with their direction kept and reported; lateral steps
and turns shared by both feet of a pair. No simulation (the walks in pybullet: test_gait_teleop_sim.py)."""

import itertools
import math

import numpy as np
import pytest

from hoap3_walk.bench.teleop import twist_from_displacement
from hoap3_walk.bench.walk import FAST_TIMING
from hoap3_walk.gait.commands import Velocity, parameters_for
from hoap3_walk.gait.envelope import Limit, VelocityEnvelope, parameters_within, walkable
from hoap3_walk.gait.footsteps import closing_room, nominal_step
from hoap3_walk.gait.generator import GaitGenerator
from hoap3_walk.gait.parameters import GaitParameters
from hoap3_walk.gait.planar import Pose2D, mean_yaw


@pytest.fixture(scope="module")
def generator():
    return GaitGenerator()


@pytest.fixture(scope="module")
def fast(generator):
    """The fast timing's envelope, without the margin (its boundary is the step check's own)."""
    params = GaitParameters(**FAST_TIMING)
    return params, VelocityEnvelope.measure(generator, params, margin=1.0)


def on_boundary(envelope, direction):
    usage = envelope.usage(direction)
    return Velocity(direction.vx / usage, direction.vy / usage, direction.wz / usage)


def test_the_fast_timing_reaches_the_issues_speeds_with_its_margin(generator):
    envelope = VelocityEnvelope.measure(generator, GaitParameters(**FAST_TIMING))
    assert envelope.step_duration == FAST_TIMING["step_duration"]
    assert envelope.forward >= 0.15 and envelope.lateral >= 0.03 and envelope.turn >= 0.3
    assert 0 < envelope.backward < envelope.forward
    assert set(envelope.as_dict()) >= {"forward_mps", "backward_mps", "lateral_mps", "turn_radps", "step_duration_s"}


def test_slower_steps_have_a_smaller_envelope(generator, fast):
    _, quick = fast
    slow = VelocityEnvelope.measure(generator, GaitParameters(**{**FAST_TIMING, "step_duration": 0.8}), margin=1.0)
    rescaled = quick.for_step_duration(0.8)  # what the gait node uses for another timing of the same steps
    for axis in ("forward", "backward", "lateral", "turn"):
        assert getattr(slow, axis) == pytest.approx(getattr(quick, axis) / 2, rel=0.02), axis
        assert getattr(rescaled, axis) == pytest.approx(getattr(slow, axis), rel=0.02), axis
    assert rescaled.step_duration == 0.8 and rescaled.sideways_turning == quick.sideways_turning


def test_every_direction_on_the_boundary_is_walkable_and_a_little_beyond_the_axes_is_not(generator, fast):
    params, envelope = fast
    values = np.linspace(-1.0, 1.0, 5)
    for x, y, w in itertools.product(values, repeat=3):
        if x == y == w == 0:
            continue
        direction = Velocity(x * envelope.forward, y * envelope.lateral, w * envelope.turn)
        assert walkable(generator, parameters_for(on_boundary(envelope, direction), params)), (x, y, w)
    # each axis alone ends where the legs (or the parameter's range) end
    turn_beyond = parameters_for(Velocity(0.0, 0.0, 1.05 * envelope.turn), params)
    assert not walkable(generator, turn_beyond)


def test_a_command_inside_is_walked_as_it_is(fast):
    _, envelope = fast
    command = Velocity(0.3 * envelope.forward, -0.2 * envelope.lateral, 0.3 * envelope.turn)
    result = envelope.limit(command)
    assert result.applied == command and result.scale == 1.0 and result.limit is Limit.NONE
    assert not result.scaled and envelope.contains(command)


@pytest.mark.parametrize(
    ("command", "limit"),
    [
        (Velocity(1.0, 0.0, 0.0), Limit.FORWARD),
        (Velocity(-1.0, 0.0, 0.0), Limit.BACKWARD),
        (Velocity(0.0, -0.5, 0.0), Limit.LATERAL),
        (Velocity(0.0, 0.0, 3.0), Limit.TURN),
        (Velocity(0.2, 0.05, -0.5), Limit.COMBINED),
    ],
)
def test_a_command_beyond_is_scaled_onto_the_boundary_with_its_direction_kept_and_reported(fast, command, limit):
    _, envelope = fast
    result = envelope.limit(command)
    assert result.scaled and result.limit is limit and 0 < result.scale < 1
    assert envelope.usage(result.applied) == pytest.approx(1.0)
    for axis in ("vx", "vy", "wz"):
        assert getattr(result.applied, axis) == pytest.approx(result.scale * getattr(command, axis))
    assert limit.value in result.reason() and "scaled" in result.reason()


def test_the_generator_walks_a_boundary_command_without_clipping_a_step(generator, fast):
    params, envelope = fast
    walker = GaitGenerator(params=params)
    width = params.foot_width
    walker.reset(Pose2D(0.0, width / 2, 0.0), Pose2D(0.0, -width / 2, 0.0))
    command = on_boundary(envelope, Velocity(0.1, -0.03, 0.2))
    step_params, result = parameters_within(envelope, command, params)
    assert not result.scaled
    walker.set_parameters(step_params)
    clips = []
    for _ in range(400):
        posture = walker.step()
        clips.extend(posture.clips)
        assert not posture.ik_failed and not posture.adjustments
    assert walker.steps_taken >= 6 and not clips


def test_parameters_within_refuses_an_envelope_of_another_timing(fast):
    params, envelope = fast
    with pytest.raises(ValueError, match="measure it again"):
        parameters_within(envelope, Velocity(0.05, 0.0, 0.0), params.with_changes(step_duration=0.8))


def test_bad_envelopes_and_commands_are_refused(fast):
    _, envelope = fast
    with pytest.raises(ValueError):
        VelocityEnvelope(0.4, forward=-0.1, backward=0.1, lateral=0.05, turn=0.4)
    with pytest.raises(ValueError):
        VelocityEnvelope(0.4, forward=0.1, backward=0.1, lateral=math.nan, turn=0.4)
    with pytest.raises(ValueError):
        envelope.limit(Velocity(math.nan, 0.0, 0.0))
    with pytest.raises(ValueError):
        VelocityEnvelope.measure(GaitGenerator(), margin=1.5)


@pytest.mark.parametrize("turn", [0.0, 0.2])
def test_both_feet_of_a_pair_share_a_sideways_step_and_a_turn(turn):
    params = GaitParameters(lateral_step=0.02, turn_angle=turn)
    width = params.foot_width
    right = Pose2D(0.0, -width / 2, 0.0)
    left = nominal_step("r", right, params).pose  # the left foot opens: beyond the width, toes out
    in_right = right.relative(left)
    assert in_right.y > width + 0.005 and in_right.yaw == pytest.approx(turn / 2)
    new_right = nominal_step("l", left, params).pose  # the right foot closes: inside the width, toes in
    in_left = left.relative(new_right)
    assert -width + 0.005 < in_left.y < 0 and in_left.yaw == pytest.approx(turn / 2)
    # a pair turns the robot by the pair's turn and, without one, moves it by the pair's displacement
    pair = right.relative(new_right)
    assert pair.yaw == pytest.approx(turn)
    if not turn:
        assert in_right.y - width == pytest.approx(0.02 - min(0.01, closing_room(width)))
        assert width + in_left.y == pytest.approx(min(0.01, closing_room(width)))
        assert (pair.x, pair.y) == pytest.approx((0.0, 0.02))


def _footprint(feet: dict[str, Pose2D]) -> Pose2D:
    left, right = feet["l"], feet["r"]
    return Pose2D((left.x + right.x) / 2, (left.y + right.y) / 2, mean_yaw(left.yaw, right.yaw))


@pytest.mark.parametrize(
    "velocity",
    [
        Velocity(0.08, 0.0, 0.18),  # an arc: drifted outwards by 3 mm/s along the landed foot's heading
        Velocity(0.08, 0.0, -0.18),
        Velocity(0.047, 0.0113, -0.12),  # all three: 0.89 of the sideways speed
        Velocity(0.0, 0.013, 0.14),
        Velocity(-0.04, -0.017, 0.1),
    ],
)
def test_nominal_steps_move_base_footprint_at_the_commanded_twist(velocity):
    params = parameters_for(velocity, GaitParameters(**FAST_TIMING))
    half = params.foot_width / 2
    feet = {"l": Pose2D(0.0, half, 0.0), "r": Pose2D(0.0, -half, 0.0)}
    support = "r" if params.lateral_step + params.turn_angle > 0 else "l"
    footprints = []
    for _ in range(26):
        step = nominal_step(support, feet[support], params)
        feet[step.side], support = step.pose, step.side
        footprints.append(_footprint(feet))
    start, end = footprints[5], footprints[25]  # 10 pairs, past the first step out of the stance
    moved = start.relative(end)
    achieved = twist_from_displacement(Pose2D(moved.x, moved.y, end.yaw - start.yaw), 20 * params.step_duration)
    speed = math.hypot(velocity.vx, velocity.vy)
    assert achieved.wz == pytest.approx(velocity.wz, rel=1e-6)
    assert math.hypot(achieved.vx - velocity.vx, achieved.vy - velocity.vy) <= 0.02 * speed
