"""The walking gait generator of the paper's §III.

Three drivers are moved explicitly: the root (base_link) and the two soles. The soles follow the
footsteps (the swing foot along the lift curve of Fig. 3), the root keeps its height and turns by half
of the stepping foot's turn (Fig. 4), and the root's floor position is found each frame by the paper's
CoM control: move the root to the desired CoM minus the root-to-CoM vector of the previous iteration,
solve both legs' IK again, and repeat until the CoM projection is within `com_tolerance` of the target.

A walk is a start phase (from double support, the CoM moves over the first support foot), a walking
phase (per step: the CoM moves to the new support foot in double support, then the other foot swings),
and a return phase (the CoM back between the feet). Every step is checked before it is taken: when its
frames cannot all be solved, the displacement is scaled down until they can, and the clip is reported.
Frames that still fail are adjusted on the fly as the paper does (less lift, the swing foot turned
back towards the support foot, moved away from the body), and each adjustment is reported.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from hoap3_walk.gait.curves import lift_curve, smooth, swing_progress, tilt_curve
from hoap3_walk.gait.footsteps import (
    Footstep,
    feet_overlap,
    foot_centre,
    nominal_step,
    other,
    side_sign,
    step_is_displacement,
)
from hoap3_walk.gait.parameters import Clip, GaitParameters, clip_to_ranges
from hoap3_walk.gait.planar import Pose2D, mean_yaw
from hoap3_walk.gait.preview import ZmpPreview
from hoap3_walk.ik.leg import leg_ik
from hoap3_walk.model.com import LegComModel
from hoap3_walk.model.joints import LEG_INDICES
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.resources import urdf_path
from hoap3_walk.sim.robot import stance_angles

OFFSET_RATE = 0.15  # m/s: how fast the applied CoM offset may change
TILT_RATE = 0.02  # rad/s: how fast the leg-base tilt amplitude may change
TOGETHER_TOLERANCE = 0.006  # m: feet this close to side by side end a walk without a closing step ...
TOGETHER_YAW_TOLERANCE = math.radians(2.0)  # ... and this close to parallel (the path follower's own tolerance)


def rigid_inverse(transform: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform (transpose the rotation), cheaper than a general inverse."""
    inverse = np.eye(4)
    rotation_t = transform[:3, :3].T
    inverse[:3, :3] = rotation_t
    inverse[:3, 3] = -rotation_t @ transform[:3, 3]
    return inverse


class Phase(enum.Enum):
    """What the generator is doing."""

    STANDING = "standing"  # double support, CoM between the feet
    START = "start"  # double support, CoM moving over the first support foot
    TRANSFER = "transfer"  # double support, CoM moving to the new support foot (walking)
    SWING = "swing"  # single support, the other foot stepping (walking)
    RETURN = "return"  # double support, CoM moving back between the feet


@dataclass(frozen=True)
class Adjustment:
    """An on-the-fly change to a frame whose IK failed: what was changed and how much."""

    kind: str
    amount: float
    reason: str


@dataclass
class Posture:
    """One output frame of the generator."""

    time: float  # s since reset
    duration: float  # s the interpolator takes to reach it
    q: np.ndarray  # 21 joint angles (rad, device order)
    phase: Phase
    support: str  # "l", "r" or "both"
    root: np.ndarray  # 4x4 base_link pose in the world
    feet: dict[str, Pose2D]  # sole poses on the floor (the swing foot at its current place)
    swing_height: float  # m
    com: np.ndarray  # whole-body CoM (m, world) of this posture
    com_target: np.ndarray  # desired CoM projection (m, world x y)
    com_iterations: int
    clips: list[Clip] = field(default_factory=list)
    adjustments: list[Adjustment] = field(default_factory=list)
    landed: Footstep | None = None  # the footstep completed by this frame, if any
    planned: Footstep | None = None  # the footstep being taken
    ik_failed: bool = False
    zmp_reference: np.ndarray | None = None  # where the CoP should be (m, world x y): the balance reference
    progress: float = 0.0  # fraction of the current phase done


