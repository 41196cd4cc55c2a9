"""The player's clock: when each recorded message is due, with pause, resume and single steps.

File times are the recording's log times (ns); wall times are the monotonic clock (s). While playing, a
message of file time `t` is due at `anchor_wall + (t - anchor_file) / rate`. Pausing freezes the file
time (`/clock` stands still); resuming anchors the file time where it stood to the wall time of the
resume, so the pause is not made up by a burst. A step while paused lets exactly the next message out and
moves the frozen file time to it, as `ros2 bag play`'s `play_next` does.

`Playback` is the player's whole schedule on top of that clock: which recorded messages go out at a wall
time, the transient-local messages before the start offset, `/clock` at its rate, the passes of a loop, and
how long to wait before asking again (`playback_of`: the one of the player's parameters). `SubscriberWait`
is the optional wait for subscribers before it; `control` answers the pause and step services. Plain
Python: the player node calls them with its times and publishes what they return (tested with a fake
clock).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from hoap3_walk.bag.errors import BagError
from hoap3_walk.bag.qos import replay_offer
from hoap3_walk.bag.reader import BagMessage, BagReader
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


MAX_NAP = 0.1  # s: the longest wait between turns (a pause, a stop or a parameter change is seen by then)
TURN_MESSAGES = 100  # most messages one turn lets out: a burst (a high rate) still returns to the caller


@dataclass
class PlaybackTurn:
    """What the player does at one wall time: publish, then wait `nap` s (or until a pause, resume or step).

    `clock` (file time, ns) goes out on /clock first, then `messages` ((topic, CDR bytes), in order).
    """

    messages: list[tuple[str, bytes]] = field(default_factory=list)
    clock: int | None = None
    nap: float = 0.0
    finished: bool = False
    file_time: int | None = None  # log time (ns) of the last recorded message let out (the progress bar's)


class Playback:
    """Which recorded messages are due when: the passes over the file, from `start` (file time, ns).

    Each pass reads `open_messages()` afresh (log-time order). Messages before `start` are skipped, except
    the last one of each `latched` (transient-local) topic, published when the pass starts so that late
    subscribers get it. The pass starts `clock` at the wall time of its first message. With `clock_period`
    (s) the file time goes out on /clock at that period, also while paused. `loop` (settable while playing)
    starts another pass at the end of one; a pass that has nothing from `start` on ends the playback.
    """

    def __init__(
        self,
        open_messages: Callable[[], Iterable[BagMessage]],
        clock: PlaybackClock,
        start: int,
        latched: Collection[str] = (),
        clock_period: float | None = None,
        loop: bool = False,
    ) -> None:
        self.open_messages = open_messages
        self.clock = clock
        self.start = start
        self.latched = set(latched)
        self.clock_period = clock_period
        self.loop = loop
        self.published = 0  # recorded messages let out (the latched ones repeated at a start not counted)
        self.passes = 0
        self.finished = False
        self._messages: Iterator[BagMessage] | None = None
        self._next: BagMessage | None = None
        self._started = False  # the pass in progress has let its first message out
        self._next_clock = 0.0  # wall time (s) /clock is due next

    def set_parameters(self, changes: dict[str, Any]) -> None:
        """Player parameters changed while playing (name -> value): `loop` applies at the end of this pass.

        The others are fixed at the start and are ignored.
        """
        if "loop" in changes:
            self.loop = bool(changes["loop"])

    def turn(self, wall: float) -> PlaybackTurn:
        """What to publish at wall time `wall` (s, monotonic) and how long to wait before the next turn."""
        out = PlaybackTurn(finished=self.finished)
        nap = MAX_NAP
        while not self.finished and len(out.messages) < TURN_MESSAGES:
            message = self._peek(wall, out)
            if message is None:
                continue  # a pass ended: the next starts, or the playback is finished
            wait = self.clock.wait(message.log_time, wall)
            if wait != 0.0:
                nap = MAX_NAP if wait is None else wait  # None: paused, until a step or the resume
                break
            self.clock.published(message.log_time, wall)
            out.messages.append((message.topic, message.data))
            out.file_time = message.log_time
            self.published += 1
            self._next = None
        else:
            nap = 0.0  # finished, or a full turn: more may be due at once
        out.finished = self.finished
        if self.clock_period is not None and not self.finished:
            if wall >= self._next_clock and (file_now := self.clock.file_now(wall)) is not None:
                out.clock = file_now
                self._next_clock = wall + self.clock_period
            nap = min(nap, max(0.0, self._next_clock - wall))
        out.nap = min(nap, MAX_NAP)
        return out

    def _peek(self, wall: float, out: PlaybackTurn) -> BagMessage | None:
        """The next message of the pass in progress (a new pass at the end of one); None when one ended."""
        if self._next is not None:
            return self._next
        if self._messages is None:
            self._messages = iter(self.open_messages())
            self._started = False
            self.passes += 1
        pending: dict[str, bytes] = {}
        for message in self._messages:
            if message.log_time < self.start:
                if message.topic in self.latched:
                    pending[message.topic] = message.data
                continue
            if not self._started:
                self._started = True
                self.clock.start(self.start, wall)
                out.messages.extend(pending.items())
            self._next = message
            return message
        # the pass is over: another only if looping and this one had something to play
        self.finished = not (self.loop and self._started)
        self._messages = None
        return None


# The pause and step services, with `ros2 bag play`'s names (std_srvs/Trigger answers), in creation order.
CONTROL_SERVICES = ("pause", "resume", "toggle_paused", "play_next")


def control(clock: PlaybackClock, service: str, wall: float) -> tuple[bool, str]:
    """Service `service` of `CONTROL_SERVICES` called at wall time `wall` (s): its (success, message).

    pause and resume fail when there is nothing to do; toggle_paused always succeeds and says the state it
    left; play_next lets one message out of a paused player and fails when playing.
    """
    if service == "pause":
        done = clock.pause(wall)
        return done, "paused" if done else "already paused"
    if service == "resume":
        done = clock.resume(wall)
        return done, "playing" if done else "not paused"
    if service == "toggle_paused":
        return True, "paused" if clock.toggle(wall) else "playing"
    if service == "play_next":
        done = clock.step()
        return done, "one message" if done else "not paused: play_next steps a paused player"
    raise ValueError(f"no player service {service!r}; they are {', '.join(CONTROL_SERVICES)}")


class SubscriberWait:
    """Waiting, at most `timeout` s from wall time `wall`, until every one of `topics` has a subscriber."""

    def __init__(self, topics: Iterable[str], timeout: float, wall: float) -> None:
        self.timeout = timeout
        self.deadline = wall + timeout
        self.waiting = set(topics)

    def still_waiting(self, subscribers: Mapping[str, int], wall: float) -> bool:
        """Given each waited topic's subscriber count now: whether to wait on (False: done or timed out)."""
        self.waiting = {topic for topic in self.waiting if subscribers.get(topic, 0) == 0}
        return bool(self.waiting) and wall < self.deadline

    def warning(self) -> str | None:
        """What is missing after the wait, or None when every topic has a subscriber."""
        if not self.waiting:
            return None
        return f"no subscriber after {self.timeout} s on {', '.join(sorted(self.waiting))}"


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


