"""Pace simulated time against the wall clock, catching up after short stalls.

A simulation at `realtime_factor` 1 should keep simulated time level with the wall on average. Anchoring
the schedule anew after every stall (a lockstep wait, a process descheduled on a loaded machine) loses
each stall's length for good, so the long-run factor drifts below 1 by the sum of the stalls. This pacer
keeps one anchor and lets the simulation run unpaced until it is level again, unless it has fallen more
than `max_lag` behind: then catching up would be a burst of seconds, and the schedule starts afresh.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class WallPacer:
    """Tells how long to sleep so that simulated time keeps `factor` x the wall time elapsed.

    Attributes:
        max_lag: largest lag (s of wall time) that is caught up by running unpaced.
        restarts: schedules started afresh after a lag over `max_lag` (robot_sim's status: `pace_restarts`).
        lag_given_up: s of wall time those restarts did not make up (`pace_lag_given_up_s`): what a
            realtime factor below the one asked for lost to them.

    """

    max_lag: float = 0.5
    restarts: int = 0
    lag_given_up: float = 0.0
    _wall_anchor: float | None = None
    _sim_anchor: float = 0.0
    _factor: float = 0.0

    def rebase(self, sim_time: float, wall_time: float) -> None:
        """Start the schedule afresh at this moment (s, s)."""
        self._wall_anchor, self._sim_anchor = wall_time, sim_time

    def sleep_for(self, sim_time: float, wall_time: float, factor: float) -> float:
        """Wall time (s) to sleep before the next step, given the simulated and wall time now (s).

        `factor` is simulated seconds per wall second; 0 or less means unpaced (the schedule follows
        along so that pacing resumes without a burst when the factor is set again). A new factor starts
        a new schedule, so the time already run at the old one is neither made up nor slept away.
        """
        if self._wall_anchor is None or factor <= 0 or factor != self._factor:
            self._factor = factor
            self.rebase(sim_time, wall_time)
            return 0.0
        ahead = (sim_time - self._sim_anchor) / factor - (wall_time - self._wall_anchor)
        if ahead < -self.max_lag:
            self.restarts += 1
            self.lag_given_up += -ahead
            self.rebase(sim_time, wall_time)
            return 0.0
        return max(ahead, 0.0)
