"""The `Architecture` a user writes in a sympy file, validated on construction.

An architecture is the paper's triple (P, Q, T): design parameters with their allowed box (APB) and
epsilon, pose parameters with their workspace box, and constraints T(P, Q) <= 0; optionally the
actuated coordinates rho(P, Q), the pose coordinates X the pose error is measured in, an explicit inverse
Jacobian and default accuracy settings (section 5). Everything is checked here, before any code is
generated; each problem raises an `ArchitectureError` naming the item.
"""
from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from typing import Any, Mapping

import sympy
from sympy.core.relational import Relational

from ..errors import ArchitectureError
from .constants import NotAConstantError, enclose
from .expressions import NOT_SMOOTH, exact_numbers, find_unsupported

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
_KIND_DESIGN, _KIND_POSE, _KIND_MIXED = "design", "pose", "mixed"


@dataclass(frozen=True)
class Parameter:
    """One design or pose parameter and its range.

    `lo`, `hi` are doubles: rounded inward for design ranges (no design outside the allowed box is
    ever examined) and outward for pose ranges (the box always covers the exact workspace).
    """

    symbol: sympy.Symbol
    kind: str
    exact_lo: sympy.Expr
    exact_hi: sympy.Expr
    lo: float
    hi: float
    epsilon: float | None = None

    @property
    def name(self) -> str:
        return self.symbol.name


@dataclass(frozen=True)
class Constraint:
    """A compulsory constraint in the normal form g <= 0 (g < 0 when `strict`).

    `kind` says which parameters g depends on: "design", "pose" (a workspace shape) or "mixed".
    """

    name: str
    source: Any
    g: sympy.Expr
    strict: bool
    kind: str

    @property
    def text(self) -> str:
        return str(self.source)


@dataclass(frozen=True)
class AccuracyDefaults:
    """Default accuracy requirement: the pose error bound DeltaX_k per error coordinate and the actuator
    error bound Delta rho^m_i per actuator, each exact and as its outward-rounded double enclosure."""

    delta_x: tuple[sympy.Expr, ...]
    delta_rho: tuple[sympy.Expr, ...]
    delta_x_bounds: tuple[tuple[float, float], ...]
    delta_rho_bounds: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Checkpoint:
    """A named pose: exact values and their double enclosures, in the order of the pose parameters."""

    name: str
    exact: tuple[sympy.Expr, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]


