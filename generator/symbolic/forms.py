"""Rewritten forms of a constraint: the same function, written so that natural interval evaluation
overestimates less (section 3.1 of the paper: x^2 + x vs (x + 1/2)^2 - 1/4).

A form is accepted only if it is equivalent to the constraint: their difference simplifies to zero, or,
when sympy cannot decide, agrees to 30 digits at random points (then only numerically, with a
warning); a generated rewrite that is an identity by its construction (BY_CONSTRUCTION) is not checked. A form keeps the constraint's domain: the generator evaluates the original's
domain-restricted sub-expressions (square roots, logarithms, divisions, ...) beside the form, so a
form never reports as defined what the constraint leaves undefined.

A generated rewrite is tried only within its budget (budget.py: from the size of the expression, the
same on every machine), and offered only if it grows the expression at most MAX_GROWTH times. sympy's
random generator is seeded for each rewrite and equivalence check (and put back after): sympy.factor
draws evaluation points from it, and on the wrist's assembly constraints about 1 seed in 30 makes it run
for minutes (one run was stopped after 10) where it otherwise takes 0.05 s; seeded, its path is the same
on every run.
"""
from __future__ import annotations

import random
import weakref
from contextlib import contextmanager
from dataclasses import dataclass

import mpmath
import sympy
from sympy.core import random as sympy_random
from sympy.simplify.fu import TR8, TR10i

from ..cores import fork_map
from ..errors import ArchitectureError
from ..form_option import DERIVATIVE_FORMS, DERIVATIVE_PROGRAMS, split_form
from .analysis import domain_guards
from .budget import over_budget
from .rewrite_cache import Store

# A rewrite that grows the expression beyond this many times its operation count is not offered.
MAX_GROWTH = 8
# The seed of sympy's random generator in a rewrite: one under which every rewrite of the bundled
# mechanisms takes well under a second (of seeds 0 to 39, 4, 9, 14, 15, 20, 25 and 36 make sympy.factor
# run for more than 2 s on one of the wrist's assembly constraints; seed 9 more than 30 s on leg0's).
SYMPY_SEED = 0


@contextmanager
def _seeded():
    """sympy's random generator seeded with SYMPY_SEED inside, as it was outside (also a decorator)."""
    state = sympy_random.rng.getstate()
    sympy_random.rng.seed(SYMPY_SEED)
    try:
        yield
    finally:
        sympy_random.rng.setstate(state)


@dataclass(frozen=True)
class Form:
    """One way of writing a constraint's g."""

    name: str
    g: sympy.Expr
    equivalence: str  # "symbolic", "numerical" or "identical"


def _rationalize(expr: sympy.Expr) -> sympy.Expr:
    """c sqrt(a) - c sqrt(b) -> c (a - b) / (sqrt(a) + sqrt(b)) in every sum, bottom up: when a and b
    share large terms (both grow with a leg length, say), a - b cancels them exactly."""
    if not expr.args:
        return expr
    expr = expr.func(*[_rationalize(a) for a in expr.args])
    if not isinstance(expr, sympy.Add):
        return expr
    roots = []
    for term in expr.args:
        coeff, rest = term.as_coeff_Mul()
        if isinstance(rest, sympy.Pow) and rest.exp == sympy.Rational(1, 2):
            roots.append((term, coeff, rest.base))
    plus = [r for r in roots if r[1] > 0]
    minus = [r for r in roots if r[1] < 0]
    terms = list(expr.args)
    for tp, cp, a in plus:
        for tm, cm, b in minus:
            if cp == -cm and tp in terms and tm in terms:
                difference = a - b  # like terms cancel (sympy adds them up), nothing is multiplied out
                if sympy.count_ops(difference) < sympy.count_ops(a) + sympy.count_ops(b):
                    terms.remove(tp)
                    terms.remove(tm)
                    terms.append(cp * difference / (sympy.sqrt(a) + sympy.sqrt(b)))
                    break
    return sympy.Add(*terms)


