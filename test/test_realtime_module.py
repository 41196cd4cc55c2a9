"""The real-time module's behaviour on fake clocks: start-up, pacing, the lockstep wait, feeding, restarts."""

import math

import numpy as np
import pytest

from hoap3_walk.diagnostics import Level
from hoap3_walk.model.joints import (
    JOINT_NAMES,
    angles_to_encoder,
    encoder_to_angles,
    joint_limits,
    joint_table,
    stance_angles,
)
from hoap3_walk.model.urdf import UrdfError
from hoap3_walk.realtime import datalog
from hoap3_walk.realtime.module import (
    LEAD_DECAY,
    MAX_START_AHEAD,
    STARTUP_SETTLE,
    RealtimeConfig,
    RealtimeModule,
)
from hoap3_walk.realtime.node_parameters import INTERPOLATOR_PARAMETERS, realtime_module
from hoap3_walk.realtime.posture_queue import PostureQueue
from hoap3_walk.resources import urdf_path
from hoap3_walk.throttle import LogThrottle

TICK = 0.001
BATCH = 10
ELBOW = JOINT_NAMES.index("r_elbow")


def make_module(capacity: int = 64, **config) -> RealtimeModule:
    """A module; `sync_settle` 0 unless given: feeding from the first feed, for the tests of everything else."""
    config.setdefault("sync_settle", 0.0)
    joints = joint_table(urdf_path())
    queue = PostureQueue(capacity, np.array([j.lower for j in joints]), np.array([j.upper for j in joints]))
    return RealtimeModule(queue, RealtimeConfig(**config))


def started(module: RealtimeModule, angles=None, at: float = 1.0) -> RealtimeModule:
    """Give the module STARTUP_SETTLE s of joint_states ending at `at` (s): it starts from `angles`."""
    angles = stance_angles() if angles is None else angles
    for k in range(11):
        out = module.on_joint_states(angles, at - STARTUP_SETTLE + 0.01 * k, at)
    assert module.started and out.infos == [f"starting from the measured posture at t = {at:.3f} s"]
    return module


def ticks(outputs) -> tuple[np.ndarray, np.ndarray]:
    """Planned tick times (s) and angles of every batch in `outputs`, in order."""
    times, angles = [], []
    for out in outputs:
        for batch in out.batches:
            times.extend(batch.start + TICK * np.arange(len(batch.angles)))
            angles.extend(batch.angles)
    return np.array(times), np.array(angles)


def test_nothing_is_sent_before_joint_states_settle_then_feeding_waits_for_the_first_postures():
    module = make_module()
    assert module.feed(1.0, 0.0, subscribed=True).batches == []
    measured = stance_angles()
    measured[ELBOW] = -0.2
    for k in range(10):  # 0.09 s of joint_states: not yet
        assert module.on_joint_states(measured, 0.91 + 0.01 * k, 1.0).infos == []
    assert not module.started
    started(module, measured)
    out = module.feed(1.0, 0.0, subscribed=True)
    assert out.feeding is True and out.batches == [] and module.waiting  # the lockstep from the first moment


def test_feeding_is_said_only_once_the_ticks_reach_robot_sim_in_time_the_measured_posture_held_until_then():
    """A process whose view of the clock lags (CI: 0.2 s at start-up) sends ticks robot_sim drops as late. The gait
    must not start its timeline on them: `feeding` comes after sync_settle s of simulated time without an underrun."""
    module = started(make_module(sync_settle=0.05))
    standing = encoder_to_angles(angles_to_encoder(stance_angles()))
    outputs = [module.feed(1.0, 0.0, True)]
    assert outputs[0].feeding is None and len(ticks(outputs)[0]) == 2 * BATCH  # the measured posture, held
    outputs.append(module.feed(1.2, 0.01, True))  # the view of the clock catches up: an underrun
    assert module.underruns == 1 and outputs[-1].feeding is None
    t, wall = 1.2, 0.01
    while t < 1.2 + 0.05 - 1e-9:  # in time from 1.2 s on: fed every 5 ms
        t, wall = round(t + 0.005, 9), wall + 0.005
        outputs.append(module.feed(t, wall, True))
        assert (outputs[-1].feeding is True) == (t >= 1.25 - 1e-9)
    for _ in range(10):  # from feeding on, the lockstep waits for the gait's first postures once the lead is used
        t, wall = round(t + 0.005, 9), wall + 0.005
        outputs.append(module.feed(t, wall, True))
    assert module.waiting and ticks(outputs)[0][-1] < t + 0.001
    times, angles = ticks(outputs)
    assert np.array_equal(angles, np.tile(standing, (len(times), 1)))  # nothing but the held posture until then


