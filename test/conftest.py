"""Test set-up shared by every test: a DDS domain of this run's own, discovery kept on this machine,
and helpers to run real nodes (as `ros2 run` would) and listen to them over real DDS."""

import faulthandler
import os
import shutil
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

# Before any rclpy.init(): this run's nodes must not hear another run's (nor a developer's graph). Under
# pytest-xdist (`make test` runs modules on TEST_WORKERS processes) each worker is a run of its own, with
# a domain of its own: the first process (the controller, or pytest alone) picks a base from its pid, and
# its workers (environment inherited) take the next ids. Fast DDS's ports allow domains up to 232.
MAX_WORKERS = 12
if "HOAP3_TEST_DOMAIN_BASE" not in os.environ:
    os.environ["HOAP3_TEST_DOMAIN_BASE"] = str(20 + os.getpid() % 200)
_worker = os.environ.get("PYTEST_XDIST_WORKER", "")  # gw0, gw1, ... in a worker of pytest-xdist
_offset = 1 + int(_worker.removeprefix("gw")) if _worker.startswith("gw") else 0
assert _offset <= MAX_WORKERS, f"more than {MAX_WORKERS} workers: their DDS domains would reach past 232"
os.environ["ROS_DOMAIN_ID"] = str(int(os.environ["HOAP3_TEST_DOMAIN_BASE"]) + _offset)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


# pytest-timeout (60 s a test, pyproject.toml; longer where a test says so with @pytest.mark.timeout) fails a
# test that does not finish, naming it. It needs the GIL to act: a hang holding the GIL (Fast DDS's teardown
# deadlock did, README "Known issues") is ended by this watchdog instead, a C thread of faulthandler that
# needs no GIL, 30 s after the test's own timeout: it prints every thread's stack (the test's function among
# them) and ends the run with status 1. HOAP3_TEST_WATCHDOG_S sets it outright.
WATCHDOG_MARGIN = 30.0  # s after a test's timeout


def watchdog_seconds(item) -> float:
    """How long test `item` (fixtures included) may take before the watchdog ends the run (s)."""
    if "HOAP3_TEST_WATCHDOG_S" in os.environ:
        return float(os.environ["HOAP3_TEST_WATCHDOG_S"])
    marker = item.get_closest_marker("timeout")
    timeout = float(marker.args[0]) if marker and marker.args else float(item.config.getini("timeout") or 300)
    return timeout + WATCHDOG_MARGIN


def _terminal_stderr(config) -> int:
    """The run's own standard error: while pytest captures, fd 2 is its temporary file (saved fd here)."""
    capture = getattr(config.pluginmanager.getplugin("capturemanager"), "_global_capturing", None)
    saved = getattr(getattr(capture, "err", None), "targetfd_save", None)
    return saved if isinstance(saved, int) else sys.__stderr__.fileno()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    faulthandler.dump_traceback_later(watchdog_seconds(item), exit=True, file=_terminal_stderr(item.config))
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


# The modules that take longest (s of a clean-clone run with two workers, junit), run first: pytest-xdist
# hands out whole modules in the order they were collected, and one of these left for last kept a worker
# busy for minutes while the other had nothing to do. Only the order changes; a module not named keeps its
# place after these.
LONGEST_MODULES = (
    "test_readme_running_nodes",  # 60-160
    "test_bench_quick",  # 125-145
    "test_inspect_cli",  # 130
    "test_bag_nodes",  # 120
    "test_goal_server_node",  # 115
    "test_plot",  # 93
    "test_demo",  # 76
    "test_gait_sim",  # 72
    "test_bag_bench",  # 70
    "test_walk_graph",  # 57
    "test_hosts",  # 26-52
    "test_path_follower_node",  # 49
    "test_balance_node",  # 48
    "test_interpolator_node",  # 41
)


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONGEST_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.stem, len(rank)))  # stable: the rest keep their order


