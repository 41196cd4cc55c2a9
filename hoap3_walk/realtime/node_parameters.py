"""The interpolator node's parameters (no ROS here): the real-time module's settings and which are writable."""

from __future__ import annotations

from typing import Any

from hoap3_walk.model.joints import joint_limits
from hoap3_walk.parameter_spec import ParameterSpec
from hoap3_walk.realtime.module import RealtimeConfig, RealtimeModule
from hoap3_walk.realtime.posture_queue import MAX_STEP_SIZE, PostureQueue
from hoap3_walk.resources import urdf_path

INTERPOLATOR_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "tick", 0.001, "motor-board tick (s): one command per tick; equal to robot_sim's physics_dt", 1e-4, 1e-2, True
    ),
    ParameterSpec(
        "queue_capacity",
        64,
        "postures the circular queue holds; when full, the oldest is dropped (and counted)",
        1,
        100_000,
        True,
    ),
    ParameterSpec("batch_ticks", 10, "ticks per joint_commands message", 1, 1000, True),
    ParameterSpec(
        "lead_batches",
        2,
        "batches sent ahead of the simulated clock (more: fewer underruns on a loaded machine, more latency)",
        1,
        100,
    ),
    ParameterSpec("max_lead_batches", 8, "the lead grows by one batch per underrun up to this many batches", 1, 100),
    ParameterSpec(
        "posture_wait",
        2.0,
        "wall time (s) since the last posture during which an empty queue waits for the next posture instead of "
        "holding the last one (the lockstep); 0 always holds",
        0.0,
        10.0,
    ),
    ParameterSpec(
        "default_step_size",
        10.0,
        "step size (encoder pulses per tick) of postures that carry neither a step size nor a duration",
        0.01,
        MAX_STEP_SIZE,
    ),
    ParameterSpec(
        "urdf_file", "", "robot URDF for the joint limits; empty: the package's urdf/hoap3.urdf", read_only=True
    ),
)


def realtime_module(values: dict[str, Any]) -> RealtimeModule:
    """The interpolator's real-time module from its parameter values (name -> value).

    The posture queue holds `queue_capacity` postures checked against the joint limits of `urdf_file`
    (empty: the package's URDF); a missing or bad URDF raises (OSError, ValueError) with the reason.
    """
    queue = PostureQueue(values["queue_capacity"], *joint_limits(values["urdf_file"] or urdf_path()))
    config = RealtimeConfig(
        tick=values["tick"],
        batch_ticks=values["batch_ticks"],
        lead_batches=values["lead_batches"],
        max_lead_batches=values["max_lead_batches"],
        posture_wait=values["posture_wait"],
    )
    return RealtimeModule(queue, config, values["default_step_size"])
