"""The rewrite budget: which generated rewrites (forms.py) of a constraint are tried, decided from the
expression alone before sympy is asked, so that the same rewrites are offered on every machine whatever
its speed or load.

Some sympy rewrites take minutes on a large expression: multiplying out a product of sums, factoring a
polynomial of high degree, splitting a long product of sines, pairing the terms of a long sum. Each
rewrite's work is estimated by one walk over the expression (how many terms it would write, the degree
of the polynomial it works on, how many pairs of terms it compares), and a rewrite whose estimate exceeds
its budget is not tried: the constraint keeps its other forms, and the cut is recorded (the module's meta,
and what `ivdesign gen` prints). The estimates are integers computed from the tree of the expression,
the same wherever it runs. The budgets are ten times what the bundled mechanisms need or more (the
figures below: sympy 1.14, on the machine they were measured on), and stop the rewrites that would take
more than a second or so there.
"""
from __future__ import annotations

import functools
from math import comb

import sympy

# sympy.count_ops(g) above which no rewrite is tried. Bundled: at most 100. A sum of 300 random monomials
# (954 operations) takes 0.3 s in horner, 5 to 8 s in TR10i (cut by MAX_PAIRS too).
MAX_OPS = 1000
# Terms written: g multiplied out (expanded, collected, factored, horner-<p>: all go through the expanded
# polynomial), its products of sines and cosines split (trig-product-to-sum) or its sines and cosines of
# sums split (trig-expanded). Bundled: at most 81. A product of 8 sums of 3 terms (6561) takes 0.5 s in
# sympy.expand, a product of 10 sines (512 terms) 1.4 s in TR8 (it multiplies out again at each split),
# a product of 11 (1024) 3 s.
MAX_TERMS = 1000
# factored: terms multiplied out times the degree, and the degree (sympy.factor's work grows with both:
# a univariate polynomial of degree 100 takes 0.3 s, of degree 200 3 s). Bundled: at most 770 (77 terms
# of degree 10). (xy + yz + zx + 1)^n - (x + y + z)^n takes 0.6 s at n = 10 (7040), 3 to 4 s at n = 14 (22400).
MAX_FACTOR_WORK = 10000
MAX_DEGREE = 100
# Pairs of terms over the sums of g (trig-contracted: fu's TR10i compares the terms of each sum two by
# two). Bundled: at most 49. A sum of 100 terms (4950 pairs) takes about 1 s, of 132 terms (8646) 2 s.
MAX_PAIRS = 5000

_TRIG = (sympy.sin, sympy.cos)


def _walk(expr, node, memo):
    if expr not in memo:
        memo[expr] = node(expr, [_walk(a, node, memo) for a in expr.args])
    return memo[expr]


def _power_terms(terms: int, n: int) -> int:
    """Terms of (a sum of `terms` terms)**n multiplied out: the monomials of degree n in `terms` letters."""
    return comb(terms + n - 1, n) if terms > 1 else 1


def _operands(e, args):
    """The arguments of a function node that get rewritten: all of a function's, a power's base."""
    return args[:1] if isinstance(e, sympy.Pow) else args


def _product(values) -> int:
    out = 1
    for v in values:
        out *= v
    return out


@functools.lru_cache(maxsize=4096)
def expanded_terms(g: sympy.Expr) -> int:
    """About how many terms sympy.expand(g) writes, counting those inside function arguments and
    denominators (expand multiplies them out too)."""
    def node(e, args):  # (terms of e at its level, terms of e and of everything inside it)
        if not args:
            return 1, 1
        inner = sum(total - top for top, total in args)
        if isinstance(e, sympy.Add):
            top = sum(t for t, _ in args)
        elif isinstance(e, sympy.Mul):
            top = _product(t for t, _ in args)
        elif isinstance(e, sympy.Pow) and e.exp.is_Integer:
            power = _power_terms(args[0][0], abs(int(e.exp)))
            if e.exp > 0:
                top = power
            else:  # 1/(a + b)**n: the denominator multiplied out, one term above it
                top, inner = 1, inner + power
        else:  # a function, or a power with another exponent: one term, its arguments multiplied out
            top, inner = 1, sum(total for _, total in _operands(e, args))
        return top, top + inner
    return _walk(g, node, {})[1]


