#!/usr/bin/env python3
"""Generates config/urdf/{panda_arm,avatar,operator_station}.urdf.

One function writes the Panda chain, so the five arm copies (one stand-alone, two on the avatar,
two on the operator station) stay identical apart from their prefix, mounting and hand.
Numbers come from /work/shared/HARDWARE.md (Franka docs [OFF], Gaz et al. 2019 [ID]).

Usage: python3 tools/urdf/gen_urdf.py [output_dir]   (default: config/urdf next to this repo)
Standard library only.
"""
import math
import os
import sys

PI = math.pi

HAND_FRAME_DOC = """\
  Hand-frame convention (common to operator and avatar, see the paper's "common control frame in
  the middle of the palm"): the <prefix>palm link is the palm centre with
    z = approach direction (from the wrist toward the fingertips, along the flange z),
    x = palm normal (pointing out of the palm),
    y = z cross x.
  <prefix>ft_sensor is the wrist F/T sensor frame (OnRobot HEX-E; its origin is the measuring
  point; x, y rotated -pi/4 about the flange z as Franka's hand mount). The sensor's own mass
  belongs to <prefix>ft_sensor (arm side, not seen by the sensor); everything in <prefix>hand
  is beyond the measuring face and is seen by the sensor."""

# --- Panda kinematics [OFF] --------------------------------------------------------------------
JOINT_ORIGINS = [  # (xyz, rpy) of panda_joint1..7 in the parent link
    ((0, 0, 0.333), (0, 0, 0)),
    ((0, 0, 0), (-PI / 2, 0, 0)),
    ((0, -0.316, 0), (PI / 2, 0, 0)),
    ((0.0825, 0, 0), (PI / 2, 0, 0)),
    ((-0.0825, 0.384, 0), (-PI / 2, 0, 0)),
    ((0, 0, 0), (PI / 2, 0, 0)),
    ((0.088, 0, 0), (PI / 2, 0, 0)),
]
Q_MIN = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
Q_MAX = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
DQ_MAX = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
TAU_MAX = [87, 87, 87, 87, 12, 12, 12]
FLANGE_Z = 0.107

# --- Inertials: (mass, com, (ixx, ixy, ixz, iyy, iyz, izz)) about the CoM, link axes -------------
# link0: not identified by Gaz et al.; a plausible base (cast housing ~2.9 kg, CoM behind the axis).
LINK0_INERTIAL = (2.9, (-0.025, 0.0, 0.065), (0.011, 0.0, 0.0008, 0.014, 0.0, 0.013))
GAZ = [  # links 1..7 [ID]; link1 CoM z = 0 as Gaz et al. (franka_ros uses -0.04762)
    (4.970684, (0.003875, 0.002081, 0.0), (0.70337, -0.000139, 0.006772, 0.70661, 0.019169, 0.009117)),
    (0.646926, (-0.003141, -0.02872, 0.003495), (0.007962, -0.003925, 0.010254, 0.02811, 0.000704, 0.025995)),
    (3.228604, (0.027518, 0.039252, -0.066502), (0.037242, -0.004761, -0.011396, 0.036155, -0.012805, 0.01083)),
    (3.587895, (-0.05317, 0.104419, 0.027454), (0.025853, 0.007796, -0.001332, 0.019552, 0.008641, 0.028323)),
    (1.225946, (-0.011953, 0.041065, -0.038437), (0.035549, -0.002117, -0.004037, 0.029474, 0.000229, 0.008627)),
    (1.666555, (0.060149, -0.014117, -0.010517), (0.001964, 0.000109, -0.001158, 0.004354, 0.000341, 0.005433)),
    (0.735522, (0.010517, -0.004252, 0.061597), (0.012516, -0.000428, -0.001196, 0.010027, -0.000741, 0.004815)),
]