@dataclass(frozen=True)
class GeneratorConfig:
    """Fixed settings of the generator."""

    frame_interval: float = 0.01  # s between output postures (the paper: 60 fps)
    com_tolerance: float = 2e-4  # m, CoM projection error at which the iterations stop (issue: 1 mm)
    max_com_iterations: int = 12
    check_samples: int = 6  # frames checked per step before it is taken
    clip_bisections: int = 7
    com_reference: str = "preview"  # "static": the paper's CoM over the support foot; "preview": ZMP preview
    preview_horizon: float = 1.6  # s


@dataclass
class PlannedPhase:
    """One phase of the plan: what, how long, on which foot, the footstep and the ZMP reference."""

    phase: Phase
    duration: float  # s (inf for standing)
    support: str  # "l", "r" or "both"
    zmp_from: np.ndarray
    zmp_to: np.ndarray
    step: Footstep | None = None  # the swing's target (SWING only)
    towards: str | None = None  # START and TRANSFER: the foot the CoM moves over
    from_queue: bool = False  # the step is the head of the explicit footstep queue
    checked: bool = False  # the step's frames were checked (and clipped) before it began


class GaitGenerator:
    """Produces HOAP-3 postures for a walk driven by gait parameters or explicit footsteps.

    The future is kept as a plan of phases (the current one first), extended as far as the CoM
    preview needs and planned again whenever the parameters, footsteps or a clip change it.
    """

    def __init__(self, config: GeneratorConfig | None = None, params: GaitParameters | None = None) -> None:
        self.config = config or GeneratorConfig()
        if self.config.com_reference not in ("static", "preview"):
            raise ValueError(f"com_reference must be 'static' or 'preview', not {self.config.com_reference!r}")
        self.model = RobotModel.from_urdf(urdf_path())
        self.rest = stance_angles()
        self.com_model = LegComModel(self.model, self.rest)
        self.ik = {side: leg_ik(side) for side in ("l", "r")}
        self.params, _ = clip_to_ranges(params or GaitParameters())
        self.com_offset = np.zeros(2)  # m, in the support foot's frame (balance control)
        self.tilt_amplitude = 0.0  # rad, leg-base tilt (balance control)
        self.applied_offset = np.zeros(2)  # the offset in use, following com_offset at OFFSET_RATE
        self.applied_tilt = 0.0

        self.footsteps: deque[Footstep] = deque()
        self.pending_clips: list[Clip] = []
        self.preview: ZmpPreview | None = None
        self.reset(Pose2D(0.0, 0.039, 0.0), Pose2D(0.0, -0.039, 0.0))

    # --- inputs -------------------------------------------------------------------------------------

    def reset(self, left: Pose2D, right: Pose2D, root_height: float | None = None,
              com_xy: np.ndarray | None = None) -> None:
        """Stand in double support with the soles at `left` and `right` (world).

        `com_xy` (m, world) is where the robot's CoM is now (default: between the foot centres); the
        generator holds it there until it walks, so that its first posture does not jerk the robot.
        """
        self.feet = {"l": left, "r": right}
        self.time = 0.0
        self.phase_time = 0.0
        self.footsteps.clear()
        self.stop_requested = False
        self.height = self.params.root_height if root_height is None else root_height
        self.height_start = self.height
        middle = self._middle(self.feet) if com_xy is None else np.array(com_xy, dtype=float)
        self.stand_point = middle
        self.root_xy = middle.copy()
        self.last_target: np.ndarray | None = None
        self.tilt_end: tuple[str, float] | None = None  # (side, tilt) at the end of the last swing
        self.last_q = self.rest.copy()
        self.last_root = np.eye(4)
        self.last_com = np.zeros(3)
        self.steps_taken = 0
        self.plan = [self._standing()]
        if self.config.com_reference == "preview":
            if self.preview is None:
                solved = self._solve(self.feet, None, 0.0, middle, middle)
                com_height = float(solved[2][2]) if solved is not None else 0.28
                self.preview = ZmpPreview(self.config.frame_interval, com_height, self.config.preview_horizon)
            self.preview.reset(middle)

    def set_parameters(self, params: GaitParameters) -> list[Clip]:
        """Take new gait parameters (clamped to their ranges); they apply from the next step."""
        self.params, clips = clip_to_ranges(params)
        self.pending_clips.extend(clips)
        if params.moving:
            self.stop_requested = False
        self._replan()
        return clips

    def request_stop(self) -> None:
        """Finish the current step, put the feet side by side and return to double support."""
        self.params = self.params.with_changes(step_length=0.0, lateral_step=0.0, turn_angle=0.0)
        self.footsteps.clear()
        self.stop_requested = True
        self._replan()

    def add_footsteps(self, steps: list[Footstep]) -> None:
        """Queue explicit foot placements (world sole poses); they are taken in order."""
        self.footsteps.extend(steps)
        self.stop_requested = False
        self._replan()

    @property
    def phase(self) -> Phase:
        """The current phase."""
        return self.plan[0].phase

    @property
    def support(self) -> str:
        """The current support foot: "l", "r" or "both"."""
        return self.plan[0].support

    @property
    def swing(self) -> Footstep | None:
        """The footstep being taken, if any."""
        return self.plan[0].step

    @property
    def walking(self) -> bool:
        """True from the start phase to the end of the return phase."""
        return self.phase is not Phase.STANDING

    # --- geometry -----------------------------------------------------------------------------------

    def _solve(self, feet: dict[str, Pose2D], swing_side: str | None, swing_height: float, com_target: np.ndarray,
               root_xy: np.ndarray, tilt: float = 0.0, support: str | None = None):
        """Root position by the CoM iterations, then IK of both legs; (q, root, com, iterations) or None."""
        yaw = mean_yaw(feet["l"].yaw, feet["r"].yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        soles = {side: feet[side].matrix(swing_height if side == swing_side else 0.0) for side in ("l", "r")}
        root = np.array([[c, -s, 0.0, root_xy[0]], [s, c, 0.0, root_xy[1]], [0.0, 0.0, 1.0, self.height],
                         [0.0, 0.0, 0.0, 1.0]])
        legs: dict[str, np.ndarray] = {}
        com = np.zeros(3)
        iterations = 0
        while iterations < self.config.max_com_iterations:
            iterations += 1
            inverse = rigid_inverse(root)
            for side in ("l", "r"):
                result = self.ik[side].solve(inverse @ soles[side])
                if not result.ok:
                    return None
                legs[side] = np.asarray(result.q)
            com = root[:3, :3] @ self.com_model.com_in_base(legs["l"], legs["r"]) + root[:3, 3]
            error = com_target - com[:2]
            if math.hypot(*error) <= self.config.com_tolerance:
                break
            root[:2, 3] += error  # the paper: root := target - (CoM - root) of the previous iteration
        if tilt and support in ("l", "r"):
            root, legs = self._tilted(root, soles, support, tilt) or (None, None)
            if root is None:
                return None
        q = self.rest.copy()
        q[LEG_INDICES["l"]] = legs["l"]
        q[LEG_INDICES["r"]] = legs["r"]
        return q, root, com, iterations

    def _tilted(self, root: np.ndarray, soles: dict[str, np.ndarray], support: str, tilt: float):
        """Leg-base tilt: the whole body rolled about the support ankle, outwards by `tilt` (rad)."""
        ankle = soles[support] @ np.array([0.0, 0.0, 0.040, 1.0])
        roll = -side_sign(support) * tilt  # a positive roll about x leans the body to -y
        axis_yaw = math.atan2(soles[support][1, 0], soles[support][0, 0])
        c, s = math.cos(axis_yaw), math.sin(axis_yaw)
        about = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        cr, sr = math.cos(roll), math.sin(roll)
        rotation = about @ np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]) @ about.T
        tilted = root.copy()
        tilted[:3, :3] = rotation @ root[:3, :3]
        tilted[:3, 3] = rotation @ (root[:3, 3] - ankle[:3]) + ankle[:3]
        inverse = rigid_inverse(tilted)
        legs = {}
        for side in ("l", "r"):
            result = self.ik[side].solve(inverse @ soles[side])
            if not result.ok:
                return None
            legs[side] = np.asarray(result.q)
        return tilted, legs

    # --- the plan -----------------------------------------------------------------------------------

    def _standing(self) -> PlannedPhase:
        return PlannedPhase(Phase.STANDING, math.inf, "both", self.stand_point, self.stand_point)

    def _wants_to_move(self, queued: int = 0) -> bool:
        return len(self.footsteps) > queued or (self.params.moving and not self.stop_requested)

    def _first_swing(self) -> str:
        if self.footsteps:
            return self.footsteps[0].side
        lateral_or_turn = self.params.lateral_step + self.params.turn_angle
        return "l" if lateral_or_turn > 1e-9 else "r"

    @staticmethod
    def _together(feet: dict[str, Pose2D], width: float) -> bool:
        # A stance a few millimetres off the nominal one stands just as well: a closing step to fix it
        # is a whole step (a 5 cm sway over each foot) taken for nothing.
        return not step_is_displacement(feet["r"], "l", feet["l"], width, TOGETHER_TOLERANCE, TOGETHER_YAW_TOLERANCE)

    def _centre(self, side: str, feet: dict[str, Pose2D]) -> np.ndarray:
        centre = foot_centre(side, feet[side])
        return np.array([centre.x, centre.y])

    def _offset_in_world(self, feet: dict[str, Pose2D], support: str | None) -> np.ndarray:
        """The balance CoM offset (support-foot frame) turned into the world; between the feet in double support.

        The offset applied follows `com_offset` at a limited rate: a CoM target that jumps (balance
        feedback switched on or off, a late message dropped) jerks a position-controlled robot off its feet.
        """
        step = OFFSET_RATE * self.config.frame_interval
        self.applied_offset = self.applied_offset + np.clip(self.com_offset - self.applied_offset, -step, step)
        yaw = feet[support].yaw if support is not None else mean_yaw(feet["l"].yaw, feet["r"].yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = self.applied_offset
        return np.array([c * x - s * y, s * x + c * y])

    def _middle(self, feet: dict[str, Pose2D]) -> np.ndarray:
        left, right = foot_centre("l", feet["l"]), foot_centre("r", feet["r"])
        return np.array([(left.x + right.x) / 2, (left.y + right.y) / 2])

    def _replan(self) -> None:
        """Forget the planned future beyond the current phase; a standing robot that should walk starts."""
        self.plan = self.plan[:1]
        if self.plan[0].phase is Phase.STANDING and self._wants_to_move():
            self.plan = []
            self.phase_time = 0.0
            self._extend_plan(0.0)
            self._begin_current()

    def _feet_after(self, index: int) -> dict[str, Pose2D]:
        feet = dict(self.feet)
        for planned in self.plan[: index + 1]:
            if planned.phase is Phase.SWING and planned.step is not None:
                feet[planned.step.side] = planned.step.pose
        return feet

    def _extend_plan(self, horizon: float) -> None:
        """Append phases until the plan covers `horizon` seconds from now (or ends standing)."""
        p = self.params
        transfer = p.step_duration * p.double_support_ratio
        swing_time = p.step_duration * (1.0 - p.double_support_ratio)
        if not self.plan:
            feet = dict(self.feet)
            support = other(self._first_swing())
            self.plan.append(PlannedPhase(Phase.START, transfer, "both", self.stand_point,
                                          self._centre(support, feet), towards=support))
        covered = self.plan[0].duration - self.phase_time + sum(x.duration for x in self.plan[1:])
        queued = sum(1 for x in self.plan if x.from_queue)
        while covered < horizon:
            last = self.plan[-1]
            feet = self._feet_after(len(self.plan) - 1)
            if last.phase is Phase.STANDING:
                break
            if last.phase in (Phase.START, Phase.TRANSFER):
                support = last.towards
                swing = other(support)
                from_queue = len(self.footsteps) > queued and self.footsteps[queued].side == swing
                if from_queue:
                    step = self.footsteps[queued]
                    queued += 1
                elif self.params.moving and not self.stop_requested:
                    step = nominal_step(support, feet[support], p)
                else:
                    step = nominal_step(support, feet[support], p, 0.0)  # close the feet
                centre = self._centre(support, feet)
                nxt = PlannedPhase(Phase.SWING, swing_time, support, centre, centre, step, from_queue=from_queue)
            elif last.phase is Phase.SWING:
                if self._wants_to_move(queued) or not self._together(feet, p.foot_width):
                    support = last.step.side
                    nxt = PlannedPhase(Phase.TRANSFER, transfer, "both", self._centre(last.support, feet),
                                       self._centre(support, feet), towards=support)
                else:
                    nxt = PlannedPhase(Phase.RETURN, transfer, "both", self._centre(last.support, feet),
                                       self._middle(feet))
            else:  # RETURN
                middle = self._middle(feet)
                nxt = PlannedPhase(Phase.STANDING, math.inf, "both", middle, middle)
            self.plan.append(nxt)
            covered += nxt.duration

    def _begin_current(self) -> None:
        """The current phase begins: check and clip a swing's step, take it off the footstep queue."""
        current = self.plan[0]
        if current.phase is Phase.START:
            self.height_start = self.height
        if current.phase is Phase.SWING and not current.checked:
            if current.from_queue and self.footsteps:
                self.footsteps.popleft()
            checked = self._clip_step(current.support, current.step, current.from_queue)
            current.checked = True
            current.from_queue = False
            if checked != current.step:
                current.step = checked
                self.plan = self.plan[:1]

    # --- step checking ------------------------------------------------------------------------------

    def _swing_feet(self, swing: str, start: Pose2D, target: Pose2D, progress: float) -> tuple[dict, float]:
        feet = dict(self.feet)
        feet[swing] = start.interpolate(target, swing_progress(progress))
        return feet, self.params.step_height * lift_curve(progress)

    def _step_feasible(self, support: str, target: Footstep) -> bool:
        """Whether every checked frame of the swing to `target` solves (and the feet do not collide)."""
        start = self.feet[target.side]
        left = target.pose if target.side == "l" else self.feet["l"]
        right = target.pose if target.side == "r" else self.feet["r"]
        if feet_overlap(left, right):
            return False
        com_target = self._centre(support, self.feet)
        root_xy = com_target.copy()
        for k in range(self.config.check_samples + 1):
            feet, height = self._swing_feet(target.side, start, target.pose, k / self.config.check_samples)
            solved = self._solve(feet, target.side, height, com_target, root_xy)
            if solved is None:
                return False
            root_xy = solved[1][:2, 3]
        # after landing, the CoM must be able to move over the new support foot
        feet = dict(self.feet)
        feet[target.side] = target.pose
        return self._solve(feet, None, 0.0, self._centre(target.side, feet), root_xy) is not None

    def _clip_step(self, support: str, asked: Footstep, explicit: bool) -> Footstep:
        """`asked`, or its displacement scaled down until all its frames solve; clips are reported."""
        if self._step_feasible(support, asked):
            return asked
        swing = asked.side
        zero = self.feet[support].relative(self.feet[support].compose(
            Pose2D(0.0, side_sign(swing) * self.params.foot_width, 0.0)))
        relative = self.feet[support].relative(asked.pose)

        def candidate(fraction: float) -> Footstep:
            return Footstep(swing, self.feet[support].compose(zero.interpolate(relative, fraction)))

        low, high = 0.0, 1.0
        for _ in range(self.config.clip_bisections):
            middle = (low + high) / 2
            if self._step_feasible(support, candidate(middle)):
                low = middle
            else:
                high = middle
        names = ("footstep",) if explicit else ("step_length", "lateral_step", "turn_angle")
        for name in names:
            asked_value = 1.0 if name == "footstep" else getattr(self.params, name)
            if asked_value:
                self.pending_clips.append(Clip(name, asked_value, asked_value * low,
                                               "the step's frames are not all reachable (IK); scaled down"))
        return candidate(low)

    # --- the frame loop -----------------------------------------------------------------------------

    def _advance(self) -> Footstep | None:
        """Move to the next phase when the current one is over; return a footstep that just landed."""
        current = self.plan[0]
        if self.phase_time < current.duration - 1e-9:
            return None
        landed = None
        if current.phase is Phase.SWING:
            self.feet[current.step.side] = current.step.pose
            landed = current.step
            self.steps_taken += 1
        if current.phase is Phase.RETURN:
            self.stop_requested = False
            self.stand_point = current.zmp_to
        if len(self.plan) == 1:  # the static CoM reference plans no further than the current phase
            self._extend_plan(current.duration - self.phase_time + self.config.frame_interval)
        self.phase_time -= current.duration
        self.plan.pop(0)
        self._begin_current()
        if self.plan[0].phase is Phase.STANDING and self._wants_to_move():
            self._replan()  # footsteps or a velocity that came during the return phase: walk again
        return landed

    def _zmp_at(self, planned: PlannedPhase, t: float) -> np.ndarray:
        progress = min(max(t / planned.duration, 0.0), 1.0) if math.isfinite(planned.duration) else 1.0
        return planned.zmp_from + (planned.zmp_to - planned.zmp_from) * smooth(progress)

    def _future_zmp(self) -> np.ndarray:
        """The ZMP reference at the next preview samples, from the plan (vectorised per phase)."""
        preview = self.preview
        dt = self.config.frame_interval
        self._extend_plan(preview.steps * dt + dt)
        times = np.arange(1, preview.steps + 1) * dt
        samples = np.empty((preview.steps, 2))
        start = -self.phase_time  # start time of the phase relative to now
        for i, planned in enumerate(self.plan):
            end = start + planned.duration
            mask = times >= start if i == len(self.plan) - 1 else (times >= start) & (times < end)
            if i == 0:
                mask = times < end if len(self.plan) > 1 else np.ones_like(times, dtype=bool)
            if np.any(mask):
                if math.isfinite(planned.duration):
                    progress = np.clip((times[mask] - start) / planned.duration, 0.0, 1.0)
                    blend = 0.5 - 0.5 * np.cos(np.pi * progress)
                else:
                    blend = np.ones(int(mask.sum()))
                samples[mask] = planned.zmp_from + np.outer(blend, planned.zmp_to - planned.zmp_from)
            start = end
        return samples

    def step(self) -> Posture:
        """Advance by one frame interval and return the posture for that time."""
        dt = self.config.frame_interval
        self.time += dt
        self.phase_time += dt
        landed = self._advance()
        current = self.plan[0]
        progress = min(self.phase_time / current.duration, 1.0) if math.isfinite(current.duration) else 1.0
        feet, swing_side, swing_height, tilt = dict(self.feet), None, 0.0, 0.0
        support = current.support if current.support in ("l", "r") else None
        tilt_side = support
        if current.phase is Phase.SWING:
            swing_side = current.step.side
            feet, swing_height = self._swing_feet(swing_side, self.feet[swing_side], current.step.pose, progress)
            step = TILT_RATE * self.config.frame_interval
            self.applied_tilt += float(np.clip(self.tilt_amplitude - self.applied_tilt, -step, step))
            tilt = self.applied_tilt * tilt_curve(progress)
            self.tilt_end = (support, tilt)
        elif self.tilt_end is not None and current.phase in (Phase.TRANSFER, Phase.RETURN):
            # The tilt curve ends at 0.83 of its peak; it fades out over the transfer instead of jumping.
            tilt_side, end = self.tilt_end
            tilt = end * (1.0 - smooth(progress))
        if current.phase is Phase.START:
            self.height = self.height_start + (self.params.root_height - self.height_start) * smooth(progress)
        zmp_reference = self._zmp_at(current, self.phase_time)
        # The paper's CoM offset (§IV) moves the desired CoM projection.
        reference = self.preview.step(self._future_zmp()) if self.preview is not None else zmp_reference
        com_target = reference + self._offset_in_world(feet, support)
        solved, adjustments = self._solve_with_adjustments(feet, swing_side, swing_height, com_target, tilt,
                                                           tilt_side)
        clips, self.pending_clips = self.pending_clips, []
        if solved is None:
            q, root, com, iterations = self.last_q, self.last_root, self.last_com, 0
        else:
            q, root, com, iterations = solved
            self.root_xy = root[:2, 3].copy()
            self.last_q, self.last_root, self.last_com = q, root, com
        return Posture(self.time, dt, q.copy(), current.phase, current.support, root, feet, swing_height, com,
                       np.array(com_target), iterations, clips, adjustments, landed, current.step,
                       ik_failed=solved is None, zmp_reference=zmp_reference, progress=progress)

    def _solve_with_adjustments(self, feet, swing_side, swing_height, com_target, tilt, support):
        # warm start: the previous frame's root moved by how much the CoM target moved
        start_xy = self.root_xy + (com_target - self.last_target) if self.last_target is not None else self.root_xy
        self.last_target = np.array(com_target, dtype=float)
        solved = self._solve(feet, swing_side, swing_height, com_target, start_xy, tilt, support)
        if solved is not None or swing_side is None:
            return solved, []
        # The paper's on-the-fly adjustment of the stepping foot: turn it back towards the support foot
        # in increments, move it away from the body so it can be lifted higher, and lift it less.
        base_feet = feet
        for kind, amount in (("rotation", 0.25), ("rotation", 0.5), ("away_from_body", 0.005),
                             ("away_from_body", 0.01), ("lift", 0.5), ("lift", 0.0)):
            feet = dict(base_feet)
            height = swing_height
            if kind == "rotation":
                pose = feet[swing_side]
                target_yaw = feet[other(swing_side)].yaw
                feet[swing_side] = Pose2D(pose.x, pose.y, pose.yaw + (target_yaw - pose.yaw) * amount)
            elif kind == "away_from_body":
                feet[swing_side] = feet[swing_side].compose(Pose2D(0.0, side_sign(swing_side) * amount, 0.0))
            else:
                height = swing_height * amount
            solved = self._solve(feet, swing_side, height, com_target, self.root_xy, tilt, support)
            if solved is not None:
                return solved, [Adjustment(kind, amount, "the frame's IK failed")]
        return None, [Adjustment("hold", 0.0, "no adjustment solved the frame; the last posture is held")]

    def standing(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (device order) and root pose (4x4, world) of standing at the current feet and height."""
        middle = self._middle(self.feet)
        solved = self._solve(self.feet, None, 0.0, middle, middle)
        if solved is None:
            raise ValueError(f"cannot stand with the feet at {self.feet} and the root at {self.height} m")
        return solved[0], solved[1]

    def standing_posture(self) -> np.ndarray:
        """The joint angles (device order) of standing at the current feet and root height."""
        return self.standing()[0]


