"""robot_sim's physics thread on the real pybullet robot, without ROS, on a fake wall clock."""

import math
import threading

import numpy as np
import pytest
from conftest import wait_until

from hoap3_walk.model.joints import stance_angles
from hoap3_walk.sim.lockstep import CommandBuffer
from hoap3_walk.sim.physics_loop import PhysicsLoop
from hoap3_walk.sim.robot import HoapSim

COMMAND_WAIT = 0.5  # s of the fake wall clock; also how often (real s) a frozen wait looks again
COUNT = math.radians(1 / 209)  # rad: the motor boards' command resolution (an encoder count)


class Loop:
    """A physics loop run in its thread, unpaced, on a wall clock the test moves."""

    def __init__(self) -> None:
        self.sim = HoapSim()
        self.wall = 100.0
        self.commands = CommandBuffer(self.sim.lower, self.sim.upper, command_wait=COMMAND_WAIT)
        self.published: list[int] = []  # the tick after which publish_due was called
        self.loop = PhysicsLoop(
            self.sim, self.commands, lambda: self.published.append(self.sim.ticks), lambda: 0.0, wall=lambda: self.wall
        )
        self.thread = threading.Thread(target=self.loop.run, name="physics", daemon=True)
        self.thread.start()

    def ticks(self) -> int:
        with self.loop.lock:
            return self.sim.ticks

    def waiting_at(self, applied: int) -> int:
        """The tick at which the loop waits for commands once it applied `applied` of them (waited for)."""

        def waits() -> bool:
            with self.loop.lock:
                return self.loop.waiting and self.commands.applied == applied

        assert wait_until(waits, 10), f"the loop never waited for commands with {applied} applied"
        return self.ticks()

    def close(self) -> None:
        self.loop.stop()
        self.thread.join(timeout=5)
        assert not self.thread.is_alive(), "stop did not end the physics loop within 5 s"
        self.sim.close()


@pytest.fixture
def physics():
    loop = Loop()
    yield loop
    loop.close()


def marked(count: int, first: int) -> list[np.ndarray]:
    """`count` stance postures whose first joint says which one each is (rad: 0.001 per posture from `first`)."""
    postures = [stance_angles() for _ in range(count)]
    for k, posture in enumerate(postures):
        posture[0] = 0.001 * (first + k)
    return postures


def test_without_a_sender_the_world_runs_and_publishes_after_every_tick(physics):
    assert wait_until(lambda: physics.ticks() >= 100, 30), "the world did not run without commands"
    with physics.loop.lock:
        ticks, published = physics.sim.ticks, list(physics.published)
    assert published[-1] == ticks and published == list(range(published[0], ticks + 1))
    assert not physics.loop.waiting


def test_once_commands_come_each_tick_applies_one_and_the_clock_waits_for_the_next(physics):
    assert wait_until(lambda: physics.ticks() >= 10, 30)
    result = physics.loop.add_commands(marked(20, 0), start=None)
    assert result.accepted == 20
    frozen = physics.waiting_at(applied=20)
    assert physics.sim.command[0] == pytest.approx(0.019, abs=COUNT)
    # the sender is late: the clock stands still for it (the wall does not move, the wait goes on) ...
    assert physics.loop.add_commands(marked(5, 20), start=None).accepted == 5
    # ... each tick one command: five came, and the world stepped five ticks for them
    assert physics.waiting_at(applied=25) == frozen + 5 and physics.sim.command[0] == pytest.approx(0.024, abs=COUNT)
    # silent for command_wait of wall time: the sender stopped, the world runs on holding the last posture
    physics.wall += 2 * COMMAND_WAIT
    assert wait_until(lambda: physics.ticks() >= frozen + 200, 30), "the world did not run on after the silence"
    assert physics.commands.applied == 25 and physics.sim.command[0] == pytest.approx(0.024, abs=COUNT)


