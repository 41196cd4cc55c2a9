"""The player's clock: when each recorded message is due, with pause, resume and single steps.

File times are the recording's log times (ns); wall times are the monotonic clock (s). While playing, a
message of file time `t` is due at `anchor_wall + (t - anchor_file) / rate`. Pausing freezes the file
time (`/clock` stands still); resuming anchors the file time where it stood to the wall time of the
resume, so the pause is not made up by a burst. A step while paused lets exactly the next message out and
moves the frozen file time to it, as `ros2 bag play`'s `play_next` does. Plain Python: the player node
calls it with its times (tested with a fake clock).
"""

from __future__ import annotations

import functools
import math

from hoap3_walk.bag.errors import BagError
from hoap3_walk.bag.reader import BagReader
from hoap3_walk.parameter_spec import ParameterSpec


class PlaybackClock:
    """File time <-> wall time at `rate`, with pause, resume and steps."""

    def __init__(self, rate: float = 1.0, paused: bool = False) -> None:
        if not math.isfinite(rate) or rate <= 0:
            raise ValueError(f"rate {rate} must be a finite number > 0")
        self.rate = rate
        self.paused = paused
        self.steps = 0
        self.anchor_file: int | None = None
        self.anchor_wall = 0.0
        self.frozen_file: int | None = None

    def start(self, file_time: int, wall: float) -> None:
        """Playback begins at `file_time` (ns) at wall time `wall` (s); paused stays paused."""
        self.anchor_file, self.anchor_wall = file_time, wall
        if self.paused:
            self.frozen_file = file_time

    def file_now(self, wall: float) -> int | None:
        """The file time (ns) playback stands at: frozen while paused; None before `start`."""
        if self.anchor_file is None:
            return None
        if self.paused:
            return self.frozen_file
        return self.anchor_file + int((wall - self.anchor_wall) * self.rate * 1e9)

    def wait(self, file_time: int, wall: float) -> float | None:
        """Seconds until the message of `file_time` may go out (0: now), None while paused without a step."""
        if self.anchor_file is None:
            raise RuntimeError("the playback clock was not started")
        if self.paused:
            return 0.0 if self.steps > 0 else None
        due = self.anchor_wall + (file_time - self.anchor_file) / 1e9 / self.rate
        return max(0.0, due - wall)

    def published(self, file_time: int, wall: float) -> None:
        """The message of `file_time` went out at `wall`: a step is used up, the frozen time moves to it."""
        if self.paused and self.steps > 0:
            self.steps -= 1
            self.frozen_file = file_time

    def pause(self, wall: float) -> bool:
        """Freeze playback; False if it already was."""
        if self.paused:
            return False
        self.frozen_file = self.file_now(wall)
        self.paused = True
        return True

    def resume(self, wall: float) -> bool:
        """Play on from where it stood; False if it was not paused."""
        if not self.paused:
            return False
        self.paused = False
        self.steps = 0
        if self.anchor_file is not None and self.frozen_file is not None:
            self.anchor_file, self.anchor_wall = self.frozen_file, wall
        return True

    def toggle(self, wall: float) -> bool:
        """Pause if playing, resume if paused; returns whether it is paused now."""
        if self.paused:
            self.resume(wall)
        else:
            self.pause(wall)
        return self.paused

    def step(self) -> bool:
        """Let the next message out while paused; False (nothing done) when playing."""
        if not self.paused:
            return False
        self.steps += 1
        return True


CLOCK_TOPIC = "/clock"
PLAYBACK = "read at the start, it holds for the whole playback"


_for_the_playback = functools.partial(ParameterSpec.fixed_at_start, PLAYBACK)  # read once at the start

PLAYER_PARAMETERS: tuple[ParameterSpec, ...] = (
    _for_the_playback("file", "", "the MCAP file to play"),
    ParameterSpec(
        "rate",
        1.0,
        "playback speed factor (2: twice as fast)",
        0.01,
        100.0,
        fixed_because="the playback's schedule is laid at the start",
    ),
    _for_the_playback("start_offset", 0.0, "s into the file to start from", 0.0, 1e6),
    _for_the_playback("topics", None, "topics to play; empty: all"),
    ParameterSpec("loop", False, "play again at the end; set false while playing: the pass in progress is the last"),
    _for_the_playback("clock", False, "publish /clock from the file's log times (and drop a recorded /clock)"),
    _for_the_playback("clock_rate", 100.0, "Hz of the published /clock", 1.0, 1000.0),
    _for_the_playback("allow_truncated", False, "play the complete part of a file whose recorder was killed"),
    _for_the_playback("wait_for_subscribers", False, "before playing, wait until every topic has a subscriber"),
    _for_the_playback("wait_timeout", 10.0, "s to wait for subscribers at most", 0.0, 600.0),
    ParameterSpec(
        "start_paused",
        False,
        "start paused (~/resume or ~/toggle_paused plays, ~/play_next steps)",
        fixed_because="the start; pause and resume with the services",
    ),
    _for_the_playback("progress", False, "show a progress bar of the file's seconds on the terminal"),
)


def topics_to_play(reader: BagReader, chosen: list[str], start_offset: float, clock: bool) -> list[str]:
    """The recorded topics to play: `chosen` (empty: all) without /clock when the player makes its own.

    BagError for a chosen topic the file does not have, or a start offset (s) past the file's end.
    """
    missing = sorted(set(chosen) - set(reader.topics))
    if missing:
        raise BagError(f"{reader.path}: has no topic {', '.join(missing)} (it has {', '.join(sorted(reader.topics))})")
    if start_offset * 1e9 > reader.end_time - reader.start_time:
        raise BagError(f"{reader.path}: start offset {start_offset} s is past its end ({reader.duration:.3f} s)")
    wanted = chosen or sorted(reader.topics)
    return [name for name in wanted if not (clock and name == CLOCK_TOPIC)]
