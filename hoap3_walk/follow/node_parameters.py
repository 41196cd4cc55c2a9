"""path_follower's parameters (no ROS here), and how a set of their values becomes the follower's settings."""

from __future__ import annotations

import math
from typing import Any

from hoap3_walk.follow.follower import PathFollower
from hoap3_walk.follow.runner import RunnerSettings, follow_config
from hoap3_walk.follow.steps import FollowConfig
from hoap3_walk.parameter_spec import ParameterSpec

CONFIG_PARAMETERS = ("goal_tolerance", "goal_heading_tolerance", "max_step_length", "max_turn", "max_offset")

PATH_FOLLOWER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "goal_tolerance", 0.02, "the goal is reached when base_footprint is this close to it (m)", 0.005, 0.2
    ),
    ParameterSpec(
        "goal_heading_tolerance",
        math.radians(5.0),
        "...and its heading this close to the goal heading (rad)",
        0.005,
        0.5,
    ),
    ParameterSpec(
        "max_step_length",
        0.05,
        "longest forward step relative to the support foot (m); the generator reaches 0.05",
        0.005,
        0.05,
    ),
    ParameterSpec(
        "max_turn",
        math.radians(15.0),
        "largest turn of one step (rad, the opening foot); the generator reaches 15 degrees",
        0.02,
        math.radians(15.0),
    ),
    ParameterSpec(
        "lookahead_steps",
        2,
        "footsteps sent ahead of the one being taken; each is planned again from tracking when a step lands",
        1,
        6,
    ),
    ParameterSpec("stuck_steps", 8, "steps without getting closer to the goal before the walk is given up", 2, 100),
    ParameterSpec("max_offset", 0.3, "a robot farther than this from a new plan is not on it (m)", 0.01, 2.0),
    ParameterSpec("fall_height", 0.12, "base_link below this height (m) means the robot fell", 0.0, 0.2),
    ParameterSpec(
        "standing_timeout",
        0.3,
        "seconds of sim time standing with nothing landing before the footsteps in flight count as dropped",
        0.05,
        5.0,
    ),
    ParameterSpec("status_rate", 5.0, "path_follower/status publish rate (Hz, sim time)", 0.5, 50.0, True),
)


def config_of(values: dict[str, Any]) -> FollowConfig:
    """The follower's settings of the parameter values (name -> value); ValueError for values it refuses."""
    return follow_config(**{name: values[name] for name in CONFIG_PARAMETERS})


def make_follower(values: dict[str, Any]) -> tuple[PathFollower, RunnerSettings]:
    """The follower and the runner's settings of the parameter values."""
    follower = PathFollower(config_of(values), values["lookahead_steps"], values["stuck_steps"])
    return follower, RunnerSettings(fall_height=values["fall_height"], standing_timeout=values["standing_timeout"])


def apply(values: dict[str, Any], follower: PathFollower, settings: RunnerSettings) -> None:
    """Parameter values set while running: tolerances and limits from the next re-planning on, the rest at once."""
    follower.config = config_of(values)
    follower.lookahead, follower.stuck_steps = values["lookahead_steps"], values["stuck_steps"]
    settings.fall_height, settings.standing_timeout = values["fall_height"], values["standing_timeout"]
