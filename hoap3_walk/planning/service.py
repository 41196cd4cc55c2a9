"""The planner node's behaviour without ROS: the world it plans in, obstacles from tracking, plans with a reason.

Obstacles come from a world file and, once the tracking system sent them, from it (the file's bounds stay).
Every change rebuilds the mesh; a change that leaves no mesh (a bad file, obstacles that leave no room) is
refused with the reason and changes nothing.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hoap3_walk.diagnostics import Health, Level
from hoap3_walk.parameter_spec import ParameterSpec
from hoap3_walk.planning.navmesh import NavMesh, WorldError
from hoap3_walk.planning.planner import PlanResult, plan
from hoap3_walk.planning.world import Obstacle, World, WorldFileError, load_world

PLANNER_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "clearance",
        0.22,
        "clearance r (m) kept from every obstacle: the half width the walking HOAP-3 sweeps (shoulders 0.136 m "
        "from base_link, plus the body's 4.7 cm sway over each support foot) + a margin for tracking error",
        0.01,
        1.0,
    ),
    ParameterSpec(
        "world_file", "", "world YAML (bounds, obstacles, start, goal); empty: the package's config/world.yaml"
    ),
)


class PlannerService:
    """The world and mesh the `plan_path` service plans on; `default_world` is used for an empty file name."""

    def __init__(self, world_file: str | Path, default_world: str | Path) -> None:
        self.default_world = default_world
        self.world = load_world(world_file or default_world)  # WorldFileError: the caller decides (the node falls back)
        self.tracked: list[Obstacle] | None = None
        self.mesh = self._build(self.world, self.tracked)

    def obstacles(self) -> list[Obstacle]:
        """The tracking system's obstacles once it sent them, else the world file's."""
        return self.tracked if self.tracked is not None else list(self.world.obstacles)

    @staticmethod
    def _build(world: World, tracked: list[Obstacle] | None) -> NavMesh:
        obstacles = tracked if tracked is not None else world.obstacles
        return NavMesh([o.footprint() for o in obstacles], world.bounds)

    def set_world_file(self, name: str | Path) -> str | None:
        """Plan in the world of file `name` (empty: the default); the reason it cannot, or None."""
        try:
            world = load_world(name or self.default_world)
            mesh = self._build(world, self.tracked)
        except (WorldFileError, WorldError) as error:
            return str(error)
        self.world, self.mesh = world, mesh
        return None

    def set_tracked(self, obstacles: list[Obstacle]) -> str | None:
        """Plan around the tracking system's obstacles from now on; the reason they cannot be used, or None."""
        try:
            mesh = self._build(self.world, obstacles)
        except WorldError as error:
            return str(error)
        self.tracked, self.mesh = obstacles, mesh
        return None

    def plan(self, start: tuple[float, float], goal: tuple[float, float], clearance: float) -> PlanResult:
        """A path with `clearance` (m) from start to goal (m, in `map`), or the reason there is none."""
        return plan(self.mesh, start, goal, clearance)

    def health(self) -> Health:
        """What it plans around, and from where."""
        source = "tracking/obstacles" if self.tracked is not None else "the world file"
        return Health(
            Level.OK,
            f"planning around {len(self.obstacles())} obstacles from {source}",
            {"mesh_triangles": str(len(self.mesh.triangles))},
        )


def segment_headings(points: np.ndarray) -> list[float]:
    """The heading (rad) of each path segment: from point k towards point k + 1."""
    return [
        math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(points[:-1].tolist(), points[1:].tolist(), strict=True)
    ]
