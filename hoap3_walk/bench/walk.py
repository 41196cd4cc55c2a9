"""`hoap3-walk bench walk`: headless walking scenarios in pybullet through the core (no ROS).

Reference: a real HOAP-3 LIPM walking configuration (mc-hoap3) walks at about 0.06 m/s.

The fastest stable forward speed is measured twice: as the robot walks (the §IV balance controllers
on, from the FSRs, as the nodes run them: `max_stable_forward_speed_mps`) and open loop (the gait alone:
`max_stable_forward_speed_open_loop_mps`). The other scenarios are open loop.
"""

from __future__ import annotations

import argparse
import math
import time

from hoap3_walk.balance.controller import BalanceGains
from hoap3_walk.gait.generator import Phase
from hoap3_walk.gait.planar import Pose2D
from hoap3_walk.sim.closed_loop import Balance, ClosedLoop, placement_errors
from hoap3_walk.sim.robot import HoapSim

REFERENCE_SPEED = 0.06  # m/s, mc-hoap3 LIPM walking (hoap3_facts.md)


def walk_scenario(name: str, steps: int, balance: bool = False, **params: float) -> dict:
    """Walk `steps` steps with the given gait parameters, then stop; report placement and speed.

    With `balance` the §IV controllers (default gains) run in the loop.
    """
    sim = HoapSim()
    try:
        loop = ClosedLoop.standing_at_origin(sim)
        generator = loop.generator
        if balance:
            loop.balance = Balance(BalanceGains())
        generator.set_parameters(generator.params.with_changes(**params))
        # the speed is the walk's, after the start phase and the first two steps have brought it up to pace
        record = loop.run(2 * generator.params.step_duration + 5.0, until=lambda: generator.steps_taken >= 2)
        start_pose, start_time = Pose2D.from_matrix(sim.base_pose()), sim.time
        if not record.fell:
            record = loop.run(steps * generator.params.step_duration + 5.0,
                              until=lambda: generator.steps_taken >= steps + 2)
        end_pose, end_time = Pose2D.from_matrix(sim.base_pose()), sim.time
        if not record.fell:
            generator.request_stop()
            loop.run(5.0, until=lambda: generator.phase is Phase.STANDING)
            record.fell = sim.has_fallen()
        rms, worst, worst_yaw = placement_errors(record.landings)
        elapsed = max(end_time - start_time, 1e-9)
        return {"name": name, "steps": generator.steps_taken, "fell": record.fell,
                "speed_mps": start_pose.distance(end_pose) / elapsed,
                "turn_rate_dps": math.degrees(abs(end_pose.yaw - start_pose.yaw)) / elapsed,
                "foot_placement_rms_m": rms, "foot_placement_max_m": worst,
                "foot_placement_max_yaw_rad": worst_yaw, "clips": len(record.clips), "balance": balance, **params}
    finally:
        sim.close()


def run(args: argparse.Namespace) -> dict:
    """Scenarios, then the fastest forward speed and turn rate that keep 30 steps on the feet."""
    start = time.perf_counter()
    steps = 6 if args.quick else 20
    scenarios = [walk_scenario("forward", steps, step_length=0.04),
                 walk_scenario("backward", steps, step_length=-0.03),
                 walk_scenario("turn_left", steps, turn_angle=math.radians(15.0)),
                 walk_scenario("turn_right", steps, turn_angle=-math.radians(15.0)),
                 walk_scenario("side_left", steps, lateral_step=0.0125),
                 walk_scenario("side_right", steps, lateral_step=-0.0125),
                 walk_scenario("arc", steps, step_length=0.03, turn_angle=math.radians(10.0))]
    long_walk = 8 if args.quick else 30
    candidates = [(0.04, 0.8), (0.05, 0.8), (0.04, 0.6), (0.05, 0.7), (0.055, 0.7), (0.05, 0.6),
                  (0.055, 0.6), (0.06, 0.6), (0.05, 0.5), (0.06, 0.55), (0.06, 0.5)]
    speed_trials = []
    for balance in (False, True):
        for length, duration in sorted(candidates, key=lambda c: c[0] / c[1]):
            trial = walk_scenario(f"speed_{length / duration:.3f}{'_balance' if balance else ''}", long_walk,
                                  balance=balance, step_length=length, step_duration=duration)
            speed_trials.append(trial)
    stable = [t for t in speed_trials if not t["fell"] and t["steps"] >= long_walk and t["balance"]]
    stable_open = [t for t in speed_trials if not t["fell"] and t["steps"] >= long_walk and not t["balance"]]
    turn_trials = []
    for duration in (0.8, 0.6, 0.5):
        turn_trials.append(walk_scenario(f"turn_{duration}", long_walk, turn_angle=math.radians(16.0),
                                         step_duration=duration))
    stable_turns = [t for t in turn_trials if not t["fell"] and t["steps"] >= long_walk]
    placements = [s["foot_placement_rms_m"] for s in scenarios if not s["fell"]]
    return {
        "scenarios": scenarios,
        "speed_trials": speed_trials,
        "turn_trials": turn_trials,
        "max_stable_forward_speed_mps": max((t["speed_mps"] for t in stable), default=0.0),
        "max_stable_forward_speed_open_loop_mps": max((t["speed_mps"] for t in stable_open), default=0.0),
        "max_turn_rate_dps": max((t["turn_rate_dps"] for t in stable_turns), default=0.0),
        "foot_placement_rms_m": max(placements, default=0.0),
        "reference_speed_mps": REFERENCE_SPEED,
        "steps_per_stability_trial": long_walk,
        "wall_time_s": time.perf_counter() - start,
    }