class Architecture:
    """A mechanism to design: build one at module level of an architecture file.

    >>> R, r = sympy.symbols("R r"); x = sympy.Symbol("x")
    >>> Architecture(name="toy", design={R: (1, 2), r: (0, 1)}, epsilon={R: 0.1, r: 0.1},
    ...              pose={x: (-1, 1)}, constraints={"reach": x**2 + r <= R})
    Architecture('toy', design=[R, r], pose=[x], constraints=['reach'])
    """

    def __init__(self, *, name: str, design: Mapping, epsilon: Mapping, pose: Mapping,
                 constraints: Mapping, checkpoints=None, forms: Mapping | None = None,
                 description: str = "", actuators=None, error_coordinates=None,
                 inverse_jacobian=None, accuracy: Mapping | None = None, requirements: Mapping | None = None,
                 criteria: Mapping | None = None, drawing: Mapping | None = None, units: Mapping | None = None):
        self.name = _check_name(name)
        self.description = str(description)
        self.design = _parameters(design, _KIND_DESIGN)
        self.pose = _parameters(pose, _KIND_POSE, allow_empty=True)
        self._check_disjoint()
        self.design = _with_epsilon(self.design, epsilon)
        self.constraints = _constraints(constraints, self.design, self.pose)
        self.checkpoints = _checkpoints(checkpoints, self.pose)
        self.forms = _forms(forms, self.constraints, self.design, self.pose)
        self.actuators = _actuators(actuators, self.design, self.pose)
        self.explicit_inverse_jacobian = _explicit_matrix(inverse_jacobian, self.design, self.pose)
        self.error_coordinates, self.error_symbols = _error_coordinates(
            error_coordinates, self.pose, bool(self.actuators), self.explicit_inverse_jacobian is not None,
            self.design)
        self.n_actuators = _check_jacobian_shape(self.actuators, self.error_symbols, self.explicit_inverse_jacobian)
        self._inverse_jacobian: sympy.Matrix | None = None  # derived when asked for (analysis.inverse_jacobian)
        self.accuracy = _accuracy(accuracy, self.n_actuators, self.error_coordinates)
        self.requirements = _requirements(requirements, self.constraints)
        self.criteria = _criteria(criteria, self.design, self.pose, self.checkpoints)
        labels = [n for n, sym in zip(self.error_coordinates, self.error_symbols) if sym is None]
        for c in self.criteria:
            if c.name in labels:
                raise ArchitectureError(f"'{c.name}' is also the name of a criterion: name the coordinate otherwise",
                                        item="error_coordinates")
        self.drawing = _drawing(drawing, self.design, self.pose)
        self.units = _units(units, self.design, self.pose, self.criteria, labels)
        # Set by the loader: where the architecture came from.
        self.file: str | None = None
        self.source_sha256: str | None = None

    # -- convenience views ------------------------------------------------------------------
    @property
    def design_symbols(self) -> list[sympy.Symbol]:
        return [p.symbol for p in self.design]

    @property
    def pose_symbols(self) -> list[sympy.Symbol]:
        return [p.symbol for p in self.pose]

    @property
    def design_names(self) -> list[str]:
        return [p.name for p in self.design]

    @property
    def pose_names(self) -> list[str]:
        return [p.name for p in self.pose]

    @property
    def constraint_names(self) -> list[str]:
        return [c.name for c in self.constraints]

    @property
    def has_accuracy(self) -> bool:
        """Whether the module gets an inverse Jacobian and the accuracy entry point."""
        return self.n_actuators > 0

    def inverse_jacobian_matrix(self) -> sympy.Matrix | None:
        """J^-1 (rows: actuators, columns: error coordinates): the explicit one, else d rho / d X;
        None without actuators."""
        if self._inverse_jacobian is None and self.has_accuracy:
            from ..symbolic.analysis import inverse_jacobian

            self._inverse_jacobian = inverse_jacobian(self)
        return self._inverse_jacobian

    def constraint(self, name: str) -> Constraint:
        for c in self.constraints:
            if c.name == name:
                return c
        raise KeyError(name)

    def __repr__(self) -> str:
        return (f"Architecture({self.name!r}, design={self.design_symbols}, pose={self.pose_symbols}, "
                f"constraints={self.constraint_names})")

    def _check_disjoint(self) -> None:
        design = set(self.design_symbols)
        for p in self.pose:
            if p.symbol in design:
                raise ArchitectureError("declared both as a design and as a pose parameter",
                                        item=f"symbol '{p.name}'")


# -- validation helpers ----------------------------------------------------------------------
def _check_name(name: Any) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise ArchitectureError("must be a string of letters, digits, '_' or '-' starting with a letter "
                                f"(it names the build folder), not {name!r}", item="name")
    return name


def _number(value: Any, item: str) -> sympy.Expr:
    """An exact finite real number from a Python or sympy number (strings are refused)."""
    if isinstance(value, (str, bytes)) or isinstance(value, bool):
        raise ArchitectureError(f"{value!r} is not a number", item=item)
    try:
        number = sympy.sympify(value, strict=True)
    except (sympy.SympifyError, TypeError, ValueError):
        raise ArchitectureError(f"{value!r} is not a number", item=item) from None
    if not isinstance(number, sympy.Expr) or number.free_symbols:
        raise ArchitectureError(f"{value!r} is not a constant number", item=item)
    try:
        enclose(number)
    except NotAConstantError as exc:
        raise ArchitectureError(f"{value!r} is not a finite real number ({exc})", item=item) from None
    return number


def _compare(a: sympy.Expr, b: sympy.Expr) -> int:
    """Sign of a - b, decided exactly when possible."""
    diff = a - b
    if diff.is_zero:
        return 0
    if diff.is_positive:
        return 1
    if diff.is_negative:
        return -1
    lo, hi = enclose(diff)
    if lo > 0:
        return 1
    if hi < 0:
        return -1
    return 0


