"""The player's clock and schedule (fake wall clock) and its pause / resume / play_next services over DDS."""

import threading

import pytest
from conftest import NodeProcess, wait_until
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from std_srvs.srv import Trigger

from hoap3_walk.bag.errors import BagError
from hoap3_walk.bag.playback import (
    CONTROL_SERVICES,
    MAX_NAP,
    PLAYER_PARAMETERS,
    TURN_MESSAGES,
    Playback,
    PlaybackClock,
    SubscriberWait,
    control,
    open_bag,
    playback_of,
    reader_warnings,
)
from hoap3_walk.bag.qos import QosProfile
from hoap3_walk.bag.reader import BagMessage
from hoap3_walk.bag.writer import BagWriter

S = 1_000_000_000  # ns


def test_messages_are_due_at_their_file_times_over_the_rate():
    clock = PlaybackClock(rate=2.0)
    clock.start(10 * S, wall=100.0)
    assert clock.wait(10 * S, 100.0) == 0.0
    assert clock.wait(12 * S, 100.0) == pytest.approx(1.0)  # 2 s of file at twice the speed
    assert clock.file_now(100.5) == 11 * S


def test_a_pause_freezes_the_file_time_and_is_not_made_up_after_the_resume():
    clock = PlaybackClock()
    clock.start(0, wall=0.0)
    assert clock.pause(2.0) and not clock.pause(2.5)
    assert clock.file_now(30.0) == 2 * S
    assert clock.wait(3 * S, 30.0) is None  # paused: not due at all
    assert clock.resume(30.0) and not clock.resume(31.0)
    assert clock.wait(3 * S, 30.0) == pytest.approx(1.0)  # one second of file after the resume, no burst


def test_steps_let_one_message_out_each_while_paused():
    clock = PlaybackClock(paused=True)
    clock.start(5 * S, wall=0.0)
    assert clock.file_now(10.0) == 5 * S
    assert clock.wait(6 * S, 10.0) is None
    assert clock.step()
    assert clock.wait(6 * S, 10.0) == 0.0
    clock.published(6 * S, 10.0)
    assert clock.wait(7 * S, 10.0) is None and clock.file_now(10.0) == 6 * S
    clock.resume(20.0)
    assert clock.wait(7 * S, 20.0) == pytest.approx(1.0)  # on from the stepped message
    assert not clock.step()  # stepping is for a paused player
    assert clock.toggle(21.0) is True and clock.toggle(22.0) is False


def test_bad_rates_are_refused():
    with pytest.raises(ValueError):
        PlaybackClock(rate=0.0)
    with pytest.raises(RuntimeError):
        PlaybackClock().wait(0, 0.0)


# -- the schedule: Playback over made-up messages, turned at chosen wall times ------------------------------


def message(topic: str, t: float) -> BagMessage:
    """A recorded message of `topic` at file time `t` s, its data naming both."""
    return BagMessage(topic, "std_msgs/msg/String", (), int(t * S), int(t * S), f"{topic}@{t}".encode())


def played(turn) -> list[bytes]:
    return [data for _, data in turn.messages]


FILE = [message("/a", 0.0), message("/latched", 0.5), message("/a", 1.0), message("/a", 1.5), message("/a", 3.0)]


def test_each_message_goes_out_at_its_file_time_over_the_rate_and_the_player_naps_until_the_next():
    playback = Playback(lambda: FILE, PlaybackClock(rate=2.0), start=0)
    first = playback.turn(100.0)
    assert played(first) == [b"/a@0.0"] and not first.finished
    assert first.nap == MAX_NAP  # the next is 0.25 s away (0.5 s of file at twice the speed): capped
    early = playback.turn(100.2)
    assert played(early) == [] and early.nap == pytest.approx(0.05)
    assert played(playback.turn(100.25)) == [b"/latched@0.5"]
    assert played(playback.turn(101.0)) == [b"/a@1.0", b"/a@1.5"]  # late: both at once, in order
    assert playback.turn(101.0).nap == MAX_NAP  # 3.0 s is due at 101.5: the nap is capped


