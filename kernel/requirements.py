"""Requirements: what a design must meet, chosen with `ivdesign solve --require NAME[@POSES],...`.

A requirement is a named group of constraints from the architecture file (`requirements=`; without it
every constraint is "workspace"), a single constraint by its name, or one of the tests built into modules with an inverse Jacobian:
"accuracy" (the pose error stays under DeltaX for every sensor error under Delta rho^m; `--accuracy-test
certified`, the default, proves the requirement itself, `paper` is the paper's F_a of section 5) and
"singularity" (J^-1 regular at every pose: no singularity in the workspace).

`@points` restricts a requirement to the check points inside a run on segments or on the box (the
paper checks accuracy at the check points and the workspace on the segments): the check points are
pose pieces of those sets, and the requirement's bits are set on their pairs only.

The built-in tests ride in one extra mask word after the constraints' words (bit 0 accuracy, bit 1
singularity); the compiled module's constraint evaluation reads only the constraints' words.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SolveError

BUILT_IN = {"accuracy": 0, "singularity": 1}
ACCURACY_TESTS = ("certified", "paper")


@dataclass(frozen=True)
class Requirement:
    name: str
    constraints: tuple[int, ...]     # constraint indices (empty for a built-in test)
    test: str | None                 # "accuracy" or "singularity" for a built-in test
    poses: str | None                # None: the run's pose set; "points": its check points only

    @property
    def label(self) -> str:
        return self.name + (f"@{self.poses}" if self.poses else "")


def groups(meta: dict) -> dict[str, list[str]]:
    """The named constraint groups of a module, and the built-in tests it offers (as empty lists)."""
    out = dict(meta.get("requirements") or {"workspace": [c["name"] for c in meta["constraints"]]})
    for c in meta["constraints"]:  # each constraint is also a requirement of its own
        out.setdefault(c["name"], [c["name"]])
    if "accuracy" in meta:
        out.update({name: [] for name in BUILT_IN})
    return out


def parse(spec: str | None, meta: dict, run_poses: str) -> list[Requirement]:
    """`--require` text -> requirements (default: every constraint, on the run's pose set)."""
    available = groups(meta)
    index = {c["name"]: j for j, c in enumerate(meta["constraints"])}
    if spec is None:
        return [Requirement("all constraints", tuple(range(len(index))), None, None)]
    out: list[Requirement] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            raise SolveError(f"--require {spec!r}: an empty requirement name")
        name, _, poses = part.partition("@")
        if name not in available:
            raise SolveError(f"--require: '{meta['name']}' has no requirement {name!r} (it has: "
                             f"{', '.join(available)}{'' if 'accuracy' in meta else '; accuracy and singularity need actuators= in the architecture file'})")
        if poses and poses != run_poses and poses != "points":
            raise SolveError(f"--require {part}: a requirement can use the run's pose set ({run_poses}) or "
                             f"its check points (@points), not {poses!r}")
        if poses == run_poses:
            poses = ""
        if poses == "points" and not meta.get("checkpoints"):
            raise SolveError(f"--require {part}: '{meta['name']}' declares no check points")
        test = name if name in BUILT_IN else None
        members = tuple(index[c] for c in available[name])
        if any(r.name == name for r in out):
            raise SolveError(f"--require: {name!r} is given twice")
        out.append(Requirement(name, members, test, poses or None))
    return out


def describe(reqs: list[Requirement]) -> list[str]:
    return [r.label for r in reqs]


@dataclass
class Masks:
    """The solver's masks for a set of requirements: per initial piece kind (point piece or not), the
    bits of constraints by kind, and of the built-in tests."""

    words: int            # constraint words
    design: np.ndarray    # (words + 1,) design-only constraints (never restricted to points)
    pose: np.ndarray      # pose-only constraints (the workspace shape)
    pair_any: np.ndarray  # bits of pairs on ordinary pieces
    pair_point: np.ndarray  # bits of pairs on check-point pieces
    tests: tuple[str, ...]  # the built-in tests in play


def masks(reqs: list[Requirement], meta: dict, words: int) -> Masks:
    kinds = [c["kind"] for c in meta["constraints"]]
    total = words + 1
    design, pose, anywhere, points = (np.zeros(total, dtype=np.uint64) for _ in range(4))
    tests = []
    for r in reqs:
        if r.test is not None:
            bit = np.uint64(1) << np.uint64(BUILT_IN[r.test])
            (points if r.poses == "points" else anywhere)[words] |= bit
            tests.append(r.test)
            continue
        for j in r.constraints:
            b = np.uint64(1) << np.uint64(j % 64)
            if kinds[j] == "design":
                design[j // 64] |= b
            elif kinds[j] == "pose":
                pose[j // 64] |= b
            else:
                (points if r.poses == "points" else anywhere)[j // 64] |= b
    return Masks(words, design, pose, anywhere, anywhere | points, tuple(sorted(set(tests))))
