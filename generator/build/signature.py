"""Signatures: hashes of exactly what shapes a module's C, computed from the architecture without
generating anything (as FFCx's signatures do), so that a module is found again after an edit that
changes only numbers (ranges, epsilon, workspace, check points, accuracy bounds, criteria, drawings).

What shapes the C: the code that writes it (the generator's sources, the templates, the fixed C), the
architecture's name, its parameters (names, order, sympy assumptions), its constraints (name, relation,
normal form), its own forms, its actuators, error coordinates and explicit J^-1, and the form asked
for. A rewritten form whose equivalence was decided at sampled points only (forms.equivalence) also
depends on the ranges: such a module's record says so, and its ranges are then part of its key
(`ranges_key`).
"""
from __future__ import annotations

import hashlib
import json

import sympy

from .. import __version__
from .cache import generator_digest


def _hash(parts) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def _parameters(arch) -> list:
    return [[sympy.srepr(s) for s in arch.design_symbols], [sympy.srepr(s) for s in arch.pose_symbols]]


def jinv_key(arch) -> str | None:
    """What shapes J^-1's translation units (render.accuracy_units); None without them."""
    if not arch.has_accuracy:
        return None
    explicit = arch.explicit_inverse_jacobian
    return _hash({
        "ivdesign": __version__, "generator": generator_digest(), "name": arch.name,
        "parameters": _parameters(arch), "actuators": [sympy.srepr(a) for a in arch.actuators],
        "error_coordinates": list(arch.error_coordinates),
        "explicit": None if explicit is None else sympy.srepr(explicit)})


def shape_key(arch, form: str) -> str:
    """What shapes a module of `arch` in `form`, the ranges aside."""
    return _hash({
        "ivdesign": __version__, "generator": generator_digest(), "name": arch.name, "form": form,
        "parameters": _parameters(arch),
        "constraints": [[c.name, c.text, sympy.srepr(c.g), c.strict, c.kind] for c in arch.constraints],
        "forms": {c: {f: sympy.srepr(g) for f, g in fs.items()} for c, fs in sorted(arch.forms.items())},
        "jinv": jinv_key(arch)})


def candidates_key(arch, candidates: list[str]) -> str:
    """What shapes the tapes of --form best's candidates (best_form.py): the code that writes them, the
    parameters, the constraints, the file's forms; not the ranges."""
    return _hash({"ivdesign": __version__, "generator": generator_digest(), "candidates": candidates,
                  "parameters": _parameters(arch), "constraints": [sympy.srepr(c.g) for c in arch.constraints],
                  "forms": {c: {f: sympy.srepr(g) for f, g in fs.items()} for c, fs in sorted(arch.forms.items())}})


def ranges_key(description) -> str:
    """The ranges of a description (description.Description), for modules whose C depends on them."""
    return _hash([[r.name, r.lo, r.hi] for r in description.design + description.pose])