def test_a_reset_is_announced_at_its_simulated_time_and_forgets_the_commands(physics):
    physics.loop.add_commands(marked(20, 0), start=None)
    physics.waiting_at(applied=20)
    announced = []
    physics.loop.reset((0.1, 0.0, 0.0), lambda t: announced.append((t, physics.sim.ticks, len(physics.commands.ticks))))
    assert len(announced) == 1
    sim_time, ticks, buffered = announced[0]
    assert buffered == 0 and sim_time == pytest.approx(ticks * physics.sim.config.physics_dt)


def test_stop_ends_the_loop_also_in_the_middle_of_a_wait_for_commands(physics):
    physics.loop.add_commands(marked(10, 0), start=None)
    physics.waiting_at(applied=10)  # waits for commands; the fake wall never lets the wait end on its own
    physics.loop.stop()
    physics.thread.join(timeout=5)
    assert not physics.thread.is_alive()


@pytest.fixture
def idle():
    """A physics loop that is not running: the test calls its methods itself."""
    sim = HoapSim()
    yield PhysicsLoop(sim, CommandBuffer(sim.lower, sim.upper), lambda: None, lambda: 0.0)
    sim.close()


def test_sensor_parameters_change_the_sensors_and_other_names_are_ignored(idle):
    before = idle.sim.config
    idle.set_sensor_parameters({"imu.gyro_noise_std": 0.02, "realtime_factor": 3.0, "imu.accel_bias": [0.1, 0.0, 0.0]})
    after = idle.sim.config
    assert after.imu_noise.gyro_std == 0.02 and after.imu_noise.accel_bias == (0.1, 0.0, 0.0)
    assert after.imu_noise.accel_std == before.imu_noise.accel_std and after.fsr_noise_std == before.fsr_noise_std
    assert after.physics_dt == before.physics_dt  # realtime_factor is not the sensors': nothing else changed


def test_a_new_seed_restarts_the_noise_from_it_and_other_changes_do_not(idle):
    idle.sim.rng.random()
    state = idle.sim.rng.bit_generator.state
    idle.set_sensor_parameters({"fsr_noise_std": 0.2})
    assert idle.sim.rng.bit_generator.state == state  # the noise goes on where it was
    idle.set_sensor_parameters({"seed": 7})
    assert idle.sim.config.seed == 7 and idle.sim.rng.random() == np.random.default_rng(7).random()


def test_an_unchecked_bad_bias_raises_and_changes_nothing(idle):
    before = idle.sim.config
    with pytest.raises(ValueError, match="needs 3 values"):
        idle.set_sensor_parameters({"imu.gyro_bias": [0.1]})
    assert idle.sim.config == before


def test_run_quietly_ends_quietly_on_an_exception_of_the_shutdown_and_raises_any_other(idle):
    state = {"alive": True}

    def publish_fails() -> None:
        raise RuntimeError("publisher gone")

    idle.publish_due = publish_fails
    with pytest.raises(RuntimeError, match="publisher gone"):
        idle.run_quietly(lambda: state["alive"])  # alive and not stopped: a real error

    def shutdown_then_fail() -> None:
        state["alive"] = False  # the context shut down between the loop's check and this publish
        raise RuntimeError("context invalid")

    idle.publish_due = shutdown_then_fail
    state["alive"] = True
    idle.run_quietly(lambda: state["alive"])  # returns: a normal end

    def stop_then_fail() -> None:
        idle.stopping.set()
        raise RuntimeError("publisher destroyed")

    idle.publish_due = stop_then_fail
    state["alive"] = True
    idle.run_quietly(lambda: state["alive"])


def test_start_runs_the_loop_in_a_physics_thread_and_join_ends_it(idle):
    idle.join()  # never started: nothing to wait for
    idle.stopping.clear()
    idle.start(alive=lambda: True)
    assert idle.thread is not None and idle.thread.name == "physics" and idle.thread.daemon
    assert wait_until(lambda: idle.sim.ticks >= 10, 30), "the started loop did not step the world"
    idle.join(timeout=5)
    assert not idle.thread.is_alive()