def open_bag(values: dict[str, Any]) -> BagReader:
    """The file of the player's parameter values (`file`, `allow_truncated`), read and checked whole.

    BagError when no file is set, or the file is missing, not MCAP, corrupt or (unless allowed) truncated.
    """
    if not values["file"]:
        raise BagError("no file to play: set the parameter file")
    return BagReader(values["file"], allow_truncated=values["allow_truncated"])


def reader_warnings(reader: BagReader) -> list[str]:
    """What to warn of before playing `reader`'s file: its own warnings, then each topic it cannot play."""
    return [*reader.warnings, *(f"not playing {topic}: {reason}" for topic, reason in reader.skipped.items())]


def playback_of(reader: BagReader, topics: list[str], values: dict[str, Any]) -> Playback:
    """The playback of `topics` of `reader`'s file by the player's parameter values.

    From `start_offset` s after the file's start at `rate`, paused with `start_paused`, looping with
    `loop`, /clock at `clock_rate` Hz with `clock`. A topic whose recorded publishers all offered
    transient-local (its replay offer, `replay_offer`, is) is latched: its last message before the start
    offset is published at the start.
    """
    latched = {name for name in topics if replay_offer(reader.topics[name].qos).durability == "transient_local"}
    return Playback(
        functools.partial(reader.messages, topics=list(topics)),
        PlaybackClock(values["rate"], paused=values["start_paused"]),
        start=reader.start_time + int(values["start_offset"] * 1e9),
        latched=latched,
        clock_period=1.0 / values["clock_rate"] if values["clock"] else None,
        loop=values["loop"],
    )
