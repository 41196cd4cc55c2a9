"""The planner node's core without ROS: the default room, a new world file, tracked obstacles, each change
that leaves no mesh refused with its reason and nothing changed."""

import math

import numpy as np
import pytest

from hoap3_walk.planning.service import PLANNER_PARAMETERS, PlannerService, segment_headings
from hoap3_walk.planning.world import Obstacle, WorldFileError
from hoap3_walk.resources import config_path

DEFAULT = config_path("world.yaml")
START, GOAL = (0.4, 0.5), (3.6, 2.5)  # either side of the default room's divider


@pytest.fixture
def service():
    return PlannerService("", DEFAULT)


def wall(x: float = 2.0) -> Obstacle:
    """A wall across the whole default room."""
    return Obstacle(
        kind="polygon",
        name="wall",
        vertices=np.array([(x - 0.1, -0.1), (x + 0.1, -0.1), (x + 0.1, 3.1), (x - 0.1, 3.1)]),
        height=0.5,
    )


def test_the_default_room_is_planned_around_its_file_obstacles(service):
    result = service.plan(START, GOAL, 0.22)
    assert result.ok and result.clearance >= 0.22
    assert service.health().message.endswith("obstacles from the world file")


def test_tracked_obstacles_replace_the_files_and_an_empty_list_frees_the_room(service):
    assert service.set_tracked([wall()]) is None
    assert not service.plan(START, GOAL, 0.22).ok
    assert "from tracking/obstacles" in service.health().message
    assert service.set_tracked([]) is None
    straight = service.plan((0.4, 1.0), (3.6, 1.0), 0.22)
    assert straight.ok and len(straight.path) == 2  # no divider any more


def test_a_world_file_that_cannot_be_read_is_refused_and_the_world_stays(service, tmp_path):
    before = service.mesh
    reason = service.set_world_file("/nonexistent/world.yaml")
    assert reason and "cannot read" in reason and service.mesh is before
    broken = tmp_path / "broken.yaml"
    broken.write_text("bounds: [0, 0]\n")
    assert service.set_world_file(broken) and service.mesh is before
    assert service.plan(START, GOAL, 0.22).ok
    with pytest.raises(WorldFileError):
        PlannerService("/nonexistent/world.yaml", DEFAULT)  # the node falls back to the default itself


def test_segment_headings_point_along_the_path():
    points = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    assert segment_headings(points) == pytest.approx([0.0, math.pi / 2, math.pi])
    assert segment_headings(points[:1]) == []


def test_the_parameters_have_their_meaning_and_range():
    (clearance, world_file) = PLANNER_PARAMETERS
    assert (clearance.name, clearance.default, clearance.low, clearance.high) == ("clearance", 0.22, 0.01, 1.0)
    assert world_file.name == "world_file" and world_file.default == "" and not world_file.read_only
