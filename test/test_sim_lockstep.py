"""robot_sim's command buffer and lockstep decisions on a fake wall clock."""

import math

import numpy as np
import pytest

from hoap3_walk.diagnostics import Level
from hoap3_walk.model.joints import JOINT_NAMES, NUM_JOINTS, joint_table, stance_angles
from hoap3_walk.resources import urdf_path
from hoap3_walk.sim.lockstep import RESET_GRACE, CommandBuffer, PublishSchedule, sim_health
from hoap3_walk.sim.pacing import WallPacer

BATCH = 5


@pytest.fixture
def buffer():
    joints = joint_table(urdf_path())
    return CommandBuffer(
        np.array([j.lower for j in joints]), np.array([j.upper for j in joints]), command_wait=3.0, max_ticks=20
    )


def batch(n: int = 10, posture=None):
    return [stance_angles() if posture is None else posture.copy() for _ in range(n)]


def test_before_any_command_the_world_runs_then_it_waits_for_commands_for_command_wait(buffer):
    assert buffer.wait_time(BATCH, wall=100.0) == 0.0  # nobody drives it yet: the world runs
    assert buffer.add(batch(10), wall=100.0, posture_now=stance_angles()).accepted == 10
    assert buffer.wait_time(BATCH, 100.1) == 0.0  # enough for a step batch
    for _ in range(10):
        assert buffer.next_tick() is not None
    assert buffer.next_tick() is None and buffer.applied == 10  # empty: the last posture is held
    assert buffer.wait_time(BATCH, 101.0) == pytest.approx(2.0)  # a controller drives it: wait for it
    assert buffer.wait_time(BATCH, 103.0) == 0.0  # silent for command_wait: it stopped, the world runs on
    buffer.wait_for_commands = False
    assert buffer.wait_time(BATCH, 101.0) == 0.0


def test_bad_batches_are_refused_whole_and_values_beyond_the_limits_clamped(buffer):
    nan = stance_angles()
    nan[3] = math.nan
    assert buffer.add([stance_angles(), nan], 0.0, stance_angles()).refused == "point 1 has NaN or infinite positions"
    assert buffer.add([np.zeros(5)], 0.0, stance_angles()).refused == f"point 0 has 5 positions, not {NUM_JOINTS}"
    assert len(buffer.ticks) == 0 and buffer.last_arrival == -math.inf  # changed nothing
    beyond = stance_angles()
    beyond[JOINT_NAMES.index("r_knee")] = 10.0
    result = buffer.add([beyond], 0.0, stance_angles())
    assert result.accepted == 1 and result.clamped
    assert buffer.next_tick()[JOINT_NAMES.index("r_knee")] == pytest.approx(buffer.upper[JOINT_NAMES.index("r_knee")])


def test_more_than_max_ticks_drops_the_oldest_and_counts_them(buffer):
    first = stance_angles()
    first[0] = 0.1
    buffer.add(batch(15, first), 0.0, stance_angles())
    result = buffer.add(batch(10), 0.01, stance_angles())
    assert result.overflow == 5 and buffer.dropped == 5 and len(buffer.ticks) == 20
    assert buffer.next_tick()[0] == pytest.approx(0.1)  # the 10 newest of the first batch are still there


def test_after_a_reset_batches_made_for_the_fallen_robot_are_dropped_for_the_grace(buffer):
    buffer.add(batch(10), 0.0, stance_angles())
    buffer.reset(wall=10.0)
    assert len(buffer.ticks) == 0 and buffer.wait_time(BATCH, 10.0) == 0.0  # the world runs until commands come
    fallen = stance_angles()
    fallen[JOINT_NAMES.index("r_knee")] += 0.5
    result = buffer.add(batch(10, fallen), 10.5, stance_angles())
    assert result.dropped and "0.50 rad" in result.dropped and len(buffer.ticks) == 0
    assert buffer.add(batch(10), 11.0, stance_angles()).accepted == 10  # made from the new posture
    assert buffer.add(batch(10, fallen), 11.1, stance_angles()).accepted == 10  # the grace has ended with it
    buffer.reset(wall=20.0)
    assert buffer.add(batch(10, fallen), 20.0 + RESET_GRACE, stance_angles()).accepted == 10  # after the grace


def test_publish_schedule_gives_each_stream_at_its_rate():
    schedule = PublishSchedule.from_rates({"clock": 200.0, "joint_states": 100.0, "status": 1.0}, 0.001)
    assert schedule.periods == {"clock": 5, "joint_states": 10, "status": 1000}
    counts = {name: sum(name in schedule.due(tick) for tick in range(1, 2001)) for name in schedule.periods}
    assert counts == {"clock": 400, "joint_states": 200, "status": 2}
    assert schedule.due(1000) == ["clock", "joint_states", "status"]  # in the given order


