"""A straightforward pure-Python implementation of the paper's loops (section 4.2) over mpmath's
interval arithmetic (mpmath.iv), on check segments: the yardstick ivdesign is measured against.

No batching, no inheritance between design boxes, no pose-part caching: loop 1 over design boxes in
the order they are created, loop 2 over the pose boxes of each, starting again from the whole check
segments for every design box, exactly as the paper writes it.
"""
from __future__ import annotations

import time
from fractions import Fraction
from itertools import combinations

import sympy
from mpmath import iv


class IntervalProgram:
    """The constraints g(P, Q) of an architecture, evaluated in mpmath.iv by walking sympy trees."""

    def __init__(self, arch):
        self.symbols = arch.design_symbols + arch.pose_symbols
        self.replacements, self.reduced = sympy.cse([c.g for c in arch.constraints], order="canonical")
        self.strict = [c.strict for c in arch.constraints]

    def __call__(self, values: list) -> list:
        env = dict(zip(self.symbols, values))
        for sym, expr in self.replacements:
            env[sym] = self._eval(expr, env)
        return [self._eval(e, env) for e in self.reduced]

    def _eval(self, e, env):
        if e in env:
            return env[e]
        if e.is_Number or not e.free_symbols:
            return _constant(e)
        args = [self._eval(a, env) for a in e.args]
        if e.is_Add:
            out = args[0]
            for a in args[1:]:
                out = out + a
            return out
        if e.is_Mul:
            out = args[0]
            for a in args[1:]:
                out = out * a
            return out
        if e.is_Pow:
            base, exp = args[0], e.exp
            if exp == sympy.Rational(1, 2):
                return iv.sqrt(base)
            if exp == sympy.Rational(-1, 2):
                return 1 / iv.sqrt(base)
            if exp.is_Integer:
                return base ** int(exp)
            raise NotImplementedError(e)
        for func, ivfunc in ((sympy.sin, iv.sin), (sympy.cos, iv.cos), (sympy.exp, iv.exp), (sympy.log, iv.log)):
            if isinstance(e, func):
                return ivfunc(args[0])
        raise NotImplementedError(type(e).__name__)


def _constant(e):
    if e.is_Rational:
        return iv.mpf(Fraction(int(e.p), int(e.q)).numerator) / int(e.q)
    return iv.mpf(str(sympy.N(e, 40)))


def _f(program, P, Q) -> int:
    """The paper's F(P, Q): -1 some constraint certainly violated, 1 all satisfied, 0 otherwise."""
    try:
        values = program(P + Q)
    except (ValueError, ZeroDivisionError):  # a square root of a partly negative interval
        return 0
    result = 1
    for g in values:
        if g.a > 0:
            return -1
        if g.b > 0:
            result = 0
    return result


def solve(arch, eps_scale: float = 1.0, varpi: float = 1 / 32, time_limit: float = 3600.0) -> dict:
    """Feasible, neglected and infeasible volumes on the check segments, and counts."""
    start = time.perf_counter()
    iv.prec = 53
    program = IntervalProgram(arch)
    eps = [p.epsilon * eps_scale for p in arch.design]
    points = [[(lo + hi) / 2 for lo, hi in zip(c.lo, c.hi)] for c in arch.checkpoints]
    segments = list(combinations(range(len(points)), 2))

    def pose(seg, l0, l1):
        m1, m2 = points[seg[0]], points[seg[1]]
        lam = iv.mpf([l0, l1])
        return [iv.mpf(a) + lam * (iv.mpf(b) - iv.mpf(a)) for a, b in zip(m1, m2)]

    todo = [[(p.lo, p.hi) for p in arch.design]]
    volume = {"feasible": 0.0, "neglected": 0.0, "infeasible": 0.0}
    tested = pairs = 0
    i = 0
    while i < len(todo):
        if time.perf_counter() - start > time_limit:
            raise TimeoutError("reference solve over its time limit")
        box = todo[i]
        i += 1
        tested += 1
        P = [iv.mpf([lo, hi]) for lo, hi in box]
        vol = 1.0
        for lo, hi in box:
            vol *= hi - lo
        queue = [(s, 0.0, 1.0) for s in segments]  # loop 2 starts from the whole segments
        j, verdict = 0, 1
        while j < len(queue):
            seg, l0, l1 = queue[j]
            j += 1
            pairs += 1
            f = _f(program, P, pose(seg, l0, l1))
            if f == -1:
                verdict = -1
                break
            if f == 0:
                if l1 - l0 < varpi:
                    verdict = 0
                    break
                mid = (l0 + l1) / 2
                queue += [(seg, l0, mid), (seg, mid, l1)]
        if verdict == 1:
            volume["feasible"] += vol
        elif verdict == -1:
            volume["infeasible"] += vol
        elif all(hi - lo < e for (lo, hi), e in zip(box, eps)):
            volume["neglected"] += vol
        else:
            k = max(range(len(box)), key=lambda d: (box[d][1] - box[d][0]) / eps[d])
            lo, hi = box[k]
            mid = (lo + hi) / 2
            todo.append(box[:k] + [(lo, mid)] + box[k + 1:])
            todo.append(box[:k] + [(mid, hi)] + box[k + 1:])
    return {"volumes": volume, "boxes_tested": tested, "pair_evaluations": pairs,
            "seconds": time.perf_counter() - start}
