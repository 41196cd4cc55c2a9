"""When the next frame is due, for a loop driven by clock updates rather than by a timer."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class FrameSchedule:
    """Frames every `interval` s of clock time, checked at each clock update.

    The first update runs a frame; so does one that skipped frames (only one: the loop does not catch
    up in a burst) and one after the clock went back (a restarted simulation starts the schedule anew).
    """

    interval: float
    _due: float | None = None

    def due(self, now: float, went_back: bool = False) -> bool:
        """Whether a frame is due at clock time `now` (s); if so, the next one is scheduled."""
        if went_back or self._due is None or now > self._due + self.interval:
            self._due = now
        if now >= self._due - 1e-9:
            self._due += self.interval
            return True
        return False
