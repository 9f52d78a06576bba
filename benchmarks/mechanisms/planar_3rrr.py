"""A planar 3-RRR parallel robot with revolute actuators at the base.

Three legs join a fixed base to a triangular moving platform. Leg i (i = 0, 1, 2) has its actuated
revolute joint A_i on a circle of radius R = 200 mm (fixed: it sets the scale), at the angle
a_i = 90 + 120 i degrees; a proximal link of
length l1 from A_i to the elbow B_i (a passive revolute joint); a distal link of length l2 from B_i to
the platform joint C_i, on a circle of radius r about the platform centre (x, y), at the angle
a_i + phi:

    A_i = R (cos a_i, sin a_i),    C_i = (x, y) + r (cos(a_i + phi), sin(a_i + phi)).

Inverse kinematics of leg i, in the leg's own frame (origin A_i, first axis the inward radial
direction -(cos a_i, sin a_i), second axis 90 degrees counter-clockwise from it): C_i - A_i has the
coordinates

    u_i = R - r cos(phi) - (x cos a_i + y sin a_i),    v_i = x sin a_i - y cos a_i - r sin(phi),

its length is D_i = sqrt(u_i^2 + v_i^2) and its direction psi_i = atan2(v_i, u_i) (near 0 over the
workspace: the atan2 is far from its cut at +-pi). The elbow is on the counter-clockwise side of
A_i -> C_i (every leg in the same working mode), so the actuated angle, from the inward radial, is

    theta_i = psi_i + acos((D_i^2 + l1^2 - l2^2) / (2 l1 D_i))      (law of cosines at A_i)

and the passive angle at the elbow, between B_i -> A_i and B_i -> C_i, is

    gamma_i = acos((l1^2 + l2^2 - D_i^2) / (2 l1 l2))               (law of cosines at B_i).

Requirements over the whole workspace box (no check points): each actuated angle within its joint
limits, 10 <= theta_i <= 110 degrees; each elbow at least 20 degrees from folded or stretched,
20 <= gamma_i <= 160 degrees (away from the serial singularities). Where the leg cannot reach
(|cos| > 1), acos is undefined and the constraint counts as violated.

Design parameters (r, l1, l2) in mm; pose: the centre x, y in mm (a 40 x 40 mm square) and the
orientation phi in radians (+-10 degrees).
"""
import sympy as sp

from generator import Architecture

r, l1, l2 = sp.symbols("r l1 l2", positive=True)
R = 200                                           # the base radius (mm)
x, y, phi = sp.symbols("x y phi", real=True)

THETA_MIN, THETA_MAX = sp.rad(10), sp.rad(110)   # joint limits of the actuators
GAMMA_MIN = sp.rad(20)                            # elbow margin from the serial singularities

constraints = {}
for i in range(3):
    a = sp.pi / 2 + 2 * sp.pi * i / 3
    u = R - r * sp.cos(phi) - (x * sp.cos(a) + y * sp.sin(a))
    v = x * sp.sin(a) - y * sp.cos(a) - r * sp.sin(phi)
    d2 = u**2 + v**2
    theta = sp.atan2(v, u) + sp.acos((d2 + l1**2 - l2**2) / (2 * l1 * sp.sqrt(d2)))
    gamma = sp.acos((l1**2 + l2**2 - d2) / (2 * l1 * l2))
    constraints[f"theta{i}_min"] = theta >= THETA_MIN
    constraints[f"theta{i}_max"] = theta <= THETA_MAX
    constraints[f"elbow{i}_min"] = gamma >= GAMMA_MIN
    constraints[f"elbow{i}_max"] = gamma <= sp.pi - GAMMA_MIN

architecture = Architecture(
    name="planar_3rrr",
    description="planar 3-RRR, actuated base joints within 10-110 degrees, elbows 20 degrees from singular",
    design={r: (20, 100), l1: (50, 250), l2: (50, 250)},
    epsilon={r: 4, l1: 10, l2: 10},
    pose={x: (-20, 20), y: (-20, 20), phi: (-sp.rad(10), sp.rad(10))},
    constraints=constraints,
)