# Generated rewrites that are identities by their construction, so that no equivalence check is run for
# them (about 0.25 s of sympy.cancel per constraint of the wrist, most of the time of finding its forms):
# `rationalized` writes c sqrt(a) - c sqrt(b) as c (a - b) / (sqrt(a) + sqrt(b)), equal wherever both
# roots are real and not both zero, with a - b formed by sympy's addition (exact for integers and
# rationals; Float coefficients are added in floating point, as every rewrite and the check itself do).
# Where both roots are zero the form is 0/0: undefined there, where the constraint is 0 (the cancel check
# accepted the same rewrite). tests/test_forms.py holds the construction to the full check on every
# mechanism it has.
BY_CONSTRUCTION = frozenset({"rationalized"})

REWRITES = {
    "expanded": "multiplied out",
    "factored": "factored (sympy.factor)",
    "collected": "expanded, then collected in each parameter",
    "trig-expanded": "trigonometric functions of sums expanded (sympy.expand_trig)",
    "trig-contracted": "sums of products of sines and cosines contracted (fu's TR10i)",
    "trig-product-to-sum": "products of sines and cosines written as sums (fu's TR8)",
    "rationalized": "sqrt(a) - sqrt(b) written (a - b) / (sqrt(a) + sqrt(b)), terms of a - b cancelled",
    "horner-<p>": "Horner's scheme in parameter p",
}


def _maker(name: str, symbols: list[sympy.Symbol]):
    """The function that writes the generated rewrite `name` of an expression in `symbols`, or None when
    there is no such rewrite (horner-p with p not among the symbols)."""
    if name.startswith("horner-"):
        v = next((s for s in symbols if s.name == name[len("horner-"):]), None)
        return None if v is None else (lambda g: sympy.horner(g, wrt=v))
    return {
        "expanded": sympy.expand,
        "factored": sympy.factor,
        "collected": lambda g: sympy.collect(sympy.expand(g), symbols),
        "trig-expanded": sympy.expand_trig,
        "trig-contracted": TR10i,
        "trig-product-to-sum": TR8,
        "rationalized": _rationalize,
    }.get(name)


_FAILED = (sympy.PolynomialError, NotImplementedError, TypeError, ValueError, RecursionError)  # a rewrite that fails


@_seeded()
def _rewrite(g: sympy.Expr, name: str, symbols: list[sympy.Symbol]) -> sympy.Expr | None:
    """The generated rewrite `name` of g, or None when there is none, it fails, changes nothing or grows g
    more than MAX_GROWTH times (g within the budget: callers check over_budget first)."""
    make = _maker(name, symbols)
    if make is None:
        return None
    try:
        form = make(g)
    except _FAILED:
        return None
    if form is None or form == g or sympy.count_ops(form) > MAX_GROWTH * max(1, sympy.count_ops(g)):
        return None
    return form


def _rewrites(g: sympy.Expr, symbols: list[sympy.Symbol]) -> dict[str, sympy.Expr]:
    """Generated rewrites of g by name ('natural' is g as written; its common subexpressions are shared
    in the generated code anyway, which does not change a natural enclosure)."""
    out = {"natural": g}
    names = [n for n in REWRITES if not n.startswith("horner-")] + [f"horner-{v.name}" for v in symbols if g.has(v)]
    for name in names:
        form = None if over_budget(g, name) else _rewrite(g, name, symbols)
        if form is not None:
            out[name] = form
    return out


def over_budget_rewrites(arch, constraints, names) -> tuple[tuple[str, str], ...]:
    """(constraint, rewrite) for each generated rewrite among `names` of each of `constraints` that is not
    tried because it is over its budget (budget.py); the file's own forms are never cut."""
    def applies(c, name):  # (horner-p only to the constraints in p)
        return not name.startswith("horner-") or name[len("horner-"):] in {s.name for s in c.g.free_symbols}

    return tuple((c.name, name) for c in constraints for name in names
                 if name not in arch.forms.get(c.name, {}) and applies(c, name) and over_budget(c.g, name))


class NotEquivalent(ValueError):
    """A form that is not the constraint's function; `sampled` when that was found at sampled points of
    the ranges (so that other ranges might find otherwise)."""

    def __init__(self, message: str, sampled: bool = True):
        super().__init__(message)
        self.sampled = sampled


