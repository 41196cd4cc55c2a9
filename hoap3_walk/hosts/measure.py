"""The command path ui -> robot measured, without ROS: posture latency, queue depth, stalls of the ui host.

A probe on the robot host hears what the real-time module hears: each posture (`joint_targets`) with the
wall times DDS gives it (its source timestamp on the ui host and its reception here; the hosts share one
machine's clock, so the difference is the crossing of the network stack), each posture taken from the queue
(`data_log`, which carries the posture's number among those accepted), and the status counters of
robot_sim and the interpolator. `PostureFlow` keeps latencies and the queue depth over simulated time;
`Counters` and `stall_trial` turn counter snapshots around a stall of the ui host into its outcome.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np


def percentile(values: Sequence[float], q: float) -> float:
    """The q-th percentile of `values` (NaN for none)."""
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else math.nan


@dataclass
class PostureFlow:
    """Postures received at the robot and taken from its queue: latencies (s) and queue depth over time."""

    latencies: list[float] = field(default_factory=list)  # s, source stamp (ui) to reception (robot)
    received: int = 0  # postures this probe has heard
    offset: int | None = None  # postures the interpolator had accepted before the probe heard any
    depth: list[tuple[float, int]] = field(default_factory=list)  # (simulated s, postures queued)
    refused: int = 0  # latencies that made no sense (negative, NaN)

    def on_posture(self, source_ns: int, received_ns: int) -> None:
        """A posture heard at the robot, with its DDS source and reception times (ns, one machine's clock)."""
        self.received += 1
        latency = (received_ns - source_ns) * 1e-9
        if not math.isfinite(latency) or latency < 0 or source_ns <= 0:
            self.refused += 1
            return
        self.latencies.append(latency)

    def on_accepted_count(self, accepted: int) -> None:
        """The interpolator's own count of accepted postures (its status), to align the probe's count once."""
        if self.offset is None and accepted >= 0:
            self.offset = accepted - self.received

    def on_taken(self, sim_time: float, sequence: int) -> None:
        """The posture numbered `sequence` (from 0, among the accepted) left the queue at `sim_time` (s)."""
        if self.offset is None:
            return
        self.depth.append((sim_time, max(0, self.received + self.offset - (sequence + 1))))

    def summary(self, since: float = -math.inf) -> dict[str, float | int]:
        """Latency percentiles (s) and the queue depth's range from simulated time `since` on."""
        depths = [d for t, d in self.depth if t >= since]
        return {
            "postures_received": self.received,
            "posture_latency_p50_s": percentile(self.latencies, 50),
            "posture_latency_p90_s": percentile(self.latencies, 90),
            "posture_latency_p99_s": percentile(self.latencies, 99),
            "posture_latency_max_s": max(self.latencies) if self.latencies else math.nan,
            "queue_depth_min": min(depths) if depths else -1,
            "queue_depth_max": max(depths) if depths else -1,
            "queue_depth_mean": float(np.mean(depths)) if depths else math.nan,
        }

    def depth_series(self, since: float, until: float, step: float = 0.1) -> list[tuple[float, int]]:
        """The queue depth over [since, until] (simulated s), the deepest of each `step`: for the JSON."""
        out: dict[int, int] = {}
        for t, d in self.depth:
            if since <= t <= until:
                k = int((t - since) // step)
                out[k] = max(out.get(k, 0), d)
        return [(round(since + k * step, 3), d) for k, d in sorted(out.items())]


@dataclass(frozen=True)
class Counters:
    """One moment of the robot host's counters: robot_sim's ticks, the interpolator's, the gait's steps."""

    sim_time: float = 0.0
    ticks: int = 0
    ticks_applied: int = 0
    ticks_late: int = 0
    underruns: int = 0
    waits: int = 0
    interpolator_ticks_held: int = 0
    postures_late: int = 0
    steps: int = 0
    fallen: bool = False
    pace_restarts: int = 0  # robot_sim's pacer: schedules started afresh after a lag over its max_lag ...
    pace_lag_given_up: float = 0.0  # ... and the wall time (s) they did not make up

    @classmethod
    def of(cls, sim: Mapping[str, str], interpolator: Mapping[str, str], steps: int, fallen: bool) -> Counters:
        """From the status values of robot_sim and the interpolator (diagnostic key -> text)."""
        return cls(
            sim_time=float(sim.get("sim_time", "nan")),
            ticks=int(sim.get("ticks", 0)),
            ticks_applied=int(sim.get("ticks_applied", 0)),
            ticks_late=int(sim.get("ticks_late", 0)),
            underruns=int(interpolator.get("underruns", 0)),
            waits=int(interpolator.get("waits_for_postures", 0)),
            interpolator_ticks_held=int(interpolator.get("ticks_held", 0)),
            postures_late=int(interpolator.get("postures_late", 0)),
            steps=steps,
            fallen=fallen or sim.get("fallen") in ("true", "True"),
            pace_restarts=int(sim.get("pace_restarts", 0)),
            pace_lag_given_up=float(sim.get("pace_lag_given_up_s", 0.0)),
        )


def ticks_lost(before: Counters, after: Counters) -> int:
    """Physics ticks between the two that applied no command (robot_sim held the posture on its own)."""
    return (after.ticks - before.ticks) - (after.ticks_applied - before.ticks_applied)


def stall_trial(
    stall_s: float, before: Counters, resumed_at: Counters, after: Counters, depth_before: int
) -> dict[str, float | int | bool]:
    """The outcome of one stall of the ui host of `stall_s` s (wall).

    `before` just before the SIGSTOP, `resumed_at` at the SIGCONT, `after` some seconds of walking later.
    Resumed: the gait took steps after the stall and the robot stands. Ticks lost: ticks without a command
    over the whole trial.
    """
    return {
        "stall_s": stall_s,
        "fell": after.fallen,
        "ticks_lost": ticks_lost(before, after),
        "resumed": after.steps > resumed_at.steps and not after.fallen,
        "queue_depth_at_stall": depth_before,
        "sim_time_during_stall_s": round(resumed_at.sim_time - before.sim_time, 4),
        "steps_after_s": round(after.sim_time - resumed_at.sim_time, 3),
        "steps_after": after.steps - resumed_at.steps,
        "underruns": after.underruns - before.underruns,
        "waits_for_postures": after.waits - before.waits,
        "interpolator_ticks_held": after.interpolator_ticks_held - before.interpolator_ticks_held,
        "postures_late": after.postures_late - before.postures_late,
        "ticks_late": after.ticks_late - before.ticks_late,
    }
