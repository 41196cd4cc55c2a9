"""The probe of `bench hosts`, run on the robot host: it drives the walk and measures the command path.

Run as `python -m hoap3_walk.bench.hosts_probe --json OUT ...` inside the robot's network namespace (the
bench starts it there): it hears `joint_targets` as the real-time module does (with DDS's source and
reception times), `data_log`, the status of robot_sim and the interpolator, `gait/state`, the ground
truth and `joint_states`; it sends the walk (`goal_pose` to goal_server, or `cmd_vel` for a number of steps)
and stalls the ui host (SIGSTOP of every process in its namespace, SIGCONT after the stall). The
bookkeeping is `hoap3_walk.hosts.measure`'s.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import threading
import time

from hoap3_walk.hosts.measure import Counters, PostureFlow, stall_trial, ticks_lost
from hoap3_walk.hosts.netns import namespace_pids

READY_TIMEOUT = 240.0  # s (wall) for the three hosts' graph to come up and stand
SETTLE = 6.0  # s (simulated) of walking after a stall before its outcome is read


def parse(argv: list[str] | None) -> argparse.Namespace:
    """The probe's options."""
    parser = argparse.ArgumentParser(prog="hosts_probe")
    parser.add_argument("--json", required=True)
    parser.add_argument("--goal", nargs=3, type=float, metavar=("X", "Y", "YAW"), help="walk to this goal")
    parser.add_argument("--steps", type=int, default=0, help="walk forward (cmd_vel) for this many steps")
    parser.add_argument("--stalls", default="", help="comma-separated stall lengths (s) of the ui host")
    parser.add_argument("--stall-every", type=float, default=12.0, help="s of simulated walking between stalls")
    parser.add_argument("--ui-namespace", default="", help="the ui host's network namespace (for the stalls)")
    parser.add_argument("--timeout", type=float, default=600.0, help="s (wall) for the whole walk")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Wait for the graph, walk, stall the ui host as asked, measure, write the JSON; 1 on a timeout."""
    args = parse(argv)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, Twist
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from hoap3_walk.interfaces import convert
    from hoap3_walk.model.kinematics import RobotModel
    from hoap3_walk.nodes.convert import matrix_from_pose
    from hoap3_walk.nodes.spinning import SPIN_TIMEOUT, make_executor
    from hoap3_walk.report.summary import base_footprint, goal_errors
    from hoap3_walk.resources import urdf_path
    from hoap3_walk_msgs.msg import DataLog, GaitState, PathFollowerStatus, PostureTarget

    rclpy.init()
    # The probe shares the robot host's two cores with the graph it measures (1.8 of them busy), and rclpy's
    # SingleThreadedExecutor costs some 0.3 ms of a core a message: only joint_targets, whose DDS times it
    # needs (the EventsExecutor gives no message info), is taken there; the other streams on an
    # EventsExecutor of their own node (C++ dispatch, `nodes.spinning`).
    node = Node("hosts_probe", parameter_overrides=[Parameter("use_sim_time", value=True)])
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    streams = Node("hosts_probe_streams")
    events = make_executor("events", streams)
    stop_events = threading.Event()
    lock = threading.Lock()
    flow = PostureFlow()
    seen: dict = {"sim": {}, "interp": {}, "steps": 0, "phase": "", "truth": None, "joints": None, "follower": ""}
    seen["tracked"] = 0

    def now() -> float:
        return node.get_clock().now().nanoseconds * 1e-9

    def on_posture(_msg, info):
        with lock:
            flow.on_posture(int(info["source_timestamp"]), int(info["received_timestamp"]))

    def on_log(msg):
        with lock:
            flow.on_taken(convert.seconds_of(msg.start_time), int(msg.sequence))

    def on_status(key):
        def keep(msg):
            values = {kv.key: kv.value for kv in msg.status[0].values} if msg.status else {}
            with lock:
                seen[key] = values
                seen[f"{key}_count"] = seen.get(f"{key}_count", 0) + 1  # how many came
                if key == "interp" and "postures_accepted" in values:
                    flow.on_accepted_count(int(values["postures_accepted"]))

        return keep

    def on_gait(msg):
        try:
            phase = convert.phase_name(msg)
        except ValueError:
            return
        with lock:
            seen["phase"], seen["steps"] = phase, int(msg.steps_taken)

    def on_truth(msg):
        truth = matrix_from_pose(msg.pose)
        with lock:  # the robot's own fall, whatever the gait's detector says: the lowest and most tilted base
            seen["truth"] = truth
            seen["truth_min_height_m"] = min(seen.get("truth_min_height_m", math.inf), float(truth[2, 3]))
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(truth[2, 2])))))
            seen["truth_max_tilt_deg"] = max(seen.get("truth_max_tilt_deg", 0.0), tilt)

    def on_tracked(_msg):
        with lock:
            seen["tracked"] += 1

    def on_joints(msg):
        with lock:
            seen["joints"] = dict(zip(msg.name, msg.position, strict=False))

    def on_follower(msg):
        try:
            state = convert.follow_state_of(msg).value
        except ValueError:
            return
        with lock:
            seen["follower"], seen["follower_reason"] = state, msg.reason

    node.create_subscription(PostureTarget, "joint_targets", on_posture, 200)
    streams.create_subscription(DataLog, "data_log", on_log, 200)
    streams.create_subscription(DiagnosticArray, "robot_sim/status", on_status("sim"), 10)
    streams.create_subscription(DiagnosticArray, "interpolator/status", on_status("interp"), 10)
    streams.create_subscription(GaitState, "gait/state", on_gait, 200)
    streams.create_subscription(PoseStamped, "ground_truth/robot_pose", on_truth, 20)
    # The tracked pose is only waited for and the joints only read at the end: those two 100 Hz streams are
    # listened to only then (on the standard executor, which takes subscriptions made while it spins).
    tracked_sub = node.create_subscription(PoseStamped, "tracking/robot_pose", on_tracked, 20)
    streams.create_subscription(PathFollowerStatus, "path_follower/status", on_follower, 10)
    goal_pub = node.create_publisher(PoseStamped, "goal_pose", 10)
    cmd_pub = node.create_publisher(Twist, "cmd_vel", 10)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()

    def spin_streams() -> None:  # with a timeout: rclpy 7.1.6's EventsExecutor busy-loops without one
        while not stop_events.is_set() and rclpy.ok():
            events.spin_once(timeout_sec=SPIN_TIMEOUT)

    events.add_node(streams)  # after its subscriptions are made
    streams_spinner = threading.Thread(target=spin_streams, daemon=True)
    streams_spinner.start()

    def wait(condition, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while True:
            with lock:
                if condition():
                    return
            if time.monotonic() > deadline:
                raise TimeoutError(f"waited {timeout:g} s for {what}")
            time.sleep(0.05)

    def fallen() -> bool:
        truth = seen["truth"]
        return bool(seen["phase"] == "fallen" or (truth is not None and truth[2, 3] < 0.15))

    def counters() -> Counters:
        with lock:
            c = Counters.of(seen["sim"], seen["interp"], seen["steps"], fallen())
        return Counters(**{**c.__dict__, "sim_time": now()})

    result: dict = {"error": ""}
    try:
        wait(
            lambda: seen["phase"] == "standing" and seen["sim"] and seen["interp"] and seen["tracked"] > 10,
            READY_TIMEOUT,
            "the graph across the hosts to stand (gait/state standing, statuses, tracking/robot_pose)",
        )
        # The counters at the start come from statuses sent after the graph stood: an older one (they come
        # about once a second) counted the ticks robot_sim ran before the interpolator fed it as lost.
        stood_at = now()
        with lock:
            interp_count = seen.get("interp_count", 0)
        wait(
            lambda: float(seen["sim"].get("sim_time", "nan")) > stood_at and seen.get("interp_count", 0) > interp_count,
            READY_TIMEOUT,
            "statuses of robot_sim and the interpolator sent after the graph stood",
        )
        node.destroy_subscription(tracked_sub)
        start, wall_start = counters(), time.monotonic()
        if args.goal:
            x, y, yaw = args.goal
            goal = PoseStamped()
            goal.header.frame_id = "map"
            goal.pose.position.x, goal.pose.position.y = x, y
            goal.pose.orientation.z, goal.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)

            def walking() -> bool:
                return seen["follower"] == "walking"

            for attempt in range(1, 4):  # once, and again only if goal_server never took it (each replaces the last)
                goal_pub.publish(goal)
                try:
                    wait(walking, 20.0, "path_follower to walk to the goal")
                    break
                except TimeoutError:
                    if attempt == 3:
                        raise
        stalls = [float(s) for s in args.stalls.split(",") if s.strip()]
        trials = []
        walk_end_wall = time.monotonic() + args.timeout
        forward = Twist()
        forward.linear.x = 0.05
        next_stall = start.sim_time + args.stall_every

        def done() -> bool:
            with lock:
                if fallen():
                    return True
                if args.goal:
                    return seen["follower"] in ("reached", "failed")
                return seen["steps"] - start.steps >= args.steps

        while not done() and time.monotonic() < walk_end_wall:
            if not args.goal:
                cmd_pub.publish(forward)
            if stalls and now() >= next_stall:
                length = stalls.pop(0)
                with lock:
                    depth = flow.depth[-1][1] if flow.depth else -1
                before = counters()
                stopped = []
                for pid in namespace_pids(args.ui_namespace):
                    with_suppress_kill(pid, 19)  # SIGSTOP
                    stopped.append(pid)
                time.sleep(length)  # the stall itself: the ui host does nothing for this long
                resumed = counters()
                for pid in stopped:
                    with_suppress_kill(pid, 18)  # SIGCONT
                settle_until = resumed.sim_time + SETTLE
                deadline = time.monotonic() + 120
                while now() < settle_until and time.monotonic() < deadline and not fallen():
                    if not args.goal:
                        cmd_pub.publish(forward)
                    time.sleep(0.05)
                trials.append(stall_trial(length, before, resumed, counters(), depth))
                trials[-1]["ui_processes_stopped"] = len(stopped)
                next_stall = now() + args.stall_every
            time.sleep(0.05)
        cmd_pub.publish(Twist())
        end, wall_end = counters(), time.monotonic()
        node.create_subscription(JointState, "joint_states", on_joints, 20)
        time.sleep(1.5)  # the robot comes to rest before its final pose is read (simulated time runs meanwhile)
        wait(lambda: seen["joints"] is not None, READY_TIMEOUT, "joint_states at the end of the walk")
        with lock:
            truth, joints = seen["truth"], dict(seen["joints"] or {})
            summary = flow.summary(since=start.sim_time)
            series = flow.depth_series(start.sim_time, end.sim_time, 0.5)
            follower = (seen["follower"], seen.get("follower_reason", ""))
        result.update(
            {
                "realtime_factor": (end.sim_time - start.sim_time) / (wall_end - wall_start),
                "walk_sim_s": end.sim_time - start.sim_time,
                "walk_wall_s": wall_end - wall_start,
                "steps": end.steps - start.steps,
                "command_ticks_lost": ticks_lost(start, end),
                "command_ticks_late": end.ticks_late - start.ticks_late,
                "underruns": end.underruns - start.underruns,
                # what of the realtime factor's shortfall robot_sim's pacer gave up after lags over 0.5 s
                "pace_restarts": end.pace_restarts - start.pace_restarts,
                "pace_lag_given_up_s": end.pace_lag_given_up - start.pace_lag_given_up,
                "fallen": end.fallen or fallen(),
                "truth_min_height_m": seen.get("truth_min_height_m", math.nan),
                "truth_max_tilt_deg": seen.get("truth_max_tilt_deg", math.nan),
                **summary,
                "queue_depth_over_time": series,
                "stall_trials": trials,
                "follower_state": follower[0],
                "follower_reason": follower[1],
            }
        )
        if args.goal and truth is not None and joints:
            final = base_footprint(RobotModel.from_urdf(urdf_path()), joints, truth)
            error, heading = goal_errors((final.x, final.y, final.yaw), tuple(args.goal))
            result.update(
                {"goal_error_m": error, "goal_heading_error_deg": heading, "reached_goal": follower[0] == "reached"}
            )
    except TimeoutError as error:
        result["error"] = str(error)
    finally:
        stop_events.set()
        streams_spinner.join(timeout=2.0)
        events.shutdown(timeout_sec=2.0)
        executor.shutdown(timeout_sec=2.0)
        streams.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown()
    with open(args.json, "w") as out:
        json.dump(result, out, indent=2)
    print(json.dumps({k: v for k, v in result.items() if not isinstance(v, list)}), flush=True)
    return 0 if not result["error"] else 1


def with_suppress_kill(pid: int, signum: int) -> None:
    """Signal `pid`, which may have ended meanwhile."""
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signum)


if __name__ == "__main__":
    sys.exit(main())
