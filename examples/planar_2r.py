"""A planar 2R arm, shoulder at the origin: which link lengths l1, l2 (metres) reach every point of a
rectangle with the elbow bent by at least 10 degrees, the arm no longer than 1 m?"""
import sympy as sp

from generator import Architecture

l1, l2 = sp.symbols("l1 l2", positive=True)   # design parameters
x, y = sp.symbols("x y", real=True)           # pose parameters: the hand's position

d2 = x**2 + y**2                                # squared distance shoulder-hand
cos_elbow = (d2 - l1**2 - l2**2) / (2 * l1 * l2)  # cosine of the elbow angle

architecture = Architecture(
    name="planar_2r",
    description="planar 2R arm reaching a rectangle",
    design={l1: (0.1, 0.8), l2: (0.1, 0.8)},
    epsilon={l1: 0.01, l2: 0.01},
    pose={x: (0.3, 0.6), y: (-0.2, 0.2)},
    constraints={
        "outer_reach": d2 <= (l1 + l2)**2,
        "inner_reach": (l1 - l2)**2 <= d2,
        "elbow_bent": cos_elbow <= sp.cos(sp.rad(10)),
        "length": l1 + l2 <= 1,
    },
    checkpoints={"near_low": {x: 0.3, y: -0.2}, "near_high": {x: 0.3, y: 0.2},
                 "far_low": {x: 0.6, y: -0.2}, "far_high": {x: 0.6, y: 0.2}},
    criteria={"total_length": (l1 + l2, "min"),
              "dexterity": (l1 * l2 * sp.sqrt(1 - cos_elbow**2), "max")},
    units={"l1": "m", "l2": "m", "x": "m", "y": "m", "total_length": "m", "dexterity": "m^2"},
)
