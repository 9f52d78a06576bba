"""The numbers of an architecture that no generated C reads: the allowed box and epsilon, the workspace,
the check points, the default accuracy bounds and the requirement groups (no sympy); and the units the
file declares, shown beside values (they pose no other problem: `same_problem` ignores them).

They live beside a compiled module, in this typed description, not inside it: editing a range, an
epsilon or a check point does not change the module's key, so nothing is compiled again (the key covers
exactly what shapes the C, as FFCx's signatures do). A module's `meta` is its own (what the C says
about itself: names, constraints, form) merged with the description it is used with.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass

from ..errors import BuildError


@dataclass(frozen=True)
class Range:
    """A design parameter's allowed range (rounded inward) and epsilon, or a pose parameter's workspace
    range (rounded outward; epsilon None)."""

    name: str
    lo: float
    hi: float
    epsilon: float | None = None


@dataclass(frozen=True)
class Point:
    """A check point: the enclosures of its pose values, in the order of the pose parameters."""

    name: str
    lo: tuple[float, ...]
    hi: tuple[float, ...]


@dataclass(frozen=True)
class Bound:
    """An accuracy bound: its exact value (as text) and its double enclosure."""

    value: str
    lo: float
    hi: float
    name: str | None = None   # the error coordinate, for DeltaX


@dataclass(frozen=True)
class Description:
    name: str
    design: tuple[Range, ...]
    pose: tuple[Range, ...]
    checkpoints: tuple[Point, ...] = ()
    delta_x: tuple[Bound, ...] | None = None
    delta_rho: tuple[Bound, ...] | None = None
    requirements: dict | None = None
    source_sha256: str | None = None
    shape_key: str | None = None    # what shaped the module it is used with (signature.shape_key), when known
    units: dict | None = None       # {parameter or criterion name: unit text} (Architecture.units); None: none

    def same_problem(self, other: "Description") -> bool:
        """Whether two descriptions pose the same problem to the same module: equal but for the file they
        came from and the units (an edit of a criterion, a drawing, a unit or a comment changes the file,
        not the problem)."""
        strip = (lambda d: dataclasses.replace(d, source_sha256=None, units=None))
        return (self.shape_key is not None and self.shape_key == other.shape_key
                and strip(self).to_json() == strip(other).to_json())

    def meta(self, shape: dict) -> dict:
        """A module's meta: its own (`shape`, from the C) with these numbers."""
        meta = dict(shape)
        meta["source_sha256"] = self.source_sha256
        meta["design"] = [{"name": r.name, "lo": r.lo, "hi": r.hi, "epsilon": r.epsilon} for r in self.design]
        meta["pose"] = [{"name": r.name, "lo": r.lo, "hi": r.hi} for r in self.pose]
        meta["checkpoints"] = [{"name": c.name, "lo": list(c.lo), "hi": list(c.hi)} for c in self.checkpoints]
        if "accuracy" in shape:
            bounds = (lambda bs: None if bs is None else [{k: v for k, v in asdict(b).items() if v is not None}
                                                          for b in bs])
            meta["accuracy"] = dict(shape["accuracy"], delta_x=bounds(self.delta_x), delta_rho=bounds(self.delta_rho))
        if self.requirements is not None:
            meta["requirements"] = self.requirements
        if self.units:
            meta["units"] = dict(self.units)
        return meta

    def check(self, shape: dict) -> None:
        """BuildError unless the description fits the module (same parameters, in the same order)."""
        names = ([p["name"] for p in shape["design"]], [p["name"] for p in shape["pose"]])
        if names != ([r.name for r in self.design], [r.name for r in self.pose]):
            raise BuildError(f"the description of '{self.name}' does not fit the module '{shape['name']}' "
                             "(other parameters)")

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @staticmethod
    def from_json(text: str) -> "Description":
        try:
            d = json.loads(text)
            return Description(
                name=d["name"], design=tuple(Range(**r) for r in d["design"]),
                pose=tuple(Range(**r) for r in d["pose"]),
                checkpoints=tuple(Point(c["name"], tuple(c["lo"]), tuple(c["hi"])) for c in d["checkpoints"]),
                delta_x=None if d["delta_x"] is None else tuple(Bound(**b) for b in d["delta_x"]),
                delta_rho=None if d["delta_rho"] is None else tuple(Bound(**b) for b in d["delta_rho"]),
                requirements=d["requirements"], source_sha256=d["source_sha256"], shape_key=d.get("shape_key"),
                units=d.get("units"))
        except (ValueError, KeyError, TypeError) as exc:
            raise BuildError(f"not an ivdesign description ({type(exc).__name__}: {exc})") from None


def describe(arch) -> Description:
    """The description of an Architecture (the numbers its module does not hold)."""
    acc = arch.accuracy
    return Description(
        name=arch.name,
        design=tuple(Range(p.name, p.lo, p.hi, p.epsilon) for p in arch.design),
        pose=tuple(Range(p.name, p.lo, p.hi) for p in arch.pose),
        checkpoints=tuple(Point(c.name, tuple(c.lo), tuple(c.hi)) for c in arch.checkpoints),
        delta_x=None if acc is None else tuple(Bound(str(v), b[0], b[1], c) for c, v, b in zip(
            arch.error_coordinates, acc.delta_x, acc.delta_x_bounds)),
        delta_rho=None if acc is None else tuple(Bound(str(v), b[0], b[1]) for v, b in zip(
            acc.delta_rho, acc.delta_rho_bounds)),
        requirements=arch.requirements,
        source_sha256=arch.source_sha256,
        units=dict(arch.units) or None)