def test_the_start_offset_skips_what_is_before_it_but_the_last_latched_message_goes_out_at_the_start():
    playback = Playback(lambda: FILE, PlaybackClock(), start=int(1.0 * S), latched={"/latched"})
    first = playback.turn(50.0)
    assert played(first) == [b"/latched@0.5", b"/a@1.0"]
    assert first.file_time == int(1.0 * S) and playback.published == 1  # the repeated latched one not counted
    assert played(playback.turn(50.49)) == []
    assert played(playback.turn(50.5)) == [b"/a@1.5"]
    last = playback.turn(52.0)
    assert played(last) == [b"/a@3.0"] and last.finished and last.nap == 0.0
    assert playback.turn(60.0).finished and played(playback.turn(60.0)) == []


def test_a_pause_holds_the_messages_and_clock_and_play_next_lets_one_out():
    playback = Playback(lambda: FILE, PlaybackClock(), start=0, clock_period=0.01)
    assert played(playback.turn(0.0)) == [b"/a@0.0"]
    assert playback.clock.pause(0.2)
    paused = playback.turn(5.0)
    assert played(paused) == [] and paused.clock == int(0.2 * S)  # /clock stands still while paused
    assert 0.0 <= paused.nap <= 0.01  # the next /clock
    assert playback.clock.step()
    assert played(playback.turn(5.005)) == [b"/latched@0.5"]
    assert played(playback.turn(6.0)) == [] and playback.turn(7.0).clock == int(0.5 * S)
    assert playback.clock.resume(10.0)
    assert played(playback.turn(10.5)) == [b"/a@1.0"]  # half a second of file after the resume: no burst


def test_clock_goes_out_at_its_period_even_when_every_turn_has_messages_due():
    dense = [message("/a", i * 0.001) for i in range(20_000)]  # 1 kHz for 20 s
    playback = Playback(lambda: dense, PlaybackClock(rate=100.0), start=0, clock_period=0.01)
    clocks, wall = [], 0.0
    while not (turn := playback.turn(wall)).finished:
        if turn.clock is not None:
            clocks.append((wall, turn.clock))
        assert len(turn.messages) <= TURN_MESSAGES
        wall += max(turn.nap, 0.001)
    assert playback.published == len(dense)
    assert len(clocks) >= 19  # 0.2 s of wall time at 100 Hz
    assert [c for _, c in clocks] == sorted(c for _, c in clocks)


def test_a_full_turn_returns_at_once_and_the_rest_goes_out_in_the_next():
    burst = [message("/a", 1.0) for _ in range(TURN_MESSAGES + 5)]
    playback = Playback(lambda: burst, PlaybackClock(), start=0)
    first = playback.turn(0.0)
    assert first.messages == [] and first.nap == MAX_NAP  # nothing due for 1 s
    full = playback.turn(1.0)
    assert len(full.messages) == TURN_MESSAGES and full.nap == 0.0 and not full.finished
    rest = playback.turn(1.0)
    assert len(rest.messages) == 5 and rest.finished


def test_a_loop_plays_pass_after_pass_and_ends_after_the_pass_in_which_it_was_switched_off():
    opened = []

    def open_file():
        opened.append(1)
        return [message("/a", 0.0), message("/a", 0.1)]

    playback = Playback(open_file, PlaybackClock(), start=0, loop=True)
    wall, out = 0.0, []
    while len(out) < 6:
        out += played(playback.turn(wall))
        wall += 0.05
    assert out[:6] == [b"/a@0.0", b"/a@0.1"] * 3 and playback.passes == len(opened) >= 3
    playback.loop = False
    while not playback.turn(wall).finished:
        wall += 0.05
        assert wall < 10.0, "the playback did not end"
    assert playback.published >= len(out) and playback.published % 2 == 0  # the pass in progress was finished