def _parameters(ranges: Any, kind: str, allow_empty: bool = False) -> list[Parameter]:
    if not isinstance(ranges, Mapping):
        raise ArchitectureError(f"must be a dict {{symbol: (lo, hi)}}, not {type(ranges).__name__}",
                                item=kind)
    if not ranges and not allow_empty:
        raise ArchitectureError("declares no parameter", item=kind)
    params = []
    for symbol, rng in ranges.items():
        if not isinstance(symbol, sympy.Symbol):
            raise ArchitectureError(f"keys must be sympy symbols, not {symbol!r}", item=kind)
        item = f"{kind} range of '{symbol.name}'"
        if not isinstance(rng, (tuple, list)) or len(rng) != 2:
            raise ArchitectureError(f"must be a pair (lo, hi), not {rng!r}", item=item)
        lo, hi = (_number(v, item) for v in rng)
        order = _compare(lo, hi)
        if order > 0:
            raise ArchitectureError(f"reversed: lower bound {lo} > upper bound {hi}", item=item)
        if order == 0:
            raise ArchitectureError(f"empty: lower bound {lo} equals upper bound {hi} "
                                    "(write a constant instead of a parameter)", item=item)
        if kind == _KIND_DESIGN:  # inward: only allowed designs are examined
            dlo, dhi = enclose(lo)[1], enclose(hi)[0]
        else:  # outward: the box covers the whole workspace
            dlo, dhi = enclose(lo)[0], enclose(hi)[1]
        if not dlo < dhi:
            raise ArchitectureError(f"narrower than a double can represent: [{lo}, {hi}]", item=item)
        params.append(Parameter(symbol, kind, lo, hi, dlo, dhi))
    return params


def _with_epsilon(design: list[Parameter], epsilon: Any) -> list[Parameter]:
    if not isinstance(epsilon, Mapping):
        raise ArchitectureError(f"must be a dict {{symbol: eps}}, not {type(epsilon).__name__}",
                                item="epsilon")
    names = {p.symbol for p in design}
    for symbol in epsilon:
        if symbol not in names:
            label = symbol.name if isinstance(symbol, sympy.Symbol) else repr(symbol)
            raise ArchitectureError("is not a design parameter", item=f"epsilon of '{label}'")
    out = []
    for p in design:
        item = f"epsilon of '{p.name}'"
        if p.symbol not in epsilon:
            raise ArchitectureError("missing: every design parameter needs its epsilon "
                                    "(twice the manufacturing tolerance)", item=item)
        eps = _number(epsilon[p.symbol], item)
        value = enclose(eps)[0]
        if not value > 0:
            raise ArchitectureError(f"must be > 0, not {eps}", item=item)
        out.append(Parameter(p.symbol, p.kind, p.exact_lo, p.exact_hi, p.lo, p.hi, value))
    return out


def _normal_form(name: str, relation: Any) -> tuple[sympy.Expr, bool]:
    """(g, strict) with the constraint meaning g <= 0, or g < 0 when strict."""
    item = f"constraint '{name}'"
    if isinstance(relation, (bool, sympy.logic.boolalg.BooleanAtom)):
        raise ArchitectureError(f"is always {bool(relation)}: sympy decided the relation when it was "
                                "written (it has no symbol left)", item=item)
    if isinstance(relation, Relational):
        if isinstance(relation, (sympy.Eq, sympy.Ne)):
            raise ArchitectureError(f"{relation} is an (in)equality: interval bisection cannot certify "
                                    "it; write it as inequalities (<=, >=, <, >)", item=item)
        lhs, rhs = exact_numbers(relation.lhs), exact_numbers(relation.rhs)  # (then lhs - rhs is exact)
        if isinstance(relation, (sympy.LessThan, sympy.StrictLessThan)):
            g = lhs - rhs
        else:
            g = rhs - lhs
        return g, isinstance(relation, (sympy.StrictLessThan, sympy.StrictGreaterThan))
    if isinstance(relation, sympy.Expr):
        return exact_numbers(relation), False
    raise ArchitectureError(f"is neither a sympy relational (a <= b) nor an expression (meaning "
                            f"expr <= 0): got {type(relation).__name__} {relation!r}", item=item)


