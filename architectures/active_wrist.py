"""The 6-DOF "active wrist" of Hao & Merlet (2005), sections 2 and 9.

Six legs of fixed length l join the mobile platform (ball joints on a circle of radius r) to U-joints
that linear actuators move vertically on the base (attachment points on a circle of radius R). The
actuated coordinate rho_i of leg i is the height of its U-joint, within [0, s].

Design parameters P = (R, r, alpha, beta, l, s); pose parameters Q = (x, y, z_r, phi1, phi2, phi3), the
platform centre C = (x, y, z_n + z_r) and the rotation Rz(phi3) Ry(phi2) Rx(phi1). Angles in radians.

Accuracy (section 5): the actuators are rho_i, the pose error is measured in (x, y, z_r, phi1, phi2, phi3)
and J^-1 = d rho / d X is derived by the generator. `explicit_architecture()` is the same mechanism with
the explicit J^-1 of equation (12), whose rotation columns measure the orientation error as an angular
displacement (omega) instead of Euler-angle increments: d rho / d phi = J^-1_(12) W(phi) with omega = W phi'.

Table 1 of our copy of the paper is garbled: the ranges below are as section 9 and Table 1 read; the
epsilons (R 10, r 10, alpha 2.8 deg, beta 2.8 deg, l 100, s 100) are our best reading of its last row.
"""
import sympy as sp

from generator import Architecture

R, r, alpha, beta, l, s = sp.symbols("R r alpha beta l s", positive=True)
x, y, z_r, phi1, phi2, phi3 = sp.symbols("x y z_r phi1 phi2 phi3", real=True)


def rotation(phi1, phi2, phi3):
    """Rz(phi3) Ry(phi2) Rx(phi1)."""
    rx = sp.Matrix([[1, 0, 0], [0, sp.cos(phi1), -sp.sin(phi1)], [0, sp.sin(phi1), sp.cos(phi1)]])
    ry = sp.Matrix([[sp.cos(phi2), 0, sp.sin(phi2)], [0, 1, 0], [-sp.sin(phi2), 0, sp.cos(phi2)]])
    rz = sp.Matrix([[sp.cos(phi3), -sp.sin(phi3), 0], [sp.sin(phi3), sp.cos(phi3), 0], [0, 0, 1]])
    return rz * ry * rx


def base_angle(i):
    """theta_i: legs 2k and 2k+1 sit at 2*pi*k/3 -+ alpha."""
    k = i // 2
    return 2 * sp.pi * k / 3 - alpha if i % 2 == 0 else 2 * sp.pi * k / 3 + alpha


def platform_angle(i):
    """psi_i: 2*pi*k/3 - pi/3 + beta (i even), 2*pi*k/3 + pi/3 - beta (i odd)."""
    k = i // 2
    if i % 2 == 0:
        return 2 * sp.pi * k / 3 - sp.pi / 3 + beta
    return 2 * sp.pi * k / 3 + sp.pi / 3 - beta


# Nominal height, equation (2): z of C when every actuator is at mid-stroke s/2.
gamma = sp.pi / 3 - alpha - beta
z_n = s / 2 + sp.sqrt(l**2 - R**2 - r**2 + 2 * R * r * sp.cos(gamma))

rot = rotation(phi1, phi2, phi3)
centre = sp.Matrix([x, y, z_n + z_r])

rho = []       # actuated coordinates rho_i(P, Q), equation (8)
reach = []     # l^2 - d_x^2 - d_y^2: the leg can be assembled when >= 0
jinv_rows = []  # rows of equation (12): [AB / (u.AB), (AB x BC) / (u.AB)]
drawing_points = {}  # named points for `ivdesign report`
for i in range(6):
    a = sp.Matrix([R * sp.cos(base_angle(i)), R * sp.sin(base_angle(i)), 0])
    b = sp.Matrix([r * sp.cos(platform_angle(i)), r * sp.sin(platform_angle(i)), 0])
    d = centre + rot * b - a
    reach.append(l**2 - d[0] ** 2 - d[1] ** 2)
    rho.append(d[2] - sp.sqrt(reach[-1]))
    ab = sp.Matrix([d[0], d[1], sp.sqrt(reach[-1])])   # B_i - A_i, A_i at height rho_i
    bc = -(rot * b)                                      # C - B_i
    u_ab = ab[2]                                         # u = (0, 0, 1): u . AB
    jinv_rows.append([v / u_ab for v in list(ab) + list(ab.cross(bc))])
    # what `ivdesign report` draws: rail foot, U-joint (at height rho_i), rail top, ball joint
    drawing_points.update({f"A{i}": tuple(a), f"U{i}": (a[0], a[1], rho[i]), f"T{i}": (a[0], a[1], s),
                           f"B{i}": tuple(centre + rot * b)})
