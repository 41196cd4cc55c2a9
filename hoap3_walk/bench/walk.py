"""`hoap3-walk bench walk`: headless walking scenarios in pybullet through the core (no ROS).

Reference: a real HOAP-3 LIPM walking configuration (mc-hoap3) walks at about 0.06 m/s.

The fastest stable forward speed is measured twice: as the robot walks (the §IV balance controllers
on, from the FSRs, as the nodes run them: `max_stable_forward_speed_mps`) and open loop (the gait alone:
`max_stable_forward_speed_open_loop_mps`); so is the fastest turn on the spot that keeps 30 steps
(`max_turn_rate_dps` at the fast timing with the controllers, `max_turn_rate_open_loop_dps`). The
candidates are the old default timing (0.5 of each step in double support, root at 0.225 m) and the
fast one (`FAST_TIMING`: 0.4 s steps, 0.3 double support, root at 0.22 m).

The scenarios are the old timing's slow walks (open loop) and, with the balance controllers, issue 18's
speeds at the fast timing (`fast_*`: 0.15 m/s forward, 0.03 m/s sideways, 0.3 rad/s turning, each
way); `foot_placement_rms_m` is the worst scenario's.

`changes` measures each change of the gait core made for speed, one at a time, in the same run: the
fast walk at 0.15 m/s and the old timing's fastest stable walk, each with the change undone (the rest
kept) and with all of them undone, over `steps_per_stability_trial` steps with the balance controllers.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

from hoap3_walk.balance.controller import BalanceGains
from hoap3_walk.gait.generator import GaitGenerator, GeneratorConfig, Phase
from hoap3_walk.gait.planar import Pose2D, wrap_angle
from hoap3_walk.sim.closed_loop import Balance, ClosedLoop, placement_errors
from hoap3_walk.sim.robot import HoapSim

REFERENCE_SPEED = 0.06  # m/s, mc-hoap3 LIPM walking (hoap3_facts.md)
FAST_TIMING = {"step_duration": 0.4, "double_support_ratio": 0.3, "root_height": 0.22}
OLD_GAINS = BalanceGains(kp=0.15)  # the balance gain before the fast gait
# What each change undoes: the generator settings, or the balance gains, before the fast gait.
CHANGES: dict[str, dict] = {
    "com_tolerance_1um": {"config": {"com_tolerance": 2e-4}},
    "zmp_inset_8mm": {"config": {"zmp_inset": 0.0}},
    "smooth_touchdown": {"config": {"smooth_touchdown": False}},
    "swing_leg_zmp_compensation": {"config": {"swing_compensation": False}},
    "arm_swing": {"config": {"arm_swing": 0.0}},
    "start_and_return_0.3s": {"config": {"min_start_duration": 0.0}},
    "balance_kp_0.2": {"gains": OLD_GAINS},
}


def walk_scenario(
    name: str,
    steps: int,
    balance: bool = False,
    config: GeneratorConfig | None = None,
    gains: BalanceGains | None = None,
    **params: float,
) -> dict:
    """Walk `steps` steps with the given gait parameters, then stop; report placement and speed.

    With `balance` the §IV controllers (`gains`, default BalanceGains()) run in the loop; `config` is the
    generator's (default GeneratorConfig()).
    """
    sim = HoapSim()
    try:
        loop = ClosedLoop.standing_at_origin(sim, GaitGenerator(config))
        generator = loop.generator
        if balance:
            loop.balance = Balance(gains or BalanceGains())
        generator.set_parameters(generator.params.with_changes(**params))
        # the speed is the walk's, after the start phase and the first two steps have brought it up to pace
        record = loop.run(2 * generator.params.step_duration + 5.0, until=lambda: generator.steps_taken >= 2)
        start_pose, start_time = Pose2D.from_matrix(sim.base_pose()), sim.time
        yaw_travelled, last_yaw = 0.0, start_pose.yaw

        def turned() -> bool:
            nonlocal yaw_travelled, last_yaw
            yaw = Pose2D.from_matrix(sim.base_pose()).yaw
            yaw_travelled += wrap_angle(yaw - last_yaw)  # unwrapped: turns beyond half a revolution count
            last_yaw = yaw
            return generator.steps_taken >= steps + 2

        if not record.fell:
            record = loop.run(steps * generator.params.step_duration + 5.0, until=turned)
        end_pose, end_time = Pose2D.from_matrix(sim.base_pose()), sim.time
        if not record.fell:
            generator.request_stop()
            loop.run(5.0, until=lambda: generator.phase is Phase.STANDING)
            record.fell = sim.has_fallen()
        rms, worst, worst_yaw = placement_errors(record.landings)
        elapsed = max(end_time - start_time, 1e-9)
        return {
            "name": name,
            "steps": generator.steps_taken,
            "fell": record.fell,
            "speed_mps": start_pose.distance(end_pose) / elapsed,
            "turn_rate_dps": math.degrees(abs(yaw_travelled)) / elapsed,
            "foot_placement_rms_m": rms,
            "foot_placement_max_m": worst,
            "foot_placement_max_yaw_rad": worst_yaw,
            "clips": len(record.clips),
            "adjustments": len(record.adjustments),
            "balance": balance,
            "cop_dev_rms_m": loop.balance.deviation_rms() if balance else None,
            **params,
        }
    finally:
        sim.close()


FAST_SPEEDS = {"forward": 0.15, "lateral": 0.03, "turn": 0.3}  # m/s, m/s, rad/s: issue 18's goals


def fast_scenarios(steps: int, both_ways: bool = True) -> list[dict]:
    """Issue 18's speeds at FAST_TIMING with the balance controllers: forward, sideways and turning (each way).

    A pair of steps moves `lateral_step` and turns `turn_angle` (both feet share them), so a velocity v
    needs 2 v T of them a pair (T the step duration). Without `both_ways`, only leftwards (the quick mode).
    """
    duration = FAST_TIMING["step_duration"]
    lateral, turn = 2.0 * FAST_SPEEDS["lateral"] * duration, 2.0 * FAST_SPEEDS["turn"] * duration
    walks = [
        ("fast_forward", {"step_length": FAST_SPEEDS["forward"] * duration}),
        ("fast_side_left", {"lateral_step": lateral}),
        ("fast_side_right", {"lateral_step": -lateral}),
        ("fast_turn_left", {"turn_angle": turn}),
        ("fast_turn_right", {"turn_angle": -turn}),
    ]
    return [
        walk_scenario(name, steps, balance=True, **params, **FAST_TIMING)
        for name, params in walks
        if both_ways or not name.endswith("_right")
    ]


def stable(trial: dict, steps: int) -> bool:
    """A trial that walked its steps without a fall."""
    return not trial["fell"] and trial["steps"] >= steps


def measure_changes(steps: int) -> list[dict]:
    """Each speed change undone alone, and all undone, on the fast walk and on the old timing's fastest walk."""
    walks = {
        "fast_0.15": {"step_length": 0.06, **FAST_TIMING},
        "old_timing_0.10": {"step_length": 0.05, "step_duration": 0.5},
    }
    variants: dict[str, tuple[GeneratorConfig, BalanceGains]] = {"all_changes": (GeneratorConfig(), BalanceGains())}
    for change, undo in CHANGES.items():
        variants[f"without_{change}"] = (
            replace(GeneratorConfig(), **undo.get("config", {})),
            undo.get("gains", BalanceGains()),
        )
    every_config = {k: v for undo in CHANGES.values() for k, v in undo.get("config", {}).items()}
    variants["without_any"] = (replace(GeneratorConfig(), **every_config), OLD_GAINS)
    rows = []
    for walk, params in walks.items():
        for variant, (config, gains) in variants.items():
            trial = walk_scenario(f"{walk}_{variant}", steps, balance=True, config=config, gains=gains, **params)
            rows.append(
                {
                    "walk": walk,
                    "variant": variant,
                    "fell": trial["fell"],
                    "steps": trial["steps"],
                    "stable": stable(trial, steps),
                    "speed_mps": trial["speed_mps"],
                    "foot_placement_rms_m": trial["foot_placement_rms_m"],
                    "foot_placement_max_m": trial["foot_placement_max_m"],
                    "cop_dev_rms_m": trial["cop_dev_rms_m"],
                    "yaw_drift_dps": trial["turn_rate_dps"],
                }
            )
    return rows