# --- Collision primitives per link (link frame): capsules as cylinder + two end spheres ---------
# A cylinder along the link's z is ("cyl", radius, length, center, rpy); spheres ("sph", r, center).
def capsule(r, p0, p1):
    """Cylinder + end spheres between p0 and p1 (axis-aligned segments only)."""
    c = tuple((a + b) / 2 for a, b in zip(p0, p1))
    d = tuple(b - a for a, b in zip(p0, p1))
    length = math.sqrt(sum(x * x for x in d))
    if abs(d[0]) > 1e-9:
        rpy = (0, PI / 2, 0)
    elif abs(d[1]) > 1e-9:
        rpy = (PI / 2, 0, 0)
    else:
        rpy = (0, 0, 0)
    return [("cyl", r, length, c, rpy), ("sph", r, p0), ("sph", r, p1)]


COLLISIONS = [
    # link0: base housing (column up to ~0.14 m, cable connector behind).
    [("cyl", 0.075, 0.15, (-0.01, 0, 0.075), (0, 0, 0)), ("box", (0.10, 0.12, 0.10), (-0.11, 0, 0.05))],
    # link1: column from the base top to joint 2 (link1 origin is at the joint-2 height).
    capsule(0.06, (0, 0, -0.19), (0, 0, -0.05)),
    # link2: joint-2 housing (along its z) and the start of the upper arm (along -y).
    capsule(0.06, (0, 0, -0.06), (0, 0, 0.06)) + capsule(0.055, (0, -0.03, 0), (0, -0.14, 0)),
    # link3: upper arm below the elbow origin, and the elbow housing.
    capsule(0.06, (0, 0, -0.22), (0, 0, -0.07)) + [("sph", 0.06, (0.0825, 0, 0))],
    # link4: elbow housing (along z) and the forearm start.
    capsule(0.06, (0, 0, -0.06), (0, 0, 0.06)) + [("sph", 0.055, (-0.04, 0.07, 0))],
    # link5: forearm (the thick tube and the thin strut beside it).
    capsule(0.06, (0, 0, -0.31), (0, 0, -0.21)) + capsule(0.025, (0, 0.08, -0.20), (0, 0.08, -0.06)),
    # link6: wrist housing.
    capsule(0.05, (0, 0, -0.07), (0, 0, 0.01)) + [("sph", 0.045, (0.088, 0, 0))],
    # link7: flange body.
    capsule(0.045, (0, 0, -0.06), (0, 0, 0.08)),
]

# --- Wrist sensor (OnRobot HEX-E [EST]) ----------------------------------------------------------
FT_MASS = 0.347
FT_RADIUS = 0.036
FT_HALF_THICK = 0.02  # sensor frame in the middle of the body; measuring face 0.02 beyond it


def cyl_inertia(m, r, h):
    ixx = m * (3 * r * r + h * h) / 12.0
    return (ixx, 0.0, 0.0, ixx, 0.0, m * r * r / 2.0)


def box_inertia(m, sx, sy, sz):
    return (m * (sy * sy + sz * sz) / 12.0, 0.0, 0.0, m * (sx * sx + sz * sz) / 12.0, 0.0,
            m * (sx * sx + sy * sy) / 12.0)


class Hand:
    """What sits beyond the sensor's measuring face: mass, CoM, collision box, palm offset.
    All in the hand link frame (= sensor axes, origin at the measuring face)."""

    def __init__(self, name, mass, com, box_size, box_center, palm_xyz):
        self.name = name
        self.mass = mass
        self.com = com
        self.box_size = box_size
        self.box_center = box_center
        self.palm_xyz = palm_xyz
        # Box inertia about its own centre, shifted nowhere: CoM given separately (plausible).
        self.inertia = box_inertia(mass, *box_size)