def test_until_the_first_tick_goes_out_the_start_posture_follows_the_measured_one():
    module = started(make_module(posture_wait=2.0))
    assert module.feed(1.0, wall=0.0, subscribed=True).batches == []  # waiting for the gait's postures
    settled = stance_angles()
    settled[ELBOW] = -0.1  # the robot settled meanwhile
    assert module.wants_joint_states
    module.on_joint_states(settled, 2.9, 3.0)
    held = module.on_wall_check(3.0, wall=2.0, subscribed=True)  # no gait came: hold, from where the robot is
    assert np.array_equal(ticks([held])[1][0], encoder_to_angles(angles_to_encoder(settled)))
    assert not module.wants_joint_states  # from the first tick on, the interpolation goes its own way
    module.on_joint_states(stance_angles(), 3.0, 3.0)
    later = module.feed(3.05, wall=2.05, subscribed=True)
    assert np.array_equal(ticks([later])[1][-1], encoder_to_angles(angles_to_encoder(settled)))


def test_nobody_taking_the_commands_pauses_sending_and_feeding():
    module = started(make_module(posture_wait=0.0))  # 0: never waits for postures, always holds
    out = module.feed(1.0, 0.0, subscribed=True)
    assert out.feeding is True and len(ticks([out])[0]) == 2 * BATCH
    out = module.feed(1.005, 0.005, subscribed=False)
    assert out.batches == [] and out.feeding is False
    assert out.warnings == ["no subscriber on joint_commands (robot_sim gone?): sending paused"]
    assert module.feed(1.01, 0.01, subscribed=False).warnings == []  # said once


def test_without_postures_for_posture_wait_the_measured_posture_is_held_one_tick_per_tick():
    module = started(make_module(posture_wait=2.0))
    measured = encoder_to_angles(angles_to_encoder(stance_angles()))
    assert module.feed(1.0, wall=100.0, subscribed=True).batches == []
    assert module.on_wall_check(1.0, 101.9, subscribed=True).batches == []  # still within posture_wait
    held = module.on_wall_check(1.0, 102.0, subscribed=True)  # no gait: hold the posture, the clock runs on
    assert not module.waiting
    outputs = [held] + [module.feed(1.0 + 0.005 * k, 102.0, True) for k in range(1, 200)]
    times, angles = ticks(outputs)
    assert times[0] == pytest.approx(1.0) and np.allclose(np.diff(times), TICK)  # no gap, no repeat
    assert 1.0 + 199 * 0.005 + 0.02 - 1e-9 <= times[-1] + TICK <= 1.0 + 199 * 0.005 + 0.025 + 1e-9  # the lead
    assert np.array_equal(angles, np.tile(measured, (len(times), 1)))


def test_postures_end_the_wait_and_each_move_keeps_its_planned_time():
    module = started(make_module())
    assert module.feed(1.0, wall=0.0, subscribed=True).batches == []
    goal = stance_angles()
    goal[ELBOW] = -0.3
    out = module.on_posture(goal, None, 0.1, 1.05, now=1.0, wall=0.01, subscribed=True)
    times, angles = ticks([out])
    assert times[0] == pytest.approx(1.0) and len(times) == 2 * BATCH  # planned holds until 1.05, the lead
    outputs = [out]
    for k in range(1, 40):  # the clock runs on while the move goes; then the queue is empty: a wait
        outputs.append(module.feed(1.0 + 0.005 * k, wall=0.01 + 0.005 * k, subscribed=True))
    times, angles = ticks(outputs)
    (taken,) = [t for o in outputs for t in o.taken]
    assert taken.start == pytest.approx(1.05) and taken.take.steps == 100
    last = int(np.argmin(np.abs(times - 1.149)))
    assert np.array_equal(angles[last], encoder_to_angles(angles_to_encoder(goal)))  # reached at 1.15 exactly
    assert times[-1] == pytest.approx(1.149) and module.waiting  # and no tick past the plan: the lockstep


def test_underruns_grow_the_lead_up_to_the_most_and_it_decays_after_calm():
    module = started(make_module(lead_batches=2, max_lead_batches=4, posture_wait=0.0))
    module.feed(1.0, 0.0, True)
    lines = []
    for k in range(5):  # the clock jumps past the commands sent five times, 0.5 s of wall time apart
        lines += module.feed(1.1 + 0.1 * k, 0.5 * k, True).infos
    assert module.underruns == 5 and module.extra_lead == 2  # capped at max_lead_batches - lead_batches
    assert len(lines) == 3 and lines[0].startswith("underrun: the commands ended at 1.020 s, the clock is at 1.100")
    assert module.status(1.5).lead == pytest.approx(4 * BATCH * TICK, abs=TICK)
    t = 1.5
    while t < 1.5 + LEAD_DECAY + 0.1:  # calm: fed every 5 ms
        t += 0.005
        out = module.feed(t, 10.0, True)
    assert module.extra_lead == 1 and out.infos == []


