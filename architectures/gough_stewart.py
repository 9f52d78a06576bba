"""A Gough-Stewart platform: six prismatic legs of variable length between a base and a platform.

Leg i joins base point A_i (circle of radius R) to platform point B_i (circle of radius r); its length
rho_i = |B_i - A_i| is the actuated coordinate, within [L, L + s] (shortest length L, stroke s).
Attachment points in pairs about three lines 120 degrees apart, as in the active wrist: base angles
2 pi k / 3 -+ alpha, platform angles 2 pi k / 3 -+ (pi/3 - beta), k = i // 2.

Design parameters (R, r, alpha, beta, L, s); pose (x, y, z, phi1, phi2, phi3): the platform centre
C = (x, y, z) and the rotation Rz(phi3) Ry(phi2) Rx(phi1). Lengths in mm, angles in radians.
"""
import sympy as sp

from generator import Architecture

R, r, alpha, beta, L, s = sp.symbols("R r alpha beta L s", positive=True)
x, y, z, phi1, phi2, phi3 = sp.symbols("x y z phi1 phi2 phi3", real=True)


def rotation(a, b, c):
    """Rz(c) Ry(b) Rx(a)."""
    rx = sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])
    ry = sp.Matrix([[sp.cos(b), 0, sp.sin(b)], [0, 1, 0], [-sp.sin(b), 0, sp.cos(b)]])
    rz = sp.Matrix([[sp.cos(c), -sp.sin(c), 0], [sp.sin(c), sp.cos(c), 0], [0, 0, 1]])
    return rz * ry * rx


rot = rotation(phi1, phi2, phi3)
centre = sp.Matrix([x, y, z])
constraints = {}
for i in range(6):
    k, sign = i // 2, (-1 if i % 2 == 0 else 1)
    theta = 2 * sp.pi * k / 3 + sign * alpha
    psi = 2 * sp.pi * k / 3 + sign * (sp.pi / 3 - beta)
    a = sp.Matrix([R * sp.cos(theta), R * sp.sin(theta), 0])
    b = sp.Matrix([r * sp.cos(psi), r * sp.sin(psi), 0])
    d = centre + rot * b - a
    rho = sp.sqrt(d.dot(d))
    constraints[f"leg{i}_min"] = rho >= L
    constraints[f"leg{i}_max"] = rho <= L + s
# A linear actuator's stroke cannot exceed its retracted length (a constraint on design parameters alone).
constraints["actuator"] = s <= L

deg = sp.pi / 180
architecture = Architecture(
    name="gough_stewart",
    description="Gough-Stewart platform with prismatic legs of length in [L, L + s]",
    design={R: (200, 300), r: (100, 150), alpha: (5 * deg, 25 * deg), beta: (5 * deg, 25 * deg),
            L: (350, 450), s: (100, 250)},
    epsilon={R: 10, r: 10, alpha: 2 * deg, beta: 2 * deg, L: 10, s: 10},
    pose={x: (-25, 25), y: (-25, 25), z: (450, 550),
          phi1: (-10 * deg, 10 * deg), phi2: (-10 * deg, 10 * deg), phi3: (-10 * deg, 10 * deg)},
    constraints=constraints,
    checkpoints=[{x: vx, y: vy, z: vz, phi1: -10 * deg, phi2: -10 * deg, phi3: -10 * deg}
                 for vx in (-25, 25) for vy in (-25, 25) for vz in (450, 550)],
    units={"R": "mm", "r": "mm", "alpha": "rad", "beta": "rad", "L": "mm", "s": "mm",
           "x": "mm", "y": "mm", "z": "mm", "phi1": "rad", "phi2": "rad", "phi3": "rad"},
)