def test_sim_health_counts_ticks_applied_held_and_dropped_and_a_fall_is_an_error(buffer):
    buffer.add(batch(10), wall=100.0, posture_now=stance_angles())
    for _ in range(4):
        buffer.next_tick()
    running = sim_health(0.006, 6, buffer, fallen=False)
    assert running.level is Level.OK and running.message == "running"
    assert (running.values["ticks_applied"], running.values["ticks_held"], running.values["commands_queued"]) == (
        "4",
        "2",
        "6",
    )
    fallen = sim_health(0.006, 6, buffer, fallen=True)
    assert fallen.level is Level.ERROR and fallen.values["fallen"] == "true"
    pacer = WallPacer(max_lag=0.5, restarts=2, lag_given_up=1.25)
    paced = sim_health(0.006, 6, buffer, fallen=False, pacer=pacer).values
    assert (paced["pace_restarts"], paced["pace_lag_given_up_s"]) == ("2", "1.250")


def test_ticks_planned_for_a_time_the_robot_has_passed_are_dropped_the_rest_applied_on_their_time(buffer):
    """A sender whose view of the clock is late loses those ticks rather than shifting its timeline."""
    first = batch(10)
    for k, posture in enumerate(first):
        posture[0] = 0.001 * k  # which tick is which
    result = buffer.add(first, wall=100.0, posture_now=stance_angles(), start=1.000, now=1.004)
    assert (result.accepted, result.late, buffer.late) == (6, 4, 4)
    assert buffer.next_tick()[0] == pytest.approx(0.004)  # the tick planned for 1.004 s, applied at 1.004 s
    # the next batch is planned right after the first one (1.010 s): nothing late, 5 ticks still buffered
    assert buffer.add(batch(10), wall=100.01, posture_now=stance_angles(), start=1.010, now=1.005).late == 0
    assert len(buffer.ticks) == 15


def test_a_batch_planned_wholly_in_the_past_is_dropped_and_starts_the_lockstep(buffer):
    assert buffer.wait_time(BATCH, 100.0) == 0.0  # nobody drives the robot yet: it runs on
    result = buffer.add(batch(10), wall=100.0, posture_now=stance_angles(), start=1.0, now=2.0)
    assert (result.accepted, result.late, len(buffer.ticks)) == (0, 10, 0)
    # a sender is there, late: the clock waits for it to catch up instead of running away from it
    assert buffer.wait_time(BATCH, 100.5) == pytest.approx(2.5)


@pytest.mark.parametrize(
    "start, now",
    [(None, 2.0), (3.0, 2.0), (1.0, None), (math.nan, 2.0), (math.inf, 2.0)],
    ids=["unstamped", "planned ahead", "no clock", "NaN stamp", "infinite stamp"],
)
def test_unstamped_or_future_batches_are_applied_after_what_is_buffered(buffer, start, now):
    result = buffer.add(batch(10), wall=100.0, posture_now=stance_angles(), start=start, now=now)
    assert (result.accepted, result.late) == (10, 0)


def test_each_result_says_what_to_log_once_per_reason_within_the_log_period(buffer):
    nan = stance_angles()
    nan[3] = math.nan
    refused = buffer.add([nan], wall=100.0, posture_now=stance_angles())
    assert refused.warnings == ["joint_commands refused: point 0 has NaN or infinite positions"]
    assert refused.infos == []
    assert buffer.add([nan], wall=101.0, posture_now=stance_angles()).warnings == []  # said 1 s ago
    assert buffer.add([np.zeros(3)], wall=101.0, posture_now=stance_angles()).warnings  # another reason
    late = buffer.add(batch(10), wall=101.5, posture_now=stance_angles(), start=1.0, now=1.25)
    assert late.infos == [
        "joint_commands late: 10 ticks planned from 1.000 s dropped, the clock is at 1.250 s "
        "(the sender's view of the clock lags)"
    ]
    assert buffer.add(batch(10), wall=102.0, posture_now=stance_angles(), start=1.0, now=1.3).infos == []
    assert buffer.add([nan], wall=102.0, posture_now=stance_angles()).warnings  # 2 s after it was said
    beyond = stance_angles()
    beyond[0] = 10.0
    clamped = buffer.add([beyond], wall=103.0, posture_now=stance_angles())
    assert clamped.accepted == 1 and clamped.warnings == ["joint_commands beyond the joint limits were clamped to them"]
    accepted = buffer.add(batch(2), wall=103.1, posture_now=stance_angles())
    assert accepted.accepted == 2 and accepted.infos == accepted.warnings == []
