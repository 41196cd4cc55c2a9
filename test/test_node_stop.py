"""A node told to stop (Ctrl-C, SIGTERM) is gone within 5 s, also on a loaded machine, and even when its
teardown hangs in C code holding the GIL (the way Fast DDS's participant teardown was seen to)."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from conftest import NodeProcess

from hoap3_walk.nodes.run import STOP_DEADLINE

pytestmark = pytest.mark.ros

GONE_WITHIN = 5.0  # s: what a `ros2 run` user may expect of Ctrl-C
READY = {"robot_sim": "HOAP-3 standing at", "teleop_joy": "hold button"}


@pytest.fixture
def cpu_hogs():
    """Two processes that keep both cores busy for as long as the test runs."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield
    for hog in hogs:
        hog.kill()
        hog.wait()


def stop_and_time(process, signum: int) -> float:
    """Send `signum`; return how long (s) the process took to end, or fail after GONE_WITHIN."""
    start = time.monotonic()
    process.process.send_signal(signum)
    try:
        process.wait(timeout=GONE_WITHIN)
    except subprocess.TimeoutExpired:
        pytest.fail(f"still running {GONE_WITHIN:g} s after {signal.Signals(signum).name}:\n{process.output}")
    return time.monotonic() - start


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("name", ["robot_sim", "teleop_joy"])
def test_a_node_is_gone_within_5_s_of_a_stop_signal(start_node, name, signum):
    process = start_node(name, "world_file:=none" if name == "robot_sim" else "timeout:=0.0")
    assert process.wait_for_output(READY[name], 60), process.output
    stop_and_time(process, signum)
    assert process.process.returncode == 0, process.output


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_node_is_gone_within_5_s_under_two_cpu_hogs(start_node, cpu_hogs, signum):
    process = start_node("robot_sim", "world_file:=none")
    assert process.wait_for_output(READY["robot_sim"], 120), process.output
    stop_and_time(process, signum)
    assert process.process.returncode == 0, process.output


def test_a_stop_whose_teardown_hangs_with_the_gil_held_ends_at_the_deadline_with_the_stacks(tmp_path):
    """`run`'s watchdog needs no GIL: a node whose last work never returns still ends, with status 1."""
    script = tmp_path / "hanging_node.py"
    script.write_text(
        textwrap.dedent("""
        import ctypes
        import sys

        from rclpy.node import Node

        from hoap3_walk.nodes.run import run


        class Hanging(Node):
            def __init__(self):
                super().__init__("hanging_teardown")
                self.get_logger().info("ready")

            def finish(self):
                # a mutex locked twice by its thread, through PyDLL so that the GIL stays held
                libc, mutex = ctypes.PyDLL(None), ctypes.create_string_buffer(64)
                libc.pthread_mutex_lock(mutex)
                libc.pthread_mutex_lock(mutex)


        sys.exit(run(Hanging, name="hanging_teardown", finish=Hanging.finish))
    """)
    )
    process = NodeProcess.of_command([sys.executable, str(script)])
    assert process.wait_for_output("ready", 60), process.output
    start = time.monotonic()
    stop_and_time(process, signal.SIGINT)
    assert time.monotonic() - start >= STOP_DEADLINE - 0.5, process.output  # the deadline ended it
    assert process.process.returncode == 1, process.output
    timeout = f"Timeout (0:00:0{int(STOP_DEADLINE)}"
    assert timeout in process.output and "finish" in process.output, process.output  # and says where it hung


