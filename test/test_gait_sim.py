"""The gait walking the simulated robot (pybullet, no ROS): straight, turning, side-stepping, stopping.

Every landing is measured against pybullet's ground truth: within 5 mm and 1 degree of its commanded
placement relative to the support foot.
"""

import math

import pytest

from hoap3_walk.gait.generator import GaitGenerator, Phase
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.sim.closed_loop import ClosedLoop, placement_errors
from hoap3_walk.sim.robot import HoapSim

pytestmark = pytest.mark.slow


@pytest.fixture
def walk():
    sims = []

    def make():
        generator = GaitGenerator()
        width = generator.params.foot_width
        generator.reset(Pose2D(0.0, width / 2, 0.0), Pose2D(0.0, -width / 2, 0.0))
        sim = HoapSim()
        sims.append(sim)
        loop = ClosedLoop(sim, generator)
        loop.start_standing()
        return generator, sim, loop

    yield make
    for sim in sims:
        sim.close()


def assert_placements_precise(record):
    rms, worst, worst_yaw = placement_errors(record.landings)
    assert record.landings
    assert worst <= 0.005, f"landing {worst * 1000:.1f} mm off (rms {rms * 1000:.2f} mm)"
    assert worst_yaw <= math.radians(1.0)


def stop_and_settle(generator, loop):
    generator.request_stop()
    record = loop.run(6.0, until=lambda: generator.phase is Phase.STANDING)
    assert generator.phase is Phase.STANDING
    loop.run(0.5)
    return record


def base_yaw(sim):
    return Pose2D.from_matrix(sim.base_pose()).yaw


def test_walks_twenty_steps_forward_with_the_default_parameters(walk):
    generator, sim, loop = walk()
    generator.set_parameters(generator.params.with_changes(step_length=0.04))
    record = loop.run(30.0, until=lambda: generator.steps_taken >= 20)
    assert not record.fell
    assert generator.steps_taken >= 20
    stop_and_settle(generator, loop)
    assert not record.fell and not sim.has_fallen()
    assert_placements_precise(record)
    assert sim.base_pose()[0, 3] > 0.6  # 20 steps of 4 cm, less the first half step


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_turns_in_place_ninety_degrees(walk, direction):
    generator, sim, loop = walk()
    per_pair = math.radians(15.0)
    generator.set_parameters(generator.params.with_changes(turn_angle=direction * per_pair))
    # both feet of a pair turn (half of the pair's turn each): the walk stops when either has turned 90 degrees
    record = loop.run(
        30.0, until=lambda: max(abs(generator.feet[side].yaw) for side in "lr") >= math.radians(90.0) - 1e-6
    )
    assert not record.fell
    record.landings.extend(stop_and_settle(generator, loop).landings)
    assert not sim.has_fallen()
    assert math.degrees(base_yaw(sim)) == pytest.approx(direction * 90.0, abs=3.0)
    assert_placements_precise(record)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_side_steps_ten_centimetres(walk, direction):
    generator, sim, loop = walk()
    generator.set_parameters(generator.params.with_changes(lateral_step=direction * 0.0125))

    def middle_y():
        return (generator.feet["l"].y + generator.feet["r"].y) / 2

    record = loop.run(40.0, until=lambda: abs(middle_y()) >= 0.1 - 0.0125 / 2 - 1e-6)
    assert not record.fell
    record.landings.extend(stop_and_settle(generator, loop).landings)
    assert not sim.has_fallen()
    assert sim.base_pose()[1, 3] == pytest.approx(direction * 0.10, abs=0.01)
    assert_placements_precise(record)
