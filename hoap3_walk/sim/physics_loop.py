"""robot_sim's physics thread without ROS: batches of physics steps, the lockstep wait, wall-clock pacing.

The loop steps the world in batches of `batch_time` (5 ms: five 1 ms motor-board ticks), each tick
applying the next buffered joint command (`CommandBuffer.next_tick`; none: the last posture is held) and
then calling `publish_due`, which publishes what the `PublishSchedule` says is due at that tick. Before a
batch it asks the buffer whether to wait for commands (the lockstep, `CommandBuffer.wait_time`) and waits
until they come, the wait ends or the loop is stopped; after it, it sleeps as `WallPacer` says for the
realtime factor, in naps of at most `pace_check` so that a new factor or a stop is heeded at once.

Commands (`add_commands`), resets (`reset`) and settings changes (`set_sensor_parameters`, or anything
else under `lock`) come from other threads; the world is touched only under `lock`, so each happens
between two physics ticks. The node converts messages and publishes; `start` runs the loop in a thread of
its own (`run_quietly`: an exception the shutdown caused ends it quietly) and `join` ends it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hoap3_walk.sim.lockstep import BatchResult, CommandBuffer
from hoap3_walk.sim.node_parameters import SENSOR_PARAMETERS, apply_sensor_parameter
from hoap3_walk.sim.pacing import WallPacer
from hoap3_walk.sim.robot import HoapSim

BATCH_TIME = 0.005  # s of simulated time stepped between two looks at the commands and the pace
PACE_CHECK = 0.1  # s (wall): the longest nap, so a new realtime factor or a stop applies within it


class PhysicsLoop:
    """Steps `sim` with the commands of `commands`, in lockstep with their sender, paced to the wall clock.

    `publish_due()` is called after every physics tick (under `lock`); `realtime_factor()` gives the
    simulated seconds per wall second wanted now (0: unpaced); `wall()` the wall time (s, monotonic).
    """

    def __init__(
        self,
        sim: HoapSim,
        commands: CommandBuffer,
        publish_due: Callable[[], None],
        realtime_factor: Callable[[], float],
        batch_time: float = BATCH_TIME,
        pace_check: float = PACE_CHECK,
        wall: Callable[[], float] = time.monotonic,
    ) -> None:
        self.sim = sim
        self.commands = commands
        self.publish_due = publish_due
        self.realtime_factor = realtime_factor
        self.batch = max(1, round(batch_time / sim.config.physics_dt))  # ticks per batch
        self.pace_check = pace_check
        self.wall = wall
        self.lock = threading.Lock()  # held while the world steps; take it to touch the world
        self.arrived = threading.Condition()  # notified when commands come or the loop is stopped
        self.stopping = threading.Event()
        self.waiting = False  # in the lockstep wait for commands (for tests and diagnostics)
        self.pacer = WallPacer()
        self.thread: threading.Thread | None = None

    def set_sensor_parameters(self, changes: dict[str, Any]) -> None:
        """Apply new sensor noise, biases or seed (robot_sim's parameters, name -> value) between two ticks.

        The values must have been checked (`sensor_problem`); names that are not sensor parameters are
        ignored. A new seed restarts the noise from it.
        """
        with self.lock:
            for name, value in changes.items():
                if name in SENSOR_PARAMETERS:
                    config = apply_sensor_parameter(self.sim.config, name, value)
                    self.sim.reconfigure_sensors(config, reseed=name == "seed")

    def add_commands(self, postures: list[np.ndarray], start: float | None) -> BatchResult:
        """Buffer a batch of per-tick postures (rad) planned from `start` (s, simulated; None: after the buffer)."""
        with self.lock:  # between two ticks: sim.time is when the next buffered tick is applied
            result = self.commands.add(
                postures, self.wall(), self.sim.joint_positions(), start=start, now=self.sim.time
            )
        if result.accepted:
            with self.arrived:
                self.arrived.notify_all()
        return result

    def reset(self, pose: tuple[float, float, float], announce: Callable[[float], None]) -> None:
        """Stand the robot at `pose` (x, y, yaw in m, m, rad) and forget the commands.

        `announce(t)` is called with the simulated time of the reset before the world steps again, so
        that whoever is told of it hears of it before any measurement after it.
        """
        with self.lock:
            self.commands.reset(self.wall())
            self.sim.reset(*pose)
            announce(self.sim.time)

    def run(self, alive: Callable[[], bool] = lambda: True) -> None:
        """Step until `stop` (or until `alive()` is false): the body of the physics thread."""
        while not self.stopping.is_set() and alive():
            self.wait_for_commands()
            self.step_batch()
            self.pace()

    def run_quietly(self, alive: Callable[[], bool]) -> None:
        """`run(alive)`; an exception raised once `alive()` is false or the loop is stopped ends it quietly.

        The process's shutdown (Ctrl-C) may take the middleware down between a check and a publish: a
        normal end, not an error. An exception while alive and not stopped is raised.
        """
        try:
            self.run(alive)
        except Exception:
            if alive() and not self.stopping.is_set():
                raise

    def start(self, alive: Callable[[], bool]) -> None:
        """Run `run_quietly(alive)` in a daemon thread named "physics"."""
        self.thread = threading.Thread(target=self.run_quietly, args=(alive,), name="physics", daemon=True)
        self.thread.start()

    def join(self, timeout: float = 2.0) -> None:
        """Stop the loop and wait up to `timeout` s (wall) for its thread to end (if `start` started one)."""
        self.stop()
        if self.thread is not None and self.thread.is_alive():
            self.thread.join(timeout=timeout)

    def wait_for_commands(self) -> None:
        """The lockstep: while a sender drives the robot and a batch is not buffered, wait for it (bounded)."""
        wait = self.commands.wait_time(self.batch, self.wall())
        if wait <= 0:
            return
        with self.arrived:
            self.waiting = True
            try:
                self.arrived.wait_for(lambda: self.commands.holds(self.batch) or self.stopping.is_set(), timeout=wait)
            finally:
                self.waiting = False

    def step_batch(self) -> None:
        """Step one batch of ticks, each applying the next buffered command, publishing what is due after it."""
        with self.lock:
            for _ in range(self.batch):
                command = self.commands.next_tick()
                if command is not None:
                    self.sim.set_command(command)
                self.sim.step()
                self.publish_due()

    def pace(self) -> None:
        """Sleep as long as the pace says (a lockstep wait is made up afterwards, so the pace holds on average)."""
        pause = self.pacer.sleep_for(self.sim.time, self.wall(), self.realtime_factor())
        while pause > 0 and not self.stopping.is_set():
            self.stopping.wait(min(pause, self.pace_check))
            pause = self.pacer.sleep_for(self.sim.time, self.wall(), self.realtime_factor())

    def stop(self) -> None:
        """End `run` at its next look (a wait for commands or a nap ends at once)."""
        self.stopping.set()
        with self.arrived:
            self.arrived.notify_all()