def test_a_reset_forgets_the_queue_stops_feeding_and_starts_again_from_joint_states():
    module = started(make_module())
    module.feed(1.0, 0.0, True)
    module.on_posture(stance_angles(), None, 0.1, None, 1.0, 0.0, True)
    module.on_posture(stance_angles(), None, 0.1, None, 1.0, 0.0, True)
    out = module.on_reset()
    assert out.feeding is False and not module.started and len(module.queue) == 0
    assert out.infos[0].startswith("robot_sim reset the robot:")
    module.on_posture(stance_angles(), None, 0.1, None, 1.1, 0.1, True)  # made for the robot before the reset
    assert module.feed(1.1, 0.1, True).batches == []
    started(module, at=1.3)
    assert len(module.queue) == 0  # dropped at the restart
    assert module.feed(1.3, 0.3, True).feeding is True


def test_a_clock_gone_back_starts_again():
    module = started(make_module())
    module.feed(1.0, 0.0, True)
    out = module.on_clock_back(0.5)
    assert out.feeding is False and not module.started and "went back by 0.500 s" in out.warnings[0]
    started(module, at=0.6)
    out = module.feed(0.6, 0.1, True)
    assert out.feeding is True and out.batches == [] and module.waiting  # waits for the gait's postures again
    times, _ = ticks([module.on_posture(stance_angles(), None, 0.1, None, 0.6, 0.2, True)])
    assert times[0] == pytest.approx(0.6)  # from the clock it restarted at


def test_bad_postures_are_refused_counted_and_logged_at_a_bounded_rate():
    module = started(make_module())
    nan = stance_angles()
    nan[0] = math.nan
    out = module.on_posture(stance_angles(), None, 0.1, 1.0 + MAX_START_AHEAD + 1, 1.0, 0.0, True)
    assert module.refused == 1 and "ahead of the clock" in out.warnings[0]
    lines = 0
    for k in range(400):
        out = module.on_posture(nan, None, 0.1, None, 1.0, 0.001 * k, True)  # 0.4 s of a flood
        lines += len(out.warnings)
    assert module.refused == 401 and lines == 1  # the same reason once a second
    assert len(module.queue) == 0


def test_a_full_queue_drops_the_oldest_and_says_so_at_a_bounded_rate():
    module = make_module(capacity=4)  # not started: the postures only queue
    warnings = []
    for k in range(10):
        q = stance_angles()
        q[ELBOW] = -0.05 * k
        warnings += module.on_posture(q, None, 0.02, None, 1.0, 0.01 * k, True).warnings
    assert module.queue.overflows == 6 and len(module.queue) == 4
    assert warnings == ["posture queue full (4): dropped the oldest posture (1 so far)"]
    assert [module.queue.pop().sequence for _ in range(4)] == [6, 7, 8, 9]


def test_log_throttle_limits_each_reason_and_the_rate():
    log = LogThrottle(period=1.0, per_second=3)
    assert log.admit("a", 0.0) and not log.admit("a", 0.5) and log.admit("a", 1.0)
    assert log.admit("b", 1.1) and log.admit("c", 1.2) and not log.admit("d", 1.3)  # 3 in the last second


def test_health_is_stale_before_joint_states_a_warning_while_not_feeding_and_ok_while_feeding():
    module = make_module(posture_wait=0.0)
    before = module.health(1.0)
    assert before.level is Level.STALE and before.values["ticks_sent"] == "0"
    started(module)
    assert module.health(1.0).level is Level.WARN  # nobody has taken commands yet
    module.feed(1.0, 0.0, subscribed=True)
    feeding = module.health(1.0)
    assert feeding.level is Level.OK and feeding.message == "holding"
    assert feeding.values["ticks_sent"] == str(2 * BATCH) and float(feeding.values["lead_s"]) == pytest.approx(0.02)
    module.feed(1.005, 0.005, subscribed=False)
    assert module.health(1.005).message == "not feeding: robot_sim does not subscribe to joint_commands"