def run(args: argparse.Namespace) -> dict:
    """Scenarios, then the fastest forward speed and turn rate that keep 30 steps on the feet."""
    start = time.perf_counter()
    steps = 6 if args.quick else 20
    scenarios = [
        walk_scenario("forward", steps, step_length=0.04),
        walk_scenario("backward", steps, step_length=-0.03),
        walk_scenario("turn_left", steps, turn_angle=math.radians(15.0)),
        walk_scenario("turn_right", steps, turn_angle=-math.radians(15.0)),
        walk_scenario("side_left", steps, lateral_step=0.0125),
        walk_scenario("side_right", steps, lateral_step=-0.0125),
        walk_scenario("arc", steps, step_length=0.03, turn_angle=math.radians(10.0)),
    ]
    scenarios += fast_scenarios(steps, both_ways=not args.quick)
    long_walk = 8 if args.quick else 30
    old_timing = [
        (0.04, 0.8),
        (0.05, 0.8),
        (0.04, 0.6),
        (0.05, 0.7),
        (0.055, 0.7),
        (0.05, 0.6),
        (0.055, 0.6),
        (0.06, 0.6),
        (0.05, 0.5),
        (0.06, 0.55),
        (0.06, 0.5),
    ]
    candidates = [{"step_length": length, "step_duration": duration} for length, duration in old_timing]
    candidates += [{"step_length": length, **FAST_TIMING} for length in (0.05, 0.055, 0.06, 0.065, 0.07)]
    if args.quick:  # the fastest of each timing
        candidates = [candidates[len(old_timing) - 1], candidates[-1]]
    speed_trials = []
    for balance in (False, True):
        for params in sorted(candidates, key=lambda c: c["step_length"] / c["step_duration"]):
            speed = params["step_length"] / params["step_duration"]
            timing = "fast" if params["step_duration"] == FAST_TIMING["step_duration"] else "old"
            speed_trials.append(
                walk_scenario(
                    f"speed_{speed:.3f}_{timing}{'_balance' if balance else ''}", long_walk, balance=balance, **params
                )
            )
    stable_closed = [t for t in speed_trials if stable(t, long_walk) and t["balance"]]
    stable_open = [t for t in speed_trials if stable(t, long_walk) and not t["balance"]]
    turn_trials = []
    for duration in () if args.quick else (0.8, 0.6, 0.5):  # the quick mode: the fast timing's only
        turn_trials.append(
            walk_scenario(f"turn_{duration}", long_walk, turn_angle=math.radians(16.0), step_duration=duration)
        )
    for balance in (True,) if args.quick else (False, True):  # the quick mode: as the nodes walk only
        name = f"turn_fast{'_balance' if balance else ''}"
        turn_trials.append(
            walk_scenario(name, long_walk, balance=balance, turn_angle=math.radians(20.0), **FAST_TIMING)
        )
    stable_turns = [t for t in turn_trials if stable(t, long_walk) and not t["balance"]]
    stable_turns_closed = [t for t in turn_trials if stable(t, long_walk) and t["balance"]]
    placements = [s["foot_placement_rms_m"] for s in scenarios if not s["fell"]]
    fastest = max(stable_closed, key=lambda t: t["speed_mps"], default=None)
    result = {
        "scenarios": scenarios,
        "speed_trials": speed_trials,
        "turn_trials": turn_trials,
        "max_stable_forward_speed_mps": fastest["speed_mps"] if fastest else 0.0,
        "max_stable_forward_speed_foot_placement_rms_m": fastest["foot_placement_rms_m"] if fastest else None,
        "max_stable_forward_speed_open_loop_mps": max((t["speed_mps"] for t in stable_open), default=0.0),
        "max_turn_rate_dps": max((t["turn_rate_dps"] for t in stable_turns_closed), default=0.0),
        "max_turn_rate_open_loop_dps": max((t["turn_rate_dps"] for t in stable_turns), default=0.0),
        "foot_placement_rms_m": max(placements, default=0.0),
        "reference_speed_mps": REFERENCE_SPEED,
        "steps_per_stability_trial": long_walk,
        "fast_timing": FAST_TIMING,
    }
    if not args.quick:
        result["changes"] = measure_changes(long_walk)
    result["wall_time_s"] = time.perf_counter() - start
    return result
