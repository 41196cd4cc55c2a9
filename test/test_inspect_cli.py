"""`hoap3-walk topic`, `param`, `info` and `goto` against running nodes (robot_sim, state_publisher, recorder,
each its own process), run as a user runs them: the console script, its output read as text."""

import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import NodeProcess, wait_until
from rosbags.highlevel import AnyReader

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
CLI = str(Path(sys.prefix) / "bin" / "hoap3-walk")


def cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([CLI, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def until(condition, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run the command again until its result meets `condition`: without ros2cli's daemon each run discovers
    the graph anew, which on a loaded machine can take longer than its --spin-time."""
    last = {}

    def attempt() -> bool:
        last["result"] = cli(*args)
        return condition(last["result"])

    assert wait_until(attempt, timeout, period=0.1), (args, last["result"].stdout, last["result"].stderr)
    return last["result"]


@pytest.fixture(scope="module")
def graph(ros):
    processes = [NodeProcess("robot_sim", "world_file:=none"), NodeProcess("state_publisher", "use_sim_time:=true")]
    assert processes[0].wait_for_output("HOAP-3 standing", 60), processes[0].output
    yield processes
    for process in processes:
        process.stop()


def test_topic_list_shows_the_graphs_topics_as_ros2_topic_list(graph):
    wanted = {"/joint_states", "/tf", "/tf_static", "/clock"}
    names = until(lambda r: wanted <= set(r.stdout.split()), "topic", "list").stdout.split()
    assert names == sorted(names) and all(n.startswith("/") for n in names)
    # each run discovers anew: wait until it saw every topic checked below (of two processes), then check the types
    checked = wanted | {"/foot_pressure"}
    typed = until(
        lambda r: checked <= {line.split(" [")[0] for line in r.stdout.splitlines()}, "topic", "list", "-t"
    ).stdout.splitlines()
    assert "/joint_states [sensor_msgs/msg/JointState]" in typed
    assert "/tf [tf2_msgs/msg/TFMessage]" in typed
    assert "/foot_pressure [hoap3_walk_msgs/msg/FootPressure]" in typed  # the project's own types by name
    assert all(re.fullmatch(r"/\S+ \[\S+/msg/\S+\]", line) for line in typed)
    count = until(lambda r: int(r.stdout.strip()) >= len(wanted), "topic", "list", "-c")
    assert count.stdout.strip().isdigit()
    verbose = until(
        lambda r: " * /joint_states [sensor_msgs/msg/JointState] 1 publisher\n" in r.stdout, "topic", "list", "-v"
    ).stdout
    assert verbose.startswith("Published topics:\n") and "\nSubscribed topics:\n" in verbose


def test_topic_echo_prints_yaml_messages_and_fields(graph):
    once = until(lambda r: r.returncode == 0, "topic", "echo", "/joint_states", "--once")
    text, _, rest = once.stdout.partition("---\n")
    message = yaml.safe_load(text)
    assert list(message) == ["header", "name", "position", "velocity", "effort"]
    assert len(message["name"]) == 21 and len(message["position"]) == 21 and rest == ""
    urdf = cli("topic", "echo", "/robot_description", "--once", "--truncate-length", "20")
    assert urdf.stdout.startswith("data: ") and "...\n---\n" in urdf.stdout  # latched: a late echo still gets it
    assert len(yaml.safe_load(urdf.stdout.split("---")[0])["data"]) == 23
    pressure = yaml.safe_load(cli("topic", "echo", "foot_pressure", "--once").stdout.split("---")[0])  # relative name
    assert list(pressure) == ["header", "left", "right"]  # hoap3_walk_msgs/FootPressure, its fields in order
    assert len(pressure["left"]) == 4 and all(isinstance(f, float) for f in pressure["left"] + pressure["right"])
    assert pressure["header"]["stamp"]["sec"] + pressure["header"]["stamp"]["nanosec"] > 0
    static = cli("topic", "echo", "/tf_static", "--once", "--no-arr")
    assert static.stdout.startswith("transforms: '<sequence type: list, length:")
    bad = cli("topic", "echo", "/no_such_topic", "--timeout", "1", "--spin-time", "0.5")
    assert bad.returncode == 1 and "Could not determine the type for the passed topic" in bad.stderr
    wrong = cli("topic", "echo", "/joint_states", "no_such_msgs/msg/Thing", "--once")
    assert wrong.returncode == 1 and "The passed message type is invalid" in wrong.stderr
    bad_field = cli("topic", "echo", "/joint_states", "--once", "--field", "header.nope")
    assert bad_field.returncode == 1 and "Invalid field 'header.nope'" in bad_field.stderr


def test_topic_echo_of_a_topic_known_only_from_a_subscriber_waits_for_its_latched_publisher(listener):
    # The graph can show a topic from its subscriber before the publisher is discovered (state_publisher
    # subscribes robot_description: a CI run's echo of it hung, which this fits). The QoS echo asks for is its
    # publishers': chosen with none, it is volatile and the latched message never comes.
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    node = listener("echo_test", sim_time=False)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, "/echo_latched", lambda _m: None, latched)
    echo = NodeProcess.of_command([CLI, "topic", "echo", "/echo_latched", "--once", "--timeout", "30"])
    assert echo.wait_for_output("waiting up to", 60), echo.output  # it saw the topic, not its publisher
    node.create_publisher(String, "/echo_latched", latched).publish(String(data="only once"))
    assert echo.wait(timeout=60) == 0, echo.output
    printed = "".join(line for line in echo.lines if not line.startswith("waiting up to"))
    assert yaml.safe_load(printed.partition("---\n")[0]) == {"data": "only once"}, echo.output


def test_topic_hz_measures_the_rate_in_simulated_time(graph):
    process = NodeProcess.of_command([CLI, "topic", "hz", "/joint_states", "--use-sim-time"])
    try:
        assert wait_until(lambda: process.output.count("average rate:") >= 3, 60), process.output
    finally:
        process.process.send_signal(signal.SIGINT)
        process.stop()
    rates = [
        float(r)
        for r in re.findall(
            r"average rate: ([0-9.]+)\n\tmin: [0-9.]+s max: [0-9.]+s "
            r"std dev: [0-9.]+s window: \d+",
            process.output,
        )
    ]
    assert len(rates) >= 3
    assert all(95.0 <= r <= 105.0 for r in rates[1:]), rates  # 100 Hz of simulated time


def test_param_list_get_and_describe_as_ros2_param(graph):
    listing = until(lambda r: r.returncode == 0, "param", "list", "/robot_sim")
    names = [line.strip() for line in listing.stdout.splitlines()]
    assert listing.stdout.startswith("  ") and {"imu.gyro_bias", "fsr_noise_std", "use_sim_time"} <= set(names)
    typed = cli("param", "list", "robot_sim", "--param-type").stdout
    assert "  fsr_noise_std (type: double)\n" in typed
    everyone = until(lambda r: "/robot_sim:\n" in r.stdout and "/state_publisher:\n" in r.stdout, "param", "list")
    assert "\n  fsr_noise_std\n" in everyone.stdout
    assert cli("param", "get", "/robot_sim", "fsr_noise_std").stdout == "Double value is: 0.05\n"
    assert cli("param", "get", "/robot_sim", "fsr_noise_std", "--hide-type").stdout == "0.05\n"
    described = cli("param", "describe", "/robot_sim", "fsr_noise_std").stdout
    assert described.startswith("Parameter name: fsr_noise_std\n  Type: double\n  Description: ")
    assert "  Constraints:\n    Min value: " in described
    missing = cli("param", "get", "/no_such_node", "x", "--timeout", "0", "--spin-time", "0.1")
    assert missing.returncode == 1 and missing.stderr.strip() == "Node not found"
    unset = cli("param", "get", "/robot_sim", "no_such_parameter")
    assert unset.returncode == 1 and unset.stderr.strip() == "Parameter not set"


def test_param_set_reads_back_and_acts_and_a_refused_value_changes_nothing(graph):
    # set, read back, see it act: a gyro bias on z shows in the IMU's angular velocity
    setting = cli("param", "set", "/robot_sim", "imu.gyro_bias", "[0.0, 0.0, 0.5]")
    assert (setting.returncode, setting.stdout) == (0, "Set parameter successful\n"), setting.stderr
    assert cli("param", "get", "/robot_sim", "imu.gyro_bias").stdout == "Double values are: [0.0, 0.0, 0.5]\n"
    echoed = cli("topic", "echo", "/imu/data_raw", "--once", "--field", "angular_velocity")
    z = yaml.safe_load(echoed.stdout.split("---")[0])["z"]
    assert abs(z - 0.5) < 0.05, echoed.stdout  # the bias, plus the gyro's noise (0.005 rad/s)
    assert cli("param", "set", "/robot_sim", "imu.gyro_bias", "[0.0, 0.0, 0.0]").returncode == 0
    refused = cli("param", "set", "/robot_sim", "fsr_noise_std", "-1.0")
    assert refused.returncode == 1 and refused.stderr.startswith("Setting parameter failed")
    assert cli("param", "get", "/robot_sim", "fsr_noise_std").stdout == "Double value is: 0.05\n"  # unchanged


def test_info_describes_a_recording_as_ros2_bag_info(graph, tmp_path):
    output = tmp_path / "run.mcap"
    recorder = NodeProcess("recorder", f"output:={output}", "use_sim_time:=true", "discovery_period:=0.2")
    try:
        assert wait_until(lambda: output.exists() and output.stat().st_size > 100_000, 60), recorder.output
    finally:
        assert recorder.stop() == 0, recorder.output
    info = cli("info", str(output))
    assert info.returncode == 0, info.stderr
    lines = info.stdout.splitlines()
    assert lines[0] == "" and lines[1] == "Files:             run.mcap"
    assert [line[:19] for line in lines[2:9]] == [
        "Bag size:          ",
        "Storage id:        ",
        "ROS Distro:        ",
        "Duration:          ",
        "Start:             ",
        "End:               ",
        "Messages:          ",
    ]
    assert lines[3] == "Storage id:        mcap" and lines[4] == "ROS Distro:        jazzy"
    rows = re.findall(r"Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| Serialization Format: cdr", info.stdout)
    with AnyReader([output]) as reader:  # the independent reader's counts
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        duration = (reader.end_time - reader.start_time) * 1e-9
    assert {t: (ty, int(n)) for t, ty, n in rows} == {t: (types[t], counts[t]) for t in counts}
    assert int(lines[8].split()[1]) == sum(counts.values())
    assert float(lines[5].split()[1].rstrip("s")) == pytest.approx(duration, abs=1e-6)
    verbose = cli("info", str(output), "-v").stdout
    assert re.search(r"Topic: /robot_description \| QoS: reliable, transient_local\n", verbose)
    assert re.search(r"Topic: /joint_states \| QoS: reliable, volatile\n", verbose)
    names = cli("info", str(output), "-t").stdout.split()
    assert sorted(names) == sorted(counts)
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"not an mcap file")
    refused = cli("info", str(broken))
    assert refused.returncode == 2 and refused.stderr.startswith("hoap3-walk info: error:")
