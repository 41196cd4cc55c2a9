"""interpolator: the real-time module of §VI — circular posture queue, step-size interpolation, data log.

Input, `joint_targets` (hoap3_walk_msgs/PostureTarget), ONE posture per message:
- `joint_names`: the 21 HOAP-3 joints (`hoap3_walk.model.joints.JOINT_NAMES`), each exactly once, in
  any order; a subset is refused. `positions`: the 21 joint angles (rad), in the order of
  `joint_names`, finite and within the URDF's joint limits (1e-6 rad of float noise is tolerated).
- How fast to move to it (at most one of these; neither: the `default_step_size` parameter):
  - `duration` > 0: the duration of the move (s, at most 60); the move takes exactly
    round(duration / tick) ticks, so a gait's timing stays exact. Zero means "not given".
  - `step_size` > 0: the paper's step size, encoder pulses per 1 ms tick, in (0, 1000] (the joints'
    5 rad/s is about 60 pulses/tick). Zero means "not given"; negative or NaN is refused.
- `header.stamp`: the simulated time at which the move to it starts (duration counts from it); it is
  waited for, holding the posture, and a move that comes late is made faster so that it still ends at
  stamp + duration (see `hoap3_walk.realtime.interpolator`). Zero: as soon as the previous move ends.
  At most 60 s ahead of the clock.
A bad message is refused whole with a logged reason (throttled per reason) and counted; it changes
nothing else (`hoap3_walk.interfaces.convert.posture_target_of` checks the shape, the posture queue
the values). Accepted postures are queued (a full queue drops its oldest posture, counted).

`joint_commands` (trajectory_msgs/JointTrajectory) for robot_sim: batches of `batch_ticks`
points (fewer when a batch waits for a posture, see Pacing), one per tick of `tick` s, joint_names =
the 21 joints in device order, positions in rad (fractional encoder counts converted back).
`header.stamp` is the planned simulated time of the batch's first tick and `points[j].time_from_start`
= (j + 1) * tick, the end of the tick that point j is applied over.

When it starts (after 0.1 s of `joint_states`, from the measured posture), how it paces the ticks
ahead of the clock, the lockstep wait for postures, underruns and restarts (the clock gone back, or
`robot_sim/resets`): `hoap3_walk.realtime.module`, which this node wires to the topics.

`data_log` (hoap3_walk_msgs/DataLog): one record each time a posture is taken from the queue, with the
latest `foot_pressure` (hoap3_walk_msgs/FootPressure), `imu/data_raw` and `joint_states`: the time it
was taken (header.stamp), the move's start time, sequence number, steps and step size, the eight FSR
forces, accelerometer, gyro, and the encoder and commanded pulses of the 21 joints (sensors not received
yet are NaN; `hoap3_walk.realtime.datalog` is the record's layout in the core).

`interpolator/feeding` (std_msgs/Bool, latched): true while the interpolation runs and robot_sim takes
the commands; gait_generator starts its timeline only then (postures made before would pile up in the
queue, overflow it, and be played late at twice their pace).

`interpolator/status` (diagnostic_msgs/DiagnosticArray), 1 Hz of simulated time: queue length and
capacity, postures accepted, refused, dropped (overflows) and taken, ticks sent and held, estimated
underruns (robot_sim may have run dry), the lead (s).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType, TimeJump
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, Header
from trajectory_msgs.msg import JointTrajectory

from hoap3_walk.interfaces import convert
from hoap3_walk.nodes.convert import joint_commands_msg, stamp
from hoap3_walk.nodes.diagnostics import TOPIC as DIAGNOSTICS
from hoap3_walk.nodes.diagnostics import log_lines, status_message
from hoap3_walk.nodes.latest_sensors import LatestSensors
from hoap3_walk.nodes.params import declare_all, refuse_non_finite
from hoap3_walk.nodes.qos import LATCHED
from hoap3_walk.nodes.run import run
from hoap3_walk.nodes.sim_clock import on_clock_update
from hoap3_walk.realtime.module import Output, Taken
from hoap3_walk.realtime.node_parameters import INTERPOLATOR_PARAMETERS, realtime_module
from hoap3_walk_msgs.msg import DataLog, PostureTarget


class Interpolator(Node):
    """Converts joint_targets and sensor messages for the real-time module and publishes what it returns."""

    def __init__(self) -> None:
        super().__init__("interpolator")
        values = declare_all(self, INTERPOLATOR_PARAMETERS)
        tick, batch_ticks = values["tick"], values["batch_ticks"]
        self.add_on_set_parameters_callback(refuse_non_finite)
        if not self.get_parameter("use_sim_time").value:
            self.get_logger().warn("use_sim_time is false: commands are paced by the wall clock, not robot_sim's")

        self.module = realtime_module(values)  # raises on a bad URDF, with the reason
        self.add_post_set_parameters_callback(self.on_parameters_set)

        self.from_start = [convert.duration_msg((j + 1) * tick) for j in range(batch_ticks)]

        self.commands_pub = self.create_publisher(JointTrajectory, "joint_commands", 20)
        self.log_pub = self.create_publisher(DataLog, "data_log", 100)
        self.status_pub = self.create_publisher(DiagnosticArray, "interpolator/status", 10)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.feeding_pub = self.create_publisher(Bool, "interpolator/feeding", LATCHED)
        self.feeding_pub.publish(Bool(data=False))
        self.create_subscription(PostureTarget, "joint_targets", self.on_target, 50)
        self.create_subscription(Header, "robot_sim/resets", self.on_reset, 10)
        self.sensors = LatestSensors(self, self.refuse, self.on_joint_states, lambda: self.module.wants_joint_states)
        self.create_timer(1.0, self.publish_status)
        # While the module waits for postures the clock may stand still: a wall-clock check ends the wait.
        self.create_timer(0.05, self.on_wait_check, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        if self.get_parameter("use_sim_time").value:
            # Feed on every /clock update: the freshest view of the simulated time, and no timer that
            # would cost another turn of the executor per update.
            self.jump_handle = on_clock_update(self, self.on_time_jump)
        else:
            self.create_timer(batch_ticks * tick, self.on_feed)
        self.get_logger().info(
            f"queue of {values['queue_capacity']} postures, batches of {batch_ticks} ticks of "
            f"{tick * 1e3:g} ms; waiting for joint_states"
        )

    def on_parameters_set(self, parameters: list[Parameter]) -> None:
        """Apply writable parameters (the ranges were checked by the descriptors)."""
        self.module.set_parameters({p.name: p.value for p in parameters})

    def now(self) -> float:
        """The simulated time (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def subscribed(self) -> bool:
        """Whether anybody (robot_sim) takes the commands."""
        return self.commands_pub.get_subscription_count() > 0

    def publish(self, out: Output) -> None:
        """Publish the commands, data log records and feeding state of `out`, and log its lines."""
        for batch in out.batches:
            self.commands_pub.publish(joint_commands_msg(stamp(batch.start), batch.angles, self.from_start))
        if out.taken:
            self.sensors.read()
            now = self.now()
            for taken in out.taken:
                self.publish_data_log(taken, now)
        if out.feeding is not None:
            self.feeding_pub.publish(Bool(data=out.feeding))
        log_lines(self, out)

    # --- inputs ---------------------------------------------------------------------------------------

    def on_time_jump(self, jump: TimeJump) -> None:
        """A /clock update: feed robot_sim; a clock gone back starts again from joint_states."""
        delta = jump.delta.nanoseconds * 1e-9
        self.publish(self.module.on_clock(delta, self.now(), time.monotonic(), self.subscribed()))

    def on_feed(self) -> None:
        """Send what is due."""
        self.publish(self.module.feed(self.now(), time.monotonic(), self.subscribed()))

    def on_wait_check(self) -> None:
        """Once postures stopped for posture_wait (wall), hold the last one instead of waiting."""
        self.publish(self.module.on_wall_check(self.now(), time.monotonic(), self.subscribed()))

    def on_reset(self, msg: Header) -> None:
        """robot_sim stood the robot up again: start again from the measured posture."""
        self.publish(self.module.on_reset())

    def on_target(self, msg: PostureTarget) -> None:
        """Queue the posture of a `joint_targets` message, or refuse it with the reason."""
        wall = time.monotonic()
        try:
            angles, step_size, duration, start = convert.posture_target_of(msg)
        except ValueError as error:
            self.publish(self.module.refuse_posture(str(error), wall))
            return
        self.publish(self.module.on_posture(angles, step_size, duration, start, self.now(), wall, self.subscribed()))

    def refuse(self, topic: str, reason: str) -> None:
        """Log why a sensor message was refused (rate-limited)."""
        self.publish(self.module.refuse(topic, reason, time.monotonic()))

    def on_joint_states(self, angles: np.ndarray, stamp: float) -> None:
        """A joint measurement (rad, at `stamp` s): while starting, it starts the interpolation."""
        self.publish(self.module.on_joint_states(angles, stamp, self.now()))

    # --- output ---------------------------------------------------------------------------------------

    def publish_data_log(self, taken: Taken, now: float) -> None:
        """The §VI data log record of a posture taken from the queue, with the latest sensor values."""
        sensors = self.sensors
        record = taken.record(now, sensors.fsr, sensors.accel, sensors.gyro, sensors.encoder)
        self.log_pub.publish(convert.data_log_msg(record))

    def publish_status(self) -> None:
        """Queue and tick counters as a diagnostic_msgs/DiagnosticArray, on interpolator/status and /diagnostics."""
        now = self.now()
        msg = DiagnosticArray(status=[status_message(self.get_name(), self.module.health(now))])
        msg.header.stamp = stamp(now)
        self.status_pub.publish(msg)
        self.diagnostics_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the interpolator until Ctrl-C or SIGTERM; a bad URDF or parameter ends it at once with the reason."""
    return run(Interpolator, args, name="interpolator")


if __name__ == "__main__":
    sys.exit(main())