def test_a_looping_pass_with_nothing_after_the_start_ends_the_playback_rather_than_spinning():
    playback = Playback(lambda: [message("/a", 0.0)], PlaybackClock(), start=int(5 * S), loop=True)
    turn = playback.turn(0.0)
    assert turn.finished and turn.messages == [] and playback.passes == 1


def test_a_pause_waits_at_most_max_nap_so_that_a_stop_is_seen():
    playback = Playback(lambda: FILE, PlaybackClock(paused=True), start=0)
    turn = playback.turn(0.0)
    assert turn.messages == [] and turn.nap == MAX_NAP


def test_the_subscriber_wait_ends_when_every_topic_has_one_or_at_its_timeout_naming_the_rest():
    wait = SubscriberWait(["/a", "/b"], timeout=2.0, wall=10.0)
    assert wait.still_waiting({"/a": 1, "/b": 0}, 10.5)
    assert not wait.still_waiting({"/a": 0, "/b": 2}, 11.0)  # /a's subscriber, once seen, counts
    assert wait.warning() is None
    timed_out = SubscriberWait(["/a", "/b"], timeout=2.0, wall=10.0)
    assert not timed_out.still_waiting({"/a": 1}, 12.0)
    assert timed_out.warning() == "no subscriber after 2.0 s on /b"


def write_chatter(path, count: int) -> None:
    writer = BagWriter(path)
    writer.add_topic("/chatter", "std_msgs/msg/String", [QosProfile()])
    for i in range(count):
        t = 1_000 * S + i * 10_000_000  # 100 Hz
        writer.write("/chatter", bytes(serialize_message(String(data=f"message {i}"))), t, t, i)
    writer.close()


def call(node, name: str) -> Trigger.Response:
    client = node.create_client(Trigger, name)
    assert client.wait_for_service(timeout_sec=30), f"no {name} service"
    future = client.call_async(Trigger.Request())
    assert wait_until(future.done, 30), f"{name} did not answer"
    node.destroy_client(client)
    return future.result()


def test_the_pause_and_step_services_answer_what_they_did():
    clock = PlaybackClock()
    clock.start(0, 0.0)
    assert CONTROL_SERVICES == ("pause", "resume", "toggle_paused", "play_next")
    assert control(clock, "play_next", 1.0) == (False, "not paused: play_next steps a paused player")
    assert control(clock, "resume", 1.0) == (False, "not paused")
    assert control(clock, "pause", 1.0) == (True, "paused") and clock.file_now(5.0) == 1 * S
    assert control(clock, "pause", 2.0) == (False, "already paused")
    assert control(clock, "play_next", 2.0) == (True, "one message") and clock.steps == 1
    assert control(clock, "resume", 3.0) == (True, "playing") and clock.file_now(4.0) == 2 * S
    assert control(clock, "toggle_paused", 4.0) == (True, "paused") and clock.paused
    assert control(clock, "toggle_paused", 5.0) == (True, "playing") and not clock.paused
    with pytest.raises(ValueError, match="no player service 'stop'"):
        control(clock, "stop", 5.0)


def test_loop_changes_while_playing_and_the_other_parameters_are_ignored():
    playback = Playback(lambda: FILE, PlaybackClock(rate=2.0), start=0)
    playback.set_parameters({"loop": True, "rate": 5.0})
    assert playback.loop and playback.clock.rate == 2.0
    playback.set_parameters({"start_offset": 1.0})
    assert playback.loop and playback.start == 0
    playback.set_parameters({"loop": False})
    assert not playback.loop


PLAYER_DEFAULTS = {spec.name: spec.default for spec in PLAYER_PARAMETERS}


