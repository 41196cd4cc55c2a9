"""`player`: publish a recorded MCAP file into the live graph with its original timing and QoS.

The file is validated whole before anything is published (`hoap3_walk.bag.reader.BagReader`): a
missing, truncated (unless `allow_truncated`), corrupt or non-MCAP file is one clear error and exit
status 1, and no publisher is created. Messages are published raw (the recorded CDR bytes) at their
recorded log-time spacing divided by `rate`, from `start_offset` s into the file, optionally only
`topics`, and again and again with `loop`.

QoS: each topic is offered what its recorded publishers offered (rosbag2's
`adapt_offer_to_recorded_offers`: their common reliability and durability; the default profile if they
differ); history is keep-last with the recorded depth, or 100 (volatile) / 1 (transient local) when the
recording says "unknown". Transient-local topics (robot_description, /tf_static) whose last message is
before `start_offset` are published once at the start, so late subscribers still get them.

`/clock`: a recorded `/clock` topic is replayed like any other. With `clock` true it is dropped and a
rosgraph_msgs/Clock is published at `clock_rate` Hz from the file's log times instead (what `ros2 bag
play --clock` does). Topics whose type is not installed here (tf2_msgs for `/tf`) cannot be published
and are skipped with a warning; they stay in the file for Foxglove.

Pause and step, with `ros2 bag play`'s service names (std_srvs/Trigger here): `~/pause`, `~/resume`,
`~/toggle_paused` and `~/play_next` (one message while paused); `start_paused` starts paused. The
pacing is `hoap3_walk.bag.playback.Playback`'s (a pause is not made up afterwards). With `progress`
true (`hoap3-walk play` sets it) a tqdm bar shows the file's seconds played.
"""

from __future__ import annotations

import functools
import sys
import threading
import time
from typing import Any

from rclpy.duration import Duration
from rclpy.exceptions import NameValidationException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from hoap3_walk.bag.errors import BagError
from hoap3_walk.bag.playback import (
    CLOCK_TOPIC,
    CONTROL_SERVICES,
    PLAYER_PARAMETERS,
    SubscriberWait,
    control,
    open_bag,
    playback_of,
    reader_warnings,
    topics_to_play,
)
from hoap3_walk.bag.reader import BagReader
from hoap3_walk.nodes.convert import clock_msg
from hoap3_walk.nodes.params import declare_all
from hoap3_walk.nodes.qos import message_class, offer_qos
from hoap3_walk.nodes.run import START_ERRORS, run
from hoap3_walk.progress import seconds_bar

STOP_JOIN = 2.0  # s to wait for the playback thread at the stop (well inside run.STOP_DEADLINE)
CLOCK_DEPTH = 100  # /clock samples a reliable writer keeps for a reader that stalls (1 s at 100 Hz)
SUBSCRIBER_POLL = 0.02  # s between looks at the subscriber counts while waiting for them