def _constraints(constraints: Any, design: list[Parameter], pose: list[Parameter]) -> list[Constraint]:
    if not isinstance(constraints, Mapping):
        raise ArchitectureError("must be a dict {'name': relation}", item="constraints")
    if not constraints:
        raise ArchitectureError("declares no constraint", item="constraints")
    design_syms = {p.symbol for p in design}
    pose_syms = {p.symbol for p in pose}
    out = []
    for name, relation in constraints.items():
        if not isinstance(name, str) or not name.strip() or "\n" in name:
            raise ArchitectureError(f"constraint names must be non-empty one-line strings, not {name!r}",
                                    item="constraints")
        item = f"constraint '{name}'"
        g, strict = _normal_form(name, relation)
        if g.has(sympy.I) or g.has(sympy.zoo) or g.has(sympy.nan) or g.has(sympy.oo):
            raise ArchitectureError(f"contains a non-real or infinite constant: {relation}", item=item)
        symbols = g.free_symbols
        for s in sorted(symbols, key=lambda s: s.name):
            if s not in design_syms and s not in pose_syms:
                raise ArchitectureError(f"uses symbol '{s.name}', which is neither a design nor a pose "
                                        "parameter", item=item)
        if not symbols:
            raise ArchitectureError(f"{relation} uses no parameter", item=item)
        bad = find_unsupported(g)
        if bad is not None:
            node, why = bad
            raise ArchitectureError(f"{why}: {node}", item=item)
        uses_design = bool(symbols & design_syms)
        uses_pose = bool(symbols & pose_syms)
        kind = _KIND_MIXED if uses_design and uses_pose else (_KIND_DESIGN if uses_design else _KIND_POSE)
        out.append(Constraint(name, relation, g, strict, kind))
    return out


def _forms(forms: Any, constraints: list[Constraint], design: list[Parameter],
           pose: list[Parameter]) -> dict[str, dict[str, sympy.Expr]]:
    """Alternative ways of writing constraints: {constraint name: {form name: relation or expression}},
    each written like its constraint (the same relation, or an expression meaning expr <= 0). They are
    checked for equivalence when used (generator.symbolic.forms)."""
    if forms is None:
        return {}
    if not isinstance(forms, Mapping):
        raise ArchitectureError("must be a dict {'constraint name': {'form name': relation}}", item="forms")
    by_name = {c.name: c for c in constraints}
    known = {p.symbol for p in design + pose}
    out: dict[str, dict[str, sympy.Expr]] = {}
    for cname, alternatives in forms.items():
        if cname not in by_name:
            raise ArchitectureError(f"'{cname}' is not a constraint of this architecture", item="forms")
        if not isinstance(alternatives, Mapping):
            raise ArchitectureError("must be a dict {'form name': relation}", item=f"forms of '{cname}'")
        out[cname] = {}
        for fname, relation in alternatives.items():
            item = f"form '{fname}' of constraint '{cname}'"
            if not isinstance(fname, str) or not fname.strip() or fname in ("natural", "centered", "best",
                                                                               "monotone"):
                raise ArchitectureError("form names are non-empty strings other than natural, centered, "
                                        "monotone and best", item=item)
            g, strict = _normal_form(cname, relation)
            if strict != by_name[cname].strict:
                raise ArchitectureError("must be strict exactly when its constraint is", item=item)
            for sym in sorted(g.free_symbols - known, key=lambda s: s.name):
                raise ArchitectureError(f"uses symbol '{sym.name}', which is neither a design nor a pose "
                                        "parameter", item=item)
            bad = find_unsupported(g)
            if bad is not None:
                raise ArchitectureError(f"{bad[1]}: {bad[0]}", item=item)
            out[cname][fname] = g
    return out


def _checkpoints(checkpoints: Any, pose: list[Parameter]) -> list[Checkpoint]:
    if checkpoints is None:
        return []
    if isinstance(checkpoints, Mapping):
        named = list(checkpoints.items())
    elif isinstance(checkpoints, (list, tuple)):
        named = [(f"M{i + 1}", point) for i, point in enumerate(checkpoints)]
    else:
        raise ArchitectureError("must be a list of {symbol: value} dicts or a dict of them by name",
                                item="checkpoints")
    out = []
    for label, point in named:
        item = f"checkpoint '{label}'"
        if not isinstance(point, Mapping):
            raise ArchitectureError(f"must be a dict {{symbol: value}}, not {point!r}", item=item)
        pose_syms = [p.symbol for p in pose]
        for s in point:
            if s not in pose_syms:
                label_s = s.name if isinstance(s, sympy.Symbol) else repr(s)
                raise ArchitectureError(f"'{label_s}' is not a pose parameter", item=item)
        exact, lo, hi = [], [], []
        for p in pose:
            if p.symbol not in point:
                raise ArchitectureError(f"gives no value for '{p.name}'", item=item)
            v = _number(point[p.symbol], f"{item}, '{p.name}'")
            if _compare(v, p.exact_lo) < 0 or _compare(v, p.exact_hi) > 0:
                raise ArchitectureError(f"'{p.name}' = {v} lies outside the workspace range "
                                        f"[{p.exact_lo}, {p.exact_hi}]", item=item)
            a, b = enclose(v)
            exact.append(v)
            lo.append(a)
            hi.append(b)
        out.append(Checkpoint(str(label), tuple(exact), tuple(lo), tuple(hi)))
    return out


