"""The rewrites of a constraint, kept in the cache: a designer who edits one constraint of a file does not
wait again for the rewrites of all the others.

A generated rewrite (forms.py: rationalized, factored, ...) and its equivalence proof take seconds of sympy
each, and depend on the constraint's expression alone (its symbols with their assumptions), not on the
file around it nor on the ranges. `--form best` measures every candidate rewrite of every constraint, so
without this an edited constraint would cost the whole file's rewrites again (on the active wrist, 7 s on
two cores for a 4 s natural build).

Each verdict is a JSON file under `rewrites/` of the cache folder, named by a hash of what it depends on
(the rewrite's name, the expression's srepr, sympy's version, the code of forms.py and of this module).
The rewritten expression is stored as a tree of class names and arguments, and rebuilt only from the
classes of `_CLASSES`, unevaluated, so that it is the same expression (checked before it is stored): no
`eval`, no pickle. Only what is a function of the expression is kept: a rewrite proved equivalent
symbolically, or none (the rewrite fails, changes nothing or grows too much). A verdict that rests on
sampled points (they are drawn in the ranges) is found again on each run. A rewrite over its budget
(budget.py) is neither stored nor looked up: the budget is checked first, so a verdict stored before a
budget was lowered is not used for a rewrite it now cuts. (The time limit that came before the budget
left nothing here either: what it cut was not stored.)
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

import sympy

from .. import __version__

_CLASSES = {cls.__name__: cls for cls in (
    sympy.Add, sympy.Mul, sympy.Pow, sympy.sin, sympy.cos, sympy.tan, sympy.asin, sympy.acos, sympy.atan,
    sympy.atan2, sympy.exp, sympy.log, sympy.Abs, sympy.Min, sympy.Max)}
_CONSTANTS = {"pi": sympy.pi, "E": sympy.E}


class Unstorable(ValueError):
    """An expression with a part that the stored form does not describe."""


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    h = hashlib.sha256()
    for name in ("forms.py", "rewrite_cache.py"):
        h.update((Path(__file__).parent / name).read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=1024)
def _srepr(expr: sympy.Expr) -> str:
    return sympy.srepr(expr)


def key(expr: sympy.Expr, name: str) -> str:
    return hashlib.sha256(json.dumps(
        {"ivdesign": __version__, "sympy": sympy.__version__, "code": _code_digest(), "rewrite": name,
         "expr": _srepr(expr)}, sort_keys=True).encode()).hexdigest()


def to_tree(expr: sympy.Expr):
    """JSON data for expr: ["S", name], ["Z", "int"], ["Q", "p", "q"], ["F", sign, "mantissa", exponent,
    precision], ["K", constant] or [class name, child, ...]."""
    if isinstance(expr, sympy.Symbol):
        return ["S", expr.name]
    if isinstance(expr, sympy.Integer):
        return ["Z", str(int(expr))]
    if isinstance(expr, sympy.Rational):
        return ["Q", str(expr.p), str(expr.q)]
    if isinstance(expr, sympy.Float):
        sign, man, exp, _ = expr._mpf_  # the exact value (-1)^sign man 2^exp, and its precision
        return ["F", int(sign), str(int(man)), int(exp), expr._prec]
    for text, constant in _CONSTANTS.items():
        if expr == constant:
            return ["K", text]
    name = type(expr).__name__
    if _CLASSES.get(name) is not type(expr):
        raise Unstorable(f"{name} in {expr}")
    return [name, *(to_tree(a) for a in expr.args)]


def from_tree(data, symbols: dict[str, sympy.Symbol]) -> sympy.Expr:
    """The expression of to_tree's data, its symbols taken from `symbols` (by name); ValueError (or
    KeyError, TypeError) when the data is not such a tree."""
    tag, *rest = data
    if tag == "S":
        return symbols[rest[0]]
    if tag == "Z":
        return sympy.Integer(int(rest[0]))
    if tag == "Q":
        return sympy.Rational(int(rest[0]), int(rest[1]))
    if tag == "F":
        sign, man, exp, prec = int(rest[0]), int(rest[1]), int(rest[2]), int(rest[3])
        if not (abs(exp) < 1 << 16 and man.bit_length() <= prec):
            raise ValueError("not a float of the tree's precision")
        value = sympy.Integer((-1) ** sign * man) * sympy.Integer(2) ** exp
        return sympy.Float(value, precision=prec)  # exact: the value has prec bits
    if tag == "K":
        return _CONSTANTS[rest[0]]
    return _CLASSES[tag](*(from_tree(a, symbols) for a in rest), evaluate=False)


class Store:
    """The verdicts of a cache folder (`folder`/rewrites)."""

    def __init__(self, cache_dir):
        self.folder = Path(cache_dir) / "rewrites"

    def _path(self, expr, name: str) -> Path:
        return self.folder / f"{key(expr, name)[:40]}.json"

    def load(self, expr: sympy.Expr, name: str):
        """(found, form expression or None, equivalence): found False when nothing usable is stored."""
        try:
            data = json.loads(self._path(expr, name).read_text())
            symbols = {s.name: s for s in expr.free_symbols}
            if data["form"] is None:
                return True, None, None
            return True, from_tree(data["form"], symbols), str(data["equivalence"])
        except (OSError, ValueError, KeyError, TypeError, IndexError):  # absent or unreadable: found again
            return False, None, None

    def save(self, expr: sympy.Expr, name: str, form: sympy.Expr | None, equivalence: str | None) -> None:
        """Keep a verdict, unless the form cannot be stored so that it is rebuilt as the same expression."""
        try:
            tree = None if form is None else to_tree(form)
            if form is not None and from_tree(tree, {s.name: s for s in form.free_symbols}) != form:
                return
        except (Unstorable, ValueError, TypeError):
            return
        path = self._path(expr, name)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"rewrite": name, "form": tree, "equivalence": equivalence}))
            os.replace(tmp, path)
        except OSError:  # a read-only cache: the verdict is found again next time
            pass
