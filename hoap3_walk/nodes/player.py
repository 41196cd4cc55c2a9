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
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.duration import Duration
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from hoap3_walk.bag.errors import BagError
from hoap3_walk.bag.qos import QosProfile
from hoap3_walk.bag.reader import BagReader
from hoap3_walk.nodes.recorder import message_class
from hoap3_walk.nodes.spinning import spin

CLOCK_TOPIC = "/clock"


def offer_qos(recorded: tuple[QosProfile, ...]) -> QoSProfile:
    """The QoS to publish a recorded topic with (see the module docstring)."""
    same = bool(recorded) and all((q.reliability, q.durability) == (recorded[0].reliability, recorded[0].durability)
                                  for q in recorded)
    reliable = not same or recorded[0].reliability != "best_effort"
    latched = same and recorded[0].durability == "transient_local"
    depths = [q.depth for q in recorded if q.history == "keep_last" and q.depth > 0]
    depth = max(depths) if depths else (1 if latched else 100)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Player(Node):
    """Replays one MCAP file; `finished` completes after the last message (never with `loop`)."""

    def __init__(self, reader: BagReader | None = None, **kwargs: Any) -> None:
        super().__init__("player", **kwargs)
        path = self.declare_parameter("file", "", ParameterDescriptor(description="the MCAP file to play")).value
        self.rate = self.declare_parameter("rate", 1.0, ParameterDescriptor(
            description="playback speed factor (2: twice as fast)",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=100.0)])).value
        self.start_offset = self.declare_parameter("start_offset", 0.0, ParameterDescriptor(
            description="s into the file to start from",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e6)])).value
        chosen = self.declare_parameter("topics", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="topics to play; empty: all")).value or []
        self.loop = self.declare_parameter("loop", False, ParameterDescriptor(
            description="play again at the end")).value
        self.clock = self.declare_parameter("clock", False, ParameterDescriptor(
            description="publish /clock from the file's log times (and drop a recorded /clock)")).value
        clock_rate = self.declare_parameter("clock_rate", 100.0, ParameterDescriptor(
            description="Hz of the published /clock",
            floating_point_range=[FloatingPointRange(from_value=1.0, to_value=1000.0)])).value
        allow_truncated = self.declare_parameter("allow_truncated", False, ParameterDescriptor(
            description="play the complete part of a file whose recorder was killed")).value
        self.wait_for_subscribers = self.declare_parameter("wait_for_subscribers", False, ParameterDescriptor(
            description="before playing, wait until every topic has a subscriber")).value
        self.wait_timeout = self.declare_parameter("wait_timeout", 10.0, ParameterDescriptor(
            description="s to wait for subscribers at most",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=600.0)])).value

        if reader is None:
            if not path:
                raise BagError("no file to play: set the parameter file")
            reader = BagReader(path, allow_truncated=allow_truncated)
        self.reader = reader
        for warning in reader.warnings:
            self.get_logger().warning(warning)
        for topic, reason in reader.skipped.items():
            self.get_logger().warning(f"not playing {topic}: {reason}")
        names = [self.resolve_topic_name(n) for n in chosen if n]
        missing = sorted(set(names) - set(reader.topics))
        if missing:
            raise BagError(f"{reader.path}: has no topic {', '.join(missing)} "
                           f"(it has {', '.join(sorted(reader.topics))})")
        if self.start_offset * 1e9 > reader.end_time - reader.start_time:
            raise BagError(f"{reader.path}: start offset {self.start_offset} s is past its end "
                           f"({reader.duration:.3f} s)")
        wanted = names or sorted(reader.topics)
        if self.clock:
            wanted = [n for n in wanted if n != CLOCK_TOPIC]
        self._publishers_by_topic: dict[str, Any] = {}
        self.latched: set[str] = set()
        for name in wanted:
            info = reader.topics[name]
            try:
                cls = message_class(info.type)
            except (ImportError, AttributeError, BagError) as error:
                self.get_logger().warning(f"not playing {name}: its type {info.type} is not installed ({error})")
                continue
            qos = offer_qos(info.qos)
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                self.latched.add(name)
            self._publishers_by_topic[name] = self.create_publisher(cls, name, qos)
        self._clock_publisher = None
        self._clock_period = 1.0 / clock_rate
        if self.clock:
            from rosgraph_msgs.msg import Clock

            self._clock_message = Clock
            self._clock_publisher = self.create_publisher(Clock, CLOCK_TOPIC, 10)
        self.finished: Future = Future()
        self.published = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, name="player", daemon=True)
        self.get_logger().info(
            f"playing {reader.path}: {len(self._publishers_by_topic)} topics, {reader.duration:.3f} s, "
            f"rate {self.rate}, from {self.start_offset} s{', looping' if self.loop else ''}")
        self._thread.start()

    # -- playback thread ----------------------------------------------------------------------------------
    def _wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.wait_timeout
        waiting = dict(self._publishers_by_topic)
        while waiting and time.monotonic() < deadline and not self._stop.is_set():
            waiting = {n: p for n, p in waiting.items() if p.get_subscription_count() == 0}
            self._stop.wait(0.02)
        if waiting:
            self.get_logger().warning(f"no subscriber after {self.wait_timeout} s on {', '.join(sorted(waiting))}")

    def _sleep_until(self, target: float, wall0: float, bag0: int) -> None:
        """Sleep until monotonic time `target`, publishing /clock on the way if asked to."""
        while not self._stop.is_set():
            now = time.monotonic()
            if self._clock_publisher is not None and now >= self._next_clock:
                bag_now = bag0 + int((now - wall0) * self.rate * 1e9)
                message = self._clock_message()
                message.clock.sec, message.clock.nanosec = divmod(bag_now, 1_000_000_000)
                self._clock_publisher.publish(message)
                self._next_clock = now + self._clock_period
            wake = target if self._clock_publisher is None else min(target, self._next_clock)
            if now >= target:
                return
            self._stop.wait(max(0.0, wake - now))

    def _play_once(self) -> None:
        start = self.reader.start_time + int(self.start_offset * 1e9)
        pending_latched: dict[str, bytes] = {}
        wall0 = None
        self._next_clock = 0.0
        for message in self.reader.messages(topics=list(self._publishers_by_topic)):
            if self._stop.is_set():
                return
            if message.log_time < start:
                if message.topic in self.latched:
                    pending_latched[message.topic] = message.data
                continue
            if wall0 is None:
                wall0 = time.monotonic()
                for topic, data in pending_latched.items():
                    self._publishers_by_topic[topic].publish(data)
            self._sleep_until(wall0 + (message.log_time - start) / 1e9 / self.rate, wall0, start)
            if self._stop.is_set():
                return
            self._publishers_by_topic[message.topic].publish(message.data)
            self.published += 1

    def _play(self) -> None:
        try:
            if self.wait_for_subscribers:
                self._wait_for_subscribers()
            self._play_once()
            while self.loop and not self._stop.is_set():
                self._play_once()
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
            self._thread.join(timeout=5.0)


def main(args: list[str] | None = None, parameter_overrides: list[Parameter] | None = None,
         reader: BagReader | None = None) -> int:
    """Play the file until its end (or Ctrl-C); exit status 1 when the file or a parameter is bad."""
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = Player(reader=reader, parameter_overrides=parameter_overrides or [])
        spin(node, until=node.finished)
        node.get_logger().info(f"published {node.published} messages")
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagError, ParameterException, NameValidationException) as error:  # say why, no traceback
        rclpy.logging.get_logger("player").error(f"cannot play: {error}")
        status = 1
    finally:
        if node is not None:
            node.stop()
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