drawing_segments = ([(f"A{i}", f"T{i}") for i in range(6)] + [(f"U{i}", f"B{i}") for i in range(6)]
                    + [(f"A{i}", f"A{(i + 1) % 6}") for i in range(6)] + [(f"B{i}", f"B{(i + 1) % 6}") for i in range(6)])


def angular_velocity_matrix(phi1, phi2, phi3):
    """W(phi) with omega = W phi' for the rotation Rz(phi3) Ry(phi2) Rx(phi1) (omega in the base frame)."""
    rz = rotation(0, 0, phi3)
    ry = rotation(0, phi2, 0)
    ex, ey, ez = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0]), sp.Matrix([0, 0, 1])
    return sp.Matrix.hstack(rz * ry * ex, rz * ey, ez)

constraints = {}
for i in range(6):
    constraints[f"rho{i}_min"] = rho[i] >= 0            # equation (9): 0 <= rho_i
    constraints[f"rho{i}_max"] = rho[i] <= s            #               rho_i <= s
    constraints[f"leg{i}_assembly"] = reach[i] >= 0     # the square root of equation (8) is real

checkpoints = [
    {x: vx, y: vy, z_r: vz, phi1: -sp.pi / 9, phi2: -sp.pi / 9, phi3: -sp.pi / 6}
    for vx in (-100, 100) for vy in (-100, 100) for vz in (-500, 500)
]

# Default accuracy requirement: pose errors within DELTA_X (mm for x, y, z_r; rad for the angles) for
# actuator sensor errors within DELTA_RHO (mm). Chosen so that it binds inside the allowed box at the
# check points (point samples of the APB: some designs meet it, some do not; tests/test_accuracy.py).
DELTA_X = {x: 1, y: 1, z_r: 1, phi1: sp.Rational(1, 250), phi2: sp.Rational(1, 250), phi3: sp.Rational(1, 250)}
DELTA_RHO = sp.Rational(1, 10)

_common = dict(
    description="Hao & Merlet 2005: 6-DOF active wrist, vertical actuators (section 2, example of section 9)",
    design={
        R: (500, 550),
        r: (130, 180),
        alpha: (sp.rad(10), sp.rad(30)),
        beta: (sp.rad(10), sp.rad(30)),
        l: (500, 1200),
        s: (1400, 2200),
    },
    epsilon={R: 10, r: 10, alpha: sp.rad(sp.Rational(28, 10)), beta: sp.rad(sp.Rational(28, 10)),
             l: 100, s: 100},
    pose={
        x: (-100, 100),
        y: (-100, 100),
        z_r: (-500, 500),
        phi1: (-sp.pi / 9, sp.pi / 9),
        phi2: (-sp.pi / 9, sp.pi / 9),
        phi3: (-sp.pi / 6, sp.pi / 6),
    },
    constraints=constraints,
    checkpoints=checkpoints,
    actuators=rho,
    # `ivdesign select`: relaxable criteria (the conditioning of J^-1 is built in: actuators=)
    criteria={"cost": (l + s, "min"), "footprint": (R, "min")},
    drawing={"points": drawing_points, "segments": drawing_segments},
    # shown beside values (nothing is converted): lengths in mm, angles in rad, as the paper's section 9
    units={"R": "mm", "r": "mm", "alpha": "rad", "beta": "rad", "l": "mm", "s": "mm",
           "x": "mm", "y": "mm", "z_r": "mm", "phi1": "rad", "phi2": "rad", "phi3": "rad",
           "cost": "mm", "footprint": "mm"},
    # `ivdesign solve --require workspace,accuracy`: accuracy and singularity are built in (actuators=)
    requirements={
        "workspace": list(constraints),
        "strokes": [n for n in constraints if n.startswith("rho")],
        "assembly": [n for n in constraints if n.endswith("_assembly")],
    },
)

architecture = Architecture(
    name="active_wrist",
    error_coordinates=[x, y, z_r, phi1, phi2, phi3],
    accuracy={"delta_x": DELTA_X, "delta_rho": DELTA_RHO},
    **_common,
)


def explicit_architecture():
    """The same wrist with the explicit J^-1 of equation (12): columns x, y, z (as z_r), then the angular
    displacement about the base axes (theta_x, theta_y, theta_z, in rad)."""
    return Architecture(
        name="active_wrist_explicit",
        error_coordinates=["x", "y", "z_r", "theta_x", "theta_y", "theta_z"],
        inverse_jacobian=jinv_rows,
        accuracy={"delta_x": list(DELTA_X.values()), "delta_rho": DELTA_RHO},
        **dict(_common, units={**_common["units"], "theta_x": "rad", "theta_y": "rad", "theta_z": "rad"}),
    )