# Avatar hands: the collision box covers palm and (slightly flexed) fingers, from the back of the
# hand (-x_hand) to the finger pads 4 cm (SVH) / 3.5 cm (SIH) beyond the palm centre on the palm
# side (+x_hand, the palm normal), and from the mount to the fingertips along z. In the working
# pose (palm down, approach pitched down, see telemand.yaml `arms:`) its front-lower edge is the
# lowest point of the whole arm, so the hand meets the table before the wrist or forearm does
# (tests/rt/test_arm_model.cpp, AvatarHandLowest.*).
# The palm centre (the common hand frame) lies on the palm surface, 2 cm (SVH) / 1.5 cm (SIH) off
# the flange axis toward the palm side, as on a human hand whose palm is in front of the wrist axis.
# Avatar right: Schunk SVH type, ~1.3 kg, palm centre ~0.10 m beyond the mount.
SVH = Hand("schunk_svh", 1.3, (0.0, 0.0, 0.075), (0.085, 0.095, 0.21), (0.0175, 0.0, 0.105), (0.02, 0.0, 0.10))
# Avatar left: Schunk SIH type, ~0.7 kg [EST].
SIH = Hand("schunk_sih", 0.7, (0.0, 0.0, 0.07), (0.072, 0.085, 0.19), (0.014, 0.0, 0.095), (0.015, 0.0, 0.09))
# Operator: handle + strap + SenseGlove bracket, ~0.5 kg, holding the wrist from outside. The
# operator's palm centre lies 0.08 m inward (toward the body's midline in the working pose: -y_hand
# for the left arm, +y_hand for the right; the flange axis runs outside the forearm) and 0.09 m ahead.
def operator_handle(side):
    s = -1.0 if side == "left" else 1.0
    return Hand("operator_handle", 0.5, (0.0, 0.015 * s, 0.04), (0.07, 0.06, 0.09), (0.0, 0.0, 0.045),
                (0.0, 0.08 * s, 0.09))


# --- XML helpers ---------------------------------------------------------------------------------
def f(x):
    s = "%.15g" % x
    return "0" if s in ("-0", "0") else s


def v3(v):
    return " ".join(f(x) for x in v)


def origin(xyz, rpy=(0, 0, 0)):
    return '<origin xyz="%s" rpy="%s"/>' % (v3(xyz), v3(rpy))


def inertial_xml(m, com, inertia, ind):
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    return (
        f"{ind}<inertial>\n"
        f"{ind}  {origin(com)}\n"
        f'{ind}  <mass value="{f(m)}"/>\n'
        f'{ind}  <inertia ixx="{f(ixx)}" ixy="{f(ixy)}" ixz="{f(ixz)}" iyy="{f(iyy)}" iyz="{f(iyz)}" izz="{f(izz)}"/>\n'
        f"{ind}</inertial>\n"
    )


def collision_xml(prims, ind):
    out = []
    for p in prims:
        if p[0] == "cyl":
            _, r, length, c, rpy = p
            geom = f'<cylinder radius="{f(r)}" length="{f(length)}"/>'
            o = origin(c, rpy)
        elif p[0] == "sph":
            _, r, c = p
            geom = f'<sphere radius="{f(r)}"/>'
            o = origin(c)
        else:
            _, size, c = p
            geom = f'<box size="{v3(size)}"/>'
            o = origin(c)
        out.append(f"{ind}<collision>\n{ind}  {o}\n{ind}  <geometry>{geom}</geometry>\n{ind}</collision>\n")
    return "".join(out)


def link_xml(name, inertial=None, collisions=(), comment=None):
    ind = "  "
    s = ""
    if comment:
        s += f"{ind}<!-- {comment} -->\n"
    if not inertial and not collisions:
        return s + f'{ind}<link name="{name}"/>\n'
    s += f'{ind}<link name="{name}">\n'
    if inertial:
        s += inertial_xml(*inertial, ind + "  ")
    s += collision_xml(collisions, ind + "  ")
    s += f"{ind}</link>\n"
    return s


def fixed_joint(name, parent, child, xyz, rpy=(0, 0, 0)):
    return (f'  <joint name="{name}" type="fixed">\n    {origin(xyz, rpy)}\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n  </joint>\n')