# -- requirements: named groups of constraints ------------------------------------------------------
RESERVED_REQUIREMENTS = ("accuracy", "singularity")


def _requirements(requirements: Any, constraints: list[Constraint]) -> dict[str, list[str]] | None:
    """{name: [constraint names]}: the groups `ivdesign solve --require` chooses from (besides the
    built-in accuracy and singularity requirements). None when the file names none: then every
    constraint is the requirement "workspace"."""
    if requirements is None:
        return None
    if not isinstance(requirements, Mapping) or not requirements:
        raise ArchitectureError("must be a non-empty dict {name: [constraint names]}", item="requirements")
    known = [c.name for c in constraints]
    out: dict[str, list[str]] = {}
    for name, members in requirements.items():
        item = f"requirement {name!r}"
        if not isinstance(name, str) or not name.isidentifier():
            raise ArchitectureError("a requirement's name must be an identifier (letters, digits, _)", item=item)
        if name in RESERVED_REQUIREMENTS:
            raise ArchitectureError(f"'{name}' is built in (from actuators= or inverse_jacobian=); choose "
                                    "another name", item=item)
        if isinstance(members, str) or not isinstance(members, (list, tuple)) or not members:
            raise ArchitectureError("must be a non-empty list of constraint names", item=item)
        for m in members:
            if m not in known:
                raise ArchitectureError(f"names no constraint {m!r} (constraints: {', '.join(known)})", item=item)
        out[name] = list(dict.fromkeys(members))
    return out


# -- relaxable criteria ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Criterion:
    """A relaxable criterion (section 7 of the paper): an expression to minimise or maximise. One that
    depends on pose parameters is taken at its worst over the check points."""

    name: str
    expr: sympy.Expr
    direction: str        # "min" or "max"
    pose_dependent: bool


def _criteria(criteria: Any, design: list[Parameter], pose: list[Parameter],
              checkpoints: list) -> list[Criterion]:
    """{name: (expression, "min" | "max")}; ivdesign select ranks sampled designs by them."""
    if criteria is None:
        return []
    if not isinstance(criteria, Mapping):
        raise ArchitectureError("must be a dict {name: (expression, 'min' or 'max')}", item="criteria")
    out = []
    pose_symbols = {p.symbol for p in pose}
    for name, value in criteria.items():
        item = f"criterion {name!r}"
        if not isinstance(name, str) or not name.isidentifier():
            raise ArchitectureError("a criterion's name must be an identifier", item=item)
        if not (isinstance(value, (tuple, list)) and len(value) == 2 and value[1] in ("min", "max")):
            raise ArchitectureError("must be (expression, 'min') or (expression, 'max')", item=item)
        e = _check_expression(value[0], item, design, pose)
        dependent = bool(e.free_symbols & pose_symbols)
        if dependent and not checkpoints:
            raise ArchitectureError("depends on pose parameters: it is taken over the check points, and the file "
                                    "declares none", item=item)
        out.append(Criterion(name, e, value[1], dependent))
    return out


