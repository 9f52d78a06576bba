"""A planar 3-RPR parallel robot on its whole workspace box: three legs of variable length, each with
a passive revolute joint on the base, an actuated prismatic joint and a passive revolute joint on
the platform.

Base joint A_i on a circle of radius R at the angle a_i = 90 + 120 i degrees (i = 0, 1, 2); platform
joint B_i on a circle of radius r about the platform centre (x, y), at the angle a_i + phi:

    A_i = R (cos a_i, sin a_i),    B_i = (x, y) + r (cos(a_i + phi), sin(a_i + phi)).

The actuated coordinate is the leg length rho_i = |B_i - A_i|. Each linear actuator has a retracted
length rho_min (a design parameter) and a fixed stroke ratio: its extended length is
rho_max = 9/5 rho_min (a stroke of 80% of the retracted length).

Requirements over the whole workspace box, x, y in [-25, 25] mm and phi in [-15, 15] degrees:
rho_min <= rho_i <= 9/5 rho_min for every leg. Four check points, corners of the box, serve the quick
pose sets (`--poses points`, `segments`); `--poses box` requires the whole box.

Design parameters (R, r, rho_min) in mm; pose: the centre x, y in mm and the orientation phi in
radians.
"""
import sympy as sp

from generator import Architecture

R, r, rho_min = sp.symbols("R r rho_min", positive=True)
x, y, phi = sp.symbols("x y phi", real=True)

RATIO = sp.Rational(9, 5)   # rho_max / rho_min, the actuator's stroke ratio

constraints = {}
for i in range(3):
    a = sp.pi / 2 + 2 * sp.pi * i / 3
    dx = x + r * sp.cos(a + phi) - R * sp.cos(a)
    dy = y + r * sp.sin(a + phi) - R * sp.sin(a)
    rho = sp.sqrt(dx**2 + dy**2)
    constraints[f"leg{i}_min"] = rho >= rho_min
    constraints[f"leg{i}_max"] = rho <= RATIO * rho_min

PHI = sp.rad(15)
architecture = Architecture(
    name="rpr3_box",
    description="planar 3-RPR, legs within [rho_min, 9/5 rho_min] over the whole workspace box",
    design={R: (180, 260), r: (20, 60), rho_min: (80, 180)},
    epsilon={R: 2, r: 1, rho_min: 2.5},
    pose={x: (-25, 25), y: (-25, 25), phi: (-PHI, PHI)},
    constraints=constraints,
    checkpoints={"right_top": {x: 25, y: 25, phi: PHI}, "left_top": {x: -25, y: 25, phi: -PHI},
                 "left_bottom": {x: -25, y: -25, phi: PHI}, "right_bottom": {x: 25, y: -25, phi: -PHI}},
)
