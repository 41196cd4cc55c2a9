"""robot_sim's behaviour around the physics, without ROS: the command buffer, the lockstep wait, resets.

`CommandBuffer` holds the per-tick joint commands that came in batches, checks them, and tells the
physics loop, given the wall time, whether to wait for more before the next steps (the lockstep) and
which command each tick applies. The robot_sim node converts messages and runs the physics thread.

- A batch is refused whole (with the reason) when a posture has the wrong length or a NaN or infinite
  value; joint values beyond the limits are clamped (and said). At most `max_ticks` are buffered:
  older ticks are dropped (and counted).
- Lockstep: once commands arrive, the world waits for the next ones (fewer than a step batch
  buffered) for up to `command_wait` s of wall time since the last arrival, instead of holding the
  posture because a process lagged; after that silence the controller has stopped, and the world runs
  on holding the last posture.
- Planned time: a batch may say when its first tick is planned (JointTrajectory's header.stamp, in
  simulated time; 0: right after what is buffered). Its ticks planned for a time the robot has passed are
  dropped (and counted), so that every tick is applied at the time it was made for: a sender whose view of
  the clock is late (messages take a while on a loaded machine; the robot runs on until the first commands
  come) loses the ticks it was late for instead of shifting its whole timeline, and the clock it then sees
  is the clock of its ticks. A late batch starts the lockstep as any other: the clock waits for the
  sender. Ticks planned later than the end of the buffer are appended (a clock that went back, another
  time base): the lockstep keeps them in order.
- Reset: the buffer is cleared; for `reset_grace` s of wall time a batch that starts more than
  `reset_match` rad from the posture the robot was stood in was made for the fallen robot: dropped.
- What to say: each result carries the one line to log about it (`infos`, `warnings`), rate-limited per
  reason, so that a sender that keeps sending the same bad batch does not flood the log.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from hoap3_walk.diagnostics import Health, Level, format_value
from hoap3_walk.model.joints import NUM_JOINTS
from hoap3_walk.sim.pacing import WallPacer
from hoap3_walk.throttle import LogThrottle

MAX_BUFFERED_TICKS = 2000  # 2 s of commands at 1 ms; older ticks are dropped (and counted) beyond that
RESET_GRACE = 2.0  # s (wall) after a reset in which batches made for the robot before it are dropped ...
RESET_MATCH = 0.05  # rad: ... recognised by starting this far from the posture the robot was reset to
LOG_PERIOD = 2.0  # s (wall) between two lines of one reason; dropped batches: a quarter of it


@dataclass
class BatchResult:
    """What became of a batch: accepted (possibly clamped), or refused/dropped with the reason."""

    accepted: int = 0  # ticks buffered
    refused: str | None = None  # why the batch was refused (bad values) ...
    dropped: str | None = None  # ... or dropped (made before a reset)
    clamped: bool = False  # some values were beyond the joint limits and were clamped
    overflow: int = 0  # older ticks dropped to make room
    late: int = 0  # ticks dropped because their planned time had passed
    infos: list[str] = field(default_factory=list)  # what to log about it (at most one line, rate-limited)
    warnings: list[str] = field(default_factory=list)


@dataclass
class CommandBuffer:
    """Per-tick joint commands (rad, JOINT_NAMES order) waiting for the physics, and the lockstep's decisions."""

    lower: np.ndarray
    upper: np.ndarray
    command_wait: float = 3.0  # s (wall)
    wait_for_commands: bool = True
    max_ticks: int = MAX_BUFFERED_TICKS
    tick: float = 0.001  # s (simulated) that one command lasts: the physics step
    reset_grace: float = RESET_GRACE
    reset_match: float = RESET_MATCH
    ticks: deque = field(default_factory=deque)
    last_arrival: float = -math.inf  # wall time (s) of the last batch accepted
    reset_wall: float = -math.inf  # wall time (s) of the last reset
    applied: int = 0
    dropped: int = 0
    late: int = 0
    throttle: LogThrottle = field(default_factory=lambda: LogThrottle(period=LOG_PERIOD))

    def add(
        self,
        postures: list[np.ndarray],
        wall: float,
        posture_now: np.ndarray,
        start: float | None = None,
        now: float | None = None,
    ) -> BatchResult:
        """Buffer a batch of per-tick postures that came at wall time `wall` (s).

        `posture_now`: the robot's joint angles (rad), to recognise a batch made before a reset. `start` (s,
        simulated): when the first posture is planned (None: right after what is buffered); `now` (s): the
        simulated time at which the next tick applied starts. Postures planned before the end of what is
        buffered are late: dropped (`BatchResult.late`). The result says what to log about it.
        """
        result = self._add(postures, wall, posture_now, start, now)
        self._say(result, wall, start, now)
        return result

    def _add(
        self,
        postures: list[np.ndarray],
        wall: float,
        posture_now: np.ndarray,
        start: float | None,
        now: float | None,
    ) -> BatchResult:
        for k, values in enumerate(postures):
            values = np.asarray(values, dtype=float)
            if values.shape != (NUM_JOINTS,):
                return BatchResult(refused=f"point {k} has {values.size} positions, not {NUM_JOINTS}")
            if not np.all(np.isfinite(values)):
                return BatchResult(refused=f"point {k} has NaN or infinite positions")
        if not postures:
            return BatchResult()
        if wall - self.reset_wall < self.reset_grace:
            # commands already on their way at a reset were made for the fallen robot: a controller that
            # restarted from the new posture (the interpolator does, on robot_sim/resets) starts near it
            gap = float(np.max(np.abs(np.asarray(postures[0], dtype=float) - posture_now)))
            if gap > self.reset_match:
                return BatchResult(dropped=f"made before the reset (they start {gap:.2f} rad from the robot's posture)")
            self.reset_wall = -math.inf
        late = self._late_ticks(len(postures), start, now)
        self.late += late
        postures = postures[late:]
        clamped = [np.clip(np.asarray(q, dtype=float), self.lower, self.upper) for q in postures]
        result = BatchResult(
            accepted=len(clamped),
            clamped=any(not np.array_equal(a, b) for a, b in zip(postures, clamped, strict=True)),
            late=late,
        )
        # Even a batch too late altogether starts the lockstep: the clock then stands still for the sender to
        # catch up with it, where running on would keep every batch late on a machine slower than the lead.
        self.last_arrival = wall
        self.ticks.extend(clamped)
        while len(self.ticks) > self.max_ticks:
            self.ticks.popleft()
            self.dropped += 1
            result.overflow += 1
        return result

    def _say(self, result: BatchResult, wall: float, start: float | None, now: float | None) -> None:
        """Put into `result` the line to log about it, if its reason was not said within the throttle's period."""
        if result.refused and self.throttle.admit(result.refused, wall):
            result.warnings.append(f"joint_commands refused: {result.refused}")
        elif result.dropped and self.throttle.admit("dropped", wall, LOG_PERIOD / 4):
            result.infos.append(f"joint_commands dropped: {result.dropped}")
        elif result.late and self.throttle.admit("late", wall):
            result.infos.append(
                f"joint_commands late: {result.late} ticks planned from {start:.3f} s dropped, the clock is at "
                f"{now:.3f} s (the sender's view of the clock lags)"
            )
        elif result.clamped and self.throttle.admit("clamped", wall):
            result.warnings.append("joint_commands beyond the joint limits were clamped to them")

    def _late_ticks(self, count: int, start: float | None, now: float | None) -> int:
        """How many of `count` ticks planned from `start` (s) come before the end of the buffer (from `now`)."""
        if start is None or now is None or not (math.isfinite(start) and math.isfinite(now)):
            return 0
        end = now + len(self.ticks) * self.tick  # the time at which the first new tick would be applied
        behind = round((end - start) / self.tick)
        return min(count, max(0, behind))

    def reset(self, wall: float) -> None:
        """The robot was stood up again at wall time `wall` (s): forget the commands; start the grace."""
        self.ticks.clear()
        self.last_arrival = -math.inf
        self.reset_wall = wall

    def wait_time(self, batch: int, wall: float) -> float:
        """How long (s, wall) the physics should wait for commands before stepping `batch` ticks; 0: step now.

        It waits while a controller drives the robot (commands came less than `command_wait` ago) and
        fewer than `batch` ticks are buffered.
        """
        silence = wall - self.last_arrival
        if self.wait_for_commands and not self.holds(batch) and silence < self.command_wait:
            return self.command_wait - silence
        return 0.0

    def holds(self, batch: int) -> bool:
        """True when `batch` ticks are buffered: a wait for them (`wait_time`) is over."""
        return len(self.ticks) >= batch

    def next_tick(self) -> np.ndarray | None:
        """The command for the next physics tick, or None: hold the last one."""
        if self.ticks:
            self.applied += 1
            return self.ticks.popleft()
        return None


