"""Footsteps: which foot goes where, the nominal next step of a velocity-driven gait, foot overlap."""

from __future__ import annotations

import math
from dataclasses import dataclass

import shapely

from hoap3_walk.gait.parameters import GaitParameters
from hoap3_walk.gait.planar import Pose2D

FOOT_LENGTH, FOOT_WIDTH = 0.108, 0.073  # m, the HOAP-3 foot plate (hoap3_facts.md)
FOOT_CENTRE = (0.014, 0.005)  # m, plate centre from the sole frame: forward, outward
MIN_FOOT_GAP = 0.008  # m: the swing foot keeps this far from the support foot
CLOSING_CLEARANCE = 0.002  # m: a closing step keeps this much more, for the swing foot's way in


def side_sign(side: str) -> float:
    """+1 for the left foot, -1 for the right (the direction of 'outward' in y)."""
    if side not in ("l", "r"):
        raise ValueError(f"side must be 'l' or 'r', not {side!r}")
    return 1.0 if side == "l" else -1.0


def other(side: str) -> str:
    """The other foot."""
    return "r" if side == "l" else "l"


@dataclass(frozen=True)
class Footstep:
    """A foot placement: the sole frame (`l_sole` or `r_sole`) on the floor, in the world."""

    side: str
    pose: Pose2D


def foot_centre(side: str, sole: Pose2D) -> Pose2D:
    """The centre of the foot plate of a sole pose (where the CoM projection goes in single support)."""
    return sole.compose(Pose2D(FOOT_CENTRE[0], side_sign(side) * FOOT_CENTRE[1], 0.0))


def footprint(side: str, sole: Pose2D, margin: float = 0.0) -> shapely.Polygon:
    """The foot plate's outline on the floor, grown by `margin` (m)."""
    centre = foot_centre(side, sole)
    half_x, half_y = FOOT_LENGTH / 2 + margin, FOOT_WIDTH / 2 + margin
    corners = [centre.compose(Pose2D(sx * half_x, sy * half_y, 0.0)) for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    return shapely.Polygon([(c.x, c.y) for c in corners])


def feet_overlap(left: Pose2D, right: Pose2D, gap: float = MIN_FOOT_GAP) -> bool:
    """True when the two foot plates come closer than `gap` (m)."""
    return footprint("l", left, gap / 2).intersects(footprint("r", right, gap / 2))


def closing_room(width: float) -> float:
    """How far (m) a foot may land inside the nominal `width` (m) with the plates still MIN_FOOT_GAP apart.

    Side by side and parallel the plates' inner edges are FOOT_WIDTH / 2 - FOOT_CENTRE[1] inside each
    sole frame; a further 2 mm are kept for the swing foot's path.
    """
    return max(0.0, width - (FOOT_WIDTH - 2.0 * FOOT_CENTRE[1]) - MIN_FOOT_GAP - CLOSING_CLEARANCE)


def lateral_share(swing_side: str, lateral_step: float, width: float) -> float:
    """The part (m, + left) of a pair's sideways displacement `lateral_step` that a step of `swing_side` takes.

    Both feet of a pair step sideways: the foot on the side of the motion opens (lands beyond the nominal
    width), the other closes (lands inside it), so that each step moves the pair's half and a pair moves
    `lateral_step`. The closing foot takes at most `closing_room(width)`, the opening foot the rest.
    """
    closing = math.copysign(min(abs(lateral_step) / 2.0, closing_room(width)), lateral_step)
    opening = lateral_step * side_sign(swing_side) > 0
    return lateral_step - closing if opening else closing


def nominal_step(support_side: str, support: Pose2D, params: GaitParameters, fraction: float = 1.0) -> Footstep:
    """Where the swing foot lands for the parameters, scaled by `fraction` of the displacement.

    The swing foot lands `step_length` ahead of the support foot. Both feet of a pair share the
    sideways step and the turn: each step turns the swing foot by half of `turn_angle` from the
    support foot (the opening foot toes out, the closing one toes in), and moves it sideways by its
    `lateral_share`; so every step carries half of a pair's displacement, and a pair moves `lateral_step`
    and turns `turn_angle`. (The paper's Fig. 4 turns with one foot and closes the other parallel; then
    a pair can turn only as far as one foot can open, and sideways only as far as one can step out.)
    """
    swing = other(support_side)
    sign = side_sign(swing)
    lateral = lateral_share(swing, params.lateral_step, params.foot_width)
    turn = params.turn_angle / 2.0
    # A turn pivots about the point between the feet, so that the feet stay at their width.
    half_width = params.foot_width / 2
    pivot = support.compose(Pose2D(0.0, sign * half_width, 0.0))
    beside = pivot.compose(Pose2D(0.0, 0.0, fraction * turn)).compose(Pose2D(0.0, sign * half_width, 0.0))
    # The step's displacement goes along the mean heading of the support and the landed foot. Two steps
    # in a row then move base_footprint along the heading it has halfway through the step (the chord of
    # a constant twist); along the landed foot's heading every turning step drifted sideways by
    # vx sin(turn / 2) (an arc at 0.08 m/s and 0.18 rad/s by 3 mm/s).
    forward, sideways = fraction * params.step_length, fraction * lateral
    heading = support.yaw + fraction * turn / 2.0
    c, s = math.cos(heading), math.sin(heading)
    target = Pose2D(beside.x + c * forward - s * sideways, beside.y + s * forward + c * sideways, beside.yaw)
    return Footstep(swing, target)


def step_is_displacement(
    support: Pose2D,
    swing_side: str,
    target: Pose2D,
    width: float,
    tolerance: float = 1e-4,
    yaw_tolerance: float = math.radians(0.1),
) -> bool:
    """True when the swing foot's target differs from standing beside the support foot (m, rad)."""
    beside = support.compose(Pose2D(0.0, side_sign(swing_side) * width, 0.0))
    return beside.distance(target) > tolerance or abs(target.yaw - support.yaw) > yaw_tolerance