@_seeded()
def equivalence(g: sympy.Expr, form: sympy.Expr, symbols: list[sympy.Symbol], ranges: dict,
                samples: int = 60) -> str:
    """'identical', 'symbolic' or 'numerical' (only at sampled points of the ranges: then the verdict
    depends on them); raises NotEquivalent when the form is not equivalent."""
    if form == g:
        return "identical"
    difference = g - form
    # cheap decisions first (simplify() can take minutes); cancel proves more than expand only where
    # there is a denominator (without one, both come down to the same expanded polynomial)
    divides = any(isinstance(p, sympy.Pow) and p.exp.is_negative for p in sympy.preorder_traversal(difference))
    for simplify in (sympy.expand, sympy.cancel) if divides else (sympy.expand,):
        try:
            if simplify(difference) == 0:
                return "symbolic"
        except (TypeError, ValueError, RecursionError, sympy.PolynomialError):
            pass
    if sympy.count_ops(difference) < 60:
        try:
            if sympy.simplify(difference) == 0:
                return "symbolic"
        except (TypeError, ValueError, RecursionError):
            pass
    rng = random.Random(20050101)
    f1 = sympy.lambdify(symbols, g, modules="mpmath")
    f2 = sympy.lambdify(symbols, form, modules="mpmath")
    checked = 0
    with mpmath.workdps(40):
        for _ in range(samples * 4):
            point = [mpmath.mpf(lo) + (mpmath.mpf(hi) - mpmath.mpf(lo)) * mpmath.mpf(rng.random())
                     for lo, hi in (ranges[s] for s in symbols)]
            try:
                a, b = f1(*point), f2(*point)
            except (ValueError, ZeroDivisionError):
                continue
            if isinstance(a, mpmath.mpc) or isinstance(b, mpmath.mpc):
                continue  # outside the domain: the guards decide there
            if abs(a - b) > mpmath.mpf(10) ** -30 * (1 + abs(a)):
                raise NotEquivalent(f"differs at {[float(p) for p in point]}: {float(a)!r} vs {float(b)!r}")
            checked += 1
            if checked >= samples:
                return "numerical"
    if checked == 0:
        raise NotEquivalent("could not be compared at any point of the box (undefined everywhere sampled)")
    return "numerical"


def _generated_equivalence(g: sympy.Expr, name: str, form: sympy.Expr, symbols, ranges) -> str:
    """equivalence() of a generated rewrite `name` of g; 'symbolic' without a check for the rewrites that
    are identities by construction (BY_CONSTRUCTION)."""
    if name in BY_CONSTRUCTION and form != g:
        return "symbolic"
    return equivalence(g, form, symbols, ranges)


def candidate_forms(arch, constraint) -> list[Form]:
    """Every accepted form of a constraint: generated rewrites and the file's own alternatives."""
    symbols = [s for s in arch.design_symbols + arch.pose_symbols if constraint.g.has(s)]
    ranges = {p.symbol: (p.lo, p.hi) for p in arch.design + arch.pose}
    forms = []
    for name, g in _rewrites(constraint.g, symbols).items():
        try:
            forms.append(Form(name, g, _generated_equivalence(constraint.g, name, g, symbols, ranges)))
        except ValueError:
            continue  # a rewrite of ours that is not equivalent (a branch of sqrt, say) is dropped
    for name, g in arch.forms.get(constraint.name, {}).items():
        try:
            forms.append(Form(name, g, equivalence(constraint.g, g, symbols, ranges)))
        except ValueError as exc:
            raise ArchitectureError(f"is not equivalent to the constraint: {exc}",
                                    item=f"form '{name}' of constraint '{constraint.name}'") from None
    return forms


def form_of(arch, constraint, name: str) -> Form | None:
    """The form `name` of a constraint: the file's own alternative, or a generated rewrite; None when
    the constraint has no such form (or the rewrite changes nothing)."""
    return _form_verdict(arch, constraint, name)[0]


_VERDICTS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # per architecture, what _rewrite_verdict found


def proved_form(arch, constraint, name: str) -> Form | None:
    """form_of's form when its equivalence is proved (symbolically), else None."""
    form = form_of(arch, constraint, name)
    return form if form is not None and form.equivalence != "numerical" else None


