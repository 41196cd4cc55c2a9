#!/usr/bin/env python3
"""Write urdf/hoap3.urdf from the figures in shared/hoap3_facts.md.

Every number below names its source as hoap3_facts.md does: S = sourced (the manual and the public
structure files quoted there), D = derived by arithmetic, E = our estimate. Run it again after changing
a number; the URDF is committed so that the package needs no build step.

Frames are REP-103/REP-120: x forward, y left, z up, zero pose = straight legs and arms down.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

DEG = math.pi / 180.0
LEG_THIGH = 0.105  # S: LEG2
LEG_SHIN = 0.105  # S: LEG3
ANKLE_TO_SOLE = 0.040  # S: LEG4
HIP_HALF_SPACING = 0.039  # S: LEG1
WAIST_JOINT = (0.035, 0.0, 0.055)  # S: WAIST2 forward (hip behind waist joint), WAIST1 up
SHOULDER = (-0.035, 0.111, 0.125)  # S: from the waist joint, BODY2 back, ARM1, BODY1
UPPER_ARM = 0.111  # S: ARM2
FOREARM = 0.171  # S: ARM3 (manual; SL says 0.110)
NECK = (-0.035, 0.0, 0.125)  # S
HEAD_TILT = (0.015, 0.0, 0.103)  # S: HEAD2 forward, HEAD1 up
IMU_ON_TORSO = (-0.0325, 0.0, 0.070)  # S/D: 70 mm above the waist joint (MAT), x from MC
VELOCITY_LIMIT = 5.0  # E: rad/s, the HOAP-2 Webots model value

# FSR sites: (x forward, y outward) from the ankle's vertical, on the sole (D, from FSR sensors.h).
FSR_SITES = {"front_outer": (0.0555, 0.0285), "front_inner": (0.0555, -0.0185),
             "back_outer": (-0.0275, 0.0285), "back_inner": (-0.0275, -0.0185)}
FSR_PAD_RADIUS = 0.004  # E: the pads are what touches the floor; each reads the force at its site
# E: a compliant pad (0.2 mm under a quarter of the body weight, about critically damped) stops the
# contact chatter that rigid point contacts show in pybullet, which would swamp the CoP signal.
PAD_STIFFNESS, PAD_DAMPING = 1e5, 1000.0  # N/m, N*s/m
# No torsional friction at a pad: a 4 mm pad's patch would resist the foot's yaw by some 3 % of what the
# four pads' lateral friction does 48 mm from the foot centre, and it would cost pybullet a solver row
# per contact at every step.
PAD_SPINNING_FRICTION = 0.0  # m
FOOT_PLATE = (0.108, 0.073, 0.006)  # S: 108 x 73 mm (thickness 10 mm; 6 mm here so the pads protrude)
FOOT_CENTRE = (0.014, 0.005)  # S/D: 14 mm forward, 5 mm outward of the ankle
PLATE_LIFT = 0.0045  # E: the plate's underside sits this far above the floor when the pads touch it
SOLE_FRICTION = 0.7  # S

# Joint limits in degrees: the manual's minus 1 deg (S). Right side; the left mirrors roll and yaw.
LEG_JOINTS = [  # name, axis, offset from the previous joint, (lower, upper) right, effort N*m (max, S)
    ("hip_yaw", (0, 0, 1), (0, 0, 0), (-90, 30), 3.0),
    ("hip_roll", (1, 0, 0), (0, 0, 0), (-30, 20), 4.5),
    ("hip_pitch", (0, 1, 0), (0, 0, 0), (-81, 70), 3.0),
    ("knee", (0, 1, 0), (0, 0, -LEG_THIGH), (0, 129), 4.5),
    ("ankle_pitch", (0, 1, 0), (0, 0, -LEG_SHIN), (-60, 60), 4.5),
    ("ankle_roll", (1, 0, 0), (0, 0, 0), (-24, 24), 3.0),
]
ARM_JOINTS = [
    ("shoulder_pitch", (0, 1, 0), (0, 0, 0), (-90, 150), 3.0),
    ("shoulder_roll", (1, 0, 0), (0, 0, 0), (-95, 0), 3.0),
    ("shoulder_yaw", (0, 0, 1), (0, 0, 0), (-90, 90), 3.0),
    ("elbow", (0, 1, 0), (0, 0, -UPPER_ARM), (-114, 0), 3.0),
]
MIRRORED = {"hip_yaw", "hip_roll", "shoulder_roll"}  # left limits are the right ones negated and swapped

# Link masses (kg, S: MAT) with CoM (m, S where known, else E) and a box size for inertia and collision.
LEG_LINKS = [  # link suffix, mass, com (x, y-outward, z), box (x, y, z)
    ("hip_yaw_link", 0.0587, (0.0, 0.0, 0.012), (0.03, 0.03, 0.025)),
    ("hip_roll_link", 0.210, (0.0, 0.0, -0.005), (0.05, 0.04, 0.04)),
    ("thigh", 0.519, (0.0, 0.0, -0.070), None),  # S: CoM 70 mm below the hip, inertia from MAT
    ("shank", 0.328, (0.0, 0.0, -0.051), (0.05, 0.05, 0.105)),  # S: CoM 51 mm below the knee
    ("ankle_pitch_link", 0.195, (0.0, 0.0, 0.0), (0.045, 0.045, 0.04)),
    ("ankle", 0.154, (0.008, 0.0, -0.029), None),  # S: foot CoM 29 mm below, 8 mm forward
]
THIGH_INERTIA = (3.3e-4, 7.2e-4, 6.7e-4)  # S: MAT, kg*m^2
ARM_LINKS = [
    ("shoulder_link", 0.210, (0.0, 0.0, 0.0), (0.04, 0.05, 0.04)),
    ("shoulder_roll_link", 0.234, (0.0, 0.0, -0.02), (0.04, 0.04, 0.05)),
    ("upper_arm", 0.1965, (0.0, 0.0, -0.06), (0.04, 0.04, 0.09)),
    ("forearm", 0.216, (0.0, 0.0, -0.07), (0.035, 0.035, 0.13)),
]
PELVIS = (0.417, (0.01, 0.0, 0.02), (0.07, 0.12, 0.05))  # S mass; E CoM and box
CHEST = (3.26, (-0.0495, 0.0009, 0.084), (0.0122, 0.0176, 0.0157))  # S: mass, CoM, inertia
NECK_MASS, HEAD_MASS = 0.071, 0.412  # S
SMALL_MASS = 0.01  # E: wrists, hands (SL does the same)
FRAME_MASS = 1e-4  # E: frame-only links (soles, IMU, FSR pads) need an inertial for pybullet

COLOURS = {"dark": (0.18, 0.18, 0.2, 1.0), "silver": (0.78, 0.8, 0.84, 1.0), "blue": (0.15, 0.3, 0.75, 1.0),
           "red": (0.8, 0.15, 0.15, 1.0), "green": (0.15, 0.65, 0.25, 1.0)}


def fmt(values) -> str:
    """Format a vector for an XML attribute."""
    return " ".join(f"{v:.6g}" for v in values)


def box_inertia(mass: float, size) -> tuple[float, float, float]:
    """Principal inertias (kg*m^2) of a solid box of `size` (m)."""
    x, y, z = size
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


class Urdf:
    """Collects the links and joints of the URDF as XML text."""

    def __init__(self) -> None:
        self.parts: list[str] = []

    def link(self, name: str, mass: float, com=(0, 0, 0), inertia=None, shapes=(), colour="silver",
             friction: float | None = None) -> None:
        """A link with an inertial, and visual and collision elements for every shape."""
        inertia = inertia or (1e-8, 1e-8, 1e-8)
        xml = [f'  <link name="{name}">',
               f'    <inertial><origin xyz="{fmt(com)}" rpy="0 0 0"/><mass value="{mass:.6g}"/>',
               f'      <inertia ixx="{inertia[0]:.6g}" ixy="0" ixz="0" iyy="{inertia[1]:.6g}" iyz="0" '
               f'izz="{inertia[2]:.6g}"/></inertial>']
        for kind, origin, geometry, collide in shapes:
            element = f"<{kind} {geometry}/>"
            xml.append(f'    <visual><origin xyz="{fmt(origin)}" rpy="0 0 0"/><geometry>{element}</geometry>'
                       f'<material name="{colour}"/></visual>')
            if collide:
                xml.append(f'    <collision><origin xyz="{fmt(origin)}" rpy="0 0 0"/>'
                           f"<geometry>{element}</geometry></collision>")
        if friction is not None:
            # pybullet reads contact parameters from this extension element.
            xml.append(f'    <contact><lateral_friction value="{friction}"/><rolling_friction value="0.0"/>'
                       f'<spinning_friction value="{PAD_SPINNING_FRICTION:g}"/><stiffness value="{PAD_STIFFNESS:g}"/>'
                       f'<damping value="{PAD_DAMPING:g}"/></contact>')
        xml.append("  </link>")
        self.parts.append("\n".join(xml))

    def joint(self, name: str, kind: str, parent: str, child: str, origin, axis=None, limits=None,
              effort: float = 0.0) -> None:
        """A fixed or revolute joint; limits are (lower, upper) in degrees."""
        xml = [f'  <joint name="{name}" type="{kind}">', f'    <parent link="{parent}"/><child link="{child}"/>',
               f'    <origin xyz="{fmt(origin)}" rpy="0 0 0"/>']
        if kind == "revolute":
            lower, upper = (v * DEG for v in limits)
            xml.append(f'    <axis xyz="{fmt(axis)}"/>')
            xml.append(f'    <limit lower="{lower:.9f}" upper="{upper:.9f}" effort="{effort}" '
                       f'velocity="{VELOCITY_LIMIT}"/>')
            xml.append('    <dynamics damping="0.0" friction="0.0"/>')
        xml.append("  </joint>")
        self.parts.append("\n".join(xml))

    def text(self) -> str:
        """The whole URDF document."""
        colours = "\n".join(f'  <material name="{n}"><color rgba="{fmt(c)}"/></material>' for n, c in COLOURS.items())
        header = ('<?xml version="1.0"?>\n<!-- Fujitsu HOAP-3, written by tools/make_urdf.py from '
                  "shared/hoap3_facts.md. Do not edit by hand. -->\n" + f"<robot name={quoteattr('hoap3')}>")
        return "\n".join([header, colours, *self.parts, "</robot>", ""])


def box(size, origin=(0, 0, 0), collide=True):
    return ("box", origin, f'size="{fmt(size)}"', collide)


def sphere(radius, origin=(0, 0, 0), collide=True):
    return ("sphere", origin, f'radius="{radius:.6g}"', collide)


def cylinder(radius, length, origin=(0, 0, 0), collide=True):
    return ("cylinder", origin, f'radius="{radius:.6g}" length="{length:.6g}"', collide)


def leg(urdf: Urdf, side: str) -> None:
    """One 6-DOF leg: hip yaw, roll, pitch in one point, knee, ankle pitch and roll in one point."""
    sign = 1.0 if side == "l" else -1.0  # +y is outward for the left leg
    parent = "base_link"
    colour = "red" if side == "l" else "green"
    for (joint, axis, offset, limits, effort), (link, mass, com, size) in zip(LEG_JOINTS, LEG_LINKS):
        if joint == "hip_yaw":
            offset = (0.0, sign * HIP_HALF_SPACING, 0.0)
        lower, upper = limits
        if side == "l" and joint in MIRRORED:
            lower, upper = -upper, -lower
        com = (com[0], sign * com[1], com[2])
        name = f"{side}_{link}"
        if link == "thigh":
            shapes = [box((0.05, 0.055, 0.07), (0, 0, -LEG_THIGH / 2))]
            urdf.link(name, mass, com, THIGH_INERTIA, shapes)
        elif link == "ankle":
            plate_z = -ANKLE_TO_SOLE + PLATE_LIFT + FOOT_PLATE[2] / 2
            plate_at = (FOOT_CENTRE[0], sign * FOOT_CENTRE[1], plate_z)
            shapes = [box(FOOT_PLATE, plate_at), box((0.04, 0.05, 0.025), (0, 0, -0.018), collide=False)]
            urdf.link(name, mass, com, box_inertia(mass, (0.108, 0.073, 0.03)), shapes, colour)
        else:
            centre = (0.0, 0.0, -LEG_SHIN / 2) if link == "shank" else (0.0, 0.0, 0.0)
            urdf.link(name, mass, com, box_inertia(mass, size), [box(size, centre)])
        urdf.joint(f"{side}_{joint}", "revolute", parent, name, offset, axis, (lower, upper), effort)
        parent = name
    ankle = f"{side}_ankle"
    urdf.link(f"{side}_sole", FRAME_MASS)
    urdf.joint(f"{side}_sole_joint", "fixed", ankle, f"{side}_sole", (0, 0, -ANKLE_TO_SOLE))
    for site, (x, y_out) in FSR_SITES.items():
        name = f"{side}_fsr_{site}"
        # The link frame is the sensing site on the sole plane; the pad sits on top of it.
        urdf.link(name, FRAME_MASS, shapes=[sphere(FSR_PAD_RADIUS, (0, 0, FSR_PAD_RADIUS))], colour="dark",
                  friction=SOLE_FRICTION)
        urdf.joint(f"{name}_joint", "fixed", ankle, name, (x, sign * y_out, -ANKLE_TO_SOLE))


def arm(urdf: Urdf, side: str) -> None:
    """One 4-DOF arm: shoulder pitch, roll, yaw in one point, elbow; a fixed hand."""
    sign = 1.0 if side == "l" else -1.0
    parent = "torso"
    for (joint, axis, offset, limits, effort), (link, mass, com, size) in zip(ARM_JOINTS, ARM_LINKS):
        if joint == "shoulder_pitch":
            offset = (SHOULDER[0], sign * SHOULDER[1], SHOULDER[2])
        lower, upper = limits
        if side == "l" and joint in MIRRORED:
            lower, upper = -upper, -lower
        name = f"{side}_{link}"
        urdf.link(name, mass, com, box_inertia(mass, size), [box(size, com)])
        urdf.joint(f"{side}_{joint}", "revolute", parent, name, offset, axis, (lower, upper), effort)
        parent = name
    urdf.link(f"{side}_hand", SMALL_MASS, (0, 0, -0.02), box_inertia(SMALL_MASS, (0.03, 0.02, 0.05)),
              [box((0.03, 0.02, 0.05), (0, 0, -0.025))], "dark")
    urdf.joint(f"{side}_wrist_joint", "fixed", parent, f"{side}_hand", (0, 0, -FOREARM + 0.05))


def build() -> str:
    """The HOAP-3 URDF as text."""
    urdf = Urdf()
    mass, com, size = PELVIS
    urdf.link("base_link", mass, com, box_inertia(mass, size), [box(size, (0.0, 0.0, 0.02))], "blue")
    mass, com, inertia = CHEST
    urdf.link("torso", mass, com, inertia, [box((0.11, 0.16, 0.16), (-0.045, 0.0, 0.085))], "blue")
    urdf.joint("waist", "revolute", "base_link", "torso", WAIST_JOINT, (0, 1, 0), (0, 89), 4.5)
    urdf.link("imu_link", FRAME_MASS)
    urdf.joint("imu_joint", "fixed", "torso", "imu_link", IMU_ON_TORSO)
    urdf.link("neck", NECK_MASS, (0, 0, 0.05), box_inertia(NECK_MASS, (0.03, 0.03, 0.1)),
              [cylinder(0.012, 0.09, (0, 0, 0.05), collide=False)], "dark")
    urdf.joint("neck_joint", "fixed", "torso", "neck", NECK)
    urdf.link("head", HEAD_MASS, (0.01, 0, 0.01), box_inertia(HEAD_MASS, (0.09, 0.1, 0.09)),
              [box((0.09, 0.1, 0.09), (0.01, 0, 0.01))], "silver")
    urdf.joint("head_joint", "fixed", "neck", "head", HEAD_TILT)
    for side in ("r", "l"):
        leg(urdf, side)
    for side in ("r", "l"):
        arm(urdf, side)
    return urdf.text()


if __name__ == "__main__":
    target = Path(__file__).resolve().parents[1] / "urdf" / "hoap3.urdf"
    target.write_text(build())
    print(f"wrote {target}")