def executable(name: str) -> str:
    """The node executable, looked up the way `ros2 run hoap3_walk NAME` does (ament index prefix)."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix("hoap3_walk")) / "lib" / "hoap3_walk" / name
    assert path.is_file() and os.access(path, os.X_OK), f"{path} is not an installed executable"
    return str(path)


# Every process a test started, with its output: a failed test's report ends with the output of each one
# that ran while it did (a module's graph too), so that a red CI run can be read to its cause.
# HOAP3_TEST_OUTPUT=all adds it to every test's report (shown with `pytest -rA`).
_COLLECTED: list["CollectedOutput"] = []
REPORTED_OUTPUT_CHARS = 6000  # the last characters of each process's output in a failure report
READ_TO_END = 5.0  # s the output reader is given, after a process ended, to read the rest of its pipe


class CollectedOutput:
    """The output of `process` (stdout with stderr), read by a thread; its lifetime for the failure reports."""

    def __init__(self, label: str, process: subprocess.Popen) -> None:
        self.label, self.process = label, process
        self.lines: list[str] = []
        self.began, self.ended = time.time(), None
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()
        _COLLECTED.append(self)

    def _read(self) -> None:
        for line in self.process.stdout:
            self.lines.append(line)
        self.ended = time.time()

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def wait(self, timeout: float) -> int:
        """The exit status, once the process ended within `timeout` (s) and its output is read to the end.

        A process's last lines may still be in the pipe when it has ended: `output` holds them only once
        the reader met the end (bounded: a child that keeps the pipe open must not hold the test).
        subprocess.TimeoutExpired if the process did not end.
        """
        code = self.process.wait(timeout)
        self.reader.join(timeout=READ_TO_END)
        return code


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    report = (yield).get_result()
    if report.failed or (os.environ.get("HOAP3_TEST_OUTPUT") == "all" and report.when == "call"):
        for collected in _COLLECTED:
            if collected.began <= call.stop and (collected.ended is None or collected.ended >= call.start):
                title = f"output of {collected.label} (pid {collected.process.pid}, {report.when})"
                report.sections.append((title, collected.output[-REPORTED_OUTPUT_CHARS:]))


# A node runs in a session of its own (a signal to the test's terminal must not reach it), so a pytest that is
# killed (SIGKILL, an outer timeout) would leave its graph running, loading the machine and the next runs. The
# kernel's parent-death signal ends it instead: setpriv (util-linux) sets it and execs the node, same pid.
# Sent when the thread that started the node ends: every test starts its nodes from pytest's main thread.
ORPHAN_GUARD = ["setpriv", "--pdeathsig", "TERM", "--"] if shutil.which("setpriv") else []


class NodeProcess(CollectedOutput):
    """A node started as its own process, with its output collected; it ends when the test process dies."""

    def __init__(self, name: str, *params: str, args: tuple[str, ...] = (), command: list[str] | None = None) -> None:
        if command is None:
            command = [executable(name), *args, "--ros-args", *(x for p in params for x in ("-p", p))]
        process = subprocess.Popen(
            [*ORPHAN_GUARD, *command],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        super().__init__(name, process)

    @classmethod
    def of_command(cls, command: list[str]) -> "NodeProcess":
        """Any command, with its output collected the same way."""
        return cls(command[0], command=command)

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


_session = {"ros": False, "exit_status": 0}


@pytest.fixture(scope="session")
def ros():
    """rclpy initialised once for the test process, with an executor spinning in a thread of its own.

    The context's DDS participant lives for the whole run and is never destroyed: rmw_fastrtps destroys
    it with the context's last node, and Fast DDS 2.14 can deadlock in that destruction while another
    participant comes or goes, holding the GIL (README, "Known issues"). So a hidden node anchors it
    from the first DDS test on, and the run ends in `pytest_unconfigure` with `os._exit`, after pytest
    has reported, without tearing the participant down. rclpy's signal handlers are not installed:
    Ctrl-C stays pytest's.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    _session["ros"] = True
    anchor = rclpy.create_node("_test_session_anchor")  # hidden: graph checks and `param list` skip it (never spun)
    executor = SingleThreadedExecutor()  # much cheaper per message than the multi-threaded one
    thread = threading.Thread(target=executor.spin, daemon=True, name="session executor")
    thread.start()
    yield executor
    assert anchor.handle is not None  # kept alive to here


def pytest_sessionfinish(session, exitstatus):
    _session["exit_status"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """After everything pytest reports: end a run that used DDS without its teardown (see `ros`)."""
    if _session["ros"]:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_session["exit_status"])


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
    retire(ros, nodes)


def destroy_entities(node, *entities) -> None:
    """Destroy publishers and subscriptions of a node the session executor spins, as `retire` does nodes.

    Destroyed in the middle of a turn that gathered them, their QoS event handlers raise InvalidHandle and end
    the session executor's thread (CI: every later message of the module went unheard). So the node leaves the
    executor for two turns, its entities go, and it comes back.
    """
    from rclpy.publisher import Publisher

    executor = node.executor
    if executor is not None:
        executor.remove_node(node)
        _two_turns(executor)
    for entity in entities:
        if isinstance(entity, Publisher):
            node.destroy_publisher(entity)
        else:
            node.destroy_subscription(entity)
    if executor is not None:
        executor.add_node(node)


def _two_turns(executor) -> None:
    """Return once two tasks ran one after the other: no turn that began before the call is left."""
    for _ in range(2):
        task = executor.create_task(lambda: None)
        if not wait_until(task.done, 10.0):  # the executor is not spinning: nothing uses the entities
            task.cancel()
            break


def retire(executor, nodes) -> None:
    """Take nodes out of the spinning executor and destroy them once no turn of it can still use them.

    rclpy's executor gathers a turn's entities from its nodes when the turn starts; a node destroyed while
    such a turn runs makes it raise InvalidHandle (on a QoS event handler), which ends the session executor's
    thread, and every later test that needs it fails. Two tasks run after the removal, one after the other:
    the second runs in a turn that began after the first was done, so none that gathered the nodes is left.
    """
    for node in nodes:
        executor.remove_node(node)
    _two_turns(executor)
    for node in nodes:
        node.destroy_node()


def wait_for(condition, timeout: float, what: str, poll: float = 0.05):
    """Poll `condition()` until it gives a true value, and return it; after `timeout` s fail naming `what`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(poll)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


def wait_until(condition, timeout: float = 30.0, period: float = 0.02) -> bool:
    """Poll `condition()` until it is true or `timeout` (s) passes; return its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(period)
    return bool(condition())
