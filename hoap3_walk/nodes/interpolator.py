"""interpolator: the real-time module of §VI — circular posture queue, step-size interpolation, data log.

Input, `joint_targets` (trajectory_msgs/JointTrajectory), ONE posture per message:
- `joint_names`: the 21 HOAP-3 joints (`hoap3_walk.model.joints.JOINT_NAMES`), each exactly once, in
  any order; a subset is refused.
- `points`: exactly one point. `points[0].positions`: the 21 joint angles (rad), in the order of
  `joint_names`, finite and within the URDF's joint limits (1e-6 rad of float noise is tolerated).
- How fast to move to it (at most one of these; neither: the `default_step_size` parameter):
  - `points[0].time_from_start` > 0: the duration of the move (s, at most 60); the move takes exactly
    round(duration / tick) ticks, so a gait's timing stays exact. Zero means "not given".
  - `points[0].effort = [step_size]`: the paper's step size, encoder pulses per 1 ms tick, in
    (0, 1000] (the joints' 5 rad/s is about 60 pulses/tick); `effort` must be empty or one value.
- `header.stamp`: the simulated time at which the move to it starts (the JointTrajectory convention:
  time_from_start counts from it); it is waited for, holding the posture, and a move that comes late
  is made faster so that it still ends at stamp + duration (see `hoap3_walk.realtime.interpolator`).
  Zero: as soon as the previous move ends. At most 60 s ahead of the clock.
- `velocities` and `accelerations` are ignored.
A bad message is refused whole with a logged reason (throttled per reason) and counted; it changes
nothing else. Accepted postures are queued (a full queue drops its oldest posture, counted).

Output, `joint_commands` (trajectory_msgs/JointTrajectory) for robot_sim: batches of `batch_ticks`
points (fewer when a batch waits for a posture, see Pacing), one per tick of `tick` s, joint_names =
the 21 joints in device order, positions in rad (fractional encoder counts converted back).
`header.stamp` is the planned simulated time of the batch's first tick and `points[j].time_from_start`
= (j + 1) * tick, the end of the tick that point j is applied over.

Start: nothing is sent before `joint_states` have come for 0.1 s of simulated time (so that this
process's subscriptions have settled and its view of the clock is fresh), nor while no one subscribes
to `joint_commands`. The current posture starts as the measured one, so the first move starts where
the robot is; postures that arrive before are queued.

Pacing: then one tick is sent per tick of simulated time, checked at every `/clock` update (with
use_sim_time true; otherwise once a batch on the wall clock) and at every posture that arrives,
`lead_batches` batches ahead of the clock, so robot_sim does not run dry while the latency stays a
couple of batches (about 20 ms). While postures keep coming (the last one less than `posture_wait`
s of wall time ago), an empty queue ends the batch early and the rest waits for the next posture:
robot_sim's lockstep waits with it, so a gait generator that falls behind on a loaded machine slows
the simulated time down instead of freezing the robot for a moment in the middle of a step (which
the robot's dynamics would feel). When postures stop for longer (gait_generator gone), or before the
first one, the last posture is held. When the clock passed the last tick sent (an underrun:
robot_sim held its posture meanwhile), the lead grows by a batch, up to `max_lead_batches`, and
shrinks back after 10 s of simulated time without one. robot_sim does not report how many ticks it
has buffered, so a delay in delivering the commands to it is not seen here: the planned times are
when robot_sim applies the ticks only up to that transport delay (typically a few ms).

`data_log` (std_msgs/Float64MultiArray): one record each time a posture is taken from the queue,
with the latest `foot_pressure`, `imu/data_raw` and `joint_states`: 61 values, layout in
`hoap3_walk.realtime.datalog` (time, start_time, sequence, steps, step_size, fsr[8], accel[3],
gyro[3], encoder[21], command[21]); the layout's one dimension is labelled with the fields.

`interpolator/status` (diagnostic_msgs/DiagnosticArray), 1 Hz of simulated time: queue length and
capacity, postures accepted, refused, dropped (overflows) and taken, ticks sent and held, estimated
underruns (robot_sim may have run dry), the lead (s).

If the simulated clock goes backwards (robot_sim restarted, a bag replayed), or robot_sim says on
`robot_sim/resets` (std_msgs/Header) that it stood the robot up again, the queue is cleared and the
interpolator starts again from the measured posture (`joint_states` for 0.1 s, as at start-up); the
postures that came meanwhile were made for the robot before the reset and are dropped too.
"""