def _drawing(drawing: Any, design: list[Parameter], pose: list[Parameter]) -> dict | None:
    """{"points": {name: (x, y, z)}, "segments": [(name, name), ...]}: what `ivdesign report` draws of a
    design at a pose (expressions of design and pose parameters)."""
    if drawing is None:
        return None
    item = "drawing"
    if not isinstance(drawing, Mapping) or set(drawing) != {"points", "segments"}:
        raise ArchitectureError("must be a dict with the keys 'points' and 'segments'", item=item)
    points = {}
    if not isinstance(drawing["points"], Mapping) or not drawing["points"]:
        raise ArchitectureError("'points' must be a non-empty dict {name: (x, y, z)}", item=item)
    for name, xyz in drawing["points"].items():
        if not isinstance(name, str):
            raise ArchitectureError(f"a point's name must be a string, not {name!r}", item=item)
        xyz = list(xyz) if not isinstance(xyz, (str, bytes)) else []
        if len(xyz) != 3:
            raise ArchitectureError(f"point {name!r} must have three coordinates (x, y, z)", item=item)
        points[name] = tuple(_check_expression(c, f"drawing point {name!r}", design, pose) for c in xyz)
    segments = []
    for seg in drawing["segments"]:
        if not (isinstance(seg, (tuple, list)) and len(seg) == 2 and all(n in points for n in seg)):
            raise ArchitectureError(f"segment {seg!r} must join two named points", item=item)
        segments.append((seg[0], seg[1]))
    return {"points": points, "segments": segments}


def _units(units: Any, design: list[Parameter], pose: list[Parameter], criteria: list[Criterion],
           labels: list[str] = ()) -> dict[str, str]:
    """{name: unit}: the units of design and pose parameters, of criteria and of an explicit J^-1's error
    coordinate labels, keyed by symbol or name, as texts shown beside their values ('mm', 'rad'). Metadata
    only: nothing converts them, and they do not shape the C (signature.py), so adding them compiles
    nothing. In the order of the parameters, then of the criteria, then of the labels."""
    if units is None:
        return {}
    if not isinstance(units, Mapping):
        raise ArchitectureError("must be a dict {symbol or name: 'unit'}, such as {R: 'mm', alpha: 'rad'}",
                                item="units")
    known = [p.name for p in design + pose] + [c.name for c in criteria] + list(labels)
    given: dict[str, str] = {}
    for key, unit in units.items():
        name = key.name if isinstance(key, sympy.Symbol) else key
        if not isinstance(name, str):
            raise ArchitectureError(f"keys must be parameters (symbols or names), criterion names or error "
                                    f"coordinate labels, not {key!r}", item="units")
        item = f"units of '{name}'"
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            what = "a criterion" + (" or error coordinate" if labels else "")
            raise ArchitectureError(f"is neither a design or pose parameter nor {what}{hint} (they are "
                                    f"{', '.join(known)})", item=item)
        if name in given:
            raise ArchitectureError("is given twice (as a symbol and as a name)", item=item)
        if not isinstance(unit, str) or not unit.strip() or "\n" in unit:
            raise ArchitectureError(f"must be a non-empty one-line text such as 'mm' or 'rad', not {unit!r}",
                                    item=item)
        given[name] = unit.strip()
    return {n: given[n] for n in known if n in given}


# -- accuracy: actuators, error coordinates, inverse Jacobian, defaults ----------------------------
def _check_expression(expr: Any, item: str, design: list[Parameter], pose: list[Parameter]) -> sympy.Expr:
    """A printable real sympy expression of design and pose parameters."""
    if isinstance(expr, (bool, str, bytes)) or isinstance(expr, Relational):
        raise ArchitectureError(f"must be a sympy expression, not {expr!r}", item=item)
    try:
        e = sympy.sympify(expr, strict=True)
    except (sympy.SympifyError, TypeError, ValueError):
        raise ArchitectureError(f"must be a sympy expression, not {expr!r}", item=item) from None
    if not isinstance(e, sympy.Expr):
        raise ArchitectureError(f"must be a sympy expression, not {type(expr).__name__} {expr!r}", item=item)
    if e.has(sympy.I) or e.has(sympy.zoo) or e.has(sympy.nan) or e.has(sympy.oo):
        raise ArchitectureError(f"contains a non-real or infinite constant: {e}", item=item)
    known = {p.symbol for p in design + pose}
    for sym in sorted(e.free_symbols - known, key=lambda s: s.name):
        raise ArchitectureError(f"uses symbol '{sym.name}', which is neither a design nor a pose parameter",
                                item=item)
    bad = find_unsupported(e)
    if bad is not None:
        raise ArchitectureError(f"{bad[1]}: {bad[0]}", item=item)
    return exact_numbers(e)