@functools.lru_cache(maxsize=4096)
def product_terms(g: sympy.Expr) -> int:
    """About how many terms fu's TR8 writes: products multiplied out (as sympy.expand_mul: powers of sums
    are left alone), each product of k sines and cosines (a power counted with its exponent) split into
    2**(k-1) terms."""
    def node(e, args):  # (terms, terms inside as well, sines and cosines when e is a factor)
        if not args:
            return 1, 1, 0
        inner = sum(total - top for top, total, _ in args)
        if isinstance(e, _TRIG):
            return 1, 1 + args[0][1], 1
        if isinstance(e, sympy.Pow) and isinstance(e.base, _TRIG) and e.exp.is_Integer and e.exp > 0:
            return 1, 1 + inner, int(e.exp)
        if isinstance(e, sympy.Add):
            top = sum(t for t, _, _ in args)
        elif isinstance(e, sympy.Mul):
            top = _product(t for t, _, _ in args) * 2 ** max(sum(k for _, _, k in args) - 1, 0)
        else:
            top, inner = 1, sum(total for _, total, _ in _operands(e, args))
        return top, top + inner, 0
    return _walk(g, node, {})[1]


@functools.lru_cache(maxsize=4096)
def trig_terms(g: sympy.Expr) -> int:
    """About how many terms sympy.expand_trig writes: sin(a + b) as sin(a) cos(b) + cos(a) sin(b), so a
    sine of a sum of k terms as 2**(k-1) products (and sin(n x) as n terms), then multiplied out."""
    def node(e, args):
        if not args:
            return 1, 1
        inner = sum(total - top for top, total in args)
        if isinstance(e, (*_TRIG, sympy.tan)):
            coeffs = [t.as_coeff_Mul()[0] for t in sympy.Add.make_args(e.args[0])]
            top = 2 ** (len(coeffs) - 1) * _product(abs(int(c)) if c.is_Integer and c != 0 else 1 for c in coeffs)
        elif isinstance(e, sympy.Add):
            top = sum(t for t, _ in args)
        elif isinstance(e, sympy.Mul):
            top = _product(t for t, _ in args)
        else:
            top, inner = 1, sum(total for _, total in _operands(e, args))
        return top, top + inner
    return _walk(g, node, {})[1]


@functools.lru_cache(maxsize=4096)
def degree(g: sympy.Expr) -> int:
    """The largest total degree of the polynomials in g: g itself, and the arguments of its functions and
    non-integer powers, in their symbols and the functions and powers they hold (each a letter, as
    sympy.Poly takes them)."""
    def node(e, args):  # (degree of e, largest degree inside)
        if not args:
            return (1 if isinstance(e, sympy.Symbol) else 0), 0
        inside = max(d for _, d in args)
        if isinstance(e, sympy.Add):
            return max(t for t, _ in args), inside
        if isinstance(e, sympy.Mul):
            return sum(t for t, _ in args), inside
        if isinstance(e, sympy.Pow) and e.exp.is_Integer:
            return abs(int(e.exp)) * args[0][0], inside
        return 1, max(inside, max(t for t, _ in args))
    return max(_walk(g, node, {}))


@functools.lru_cache(maxsize=4096)
def sum_pairs(g: sympy.Expr) -> int:
    """Pairs of terms over all the sums in g."""
    return sum(comb(len(e.args), 2) for e in sympy.preorder_traversal(g) if isinstance(e, sympy.Add))


@functools.lru_cache(maxsize=4096)
def operations(g: sympy.Expr) -> int:
    return int(sympy.count_ops(g))


def _expanding(g):
    return [("terms multiplied out", expanded_terms(g), MAX_TERMS)]


# Per rewrite: (what is measured, its value, its budget), each checked after MAX_OPS.
_MEASURES = {
    "expanded": _expanding,
    "collected": _expanding,
    "factored": lambda g: [("terms multiplied out", expanded_terms(g), MAX_TERMS), ("degree", degree(g), MAX_DEGREE),
                           ("terms times degree", expanded_terms(g) * degree(g), MAX_FACTOR_WORK)],
    "trig-expanded": lambda g: [("terms with sines of sums split", trig_terms(g), MAX_TERMS)],
    "trig-product-to-sum": lambda g: [("terms with products of sines split", product_terms(g), MAX_TERMS)],
    "trig-contracted": lambda g: [("pairs of terms in sums", sum_pairs(g), MAX_PAIRS)],
    "rationalized": lambda g: [],
}


def over_budget(g: sympy.Expr, rewrite: str) -> str | None:
    """Why rewrite `rewrite` of g is not tried ('terms multiplied out 6561 > 1000'), or None when it is
    within its budget (or is not a generated rewrite)."""
    measures = _MEASURES.get("expanded" if rewrite.startswith("horner-") else rewrite)
    if measures is None:
        return None
    ops = operations(g)
    if ops > MAX_OPS:
        return f"operations {ops} > {MAX_OPS}"
    for what, value, limit in measures(g):
        if value > limit:
            return f"{what} {value} > {limit}"
    return None