def test_a_stop_signal_lets_the_callback_in_progress_finish_before_the_node_stops(tmp_path):
    """A stop is taken between callbacks: raised inside one (Python's SIGINT), it once left the recorder's last
    MCAP record half written, a file rosbags could not read."""
    script = tmp_path / "busy_node.py"
    script.write_text(
        textwrap.dedent("""
        import sys
        import time

        from rclpy.node import Node

        from hoap3_walk.nodes.run import run


        class Busy(Node):
            def __init__(self):
                super().__init__("busy_callback")
                self.done = 0
                self.create_timer(0.01, self.work)

            def work(self):
                print("begin", flush=True)
                end = time.monotonic() + 0.5  # a callback long enough for the signal to land inside it
                while time.monotonic() < end:
                    pass
                self.done += 1
                print("end", flush=True)

            def finish(self):
                print(f"finished after {self.done} callbacks", flush=True)


        sys.exit(run(Busy, name="busy_callback", finish=Busy.finish))
    """)
    )
    process = NodeProcess.of_command([sys.executable, str(script)])
    assert process.wait_for_output("begin", 60), process.output
    stop_and_time(process, signal.SIGINT)
    assert process.process.returncode == 0, process.output
    lines = [line for line in process.output.splitlines() if line in ("begin", "end") or line.startswith("finished")]
    assert lines[-1] == f"finished after {lines.count('end')} callbacks", process.output
    assert lines.count("begin") == lines.count("end") >= 1, process.output  # the interrupted one ran to its end


def test_a_cli_command_whose_teardown_hangs_ends_at_the_deadline_with_its_output(tmp_path):
    """The inspecting verbs' node (`cli_node`) has the nodes' deadline: a teardown that hangs with the GIL
    held ends the command with status 1 within STOP_DEADLINE, and what it printed before is not lost."""
    script = tmp_path / "hanging_cli.py"
    script.write_text(
        textwrap.dedent("""
        import argparse
        import ctypes

        from rclpy.node import Node

        from hoap3_walk.commands.ros_node import cli_node


        def hang(self):  # a mutex locked twice by its thread, through PyDLL so that the GIL stays held
            libc, mutex = ctypes.PyDLL(None), ctypes.create_string_buffer(64)
            libc.pthread_mutex_lock(mutex)
            libc.pthread_mutex_lock(mutex)


        Node.destroy_node = hang
        with cli_node("hanging_cli", argparse.Namespace(spin_time=0.0, use_sim_time=False), discover=False):
            print("the answer")  # stdout is a pipe: block-buffered, unwritten until flushed
    """)
    )
    process = NodeProcess.of_command([sys.executable, str(script)])
    try:
        process.wait(timeout=45)  # start-up (imports, rclpy.init) and the deadline
    except subprocess.TimeoutExpired:
        pytest.fail(f"the command still runs 45 s after it started:\n{process.output}")
    finally:
        process.stop(timeout=1.0)  # killed if it still hangs: nothing is left behind
    assert process.process.returncode == 1, process.output
    assert "the answer" in process.output, process.output
    assert f"Timeout (0:00:0{int(STOP_DEADLINE)}" in process.output and "hang" in process.output, process.output


def running(pid: int) -> bool:
    """Whether process `pid` exists and is not a zombie (an orphan's zombie waits for whoever reaps it)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_a_node_started_by_a_test_process_that_is_killed_ends_with_it(tmp_path):
    # A pytest killed from outside (SIGKILL, an outer timeout) runs no fixture teardown: its nodes, in sessions
    # of their own, must end anyway (the parent-death signal of conftest.ORPHAN_GUARD).
    script = tmp_path / "test_process.py"
    script.write_text(
        textwrap.dedent(
            """
            import sys, time
            from conftest import NodeProcess
            node = NodeProcess("teleop_joy", "timeout:=0.0")
            assert node.wait_for_output("hold button", 60), node.output
            print(node.process.pid, flush=True)
            time.sleep(300)
            """
        )
    )
    test_process = subprocess.Popen(
        [sys.executable, str(script)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=Path(__file__).parent,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    try:
        line = test_process.stdout.readline()
        assert line.strip().isdigit(), f"the test process did not start its node: {line!r}"
        node_pid = int(line)
        assert running(node_pid)
        test_process.kill()
        test_process.wait(timeout=10)
        deadline = time.monotonic() + GONE_WITHIN
        while running(node_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not running(node_pid), f"the node (pid {node_pid}) outlived its killed test process"
    finally:
        test_process.kill()
        test_process.wait()