def panda_xml(prefix, hand, hand_comment):
    """Links {prefix}panda_link0..8, ft_sensor, hand, palm and their joints."""
    p = prefix
    s = ""
    s += link_xml(f"{p}panda_link0", LINK0_INERTIAL, COLLISIONS[0], f"{p}Franka Panda arm")
    for i in range(1, 8):
        (xyz, rpy) = JOINT_ORIGINS[i - 1]
        s += (f'  <joint name="{p}panda_joint{i}" type="revolute">\n'
              f"    {origin(xyz, rpy)}\n"
              f'    <parent link="{p}panda_link{i - 1}"/>\n    <child link="{p}panda_link{i}"/>\n'
              f'    <axis xyz="0 0 1"/>\n'
              f'    <limit lower="{f(Q_MIN[i - 1])}" upper="{f(Q_MAX[i - 1])}" velocity="{f(DQ_MAX[i - 1])}" '
              f'effort="{f(TAU_MAX[i - 1])}"/>\n'
              f"  </joint>\n")
        s += link_xml(f"{p}panda_link{i}", GAZ[i - 1], COLLISIONS[i])
    s += fixed_joint(f"{p}panda_joint8", f"{p}panda_link7", f"{p}panda_link8", (0, 0, FLANGE_Z))
    s += link_xml(f"{p}panda_link8", comment="flange (no mass)")
    s += fixed_joint(f"{p}ft_sensor_joint", f"{p}panda_link8", f"{p}ft_sensor", (0, 0, FT_HALF_THICK),
                     (0, 0, -PI / 4))
    s += link_xml(f"{p}ft_sensor",
                  (FT_MASS, (0, 0, 0), cyl_inertia(FT_MASS, FT_RADIUS, 2 * FT_HALF_THICK)),
                  [("cyl", FT_RADIUS, 2 * FT_HALF_THICK, (0, 0, 0), (0, 0, 0))],
                  "wrist F/T sensor (OnRobot HEX-E type); frame = measuring point; its mass is arm side")
    s += fixed_joint(f"{p}hand_joint", f"{p}ft_sensor", f"{p}hand", (0, 0, FT_HALF_THICK))
    s += link_xml(f"{p}hand", (hand.mass, hand.com, hand.inertia), [("box", hand.box_size, hand.box_center)],
                  hand_comment)
    s += fixed_joint(f"{p}palm_joint", f"{p}hand", f"{p}palm", hand.palm_xyz)
    s += link_xml(f"{p}palm", comment="palm centre: the common hand frame (z approach, x palm normal)")
    return s


def header(name, extra):
    return (f'<?xml version="1.0"?>\n<!-- GENERATED by tools/urdf/gen_urdf.py; edit the generator, not this file.\n'
            f"{extra}\n{HAND_FRAME_DOC}\n-->\n<robot name=\"{name}\">\n")


