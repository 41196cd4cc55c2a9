"""The real-time module's behaviour (§VI), without ROS: start-up, pacing, the lockstep wait, restarts.

`RealtimeModule` owns the circular posture queue and the step-size interpolator and decides, given the
simulated time and the wall time it is told, when to send which motor-board ticks to the robot. The
interpolator node only converts messages and publishes what the calls return; tests drive it with
fake clocks.

- Start: nothing is sent before `joint_states` came for `STARTUP_SETTLE` s of simulated time (the
  process's subscriptions have settled and its view of the clock is fresh), nor while nobody takes
  the commands; then the interpolation starts from the measured posture. Postures that came before
  are queued.
- Pacing: ticks are sent `lead_batches` batches ahead of the simulated clock, checked at every clock
  update and at every posture. After an underrun (the clock passed the last tick sent) the lead grows
  by a batch, up to `max_lead_batches`, and shrinks back after `LEAD_DECAY` s without one.
- Lockstep: while postures keep coming (the last one less than `posture_wait` s of wall time ago, or
  feeding began that recently), an empty queue ends a batch early and the rest waits for the next
  posture; robot_sim's lockstep waits with it, so the clock stands still instead of the robot
  freezing in mid-step. Once postures stopped for longer, the last posture is held.
- Feeding: `feeding` is true while the interpolation runs, somebody (robot_sim) takes the commands and
  they reach it in time: from `sync_settle` s of simulated time without an underrun after a start
  until a restart or until nobody takes them. A gait starts its timeline only then (see the gait node),
  and the lockstep waits for its first postures. Until then the measured posture is held. Before its
  lockstep begins robot_sim runs on, and at start-up the first commands reached it up to 0.25 s after
  the clock they were planned for (measured in CI, start-up race test): robot_sim drops such ticks, and
  had they been the gait's first moves the robot would have skipped them and fallen. The interpolator
  sees that lag only as an underrun once its view of the clock catches up (0.25 s of view time in that
  run), so `sync_settle` must be longer than that; a longer lag would still get through.
- Restart: a clock gone back or a reset of the robot clears the queue and starts again from the
  measured posture, as at start-up; postures that came meanwhile were made for the robot before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from hoap3_walk.diagnostics import Health, Level, format_value
from hoap3_walk.model.joints import encoder_to_angles
from hoap3_walk.realtime import datalog
from hoap3_walk.realtime.interpolator import StepInterpolator, Take
from hoap3_walk.realtime.posture_queue import PostureQueue
from hoap3_walk.throttle import LogThrottle

MAX_START_AHEAD = 60.0  # s: a posture due later than this after the clock is refused (it would freeze the robot)
STARTUP_SETTLE = 0.1  # s (simulated) of joint_states before the first command
LEAD_DECAY = 10.0  # s (simulated) without an underrun before the extra lead shrinks by one batch
REFUSAL_LOG_PERIOD = 1.0  # s (wall): the same reason is logged at most once per period ...
REFUSAL_LOGS_PER_SECOND = 20  # ... and at most this many reasons per second, so a flood cannot flood the log
UNDERRUN_LOG_PERIOD = 1.0  # s (wall) between two underrun lines
OVERFLOW_LOG_PERIOD = 2.0  # s (wall) between two queue-overflow lines


@dataclass(frozen=True)
class RealtimeConfig:
    """How the module runs: tick (s), batch size (ticks), lead (batches) and the lockstep wait (s, wall).

    `sync_settle` (s, simulated): how long the ticks must reach robot_sim in time after a start before the gait may.
    """

    tick: float = 0.001
    batch_ticks: int = 10
    lead_batches: int = 2
    max_lead_batches: int = 8
    posture_wait: float = 2.0
    sync_settle: float = 0.3  # s (simulated) of feeding without an underrun after a start before `feeding`


@dataclass(frozen=True)
class CommandBatch:
    """Per-tick commands for robot_sim: `angles[j]` (rad, device order) is applied over tick j from `start`."""

    start: float  # s (simulated): the planned time of the first tick
    angles: np.ndarray  # (n, 21)


@dataclass(frozen=True)
class Taken:
    """A posture taken from the queue (the data log event) and the planned start of its move (s)."""

    take: Take
    start: float

    def record(
        self, time: float, fsr: np.ndarray, accel: np.ndarray, gyro: np.ndarray, encoder: np.ndarray
    ) -> np.ndarray:
        """Its §VI data log record, taken at simulated time `time` (s), with the latest sensor values.

        `fsr`: the eight FSR forces (N), `accel` (m/s^2), `gyro` (rad/s), `encoder`: the 21 joints'
        encoder pulses; NaN where not received yet. The commanded pulses are the posture's.
        """
        event = self.take
        return datalog.make_record(
            time=time,
            start_time=self.start,
            sequence=event.sequence,
            steps=event.steps,
            step_size=event.step_size,
            fsr=fsr,
            accel=accel,
            gyro=gyro,
            encoder=encoder,
            command=event.target,
        )


@dataclass
class Output:
    """What a call asks the node to publish and log."""

    batches: list[CommandBatch] = field(default_factory=list)
    taken: list[Taken] = field(default_factory=list)
    feeding: bool | None = None  # the new value of `feeding` when it changed
    infos: list[str] = field(default_factory=list)  # lines to log (already rate-limited where they need it)
    warnings: list[str] = field(default_factory=list)

    def extend(self, other: Output) -> Output:
        """Add `other`'s items after this one's; return self."""
        self.batches += other.batches
        self.taken += other.taken
        self.feeding = other.feeding if other.feeding is not None else self.feeding
        self.infos += other.infos
        self.warnings += other.warnings
        return self


@dataclass(frozen=True)
class RealtimeStatus:
    """Counters and state for the node's diagnostics."""

    started: bool
    moving: bool
    queue_length: int
    queue_capacity: int
    postures_accepted: int
    postures_refused: int
    queue_overflows: int
    postures_taken: int
    ticks_sent: int
    ticks_held: int
    ticks_waiting_for_start: int
    postures_late: int
    waits_for_postures: int
    underruns: int
    lead: float  # s the commands sent reach past the clock