class Player(Node):
    """Replays one MCAP file; `finished` completes after the last message (with `loop`: once it is set false)."""

    def __init__(self, reader: BagReader | None = None, **kwargs: Any) -> None:
        super().__init__("player", **kwargs)
        values = declare_all(self, PLAYER_PARAMETERS)
        self.rate, self.start_offset = values["rate"], values["start_offset"]
        self.clock, self.progress = values["clock"], values["progress"]
        self.wait_for_subscribers, self.wait_timeout = values["wait_for_subscribers"], values["wait_timeout"]
        self._control = threading.Condition()  # the playback's: the thread's turns and the services' changes

        self.reader = reader if reader is not None else open_bag(values)  # checked whole before any publisher
        self.add_post_set_parameters_callback(self._on_parameters_set)
        for warning in reader_warnings(self.reader):
            self.get_logger().warning(warning)
        chosen = [self.resolve_topic_name(n) for n in values["topics"] or [] if n]
        wanted = topics_to_play(self.reader, chosen, self.start_offset, self.clock)
        self._publishers_by_topic: dict[str, Any] = {}
        for name in wanted:
            info = self.reader.topics[name]
            try:
                cls = message_class(info.type)
            except (ImportError, AttributeError, BagError) as error:
                self.get_logger().warning(f"not playing {name}: its type {info.type} is not installed ({error})")
                continue
            self._publishers_by_topic[name] = self.create_publisher(cls, name, offer_qos(info.qos))
        self._clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_DEPTH) if self.clock else None
        self.playback = playback_of(self.reader, list(self._publishers_by_topic), values)
        self.finished: Future = Future()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, name="player", daemon=True)
        for service in CONTROL_SERVICES:
            self.create_service(Trigger, f"~/{service}", functools.partial(self._on_control, service))
        self.get_logger().info(
            f"playing {self.reader.path}: {len(self._publishers_by_topic)} topics, {self.reader.duration:.3f} s, "
            f"rate {self.rate}, from {self.start_offset} s{', looping' if self.playback.loop else ''}"
        )
        self._thread.start()

    def _on_parameters_set(self, parameters: list[Parameter]) -> None:
        """`loop` applies at the end of the pass in progress."""
        with self._control:
            self.playback.set_parameters({p.name: p.value for p in parameters})

    @property
    def loop(self) -> bool:
        """Whether the playback starts another pass at the end of this one."""
        return self.playback.loop

    @property
    def published(self) -> int:
        """Recorded messages published so far."""
        return self.playback.published

    # -- playback thread ----------------------------------------------------------------------------------
    def _wait_for_subscribers(self) -> None:
        wait = SubscriberWait(self._publishers_by_topic, self.wait_timeout, time.monotonic())
        while not self._stop.is_set() and wait.still_waiting(self._subscriber_counts(), time.monotonic()):
            self._stop.wait(SUBSCRIBER_POLL)
        if (warning := wait.warning()) is not None:
            self.get_logger().warning(warning)

    def _subscriber_counts(self) -> dict[str, int]:
        return {name: publisher.get_subscription_count() for name, publisher in self._publishers_by_topic.items()}

    # -- pause and step (services; the playback thread waits on `_control`) -------------------------------
    def _on_control(self, service: str, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Answer `service` (see `playback.control`) and wake the playback thread for the change."""
        with self._control:
            response.success, response.message = control(self.playback.clock, service, time.monotonic())
            self._control.notify_all()
        return response

    def _play_all(self, bar: Any = None) -> None:
        """Publish what the playback's turns let out, waiting between them, until its end or the stop."""
        while not self._stop.is_set():
            with self._control:
                turn = self.playback.turn(time.monotonic())
            if turn.clock is not None and self._clock_publisher is not None:
                self._clock_publisher.publish(clock_msg(turn.clock))
            for topic, data in turn.messages:
                self._publishers_by_topic[topic].publish(data)
            if bar is not None and turn.file_time is not None:
                bar.n = round((turn.file_time - self.reader.start_time) / 1e9, 1)
                bar.refresh()
            if turn.finished:
                return
            if turn.nap > 0.0:
                with self._control:  # a pause, resume or step notifies it
                    self._control.wait(timeout=turn.nap)

    def _play(self) -> None:
        try:
            if self.wait_for_subscribers:
                self._wait_for_subscribers()
            with seconds_bar(self.progress, total=self.reader.duration, desc=self.reader.path.name) as bar:
                self._play_all(bar)
            for publisher in self._publishers_by_topic.values():
                publisher.wait_for_all_acked(Duration(seconds=2.0))  # reliable delivery before the process ends
        except Exception as error:  # the context went away under us (Ctrl-C), or a file error mid-play
            if not self._stop.is_set() and self.context.ok():
                self.get_logger().error(f"playback stopped: {type(error).__name__}: {error}")
        finally:
            if not self.finished.done():
                self.finished.set_result(self.published)

    def stop(self) -> None:
        """Stop playing and wait for the playback thread."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=STOP_JOIN)

    def finish(self) -> None:
        """Stop playing and say how many messages were published."""
        self.stop()
        self.get_logger().info(f"published {self.published} messages")


def main(
    args: list[str] | None = None, parameter_overrides: list[Parameter] | None = None, reader: BagReader | None = None
) -> int:
    """Play the file until its end (or Ctrl-C, SIGTERM); exit status 1 when the file or a parameter is bad."""
    return run(
        lambda: Player(reader=reader, parameter_overrides=parameter_overrides or []),
        args,
        name="player",
        until=lambda node: node.finished,
        finish=Player.finish,
        errors=(BagError, *START_ERRORS, NameValidationException),
    )


if __name__ == "__main__":
    sys.exit(main())
