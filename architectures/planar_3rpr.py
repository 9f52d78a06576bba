"""A planar 3-RPR manipulator: three legs of variable length from base joints to a triangular platform.

Base joint A_i on a circle of radius R at angle 2 pi i / 3; platform joint B_i on a circle of radius r
at the same angle in the platform frame; the platform centre is (x, y) and its orientation phi. Leg i
has length rho_i = |B_i - A_i|, the actuated coordinate, within [L, L + s].

The workspace is a disc of radius 40 for the centre (a workspace shape: a constraint on pose
parameters alone, inside the box x, y in [-40, 40]) and orientations phi in [-pi/6, pi/6].
Design parameters (R, r, L, s); lengths in mm, angles in radians.
"""
import sympy as sp

from generator import Architecture

R, r, L, s = sp.symbols("R r L s", positive=True)
x, y, phi = sp.symbols("x y phi", real=True)

constraints = {}
for i in range(3):
    angle = 2 * sp.pi * i / 3
    a = sp.Matrix([R * sp.cos(angle), R * sp.sin(angle)])
    b = sp.Matrix([r * sp.cos(angle + phi), r * sp.sin(angle + phi)])  # rotated by phi
    d = sp.Matrix([x, y]) + b - a
    rho = sp.sqrt(d.dot(d))
    constraints[f"leg{i}_min"] = rho >= L
    constraints[f"leg{i}_max"] = rho <= L + s
constraints["disc"] = x**2 + y**2 <= 40**2   # the workspace shape (pose parameters alone)
constraints["actuator"] = s <= L              # stroke within the retracted length (design alone)

architecture = Architecture(
    name="planar_3rpr",
    description="planar 3-RPR, centre in a disc of radius 40, orientation within +-30 degrees",
    design={R: (200, 300), r: (40, 100), L: (50, 200), s: (50, 200)},
    epsilon={R: 5, r: 5, L: 5, s: 5},
    pose={x: (-40, 40), y: (-40, 40), phi: (-sp.pi / 6, sp.pi / 6)},
    constraints=constraints,
    checkpoints=[{x: 28, y: 28, phi: sp.pi / 6}, {x: -28, y: 28, phi: -sp.pi / 6},
                 {x: -28, y: -28, phi: sp.pi / 6}, {x: 28, y: -28, phi: -sp.pi / 6}],
    units={"R": "mm", "r": "mm", "L": "mm", "s": "mm", "x": "mm", "y": "mm", "phi": "rad"},
)