def _ns(seconds: float) -> int:
    return round(seconds * 1e9)


class RealtimeModule:
    """The interpolator node's behaviour: call the `on_*` methods with the times, publish what they return."""

    def __init__(
        self, queue: PostureQueue, config: RealtimeConfig | None = None, default_step_size: float = 10.0
    ) -> None:
        self.config = config or RealtimeConfig()
        self.queue = queue
        self.interpolator = StepInterpolator(queue, self.config.tick, default_step_size)
        self.tick_ns = _ns(self.config.tick)
        self.first_state_ns: int | None = None  # stamp of the first joint_states while starting
        self.restart_pending = False  # start again from the next joint_states
        self.sent_until_ns: int | None = None  # planned simulated time at which the ticks sent are used up
        self.ticks_sent = 0
        self.ticks_sent_at_start = 0  # ticks_sent when the interpolation (re)started
        self.last_posture_wall = -math.inf  # wall time (s) of the last posture accepted, or of feeding's start
        self.waits = 0  # batches ended early because the queue was empty while postures kept coming
        self.underruns = 0
        self.extra_lead = 0  # batches added to lead_batches after underruns
        self.calm_since_ns = 0  # simulated time of the last underrun or lead decrease
        self.in_time_since_ns = 0  # simulated time of the last underrun or of the first feed after a start
        self.refused = 0
        self.overflows_logged = 0
        self.feeding = False
        self.waiting = False  # the last feed stopped for want of a posture
        self.refusals = LogThrottle(REFUSAL_LOG_PERIOD, REFUSAL_LOGS_PER_SECOND)
        self.throttle = LogThrottle(per_second=1000)  # for the module's own repeated lines

    def set_parameters(self, changes: dict[str, float]) -> None:
        """Settings changed while running (name -> value): `default_step_size`, `posture_wait`, the lead limits.

        Other names are not the module's and are ignored.
        """
        for name, value in changes.items():
            if name == "default_step_size":
                self.interpolator.default_step_size = float(value)
            elif name == "posture_wait":
                self.config = replace(self.config, posture_wait=float(value))
            elif name in ("lead_batches", "max_lead_batches"):
                self.config = replace(self.config, **{name: int(value)})

    @property
    def wants_joint_states(self) -> bool:
        """Whether joint_states matter now: while starting, and until the first tick after a start is sent.

        Until then the start posture is the latest measured one (the first ticks may wait a while for the
        gait's postures, and the robot settles meanwhile).
        """
        return not self.started or self.ticks_sent == self.ticks_sent_at_start

    @property
    def started(self) -> bool:
        """Whether the interpolation runs (started from the measured posture, no restart pending)."""
        return self.interpolator.started and not self.restart_pending

    # --- inputs ---------------------------------------------------------------------------------------

    def refuse(self, what: str, reason: str, wall: float) -> Output:
        """A refused input: counted by the caller where it counts; the reason logged at a bounded rate."""
        out = Output()
        if self.refusals.admit(reason, wall):
            out.warnings.append(f"{what} refused: {reason}")
        return out

    def refuse_posture(self, reason: str, wall: float) -> Output:
        """A joint_targets message that could not be read at wall time `wall` (s): counted, and `refuse`d."""
        self.refused += 1
        return self.refuse("joint_targets", reason, wall)

    def on_posture(
        self,
        angles: np.ndarray,
        step_size: float | None,
        duration: float | None,
        start: float | None,
        now: float,
        wall: float,
        subscribed: bool,
    ) -> Output:
        """Queue a posture (rad, device order) whose move starts at `start` (s) and lasts `duration` (s).

        `now` is the simulated time, `wall` the wall time (s); a bad posture is refused with the reason.
        Then feed: the clock may be waiting for exactly this posture (the lockstep).
        """
        try:
            if start is not None and start > now + MAX_START_AHEAD:
                raise ValueError(
                    f"header.stamp {start:.3f} s is more than {MAX_START_AHEAD:g} s ahead of the clock ({now:.3f} s)"
                )
            self.queue.push(angles, step_size=step_size, duration=duration, start_time=start)
        except ValueError as error:
            return self.refuse_posture(str(error), wall)
        out = Output()
        self.last_posture_wall = wall
        if self.queue.overflows > self.overflows_logged:
            if self.throttle.admit("overflow", wall, OVERFLOW_LOG_PERIOD):
                out.warnings.append(
                    f"posture queue full ({self.queue.capacity}): dropped the oldest posture "
                    f"({self.queue.overflows} so far)"
                )
            self.overflows_logged = self.queue.overflows
        return out.extend(self.feed(now, wall, subscribed))

    def on_joint_states(self, angles: np.ndarray, stamp: float, now: float) -> Output:
        """Measured joint angles (rad, device order) stamped `stamp` (s): while starting, they start it.

        Until the first tick is sent, the latest one is the start posture.

        The interpolation starts once joint_states came for STARTUP_SETTLE s of simulated time (messages
        queued while the process was busy starting would make the clock look older than it is).
        """
        out = Output()
        if self.started:
            if self.ticks_sent == self.ticks_sent_at_start:  # nothing sent since: start from the latest
                self.interpolator.start(angles)
            return out
        stamp_ns = _ns(stamp)
        if self.first_state_ns is None or stamp_ns < self.first_state_ns:
            self.first_state_ns = stamp_ns
        if stamp_ns - self.first_state_ns < STARTUP_SETTLE * 1e9:
            return out
        self.first_state_ns = None
        if self.restart_pending:  # what came before the restart was made for the robot before it
            self.queue.clear()
        self.interpolator.start(angles)
        self.restart_pending = False
        self.sent_until_ns = None
        self.ticks_sent_at_start = self.ticks_sent
        out.infos.append(f"starting from the measured posture at t = {now:.3f} s")
        return out

    def on_reset(self) -> Output:
        """robot_sim stood the robot up again: start again from the measured posture."""
        out = Output(
            infos=[
                f"robot_sim reset the robot: {self.queue.clear()} queued postures forgotten, "
                "restarting from joint_states"
            ]
        )
        self.restart_pending = True
        self.first_state_ns = None
        return out.extend(self._set_feeding(False, -math.inf))

    def on_clock_back(self, delta: float) -> Output:
        """The simulated clock went back by `delta` s (robot_sim restarted, a bag replayed): start again."""
        out = Output(
            warnings=[
                f"the simulated clock went back by {delta:.3f} s: {self.queue.clear()} queued "
                "postures forgotten, restarting from joint_states"
            ]
        )
        self.restart_pending = True
        return out.extend(self._set_feeding(False, -math.inf))

    def on_clock(self, delta: float, now: float, wall: float, subscribed: bool) -> Output:
        """A simulated clock update by `delta` s to `now` (s): forward, `feed`; back (or standing), `on_clock_back`."""
        if delta > 0:
            return self.feed(now, wall, subscribed)
        return self.on_clock_back(abs(delta))  # abs: a standing clock goes back by 0.000 s, not -0.000

    def on_wall_check(self, now: float, wall: float, subscribed: bool) -> Output:
        """A periodic wall-clock check: a wait for postures that lasted posture_wait ends (the last is held).

        Nothing else may come to call `feed` meanwhile: robot_sim's lockstep waits too, so the clock
        stands still.
        """
        if self.waiting and wall - self.last_posture_wall >= self.config.posture_wait:
            return self.feed(now, wall, subscribed)
        return Output()

    # --- output ---------------------------------------------------------------------------------------

    def _set_feeding(self, feeding: bool, wall: float) -> Output:
        if feeding == self.feeding:
            return Output()
        self.feeding = feeding
        if feeding:  # the lockstep from the first moment: the gait's first postures are waited for
            self.last_posture_wall = wall
        return Output(feeding=feeding)

    def feed(self, now: float, wall: float, subscribed: bool) -> Output:
        """Send batches until the commands reach the lead past the simulated clock `now` (s).

        `subscribed`: whether anybody takes the commands (robot_sim); nothing is sent while not.
        """
        out = Output()
        if not self.started:
            return out
        if not subscribed:
            if self.sent_until_ns is not None:
                out.warnings.append("no subscriber on joint_commands (robot_sim gone?): sending paused")
            self.sent_until_ns = None
            return out.extend(self._set_feeding(False, wall))
        config = self.config
        now_ns = _ns(now)
        base = config.lead_batches
        most = max(base, config.max_lead_batches)
        if self.sent_until_ns is None:
            self.sent_until_ns = self.calm_since_ns = self.in_time_since_ns = now_ns
        elif self.sent_until_ns < now_ns:
            self.underruns += 1
            self.extra_lead = min(self.extra_lead + 1, most - base)
            if self.throttle.admit("underrun", wall, UNDERRUN_LOG_PERIOD):
                out.infos.append(
                    f"underrun: the commands ended at {self.sent_until_ns * 1e-9:.3f} s, the clock is "
                    f"at {now:.3f} s; lead now {base + self.extra_lead} batches"
                )
            self.sent_until_ns = self.calm_since_ns = self.in_time_since_ns = now_ns
        elif now_ns - self.calm_since_ns > LEAD_DECAY * 1e9 and self.extra_lead > 0:
            self.extra_lead -= 1
            self.calm_since_ns = now_ns
        self.extra_lead = min(self.extra_lead, most - base)
        lead_ns = (base + self.extra_lead) * config.batch_ticks * self.tick_ns
        if self.feeding or now_ns - self.in_time_since_ns >= config.sync_settle * 1e9:
            out.extend(self._set_feeding(True, wall))
        hold = not self.feeding or wall - self.last_posture_wall >= config.posture_wait
        self.waiting = False
        while self.sent_until_ns - now_ns < lead_ns:
            complete = self._send_batch(hold, out)
            if not complete:
                self.waits += 1
                self.waiting = True
                break
        return out

    def _send_batch(self, hold: bool, out: Output) -> bool:
        """The next batch of ticks into `out`; without `hold` it ends where the queue runs empty.

        Returns whether the batch is complete.
        """
        first_tick = self.interpolator.ticks
        start_ns = self.sent_until_ns
        assert start_ns is not None, "batches are sent only by the pacing loop, after it set sent_until_ns"
        counts = self.interpolator.next_counts(self.config.batch_ticks, hold, start_ns * 1e-9)
        if len(counts) == 0:
            return False
        out.batches.append(CommandBatch(start_ns * 1e-9, encoder_to_angles(counts)))
        for event in self.interpolator.pop_events():
            out.taken.append(Taken(event, (start_ns + (event.tick - first_tick) * self.tick_ns) * 1e-9))
        self.ticks_sent += len(counts)
        self.sent_until_ns = start_ns + len(counts) * self.tick_ns
        return len(counts) == self.config.batch_ticks

    def health(self, now: float) -> Health:
        """How the real-time module is at simulated time `now` (s), for /diagnostics, with every counter."""
        st = self.status(now)
        values = {
            key: format_value(value) for key, value in vars(st).items() if key not in ("started", "moving", "lead")
        }
        values["lead_s"] = f"{st.lead:.4f}"
        if not st.started:
            return Health(Level.STALE, "waiting for joint_states", values)
        if not self.feeding:
            return Health(Level.WARN, "not feeding: robot_sim does not subscribe to joint_commands", values)
        return Health(Level.OK, "moving" if st.moving else "holding", values)

    def status(self, now: float) -> RealtimeStatus:
        """The counters for the diagnostics at simulated time `now` (s)."""
        started = self.started
        lead = self.sent_until_ns * 1e-9 - now if started and self.sent_until_ns is not None else 0.0
        interpolator, queue = self.interpolator, self.queue
        return RealtimeStatus(
            started=started,
            moving=interpolator.moving or len(queue) > 0,
            queue_length=len(queue),
            queue_capacity=queue.capacity,
            postures_accepted=queue.pushed,
            postures_refused=self.refused,
            queue_overflows=queue.overflows,
            postures_taken=interpolator.taken,
            ticks_sent=self.ticks_sent,
            ticks_held=interpolator.held_ticks,
            ticks_waiting_for_start=interpolator.scheduled_ticks,
            postures_late=interpolator.late,
            waits_for_postures=self.waits,
            underruns=self.underruns,
            lead=lead,
        )