def _form_verdict(arch, constraint, name: str) -> tuple[Form | None, bool]:
    """form_of's answer, and whether it depends on the parameter ranges (an equivalence decided, either
    way, only at sampled points). Each is found once per architecture object (a rewrite and its
    equivalence can take seconds; `forms` and `selection` ask for the same ones)."""
    known = _VERDICTS.setdefault(arch, {})
    key = (constraint.name, name)
    if key not in known:
        known[key] = _rewrite_verdict(arch, constraint, name)[:2]
    return known[key]


_FIND: list = []  # the architecture for _find_one in forked workers


def _find_one(task) -> tuple[Form | None, bool, bool]:
    constraint_name, name = task
    arch = _FIND[0]
    return _rewrite_verdict(arch, arch.constraint(constraint_name), name)


def find_forms(arch, constraints, names: list[str], cache_dir=None) -> None:
    """Find every constraint's form of each name (rewrites and equivalence checks: seconds each), by one
    process per core, and remember them for form_of and selection. The longest kinds first. With
    `cache_dir`, the generated rewrites' verdicts are kept in that cache folder and taken from it
    (rewrite_cache.py): an edited file costs the rewrites of its edited constraints only."""
    known = _VERDICTS.setdefault(arch, {})
    slow = ("trig-product-to-sum", "trig-expanded", "rationalized", "factored")
    order = sorted(names, key=lambda n: slow.index(n) if n in slow else len(slow))
    tasks = [(c.name, n) for n in order for c in constraints if (c.name, n) not in known
             and n not in ("natural",) + DERIVATIVE_FORMS]
    for cname, name in tasks:  # over the budget: not tried (nor taken from the cache), the same everywhere
        if name not in arch.forms.get(cname, {}) and over_budget(arch.constraint(cname).g, name):
            known[cname, name] = (None, False)
    tasks = [t for t in tasks if t not in known]
    store = None if cache_dir is None else Store(cache_dir)
    if store is not None:
        tasks = [t for t in tasks if not _recalled(arch, store, *t)]
    _FIND[:] = [arch]
    try:
        found = fork_map(_find_one, tasks)
    finally:
        _FIND.clear()
    for (cname, name), (form, depends, keep) in zip(tasks, found):
        known[cname, name] = (form, depends)
        if keep and store is not None:
            store.save(arch.constraint(cname).g, name, None if form is None else form.g,
                       None if form is None else form.equivalence)


def recall(arch, spec: str, choice, cache_dir) -> None:
    """find_forms, with the verdicts of the cache folder `cache_dir`, for the rewrites that
    selection(arch, spec, choice) will use."""
    base = split_form(spec)[0]
    if base == "best" and choice is not None:
        for name in sorted(set(choice.forms.values()) - {"natural"}):
            find_forms(arch, [c for c in arch.constraints if choice.forms[c.name] == name], [name], cache_dir)
    elif base not in ("natural", "best"):
        find_forms(arch, arch.constraints, [base], cache_dir)


def _recalled(arch, store, cname: str, name: str) -> bool:
    """Whether the verdict of rewrite `name` of constraint `cname` was in the store (then remembered)."""
    if name in arch.forms.get(cname, {}):
        return False
    g = arch.constraint(cname).g
    found, form, how = store.load(g, name)
    if found:
        _VERDICTS.setdefault(arch, {})[cname, name] = (None if form is None else Form(name, form, how), False)
    return found


def _rewrite_verdict(arch, constraint, name: str) -> tuple[Form | None, bool, bool]:
    """(the form or None, whether that depends on the ranges, whether it may be kept in the cache: a
    generated rewrite's verdict that is a function of the expression alone)."""
    if name in arch.forms.get(constraint.name, {}):
        form = user_form(arch, constraint, name)
        return form, form.equivalence == "numerical", False
    symbols = [s for s in arch.design_symbols + arch.pose_symbols if constraint.g.has(s)]
    if _maker(name, symbols) is None or over_budget(constraint.g, name):  # (over the budget: decided again, cheaply)
        return None, False, False
    g = _rewrite(constraint.g, name, symbols)
    if g is None:  # fails, changes nothing or grows too much
        return None, False, True
    ranges = {p.symbol: (p.lo, p.hi) for p in arch.design + arch.pose}
    try:
        how = _generated_equivalence(constraint.g, name, g, symbols, ranges)
    except NotEquivalent as exc:
        return None, exc.sampled, not exc.sampled
    return Form(name, g, how), how == "numerical", how != "numerical"