# --- Mountings -----------------------------------------------------------------------------------
# Each mounting is (xyz, rpy) of <side>_panda_link0 in the root (common) frame, for the LEFT arm;
# the right arm is its mirror image in the x-z plane (y -> -y, roll -> -roll, yaw -> -yaw).
# The numbers were chosen with an offline IK search (random mountings; per mounting a damped
# least-squares IK with null-space joint-limit avoidance for the working pose, then KDL's LMA from
# there to every workspace pose; maximise the smallest joint-limit distance). The result is
# checked by tests/rt/test_arm_model.cpp ArmConfig.*: every arm reaches the working pose and the
# demo workspace around it with at least 10 deg to every joint limit. The mountings date from the
# first (horizontal-approach) working pose; with today's pose (palms at (0.38, +-0.20, -0.35) m in
# the common frame, approach pitched 15 deg down, config/telemand.yaml `arms:`) the limiting
# joints are the wrist joints 5-7, which the base mounting hardly changes (a spin of link0 about
# its z only shifts q1; turning the hand about the flange axis only shifts q7).
def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def rot(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def rpy_of(R):
    """URDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2][0])))
    return (math.atan2(R[2][1], R[2][2]), pitch, math.atan2(R[1][0], R[0][0]))


def shoulder_mount(shoulder_xyz, tilt, yaw, spin):
    """Avatar arm: joint 2 (the Panda's 'shoulder', 0.333 m up link0's z) placed at shoulder_xyz;
    link0's z points outward (+y for the left arm), tilted down by `tilt`, turned about the vertical
    by `yaw`, and link0 spun about its own z by `spin`: R = Rz(yaw) Rx(-(pi/2 + tilt)) Rz(spin)."""
    R = matmul(matmul(rot("z", yaw), rot("x", -(PI / 2 + tilt))), rot("z", spin))
    z0 = (R[0][2], R[1][2], R[2][2])
    base = tuple(round(s - JOINT_ORIGINS[0][0][2] * z, 9) for s, z in zip(shoulder_xyz, z0))
    return (base, tuple(round(a, 9) for a in rpy_of(R)))


# Avatar: shoulders (joint 2) 0.72 m apart, the common frame midway between them; link0 z pointing
# outward, 40 deg down and 18 deg forward (a slight V), so the upper arms hang outward/down.
AVATAR_LEFT_MOUNT = shoulder_mount((0.0, 0.36, 0.0), 0.70, -0.32, -0.32)
# Operator station: bases outside, behind and above the operator's shoulders, link0 z pointing
# down and forward; the elbows stay ~0.5 m outside the operator's arms.
OPERATOR_LEFT_MOUNT = ((-0.15, 0.51, 0.37), (3.25, -0.47, 0.11))


def mirror(mount):
    (x, y, z), (r, p, yw) = mount
    return ((x, -y, z), (-r, p, -yw))


def avatar_xml():
    s = header("avatar",
               "  Avatar robot: anthropomorphic torso with two Franka Panda arms in a slight V.\n"
               "  avatar_torso origin = the avatar's common frame: midpoint between the shoulders,\n"
               "  x forward, y left, z up; the simulation places it 1.10 m above the floor.\n"
               "  Right hand Schunk SVH type (~1.3 kg), left hand Schunk SIH type (~0.7 kg); each hand's\n"
               "  collision box covers palm and fingers and reaches 4 cm (SVH) / 3.5 cm (SIH) below the\n"
               "  palm centre on the palm side, so in the working pose (palm down, approach pitched 15 deg\n"
               "  down; config/telemand.yaml arms:) the hand, not the wrist or forearm, is the lowest part\n"
               "  of each arm (tests/rt/test_arm_model.cpp, AvatarHandLowest.*).")
    torso_m = 25.0
    # Below and behind the shoulders, narrower than the arm bases so no arm link starts inside it.
    torso_box = (0.22, 0.30, 0.55)
    torso_c = (-0.22, 0.0, -0.30)
    s += link_xml("avatar_torso", (torso_m, torso_c, box_inertia(torso_m, *torso_box)),
                  [("box", torso_box, torso_c)], "torso (the common frame of the avatar side)")
    for side, hand, mount in (("left", SIH, AVATAR_LEFT_MOUNT), ("right", SVH, mirror(AVATAR_LEFT_MOUNT))):
        s += fixed_joint(f"{side}_panda_mount", "avatar_torso", f"{side}_panda_link0", *mount)
        s += panda_xml(f"{side}_", hand, f"{side} avatar hand ({hand.name}), beyond the sensor's measuring face")
    return s + "</robot>\n"


def operator_xml():
    s = header("operator_station",
               "  Operator station: two Franka Panda arms holding the seated operator's wrists from\n"
               "  outside. operator_station origin = the operator's common frame: midpoint between\n"
               "  the operator's shoulders, x forward, y left, z up. <side>_hand is the handle/glove\n"
               "  bracket strapped to the wrist; <side>_palm is the operator's palm centre.")
    # Cross beam above and behind the operator carrying both arm bases.
    frame_box = (0.08, 1.30, 0.08)
    frame_c = (-0.30, 0.0, 0.43)
    s += link_xml("operator_station", None, [("box", frame_box, frame_c)],
                  "station frame (the operator's common frame; fixed to the world)")
    for side in ("left", "right"):
        mount = OPERATOR_LEFT_MOUNT if side == "left" else mirror(OPERATOR_LEFT_MOUNT)
        s += fixed_joint(f"{side}_panda_mount", "operator_station", f"{side}_panda_link0", *mount)
        s += panda_xml(f"{side}_", operator_handle(side), f"{side} operator handle (wrist strap + glove bracket)")
    return s + "</robot>\n"


def panda_arm_xml():
    s = header("panda_arm", "  One Franka Panda arm with wrist F/T sensor and a Schunk SVH type hand;\n"
                            "  root panda_link0.")
    return s + panda_xml("", SVH, "hand (schunk_svh type), beyond the sensor's measuring face") + "</robot>\n"


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "config", "urdf")
    for name, text in (("panda_arm.urdf", panda_arm_xml()), ("avatar.urdf", avatar_xml()),
                       ("operator_station.urdf", operator_xml())):
        with open(os.path.join(out, name), "w") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
