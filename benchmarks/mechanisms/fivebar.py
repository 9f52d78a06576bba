"""A planar five-bar (2-RRRRR) with joint limits: two actuated revolute joints on the base drive two
proximal links; two distal links join them at the end effector.

Frame: the base line is the x axis; the actuated joints are at A1 = (-d/2, 0) and A2 = (d/2, 0); the
end effector P = (x, y) is above the base (y > 0). Both proximal links have length l1 (A_k to the
elbow B_k), both distal links length l2 (B_k to P). The working mode has both elbows outwards: the
left elbow on the counter-clockwise side of A1 -> P, the right one on the clockwise side of A2 -> P.
With D_k = |P - A_k|, the actuated angles, measured from the x axis, are

    theta1 = atan2(y, x + d/2) + acos((D_1^2 + l1^2 - l2^2) / (2 l1 D_1)),
    theta2 = atan2(y, x - d/2) - acos((D_2^2 + l1^2 - l2^2) / (2 l1 D_2)),

(y > 0 keeps both atan2 in (0, pi), away from their cut) and the passive angle gamma_k at the elbow
B_k, between the two links, has cos gamma_k = (l1^2 + l2^2 - D_k^2) / (2 l1 l2).

Requirements over the whole workspace box (no check points):
- joint limits of the actuators: each proximal link stays above the base line and at least 15
  degrees from pointing at the other actuator, 15 <= theta1 <= 180 and 15 <= 180 - theta2 <= 180
  degrees (acos undefined, a leg that cannot reach P, counts as violated);
- each elbow at least 20 degrees from folded or stretched (the serial singularities), written
  without acos: cos(160 deg) <= cos gamma_k <= cos(20 deg).

Design parameters (d, l1, l2) in mm; pose: the end effector x, y in mm (a 120 x 80 mm rectangle).
"""
import sympy as sp

from generator import Architecture

d, l1, l2 = sp.symbols("d l1 l2", positive=True)
x, y = sp.symbols("x y", real=True)

THETA_MIN, THETA_MAX = sp.rad(15), sp.pi      # actuator limits (theta1, and 180 deg - theta2)
COS_GAMMA = sp.cos(sp.rad(20))                 # elbow margin

constraints = {}
for k, (ax, sign) in enumerate(((-d / 2, 1), (d / 2, -1)), start=1):
    dx = x - ax
    d2 = dx**2 + y**2
    theta = sp.atan2(y, dx) + sign * sp.acos((d2 + l1**2 - l2**2) / (2 * l1 * sp.sqrt(d2)))
    angle = theta if k == 1 else sp.pi - theta   # the right arm's angle, mirrored
    cos_gamma = (l1**2 + l2**2 - d2) / (2 * l1 * l2)
    constraints[f"theta{k}_min"] = angle >= THETA_MIN
    constraints[f"theta{k}_max"] = angle <= THETA_MAX
    constraints[f"elbow{k}_folded"] = cos_gamma <= COS_GAMMA
    constraints[f"elbow{k}_stretched"] = cos_gamma >= -COS_GAMMA

architecture = Architecture(
    name="fivebar",
    description="planar five-bar, elbows out, actuators within 15-180 degrees, elbows 20 degrees from singular",
    design={d: (20, 120), l1: (60, 160), l2: (80, 220)},
    epsilon={d: 2.5, l1: 2.5, l2: 3.5},
    pose={x: (-60, 60), y: (80, 160)},
    constraints=constraints,
)