def _actuators(actuators: Any, design: list[Parameter], pose: list[Parameter]) -> list[sympy.Expr]:
    if actuators is None:
        return []
    if isinstance(actuators, (sympy.MatrixBase,)):
        actuators = list(actuators)
    if not isinstance(actuators, (list, tuple)) or not actuators:
        raise ArchitectureError("must be a non-empty list of sympy expressions rho_i(P, Q), one per actuator",
                                item="actuators")
    return [_check_expression(rho, f"actuator {i}", design, pose) for i, rho in enumerate(actuators)]


def _explicit_matrix(matrix: Any, design: list[Parameter], pose: list[Parameter]) -> sympy.Matrix | None:
    if matrix is None:
        return None
    item = "inverse_jacobian"
    if isinstance(matrix, sympy.MatrixBase):
        rows = [list(matrix.row(i)) for i in range(matrix.rows)]
    elif isinstance(matrix, (list, tuple)) and all(isinstance(r, (list, tuple, sympy.MatrixBase))
                                                     for r in matrix):
        rows = [list(r) for r in matrix]
    else:
        raise ArchitectureError("must be a sympy Matrix or a list of rows (lists of expressions)", item=item)
    if not rows or not rows[0]:
        raise ArchitectureError("is empty", item=item)
    width = len(rows[0])
    for i, row in enumerate(rows):
        if len(row) != width:
            raise ArchitectureError(f"row {i} has {len(row)} entries, row 0 has {width}", item=item)
    if len(rows) != width:
        raise ArchitectureError(f"is {len(rows)} x {width}: it must be square (as many actuators as error "
                                "coordinates) to have an inverse", item=item)
    return sympy.Matrix([[_check_expression(v, f"inverse_jacobian entry ({i}, {k})", design, pose)
                          for k, v in enumerate(row)] for i, row in enumerate(rows)])


def _error_coordinates(coords: Any, pose: list[Parameter], derived: bool, explicit: bool,
                       design: list[Parameter] = ()) -> tuple[list[str], list[sympy.Symbol | None]]:
    """Names of the error coordinates, and their pose symbols (None for a label of an explicit J^-1)."""
    item = "error_coordinates"
    if coords is None:
        if not (derived or explicit):
            return [], []
        return [p.name for p in pose], [p.symbol for p in pose]
    if not (derived or explicit):
        raise ArchitectureError("given without actuators or an inverse_jacobian: the pose error needs one "
                                "of them", item=item)
    if not isinstance(coords, (list, tuple)) or not coords:
        raise ArchitectureError("must be a non-empty list of pose parameters", item=item)
    by_name = {p.name: p.symbol for p in pose}
    by_symbol = {p.symbol: p.name for p in pose}
    names: list[str] = []
    symbols: list[sympy.Symbol | None] = []
    for c in coords:
        if isinstance(c, sympy.Symbol) and c in by_symbol:
            names.append(c.name)
            symbols.append(c)
        elif isinstance(c, str) and c in by_name:
            names.append(c)
            symbols.append(by_name[c])
        elif isinstance(c, str) and explicit and _NAME.match(c):
            if c in {p.name for p in design}:
                raise ArchitectureError(f"'{c}' is a design parameter: name the coordinate otherwise (a pose "
                                        "parameter, or a name of its own)", item=item)
            names.append(c)  # a label: the explicit J^-1 says what the coordinate means
            symbols.append(None)
        else:
            label = c.name if isinstance(c, sympy.Symbol) else (c if isinstance(c, str) else repr(c))
            extra = "" if not explicit else " (or, with an explicit inverse_jacobian, a name for the coordinate)"
            raise ArchitectureError(f"'{label}' is not a pose parameter{extra}", item=item)
    for n in names:
        if names.count(n) > 1:
            raise ArchitectureError(f"'{n}' is given twice", item=item)
    return names, symbols