@dataclass(frozen=True)
class PublishSchedule:
    """Which streams are due at a physics tick: each stream every `periods[name]` ticks."""

    periods: dict[str, int]

    @classmethod
    def from_rates(cls, rates: dict[str, float], physics_dt: float) -> PublishSchedule:
        """Periods (ticks) for rates (Hz of simulated time) at a physics step `physics_dt` (s)."""
        return cls({name: max(1, round(1.0 / (rate * physics_dt))) for name, rate in rates.items()})

    def due(self, tick: int) -> list[str]:
        """The streams due at `tick`, in the order of `periods`."""
        return [name for name, period in self.periods.items() if tick % period == 0]


def sim_health(
    sim_time: float, ticks: int, buffer: CommandBuffer, fallen: bool, pacer: WallPacer | None = None
) -> Health:
    """robot_sim's status at `sim_time` (s) after `ticks` physics steps: fallen ERROR, holding the posture OK.

    Ticks held are those that applied no new command (nothing buffered): the robot holds its posture.
    With `pacer`, also how often its schedule started afresh and the wall time (s) that gave up.
    """
    values = {
        "sim_time": f"{sim_time:.3f}",
        "ticks": str(ticks),
        "ticks_applied": str(buffer.applied),
        "ticks_held": str(ticks - buffer.applied),
        "ticks_dropped": str(buffer.dropped),
        "ticks_late": str(buffer.late),
        "commands_queued": str(len(buffer.ticks)),
        "fallen": format_value(fallen),
    }
    if pacer is not None:
        values["pace_restarts"] = str(pacer.restarts)
        values["pace_lag_given_up_s"] = f"{pacer.lag_given_up:.3f}"
    if fallen:
        return Health(Level.ERROR, "fallen", values)
    return Health(Level.OK, "running", values)