from __future__ import annotations

import functools
import math
import sys
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType, TimeJump
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hoap3_walk.model.joints import JOINT_NAMES, NUM_JOINTS, angles_to_encoder, encoder_to_angles, joint_table
from hoap3_walk.nodes.convert import stamp
from hoap3_walk.nodes.params import declare, refuse_non_finite
from hoap3_walk.nodes.sim_clock import on_clock_update
from hoap3_walk.nodes.spinning import spin
from hoap3_walk.realtime import datalog
from hoap3_walk.realtime.interpolator import StepInterpolator, Take
from hoap3_walk.realtime.posture_queue import MAX_STEP_SIZE, PostureQueue
from hoap3_walk.resources import urdf_path

NUM_FSR = 8
MAX_START_AHEAD = 60.0  # s: a posture due later than this after the clock is refused (it would freeze the robot)
STARTUP_SETTLE = 0.1  # s (simulated) of joint_states before the first command (see on_joint_states)
LEAD_DECAY = 10.0  # s (simulated) without an underrun before the extra lead shrinks by one batch
REFUSAL_LOG_PERIOD = 1.0  # s (wall): the same reason is logged at most once per period ...
REFUSAL_LOGS_PER_SECOND = 20  # ... and at most this many reasons per second, so a flood cannot flood the log


def names_reason(names: list[str]) -> str | None:
    """Why a list of joint names is not the 21 HOAP-3 joints each once, or None."""
    if len(names) == NUM_JOINTS and set(names) == set(JOINT_NAMES):
        return None
    missing = [n for n in JOINT_NAMES if n not in names]
    unknown = sorted({n for n in names if n not in JOINT_NAMES})
    repeated = sorted({n for n in names if names.count(n) > 1})
    parts = [f"{len(names)} names"]
    parts += [f"missing {missing}"] if missing else []
    parts += [f"unknown {unknown}"] if unknown else []
    parts += [f"repeated {repeated}"] if repeated else []
    return f"joint_names must be the {NUM_JOINTS} HOAP-3 joints each once: " + ", ".join(parts)


def posture_from_message(msg: JointTrajectory) -> tuple[np.ndarray, float | None, float | None, float | None]:
    """The posture of a `joint_targets` message: (angles, step size or None, duration or None, start or None).

    Angles in device order (rad), step size in pulses/tick, duration and start time (header.stamp,
    None when zero) in s. Raises ValueError with the reason when the message's shape is wrong; the
    values themselves (finite, joint limits, ranges) are checked by `PostureQueue.push`.
    """
    names = list(msg.joint_names)
    reason = names_reason(names)
    if reason:
        raise ValueError(reason)
    if len(msg.points) != 1:
        raise ValueError(f"needs exactly one point (one posture per message), got {len(msg.points)}")
    point = msg.points[0]
    values = np.asarray(point.positions, dtype=float)
    if values.shape != (NUM_JOINTS,):
        raise ValueError(f"points[0] has {values.size} positions, not {NUM_JOINTS}")
    angles = values[[names.index(n) for n in JOINT_NAMES]]
    if len(point.effort) > 1:
        raise ValueError(f"points[0].effort must be empty or [step size], got {len(point.effort)} values")
    step_size = float(point.effort[0]) if len(point.effort) == 1 else None
    seconds = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9
    duration = seconds if seconds != 0 else None
    start = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    return angles, step_size, duration, (start if start != 0 else None)