def test_the_writable_parameters_change_the_running_module_and_the_rest_are_read_only():
    writable = {spec.name for spec in INTERPOLATOR_PARAMETERS if not spec.read_only}
    assert writable == {"lead_batches", "max_lead_batches", "posture_wait", "default_step_size"}
    module = started(make_module())
    # posture_wait 0: never waits for postures but holds, so the lead shows at once
    module.set_parameters({"lead_batches": 5, "max_lead_batches": 9, "posture_wait": 0.0, "default_step_size": 3.0})
    assert (module.config.lead_batches, module.config.max_lead_batches, module.config.posture_wait) == (5, 9, 0.0)
    assert module.interpolator.default_step_size == 3.0
    # lead_batches is what the module sends ahead of the clock: five batches now
    assert len(ticks([module.feed(1.0, 0.0, True)])[0]) == 5 * BATCH
    module.set_parameters({"tick": 0.002, "use_sim_time": True})  # fixed, or not the module's: ignored
    assert module.config.tick == TICK and module.config.lead_batches == 5


def test_a_target_that_could_not_be_read_is_counted_and_logged_at_a_bounded_rate():
    module = make_module()
    out = module.refuse_posture("point has 20 positions", 0.0)
    assert out.warnings == ["joint_targets refused: point has 20 positions"] and module.refused == 1
    assert module.refuse_posture("point has 20 positions", 0.5).warnings == []  # said within the second
    assert module.refused == 2 and module.health(0.0).values["postures_refused"] == "2"
    assert len(module.queue) == 0


def test_a_clock_update_forward_feeds_and_a_standing_or_backward_clock_starts_again():
    module = started(make_module())
    out = module.on_clock(0.005, 1.0, 0.0, True)
    assert out.feeding is True and module.waiting  # fed: feeding began, and it waits for the gait's postures
    out = module.on_clock(0.0, 1.0, 0.1, True)
    assert out.feeding is False and not module.started
    assert out.warnings[0].startswith("the simulated clock went back by 0.000 s:")
    started(module, at=2.0)
    out = module.on_clock(-0.5, 1.5, 0.2, True)
    assert not module.started and "went back by 0.500 s" in out.warnings[0]


def test_the_data_log_record_of_a_taken_posture_carries_its_move_and_the_latest_sensors():
    module = started(make_module())
    module.feed(1.0, 0.0, True)
    target = stance_angles()
    target[ELBOW] -= 0.1
    out = module.on_posture(target, None, 0.05, None, 1.0, 0.01, True)
    (taken,) = out.taken
    fsr, accel, gyro = np.arange(8.0), np.array([0.1, 0.2, 9.8]), np.array([0.01, -0.02, 0.0])
    encoder = np.full(len(JOINT_NAMES), np.nan)  # joint_states not received yet
    fields = datalog.parse_record(taken.record(1.25, fsr, accel, gyro, encoder))
    assert fields["time"] == 1.25 and fields["start_time"] == taken.start == pytest.approx(1.0)  # waited for at 1 s
    assert fields["sequence"] == 0 and fields["steps"] == 50 and fields["step_size"] == taken.take.step_size
    assert fields["fsr"].tolist() == fsr.tolist() and fields["accel"].tolist() == accel.tolist()
    assert fields["gyro"].tolist() == gyro.tolist() and np.all(np.isnan(fields["encoder"]))
    assert fields["command"].tolist() == angles_to_encoder(target).tolist()


PARAMETER_DEFAULTS = {spec.name: spec.default for spec in INTERPOLATOR_PARAMETERS}


def test_the_module_of_the_parameters_takes_their_values_and_the_urdfs_joint_limits():
    values = {**PARAMETER_DEFAULTS, "queue_capacity": 16, "lead_batches": 3, "posture_wait": 0.5}
    module = realtime_module({**values, "default_step_size": 4.0, "tick": 0.002, "batch_ticks": 5})
    config = module.config
    assert (config.tick, config.batch_ticks, config.lead_batches, config.max_lead_batches) == (0.002, 5, 3, 8)
    assert config.posture_wait == 0.5 and config.sync_settle == RealtimeConfig().sync_settle
    assert module.queue.capacity == 16 and module.interpolator.default_step_size == 4.0
    lower, upper = joint_limits(urdf_path())
    assert module.queue.lower.tolist() == lower.tolist() and module.queue.upper.tolist() == upper.tolist()
    assert realtime_module({**values, "urdf_file": str(urdf_path())}).queue.upper.tolist() == upper.tolist()


def test_the_module_of_a_missing_urdf_is_refused_with_the_file_named(tmp_path):
    missing = tmp_path / "none.urdf"
    with pytest.raises(UrdfError, match=r"none\.urdf: no such URDF file"):
        realtime_module({**PARAMETER_DEFAULTS, "urdf_file": str(missing)})
