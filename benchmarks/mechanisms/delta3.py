"""A 3-DOF Delta robot (Clavel) with revolute actuators: three arms, each an actuated upper arm and
a parallelogram lower arm, carry a platform that translates without rotating.

Frame: origin at the centre of the base, z up; the platform centre (x, y, z) is below the base (z < 0).
Arm i (i = 0, 1, 2) lies in the vertical plane at the angle f_i = 120 i degrees about z. In the arm's
own frame (its first axis the radial direction (cos f_i, sin f_i, 0)) the platform centre is at

    x_i = x cos f_i + y sin f_i,    y_i = -x sin f_i + y cos f_i,    z.

The actuated revolute joint (axis horizontal, perpendicular to the arm's plane) is at distance R from
the centre: S_i = (R, 0, 0). The upper arm of length la turns by theta_i, measured downwards from the
horizontal outward direction: its elbow is E_i = (R + la cos theta_i, 0, -la sin theta_i). The lower
arm (a parallelogram of length lb) joins E_i to the platform joint P_i = (x_i + r, y_i, z), r the
platform radius. With u_i = x_i + r - R, |P_i - E_i| = lb reads

    -2 la u_i cos theta_i + 2 la z sin theta_i = lb^2 - la^2 - u_i^2 - y_i^2 - z^2,

and the elbow-out solution (the elbow outside the line S_i P_i) is

    theta_i = atan2(z, -u_i) + acos((lb^2 - la^2 - u_i^2 - y_i^2 - z^2) / (2 la sqrt(u_i^2 + z^2))).

(atan2(z, -u_i) has its cut where z = 0; z < 0 over the whole workspace.)

Requirements over the whole workspace box (no check points): the arm can be assembled (acos defined)
and each actuated angle stays within its limits, -30 <= theta_i <= 80 degrees.

Design parameters (R, r, la, lb) in mm; pose: the platform centre x, y, z in mm (a box 200 x 200 mm
wide, 150 mm high, 300 to 450 mm below the base).
"""
import sympy as sp

from generator import Architecture

R, r, la, lb = sp.symbols("R r la lb", positive=True)
x, y, z = sp.symbols("x y z", real=True)

THETA_MIN, THETA_MAX = -sp.rad(30), sp.rad(80)   # actuator limits, downwards from the horizontal

constraints = {}
for i in range(3):
    f = 2 * sp.pi * i / 3
    xi = x * sp.cos(f) + y * sp.sin(f)
    yi = -x * sp.sin(f) + y * sp.cos(f)
    u = xi + r - R
    theta = sp.atan2(z, -u) + sp.acos((lb**2 - la**2 - u**2 - yi**2 - z**2) / (2 * la * sp.sqrt(u**2 + z**2)))
    constraints[f"theta{i}_min"] = theta >= THETA_MIN
    constraints[f"theta{i}_max"] = theta <= THETA_MAX

architecture = Architecture(
    name="delta3",
    description="3-DOF Delta robot, actuated angles within -30..80 degrees over a 200 x 200 x 150 mm box",
    design={R: (100, 250), r: (30, 80), la: (150, 300), lb: (300, 500)},
    epsilon={R: 10, r: 4, la: 10, lb: 15},
    pose={x: (-100, 100), y: (-100, 100), z: (-450, -300)},
    constraints=constraints,
)
