"""The balance controller node's behaviour (§IV in the loop), without ROS: what it keeps, computes and publishes.

`BalanceLoop` takes what the graph says, as plain values with the simulated and wall times given
explicitly, and returns what balance_controller publishes (`Output`). The node converts messages and
publishes; tests drive the loop with fake clocks.

- Reference by stamp: gait_generator says, for every posture, the simulated time it is reached and
  its ZMP reference, support foot and soles, in its own frame. The loop keeps the last `HISTORY` of
  them. A CoP sample taken at t answers the posture being executed then, which was reached at
  t - `reference_delay`: its reference is that of the newest state stamped no later. A state without
  a reference (the robot fell) means none from its stamp on; a state stamped before the newest one
  kept means the generator started its timeline again, and the later ones are forgotten.
- Samples wait for their reference: a sample is answered only once the state of its posture is known,
  i.e. a state stamped at or after t - `reference_delay` has come, so which reference a sample takes depends
  on the stamps alone, not on which message came first. (The generator sends each state with its posture,
  ahead of the clock, but a loaded machine can deliver the sample of that time first: it then took the
  previous posture's reference, at a support change the other foot's.) A gait that is silent is not
  waited for: when the newest state kept is more than `REFERENCE_WAIT` older than the newest sample (or
  none came yet), the samples waiting are answered with what is known; at most `MAX_WAITING` wait.
- The CoP: the eight FSR forces at the sites placed by forward kinematics of the joint angles of the
  sample's moment on the latest tracked base pose (`cop.robot_cop`). Nothing is published before both have
  come. Joints by stamp, as references: robot_sim measures the joints and the forces at the same ticks; a
  sample takes the newest joint state stamped no later, and waits until one stamped at or after it has come
  (unless joint_states is `REFERENCE_WAIT` behind the samples, or unstamped: then the latest is used).
- Drift: the generator's frame drifts from `map` as the feet slip, so the reference is carried into
  `map` through the support sole (in double support the left one), placed where forward kinematics
  measures it (`cop.reference_in_world`): the drift is never read as a CoP error.
- The CoM offset: the PD of `controller.ComOffsetController` on the CoP error, in the axes of the
  support sole as measured (`l_sole` or `r_sole`; in double support `base_footprint`'s: the mean
  heading of the two soles). The leg-base tilt amplitude is the gains' (`controller.tilt_amplitude`).
- Published, per FSR sample once joints and base are known: one `BalanceStep` stamped with the
  sample's simulated time: the CoP (None when the feet carry no load), the reference (None without
  one), the offset and the tilt.
- Refused, with the reason (each kind logged at most once per `REFUSAL_LOG_PERIOD` s of wall time,
  and counted): forces that are not eight finite numbers, joint states with mismatched, repeated or
  NaN values, a base pose outside `map`, NaN or with a zero quaternion, a malformed reference, gains
  and delays out of range. A refused input changes nothing.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from hoap3_walk.balance.controller import BalanceGains, ComOffsetController, tilt_amplitude
from hoap3_walk.balance.cop import FSR_ORDER, reference_in_world, robot_cop
from hoap3_walk.diagnostics import Health, Level, format_value
from hoap3_walk.gait.planar import Pose2D, mean_yaw
from hoap3_walk.model.kinematics import RobotModel
from hoap3_walk.model.measured import base_pose_of, joints_of
from hoap3_walk.throttle import LogThrottle

HISTORY = 200  # gait states kept: 2 s of postures at 100 Hz, far more than any reference delay
JOINT_HISTORY = 60  # joint states kept: more than the samples that may wait (MAX_WAITING at the same rate)
REFERENCE_WAIT = 0.1  # s (simulated): a sample waits for its gait state while the newest is at most this much older
MAX_WAITING = 50  # samples that may wait for their gait state (0.5 s at 100 Hz)
MAX_REFERENCE_DELAY = 0.5  # s
REFUSAL_LOG_PERIOD = 1.0  # s (wall) between two log lines of the same kind of refusal
DOUBLE_SUPPORT_FRAME = "base_footprint"  # REP-120: between the soles, at their mean heading
STAMP_TOLERANCE = 1e-6  # s: a state stamped this much after a sample still applies to it (float stamps)


@dataclass(frozen=True)
class Reference:
    """What the balance needs of one gait state: where the CoP should be and where the generator has the feet."""

    zmp: np.ndarray  # (2,) m, x y in the generator's frame
    support: str | None  # "l" or "r" in single support, None in double support
    soles: dict[str, Pose2D]  # "l" and "r": the generator's soles on the floor (its frame)


@dataclass(frozen=True)
class BalanceStep:
    """What one FSR sample makes the node publish, all stamped `stamp` (s, simulated: the sample's time)."""

    stamp: float
    cop: np.ndarray | None  # (2,) m, x y in map; None when the feet carry no load
    reference: np.ndarray | None  # (2,) m, x y in map; None without a gait reference
    offset: np.ndarray  # (2,) m, the CoM offset in the axes of `offset_frame`
    offset_frame: str  # "l_sole", "r_sole" or "base_footprint"
    tilt: float  # rad, the leg-base tilt's overshoot angle


@dataclass
class Output:
    """What a call asks the node to publish (the steps in stamp order) and log."""

    steps: list[BalanceStep] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def step(self) -> BalanceStep | None:
        """The last step of the call, or None."""
        return self.steps[-1] if self.steps else None


class BalanceLoop:
    """balance_controller's behaviour: call the `on_*` methods with the inputs and times, publish what they return.

    Args:
        model: the robot's kinematic model (places the FSR sites and the soles).
        gains: the controller's settings (refused with a ValueError if `BalanceGains.check` refuses them).
        reference_delay: s from the time a posture is reached (its gait state's stamp) to the CoP samples
            it is compared with, [0, MAX_REFERENCE_DELAY].

    """

    def __init__(self, model: RobotModel, gains: BalanceGains | None = None, reference_delay: float = 0.0) -> None:
        gains = gains or BalanceGains()
        problem = gains.check() or delay_problem(reference_delay)
        if problem:
            raise ValueError(problem)
        self.model = model
        self.gains = gains
        self.controller = ComOffsetController(gains)
        self.reference_delay = float(reference_delay)
        self.references: deque[tuple[float, Reference | None]] = deque(maxlen=HISTORY)
        self.waiting: deque[tuple[float, np.ndarray]] = deque()  # samples (stamp s, forces N) for their gait state
        self.joints: dict[str, float] | None = None  # the latest joint state
        self.joint_history: deque[tuple[float, dict[str, float]]] = deque(maxlen=JOINT_HISTORY)  # stamped ones
        self.base: np.ndarray | None = None
        self.offset_frame = DOUBLE_SUPPORT_FRAME
        self.refused = 0  # inputs refused so far
        self.steps = 0  # control steps made
        self.last_had_reference = False  # the last control step had a gait reference to compare with
        self.throttle = LogThrottle(REFUSAL_LOG_PERIOD)

    # --- settings -----------------------------------------------------------------------------------

    def set_gains(self, gains: BalanceGains) -> str | None:
        """New gains (the PD starts again from zero), or the reason they are refused (nothing changes)."""
        problem = gains.check()
        if problem is None:
            self.gains = gains
            self.controller = ComOffsetController(gains)
        return problem

    def set_reference_delay(self, delay: float) -> str | None:
        """A new reference delay (s), or the reason it is refused (nothing changes)."""
        problem = delay_problem(delay)
        if problem is None:
            self.reference_delay = float(delay)
        return problem

    # --- inputs -------------------------------------------------------------------------------------

    def refuse(self, topic: str, reason: str, wall: float) -> Output:
        """An input of `topic` refused with `reason`: counted, logged at most once a period per topic."""
        self.refused += 1
        line = f"{topic} refused: {reason}"
        return Output(warnings=[line] if self.throttle.admit(topic, wall) else [])

    def on_joint_states(self, names: list[str], positions: list[float], wall: float, stamp: float = 0.0) -> Output:
        """The joint angles (rad, by name) measured at `stamp` (s, simulated; 0: unstamped): they place the FSR sites.

        A stamped state may answer samples that waited for it (`Output.steps`).
        """
        problem = stamp_problem(stamp)
        if problem:
            return self.refuse("joint_states", problem, wall)
        try:
            joints = joints_of(names, positions)
        except ValueError as error:
            return self.refuse("joint_states", str(error), wall)
        self.joints = joints
        if stamp <= 0.0:  # unstamped: the latest applies to every sample, as it comes
            self.joint_history.clear()
            return Output()
        while self.joint_history and self.joint_history[-1][0] >= stamp - STAMP_TOLERANCE:  # again, or went back
            self.joint_history.pop()
        self.joint_history.append((stamp, joints))
        return self._answer()

    def joints_at(self, time: float) -> dict[str, float] | None:
        """The joint angles measured at `time` (s): the newest state stamped no later (else the oldest kept)."""
        for stamp, joints in reversed(self.joint_history):
            if stamp <= time + STAMP_TOLERANCE:
                return joints
        return self.joint_history[0][1] if self.joint_history else self.joints

    def on_robot_pose(self, frame_id: str, position: list[float], orientation: list[float], wall: float) -> Output:
        """The tracked base_link pose (m, quaternion x y z w) in `map`."""
        try:
            self.base = base_pose_of(frame_id, position, orientation)
        except ValueError as error:
            return self.refuse("tracking/robot_pose", str(error), wall)
        return Output()

    def on_reference(self, stamp: float, reference: Reference, wall: float) -> Output:
        """The gait state of the posture reached at `stamp` (s, simulated): its reference from then on."""
        problem = reference_problem(reference) or stamp_problem(stamp)
        if problem:
            return self.refuse("gait/state", problem, wall)
        self._keep(stamp, reference)
        return self._answer()

    def on_no_reference(self, stamp: float, wall: float) -> Output:
        """A gait state without a reference (the robot fell): none from `stamp` (s) on."""
        problem = stamp_problem(stamp)
        if problem:
            return self.refuse("gait/state", problem, wall)
        self._keep(stamp, None)
        return self._answer()

    def _keep(self, stamp: float, reference: Reference | None) -> None:
        while self.references and self.references[-1][0] > stamp:  # the generator started again
            self.references.pop()
        self.references.append((stamp, reference))

    def reference_at(self, time: float) -> Reference | None:
        """The reference of the posture executed at `time` (s): that of the newest state stamped no later."""
        for stamp, reference in reversed(self.references):
            if stamp <= time + STAMP_TOLERANCE:
                return reference
        return None

    def on_pressure(self, forces: np.ndarray, stamp: float, wall: float) -> Output:
        """One control step for the FSR forces (N, `cop.FSR_ORDER`) sampled at `stamp` (s, simulated)."""
        forces = np.asarray(forces, dtype=float)
        if forces.shape != (len(FSR_ORDER),) or not np.all(np.isfinite(forces)):
            return self.refuse(
                "foot_pressure",
                f"need {len(FSR_ORDER)} finite forces, got {forces.size} values "
                f"({np.count_nonzero(~np.isfinite(forces))} not finite)",
                wall,
            )
        problem = stamp_problem(stamp)
        if problem:
            return self.refuse("foot_pressure", problem, wall)
        if self.joints is None or self.base is None:
            return Output()
        out = Output()
        if self.waiting and stamp < self.waiting[-1][0]:  # the clock went back (a reset): the old timeline's first
            out.steps.extend(self._step(*self.waiting.popleft()) for _ in range(len(self.waiting)))
        self.waiting.append((stamp, forces))
        out.steps.extend(self._answer().steps)
        return out

    def _known(self, stamp: float) -> bool:
        """Whether the gait state and the joint state that apply to the sample at `stamp` (s) have come, or won't."""
        if len(self.waiting) > MAX_WAITING:
            return True
        newest_sample = self.waiting[-1][0]
        joints_pending = bool(self.joint_history) and _pending(self.joint_history[-1][0], stamp, newest_sample)
        delay = self.reference_delay
        reference_pending = bool(self.references) and _pending(
            self.references[-1][0], stamp - delay, newest_sample - delay
        )
        return not (joints_pending or reference_pending)

    def _answer(self) -> Output:
        """A control step for each waiting sample, oldest first, as far as their references and joints are known."""
        out = Output()
        while self.waiting and self._known(self.waiting[0][0]):
            stamp, forces = self.waiting.popleft()
            out.steps.append(self._step(stamp, forces))
        return out

    def _step(self, stamp: float, forces: np.ndarray) -> BalanceStep:
        """The control step of the FSR forces (N) sampled at `stamp` (s)."""
        joints = self.joints_at(stamp)
        assert joints is not None and self.base is not None, "samples wait only once the robot is located"
        poses = self.model.link_poses(joints, self.base)
        cop = robot_cop(forces, poses)
        found = self.reference_at(stamp - self.reference_delay)
        reference, yaw = None, 0.0
        if found is not None:
            measured = {side: Pose2D.from_matrix(poses[f"{side}_sole"]) for side in ("l", "r")}
            anchor = found.support or "l"  # a sole on the floor
            reference = reference_in_world(found.zmp, found.soles[anchor], measured[anchor])
            # the error in the support foot's axes as the robot stands (the generator turns it back with its own)
            if found.support:
                yaw, self.offset_frame = measured[found.support].yaw, f"{found.support}_sole"
            else:
                yaw, self.offset_frame = mean_yaw(measured["l"].yaw, measured["r"].yaw), DOUBLE_SUPPORT_FRAME
        offset = self.controller.update(stamp, cop, reference, yaw)
        self.steps += 1
        self.last_had_reference = reference is not None
        return BalanceStep(stamp, cop, reference, offset, self.offset_frame, tilt_amplitude(self.gains))

    def health(self) -> Health:
        """How the controller is, for /diagnostics: controlling OK, without a gait reference WARN."""
        values = {
            "control_steps": format_value(self.steps),
            "inputs_refused": format_value(self.refused),
            "offset_frame": self.offset_frame,
        }
        missing = [
            topic
            for topic, heard in (
                ("joint_states", self.joints is not None),
                ("tracking/robot_pose", self.base is not None),
            )
            if not heard
        ]
        if missing or not self.steps:
            return Health(Level.STALE, f"waiting for {', '.join(missing or ['foot_pressure'])}", values)
        if not self.last_had_reference:
            return Health(Level.WARN, "no gait reference (gait_generator silent or fallen): offsets decay", values)
        return Health(Level.OK, "controlling", values)


def delay_problem(delay: float) -> str | None:
    """Why a reference delay (s) is refused, or None."""
    if not isinstance(delay, (int, float)) or not math.isfinite(delay) or not 0.0 <= delay <= MAX_REFERENCE_DELAY:
        return f"reference_delay = {delay} s is not within [0, {MAX_REFERENCE_DELAY}]"
    return None


def _pending(newest: float, wanted: float, latest_wanted: float) -> bool:
    """Whether a stream whose newest message is stamped `newest` (s) is still waited for at `wanted` (s).

    It is until a message stamped at or after `wanted` has come, unless it has fallen more than
    `REFERENCE_WAIT` behind `latest_wanted`, the time the newest waiting sample wants (then it is silent).
    """
    return newest < wanted - STAMP_TOLERANCE and latest_wanted - newest <= REFERENCE_WAIT


def stamp_problem(stamp: float) -> str | None:
    """Why a stamp (s) is refused, or None."""
    if not math.isfinite(stamp) or stamp < 0:
        return f"stamp {stamp} s is not a time"
    return None


def reference_problem(reference: Reference) -> str | None:
    """Why a gait reference is refused, or None."""
    zmp = np.asarray(reference.zmp, dtype=float)
    if zmp.shape != (2,) or not np.all(np.isfinite(zmp)):
        return f"the ZMP reference {reference.zmp} is not two finite numbers"
    if reference.support not in ("l", "r", None):
        return f"support {reference.support!r} is not 'l', 'r' or None (both feet)"
    if set(reference.soles) != {"l", "r"}:
        return f"the soles must be 'l' and 'r', not {sorted(reference.soles)}"
    for side, sole in reference.soles.items():
        if not all(math.isfinite(v) for v in (sole.x, sole.y, sole.yaw)):
            return f"the {side} sole {sole} is not finite"
    return None
