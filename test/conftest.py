"""Test set-up shared by every test: a DDS domain of this run's own, discovery kept on this machine,
and helpers to run real nodes (as `ros2 run` would) and listen to them over real DDS."""

import faulthandler
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# The machines are shared and noisy: no per-example time limit (properties are checked, not speed).
settings.register_profile("shared_machine", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("shared_machine")

# Before any rclpy.init(): this run's nodes must not hear another run's (nor a developer's graph).
os.environ["ROS_DOMAIN_ID"] = str(20 + os.getpid() % 200)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


# pytest-timeout (300 s a test, pyproject.toml) needs the GIL to act. Fast DDS 2.14 has been seen to deadlock
# in a participant's destruction while holding it (README, "Known issues"), which would hang the run for
# good: this watchdog is a C thread of faulthandler that needs no GIL; it prints every thread's stack
# and ends the run with status 1.
WATCHDOG_S = float(os.environ.get("HOAP3_TEST_WATCHDOG_S", "600"))  # s a test, fixtures included


def _terminal_stderr(config) -> int:
    """The run's own standard error: while pytest captures, fd 2 is its temporary file (saved fd here)."""
    capture = getattr(config.pluginmanager.getplugin("capturemanager"), "_global_capturing", None)
    saved = getattr(getattr(capture, "err", None), "targetfd_save", None)
    return saved if isinstance(saved, int) else sys.__stderr__.fileno()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    faulthandler.dump_traceback_later(WATCHDOG_S, exit=True, file=_terminal_stderr(item.config))
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


def executable(name: str) -> str:
    """The node executable, looked up the way `ros2 run hoap3_walk NAME` does (ament index prefix)."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix("hoap3_walk")) / "lib" / "hoap3_walk" / name
    assert path.is_file() and os.access(path, os.X_OK), f"{path} is not an installed executable"
    return str(path)


class NodeProcess:
    """A node started as its own process, with its output collected."""

    def __init__(self, name: str, *params: str, args: tuple[str, ...] = ()) -> None:
        command = [executable(name), *args, "--ros-args", *(x for p in params for x in ("-p", p))]
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                        start_new_session=True)
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def wait_for_output(self, text: str, timeout: float = 30.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output:
                return True
            if self.process.poll() is not None:
                self.reader.join(timeout=2)
                return text in self.output
            time.sleep(0.05)
        return False

    def stop(self, timeout: float = 10.0) -> int:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self.reader.join(timeout=2)
        return self.process.returncode


@pytest.fixture
def start_node():
    """Start node processes; every one is stopped at the end of the test."""
    started = []

    def start(name: str, *params: str, args: tuple[str, ...] = ()) -> NodeProcess:
        process = NodeProcess(name, *params, args=args)
        started.append(process)
        return process

    yield start
    for process in started:
        process.stop()


@pytest.fixture(scope="session")
def ros():
    """rclpy initialised once for the test process, with an executor spinning in a thread of its own."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    executor = SingleThreadedExecutor()  # much cheaper per message than the multi-threaded one
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield executor
    executor.shutdown()
    rclpy.try_shutdown()


@pytest.fixture
def listener(ros):
    """A fresh node on sim time in the test process, added to the spinning executor."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    nodes = []

    def make(name: str = "test_listener", sim_time: bool = True) -> Node:
        node = Node(f"{name}_{len(nodes)}", parameter_overrides=[Parameter("use_sim_time", value=sim_time)])
        ros.add_node(node)
        nodes.append(node)
        return node

    yield make
    for node in nodes:
        ros.remove_node(node)
        node.destroy_node()


def wait_until(condition, timeout: float = 30.0, period: float = 0.02) -> bool:
    """Poll `condition()` until it is true or `timeout` (s) passes; return its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(period)
    return bool(condition())