def _check_jacobian_shape(actuators: list[sympy.Expr], coords: list[sympy.Symbol | None],
                          explicit: sympy.Matrix | None) -> int:
    """The number of actuators (rows of J^-1; 0 without accuracy), after checking that J^-1 will be square
    and, when derived (d rho / d X, analysis.inverse_jacobian), printable: an actuator's derivative with
    respect to an error coordinate inside |x|, min or max is a sign or a step, which cannot be printed."""
    if explicit is not None:
        if explicit.rows != len(coords):
            raise ArchitectureError(f"is {explicit.rows} x {explicit.cols} but there are {len(coords)} error "
                                    "coordinates: one column per error coordinate", item="inverse_jacobian")
        if actuators and len(actuators) != explicit.rows:
            raise ArchitectureError(f"has {explicit.rows} rows but {len(actuators)} actuators are declared: one "
                                    "row per actuator", item="inverse_jacobian")
        return explicit.rows
    if not actuators:
        return 0
    if len(actuators) != len(coords):
        raise ArchitectureError(f"{len(actuators)} actuators and {len(coords)} error coordinates: J^-1 = "
                                f"d rho / d X would be {len(actuators)} x {len(coords)}, not square (choose "
                                "error_coordinates, one per actuator)", item="actuators")
    for i, rho in enumerate(actuators):
        for node in sympy.preorder_traversal(rho):
            if isinstance(node, NOT_SMOOTH):
                for x in coords:
                    if x in node.free_symbols:
                        raise ArchitectureError(f"its derivative with respect to '{x}' cannot be printed ({node} "
                                                "has no derivative everywhere); give an explicit inverse_jacobian",
                                                item=f"actuator {i}")
    if not any(rho.free_symbols & set(coords) for rho in actuators):
        raise ArchitectureError("depend on no error coordinate: d rho / d X is zero", item="actuators")
    return len(actuators)


def _positive(value: Any, item: str) -> tuple[sympy.Expr, tuple[float, float]]:
    v = _number(value, item)
    lo, hi = enclose(v)
    if not lo > 0:
        raise ArchitectureError(f"must be > 0, not {v}", item=item)
    return v, (lo, hi)


def _accuracy(accuracy: Any, n_act: int, coords: list[str]) -> AccuracyDefaults | None:
    """{"delta_x": {coordinate: bound} or [bounds], "delta_rho": bound or [bounds]}."""
    if accuracy is None:
        return None
    item = "accuracy"
    if not n_act:
        raise ArchitectureError("given without actuators or an inverse_jacobian", item=item)
    if not isinstance(accuracy, Mapping):
        raise ArchitectureError("must be a dict {'delta_x': {coordinate: bound}, 'delta_rho': bound}", item=item)
    for key in accuracy:
        if key not in ("delta_x", "delta_rho"):
            raise ArchitectureError(f"unknown key {key!r} (known: 'delta_x', 'delta_rho')", item=item)
    for key in ("delta_x", "delta_rho"):
        if key not in accuracy:
            raise ArchitectureError(f"missing {key!r}", item=item)
    dx = accuracy["delta_x"]
    if isinstance(dx, Mapping):
        names = {}
        for key in dx:
            label = key.name if isinstance(key, sympy.Symbol) else key
            if label not in coords:
                raise ArchitectureError(f"'{label}' is not an error coordinate (they are {', '.join(coords)})",
                                        item="accuracy delta_x")
            names[label] = dx[key]
        missing = [c for c in coords if c not in names]
        if missing:
            raise ArchitectureError(f"gives no bound for {', '.join(missing)}", item="accuracy delta_x")
        values = [names[c] for c in coords]
    elif isinstance(dx, (list, tuple)):
        if len(dx) != len(coords):
            raise ArchitectureError(f"has {len(dx)} bounds for {len(coords)} error coordinates",
                                    item="accuracy delta_x")
        values = list(dx)
    else:
        raise ArchitectureError("must be a dict {coordinate: bound} or a list of bounds, one per error "
                                "coordinate", item="accuracy delta_x")
    x_checked = [_positive(v, f"accuracy delta_x of '{c}'") for v, c in zip(values, coords)]
    dr = accuracy["delta_rho"]
    if isinstance(dr, (list, tuple)):
        if len(dr) != n_act:
            raise ArchitectureError(f"has {len(dr)} bounds for {n_act} actuators", item="accuracy delta_rho")
        r_checked = [_positive(v, f"accuracy delta_rho of actuator {i}") for i, v in enumerate(dr)]
    else:
        r_checked = [_positive(dr, "accuracy delta_rho")] * n_act
    return AccuracyDefaults(tuple(v for v, _ in x_checked), tuple(v for v, _ in r_checked),
                            tuple(b for _, b in x_checked), tuple(b for _, b in r_checked))