@dataclass(frozen=True)
class Selection:
    """What a module computes for each constraint: the expression of g (the constraint as written, or
    one of its forms), the original's domain guards (evaluated beside a form so that it keeps the
    constraint's domain), and which derivative-based refinements are generated ("centered",
    "monotone", "best" = both, or None)."""

    name: str
    gs: tuple[sympy.Expr, ...]
    guards: tuple[tuple[sympy.Expr, ...], ...]
    derivatives: str | None = None
    range_dependent: bool = False   # a form accepted or refused at sampled points of the ranges only
    forms: tuple[str, ...] | None = None  # each constraint's form by name, when they differ (--form best)
    cut: tuple[tuple[str, str], ...] = ()  # (constraint, rewrite) not tried: over the budget (budget.py)


def selection(arch, spec: str = "natural", choice=None):
    """What to generate for a form specification: 'natural', 'best' (per constraint, the form measured
    tightest: `choice`, from best_form.choose), a form name (the file's alternatives, or a generated rewrite
    such as 'rationalized'), 'centered' or 'monotone' (natural, refined by derivatives), or
    NAME+DERIVATIVE (a form, refined by derivatives: centered, monotone, best = both, gradient = the
    programs only). A constraint without the named form keeps its natural form. The selection records the
    rewrites it would have used that were over their budget (best: those the choice did not measure)."""
    base, deriv = split_form(spec)
    if deriv and deriv not in DERIVATIVE_PROGRAMS:
        raise ArchitectureError(f"unknown derivative form {deriv!r} (choose from {', '.join(DERIVATIVE_PROGRAMS)})",
                                item=f"form '{spec}'")
    known_user = {n for forms in arch.forms.values() for n in forms}
    if base not in ("natural", "best") and base not in known_user and base not in REWRITES \
            and not base.startswith("horner-"):
        raise ArchitectureError(f"unknown form {base!r}: neither natural, best, centered, monotone, a "
                                f"generated rewrite ({', '.join(REWRITES)}) nor one of the file's forms "
                                f"({', '.join(sorted(known_user)) or 'none'})", item=f"form '{spec}'")
    if base == "best":
        if choice is None:
            raise ValueError("form 'best': give the choice measured for it (best_form.choose)")
        names, dependent, cut = [choice.forms[c.name] for c in arch.constraints], False, choice.cut
        for name in sorted(set(names) - {"natural"}):  # the chosen rewrites (in parallel; known when measured here)
            find_forms(arch, [c for c, n in zip(arch.constraints, names) if n == name], [name])
    else:
        if base != "natural":
            find_forms(arch, arch.constraints, [base])  # (in parallel)
        names, dependent = [base] * len(arch.constraints), False
        cut = () if base == "natural" else over_budget_rewrites(arch, arch.constraints, [base])
    gs, guards, chosen = [], [], []
    for c, name in zip(arch.constraints, names):
        form, depends = (None, False) if name == "natural" else _form_verdict(arch, c, name)
        dependent |= depends
        if form is None:
            gs.append(c.g)
            guards.append(())
            chosen.append("natural")
        else:
            gs.append(form.g)
            guards.append(tuple(domain_guards(c.g)))
            chosen.append(name)
    return Selection(spec, tuple(gs), tuple(guards), deriv or None, dependent,
                     tuple(chosen) if base == "best" else None, cut)


def user_form(arch, constraint, name: str) -> Form:
    """The file's alternative `name` of a constraint, checked for equivalence."""
    g = arch.forms[constraint.name][name]
    symbols = [s for s in arch.design_symbols + arch.pose_symbols if constraint.g.has(s) or g.has(s)]
    ranges = {p.symbol: (p.lo, p.hi) for p in arch.design + arch.pose}
    try:
        how = equivalence(constraint.g, g, symbols, ranges)
    except ValueError as exc:
        raise ArchitectureError(f"is not equivalent to the constraint: {exc}",
                                item=f"form '{name}' of constraint '{constraint.name}'") from None
    return Form(name, g, how)