def write_latched_and_stream(path) -> None:
    """/description (transient local) at 1 s, /chatter (volatile) every 0.5 s from 1 s to 3 s."""
    writer = BagWriter(path)
    writer.add_topic("/description", "std_msgs/msg/String", [QosProfile(depth=1, durability="transient_local")])
    writer.add_topic("/chatter", "std_msgs/msg/String", [QosProfile()])
    writer.write("/description", bytes(serialize_message(String(data="urdf"))), 1 * S, 1 * S, 0)
    for i in range(5):
        t = 1 * S + i * S // 2
        writer.write("/chatter", bytes(serialize_message(String(data=f"message {i}"))), t, t, i)
    writer.close()


def test_the_playback_of_the_parameters_starts_at_the_offset_and_latches_the_transient_local_topics(tmp_path):
    path = tmp_path / "two.mcap"
    write_latched_and_stream(path)
    values = {**PLAYER_DEFAULTS, "file": str(path), "start_offset": 1.2, "rate": 2.0, "loop": True}
    reader = open_bag(values)
    playback = playback_of(reader, ["/description", "/chatter"], {**values, "clock": True, "clock_rate": 50.0})
    assert playback.start == reader.start_time + int(1.2 * S) and playback.latched == {"/description"}
    assert playback.loop and playback.clock_period == pytest.approx(0.02) and playback.clock.rate == 2.0
    assert not playback.clock.paused
    first = playback.turn(10.0)  # the latched description from before the offset goes out at the start
    assert [topic for topic, _ in first.messages] == ["/description"]
    # the first message after the offset, 1.5 s, is due 0.3 s of file time later: 0.15 s at rate 2
    # (and /clock, at the start's file time, is due again sooner: the nap is its period)
    assert first.clock == playback.start and first.nap == pytest.approx(0.02)
    assert [topic for topic, _ in playback.turn(10.15).messages] == ["/chatter"]
    only = playback_of(reader, ["/chatter"], {**values, "start_paused": True, "loop": False})
    assert only.latched == set() and only.clock_period is None and only.clock.paused and not only.loop
    assert all(topic == "/chatter" for topic, _ in only.turn(10.0).messages)


def test_the_file_to_play_must_be_set_and_readable_and_its_warnings_are_said(tmp_path):
    with pytest.raises(BagError, match="no file to play: set the parameter file"):
        open_bag(PLAYER_DEFAULTS)
    with pytest.raises(BagError, match=r"none\.mcap"):
        open_bag({**PLAYER_DEFAULTS, "file": str(tmp_path / "none.mcap")})
    path = tmp_path / "two.mcap"
    write_latched_and_stream(path)
    reader = open_bag({**PLAYER_DEFAULTS, "file": str(path)})
    assert reader_warnings(reader) == []
    reader.warnings.append("the rosbag2 metadata record is not a map")
    reader.skipped["/raw"] = "no schema"
    assert reader_warnings(reader) == ["the rosbag2 metadata record is not a map", "not playing /raw: no schema"]


@pytest.mark.ros
def test_a_paused_player_steps_one_message_at_a_time_and_resumes(tmp_path, listener):
    path = tmp_path / "chatter.mcap"
    write_chatter(path, 50)
    node = listener("player_controls", sim_time=False)
    got, lock = [], threading.Lock()

    def keep(msg):
        with lock:
            got.append(msg.data)

    node.create_subscription(String, "chatter", keep, 100)
    player = NodeProcess("player", f"file:={path}", "start_paused:=true", "wait_for_subscribers:=true")
    try:
        for i in range(3):
            response = call(node, "/player/play_next")
            assert response.success, response.message
            assert wait_until(lambda n=i: len(got) == n + 1, 30), (got, player.output)
        assert not call(node, "/player/pause").success  # already paused
        window = threading.Event()
        window.wait(0.5)  # a window in which a paused player must send nothing more
        assert got == ["message 0", "message 1", "message 2"]
        assert call(node, "/player/resume").success
        assert wait_until(lambda: len(got) == 50, 30), len(got)
        assert got == [f"message {i}" for i in range(50)]
    finally:
        player.stop()