class Interpolator(Node):
    """Queues postures from `joint_targets` and feeds robot_sim one interpolated command per tick."""

    def __init__(self) -> None:
        super().__init__("interpolator")
        self.tick = declare(self, "tick", 0.001, "motor-board tick (s): one command per tick; equal to robot_sim's "
                            "physics_dt", 1e-4, 1e-2, read_only=True)
        capacity = declare(self, "queue_capacity", 64, "postures the circular queue holds; when full, the oldest is "
                           "dropped (and counted)", 1, 100_000, read_only=True)
        self.batch_ticks = declare(self, "batch_ticks", 10, "ticks per joint_commands message", 1, 1000,
                                   read_only=True)
        declare(self, "lead_batches", 2, "batches sent ahead of the simulated clock (more: fewer underruns on a "
                "loaded machine, more latency)", 1, 100)
        declare(self, "max_lead_batches", 8, "the lead grows by one batch per underrun up to this many batches",
                1, 100)
        self.posture_wait = declare(self, "posture_wait", 2.0, "wall time (s) since the last posture during which an "
                                    "empty queue waits for the next posture instead of holding the last one (the "
                                    "lockstep); 0 always holds", 0.0, 10.0)
        declare(self, "default_step_size", 10.0, "step size (encoder pulses per tick) of postures that carry "
                "neither a step size nor a duration", 0.01, MAX_STEP_SIZE)
        urdf_file = declare(self, "urdf_file", "", "robot URDF for the joint limits; empty: the package's "
                            "urdf/hoap3.urdf", read_only=True)
        self.add_on_set_parameters_callback(refuse_non_finite)
        if not self.get_parameter("use_sim_time").value:
            self.get_logger().warn("use_sim_time is false: commands are paced by the wall clock, not robot_sim's")

        joints = joint_table(urdf_file or urdf_path())
        self.queue = PostureQueue(capacity, np.array([j.lower for j in joints]), np.array([j.upper for j in joints]))
        self.interpolator = StepInterpolator(self.queue, self.tick, self.get_parameter("default_step_size").value)
        self.add_post_set_parameters_callback(self.on_parameters_set)

        self.fsr = np.full(NUM_FSR, math.nan)
        self.accel = np.full(3, math.nan)
        self.gyro = np.full(3, math.nan)
        self.encoder = np.full(NUM_JOINTS, math.nan)
        self.first_state_ns: int | None = None  # stamp of the first joint_states while starting
        self.restart_pending = False  # the clock went back: start again from the next joint_states
        self.tick_ns = round(self.tick * 1e9)
        # planned simulated time (ns, exact integers: no drift) at which the ticks sent so far are used up
        self.sent_until_ns: int | None = None
        self.from_start = [self.duration((j + 1) * self.tick) for j in range(self.batch_ticks)]
        self.ticks_sent = 0
        self.last_posture_wall = -math.inf  # time.monotonic() of the last posture accepted
        self.waits = 0  # batches ended early because the queue was empty while postures kept coming
        self.underruns = 0
        self.extra_lead = 0  # batches added to lead_batches after underruns
        self.calm_since_ns = 0  # simulated time (ns) of the last underrun or lead decrease
        self.refused = 0
        self.overflows_logged = 0
        self._refusal_logged: dict[str, float] = {}
        self._refusal_window: list[float] = []

        self.commands_pub = self.create_publisher(JointTrajectory, "joint_commands", 20)
        self.log_pub = self.create_publisher(Float64MultiArray, "data_log", 100)
        self.status_pub = self.create_publisher(DiagnosticArray, "interpolator/status", 10)
        self.create_subscription(JointTrajectory, "joint_targets", self.on_target, 50)
        self.create_subscription(Header, "robot_sim/resets", self.on_reset, 10)
        # The sensors are only read for the data log (once per posture): keep their latest bytes and
        # deserialize on demand, which saves most of this process's time per sensor message.
        self.raw: dict[str, bytes | None] = {"joint_states": None, "imu/data_raw": None, "foot_pressure": None}
        self.decoded: dict[str, bytes | None] = dict(self.raw)
        # Best effort (the sensor data QoS) matches any publisher, so these need no QoS event handlers,
        # which would cost every turn of the executor.
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        self.create_subscription(JointState, "joint_states", self.on_raw_joint_states, qos_profile_sensor_data,
                                 raw=True, event_callbacks=quiet)
        for topic, msg_type in (("imu/data_raw", Imu), ("foot_pressure", Float64MultiArray)):
            self.create_subscription(msg_type, topic, functools.partial(self.raw.__setitem__, topic),
                                     qos_profile_sensor_data, raw=True, event_callbacks=quiet)
        self.create_timer(1.0, self.publish_status)
        # While it waits for postures, nothing else may come to call on_feed (robot_sim's lockstep waits
        # too, so the clock stands still): a wall-clock check ends the wait after posture_wait.
        self.waiting = False
        self.create_timer(0.05, self.on_wait_check, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        if self.get_parameter("use_sim_time").value:
            # Feed on every /clock update: the freshest view of the simulated time, and no timer that
            # would cost another turn of the executor per update.
            self.jump_handle = on_clock_update(self, self.on_time_jump)
        else:
            self.create_timer(self.batch_ticks * self.tick, self.on_feed)
        self.get_logger().info(f"queue of {capacity} postures, batches of {self.batch_ticks} ticks of "
                               f"{self.tick * 1e3:g} ms; waiting for joint_states")

    def on_parameters_set(self, parameters: list[Parameter]) -> None:
        """Apply a new default step size or posture wait (the ranges were checked by the descriptors)."""
        for parameter in parameters:
            if parameter.name == "default_step_size":
                self.interpolator.default_step_size = parameter.value
            elif parameter.name == "posture_wait":
                self.posture_wait = parameter.value

    def on_time_jump(self, jump: TimeJump) -> None:
        """A /clock update: feed robot_sim.

        When the clock went back (robot_sim restarted, a bag replayed), forget the queue and start again
        from joint_states.
        """
        if jump.delta.nanoseconds > 0:
            self.on_feed()
            return
        self.get_logger().warn(f"the simulated clock went back by {-jump.delta.nanoseconds * 1e-9:.3f} s: "
                               f"{self.queue.clear()} queued postures forgotten, restarting from joint_states")
        self.restart_pending = True

    def on_reset(self, msg: Header) -> None:
        """robot_sim stood the robot up again: start again from the measured posture."""
        self.get_logger().info(f"robot_sim reset the robot: {self.queue.clear()} queued postures forgotten, "
                               "restarting from joint_states")
        self.restart_pending = True
        self.first_state_ns = None

    def now(self) -> float:
        """The simulated time (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    # --- inputs ---------------------------------------------------------------------------------------

    def refuse(self, what: str, reason: str) -> None:
        """Log why an input was refused, at most once per REFUSAL_LOG_PERIOD per reason."""
        wall = time.monotonic()
        if wall - self._refusal_logged.get(reason, -math.inf) < REFUSAL_LOG_PERIOD:
            return
        self._refusal_window = [t for t in self._refusal_window if wall - t < 1.0]
        if len(self._refusal_window) >= REFUSAL_LOGS_PER_SECOND:
            return
        if len(self._refusal_logged) > 1000:  # varying reasons (values in them) must not grow this forever
            self._refusal_logged.clear()
        self._refusal_logged[reason] = wall
        self._refusal_window.append(wall)
        self.get_logger().warn(f"{what} refused: {reason}")

    def on_target(self, msg: JointTrajectory) -> None:
        """Queue the posture of a `joint_targets` message, or refuse it with the reason."""
        try:
            angles, step_size, duration, start = posture_from_message(msg)
            if start is not None and start > self.now() + MAX_START_AHEAD:
                raise ValueError(f"header.stamp {start:.3f} s is more than {MAX_START_AHEAD:g} s ahead of the "
                                 f"clock ({self.now():.3f} s)")
            self.queue.push(angles, step_size=step_size, duration=duration, start_time=start)
        except ValueError as error:
            self.refused += 1
            self.refuse("joint_targets", str(error))
            return
        self.last_posture_wall = time.monotonic()
        if self.queue.overflows > self.overflows_logged:
            self.get_logger().warn(f"posture queue full ({self.queue.capacity}): dropped the oldest posture "
                                   f"({self.queue.overflows} so far)", throttle_duration_sec=2.0)
            self.overflows_logged = self.queue.overflows
        self.on_feed()  # the clock may be waiting for exactly this posture (lockstep)

    def on_raw_joint_states(self, data: bytes) -> None:
        """Keep the latest joint_states; until started, each one is read (the start waits for them)."""
        self.raw["joint_states"] = data
        if not self.interpolator.started or self.restart_pending:
            self.read_sensors()

    def read_sensors(self) -> None:
        """Deserialize and check the sensor messages that came since the last call."""
        readers = {"joint_states": (JointState, self.on_joint_states), "imu/data_raw": (Imu, self.on_imu),
                   "foot_pressure": (Float64MultiArray, self.on_foot_pressure)}
        for topic, (msg_type, read) in readers.items():
            data = self.raw[topic]
            if data is not None and data is not self.decoded[topic]:
                self.decoded[topic] = data
                try:
                    msg = deserialize_message(data, msg_type)
                except Exception as error:  # the bytes are outside input: never let them end the node
                    self.refuse(topic, f"cannot deserialize: {error}")
                    continue
                read(msg)

    def on_joint_states(self, msg: JointState) -> None:
        """Keep the encoder values; the first message starts the interpolation from them."""
        names = list(msg.name)
        reason = names_reason(names)
        if reason is None and len(msg.position) != NUM_JOINTS:
            reason = f"{len(msg.position)} positions for {NUM_JOINTS} names"
        if reason is None:
            angles = np.asarray(msg.position, dtype=float)[[names.index(n) for n in JOINT_NAMES]]
            if not np.all(np.isfinite(angles)):
                reason = "NaN or infinite positions"
        if reason is not None:
            self.refuse("joint_states", reason)
            return
        self.encoder = angles_to_encoder(angles)
        if not self.interpolator.started or self.restart_pending:
            # start-up: let this process's subscriptions run for a while (messages queued while it was
            # busy starting would make the clock look older than it is and the first ticks late)
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if self.first_state_ns is None or stamp_ns < self.first_state_ns:
                self.first_state_ns = stamp_ns
            if stamp_ns - self.first_state_ns < STARTUP_SETTLE * 1e9:
                return
            self.first_state_ns = None
            if self.restart_pending:  # what came before the restart was made for the robot before it
                self.queue.clear()
            self.interpolator.start(angles)
            self.restart_pending = False
            self.sent_until_ns = None
            self.get_logger().info(f"starting from the measured posture at t = {self.now():.3f} s")

    def on_imu(self, msg: Imu) -> None:
        """Keep the latest accelerometer (m/s^2) and gyro (rad/s) values."""
        a, w = msg.linear_acceleration, msg.angular_velocity
        accel, gyro = np.array([a.x, a.y, a.z]), np.array([w.x, w.y, w.z])
        if not (np.all(np.isfinite(accel)) and np.all(np.isfinite(gyro))):
            self.refuse("imu/data_raw", "NaN or infinite values")
            return
        self.accel, self.gyro = accel, gyro

    def on_foot_pressure(self, msg: Float64MultiArray) -> None:
        """Keep the latest 8 FSR forces (N)."""
        forces = np.asarray(msg.data, dtype=float)
        if forces.shape != (NUM_FSR,) or not np.all(np.isfinite(forces)):
            self.refuse("foot_pressure", f"needs {NUM_FSR} finite forces, got {forces.size} values")
            return
        self.fsr = forces

    # --- output ---------------------------------------------------------------------------------------

    def on_feed(self) -> None:
        """Send batches until the commands reach the lead past the simulated clock.

        The lead is `lead_batches` batches, plus one more after each underrun (the clock reached the
        last tick sent: this process was held up and robot_sim may have held its posture meanwhile),
        up to `max_lead_batches`; it shrinks back by one batch per LEAD_DECAY s without an underrun.
        Nothing is sent while no one subscribes to `joint_commands` (robot_sim not up, or gone).
        """
        if not self.interpolator.started or self.restart_pending:
            return
        if self.commands_pub.get_subscription_count() == 0:
            if self.sent_until_ns is not None:
                self.get_logger().warn("no subscriber on joint_commands (robot_sim gone?): sending paused")
            self.sent_until_ns = None
            return
        now_ns = self.get_clock().now().nanoseconds
        base = self.get_parameter("lead_batches").value
        most = max(base, self.get_parameter("max_lead_batches").value)
        if self.sent_until_ns is None:
            self.sent_until_ns = self.calm_since_ns = now_ns
        elif self.sent_until_ns < now_ns:
            self.underruns += 1
            self.extra_lead = min(self.extra_lead + 1, most - base)
            self.get_logger().info(f"underrun: the commands ended at {self.sent_until_ns * 1e-9:.3f} s, the clock "
                                   f"is at {now_ns * 1e-9:.3f} s; lead now {base + self.extra_lead} batches",
                                   throttle_duration_sec=1.0)
            self.sent_until_ns = self.calm_since_ns = now_ns
        elif now_ns - self.calm_since_ns > LEAD_DECAY * 1e9 and self.extra_lead > 0:
            self.extra_lead -= 1
            self.calm_since_ns = now_ns
        self.extra_lead = min(self.extra_lead, most - base)
        lead_ns = (base + self.extra_lead) * self.batch_ticks * self.tick_ns
        hold = time.monotonic() - self.last_posture_wall >= self.posture_wait
        self.waiting = False
        while self.sent_until_ns - now_ns < lead_ns:
            if not self.send_batch(now_ns * 1e-9, hold):
                self.waits += 1
                self.waiting = True
                break

    def on_wait_check(self) -> None:
        """Once postures stopped for posture_wait (wall), hold the last one instead of waiting."""
        if self.waiting and time.monotonic() - self.last_posture_wall >= self.posture_wait:
            self.on_feed()

    def send_batch(self, now: float, hold: bool = True) -> bool:
        """Publish the next `batch_ticks` commands, and a data log record for each posture taken.

        Without `hold` the batch ends where the queue runs empty; returns whether it is complete.
        """
        first_tick = self.interpolator.ticks
        counts = self.interpolator.next_counts(self.batch_ticks, hold, self.sent_until_ns * 1e-9)
        if len(counts) == 0:
            return False
        angles = encoder_to_angles(counts)
        msg = JointTrajectory(joint_names=list(JOINT_NAMES))
        msg.header.stamp = stamp(self.sent_until_ns * 1e-9)
        msg.points = [JointTrajectoryPoint(positions=row.tolist(), time_from_start=self.from_start[j])
                      for j, row in enumerate(angles)]
        self.commands_pub.publish(msg)
        for event in self.interpolator.pop_events():
            start_ns = self.sent_until_ns + (event.tick - first_tick) * self.tick_ns
            self.publish_data_log(event, now, start_ns * 1e-9)
        self.ticks_sent += len(angles)
        self.sent_until_ns += len(angles) * self.tick_ns
        return len(angles) == self.batch_ticks

    @staticmethod
    def duration(seconds: float) -> Duration:
        """builtin_interfaces/Duration of a non-negative time in seconds."""
        nanoseconds = round(seconds * 1e9)
        return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)

    def publish_data_log(self, event: Take, now: float, start_time: float) -> None:
        """The §VI data log record of a posture taken from the queue, with the latest sensor values."""
        self.read_sensors()
        record = datalog.make_record(time=now, start_time=start_time, sequence=event.sequence, steps=event.steps,
                                     step_size=event.step_size, fsr=self.fsr, accel=self.accel, gyro=self.gyro,
                                     encoder=self.encoder, command=event.target)
        msg = Float64MultiArray(data=record.tolist())
        msg.layout.dim = [MultiArrayDimension(label=datalog.LABEL, size=datalog.SIZE, stride=datalog.SIZE)]
        self.log_pub.publish(msg)

    def publish_status(self) -> None:
        """Queue and tick counters as a diagnostic_msgs/DiagnosticArray."""
        now = self.now()
        started = self.interpolator.started and not self.restart_pending
        status = DiagnosticStatus(name="interpolator", hardware_id="hoap3")
        if not started:
            status.level, status.message = DiagnosticStatus.WARN, "waiting for joint_states"
        else:
            status.level = DiagnosticStatus.OK
            status.message = "moving" if self.interpolator.moving or len(self.queue) else "holding"
        lead = (self.sent_until_ns * 1e-9 - now) if started and self.sent_until_ns is not None else 0.0
        values = {
            "queue_length": len(self.queue), "queue_capacity": self.queue.capacity,
            "postures_accepted": self.queue.pushed, "postures_refused": self.refused,
            "queue_overflows": self.queue.overflows, "postures_taken": self.interpolator.taken,
            "ticks_sent": self.ticks_sent, "ticks_held": self.interpolator.held_ticks,
            "ticks_waiting_for_start": self.interpolator.scheduled_ticks, "postures_late": self.interpolator.late,
            "waits_for_postures": self.waits, "underruns": self.underruns, "lead_s": f"{lead:.4f}",
        }
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = stamp(now)
        self.status_pub.publish(msg)


def main(args: list[str] | None = None) -> None:
    """Run the interpolator until Ctrl-C; a bad URDF or parameter ends it at once with the reason."""
    rclpy.init(args=args)
    node = None
    try:
        node = Interpolator()
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (OSError, ValueError, ParameterException) as error:  # UrdfError is a ValueError
        rclpy.logging.get_logger("interpolator").fatal(str(error))
        sys.exit(1)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
