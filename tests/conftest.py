"""Shared fixtures: a private module cache for the session and strict compilation (-Wall -Werror)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

import pytest
from hypothesis import HealthCheck, settings

# Reproducible property tests: the same examples on every run and machine, whatever else is collected.
# derandomize seeds each test from its own source (and no example database is read), but Hypothesis also
# mixes into its draws the constants it finds in the project's modules imported so far (its "local
# constants", hypothesis.internal.conjecture.providers): that pool grows with what the collected files
# import (test_contract.py brings generator.symbolic.forms, generator.program.schedule, ...), and with it
# the examples changed. It is kept empty; tests/test_reproducible.py checks that the examples no longer depend on it,
# and that every @given test of the suite runs with this profile. (Loaded here, before any test module
# is imported: a test's @settings(...) inherits the profile in effect when its module is imported.)
settings.register_profile("ivdesign", derandomize=True, database=None, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ivdesign")
try:
    from hypothesis.internal.conjecture import providers as _providers
    from hypothesis.internal.constants_ast import Constants as _Constants
except ImportError:  # (a Hypothesis without local constants: nothing to keep empty)
    _providers = None
if _providers is not None and hasattr(_providers, "_get_local_constants"):
    _NO_LOCAL_CONSTANTS = _Constants()
    _providers._get_local_constants = lambda: _NO_LOCAL_CONSTANTS

REPO = Path(__file__).resolve().parent.parent
STRICT_CFLAGS = ("-Wall", "-Wextra", "-Werror")


@pytest.fixture(scope="session", autouse=True)
def module_cache(tmp_path_factory) -> Path:
    """Every build of the session goes to a fresh cache folder (never the user's). Under pytest-xdist
    (`make test` runs the suite on every core) the workers share one: the cache takes a lock per module,
    so a module is built once for the whole session, as without xdist."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        cache = tmp_path_factory.getbasetemp().parent / "ivdesign-cache"
        cache.mkdir(exist_ok=True)
    else:
        cache = tmp_path_factory.mktemp("ivdesign-cache")
    old = os.environ.get("IVDESIGN_CACHE_DIR")
    os.environ["IVDESIGN_CACHE_DIR"] = str(cache)
    yield cache
    if old is None:
        os.environ.pop("IVDESIGN_CACHE_DIR", None)
    else:
        os.environ["IVDESIGN_CACHE_DIR"] = old


@pytest.fixture(scope="session")
def compile_strict(module_cache):
    """compile_strict(arch, form="natural") -> CompiledModule, built with warnings as errors."""
    from generator import compile_architecture

    def _compile(arch, form="natural"):
        return compile_architecture(arch, cache_dir=module_cache, extra_cflags=STRICT_CFLAGS, form=form)

    return _compile


@pytest.fixture(scope="session")
def wrist_arch():
    from generator import load_architecture

    return load_architecture("active_wrist")


@pytest.fixture(scope="session")
def wrist(wrist_arch, compile_strict):
    return compile_strict(wrist_arch)


def exact_g(arch):
    """values(point) -> g_k at (design, pose) for every constraint, at 40 digits with mpmath from the
    architecture's sympy expressions (NaN where undefined): a reference that is not the code under test."""
    import mpmath
    import sympy as sp

    symbols = arch.design_symbols + arch.pose_symbols

    # Real functions, undefined (ValueError) outside their domains as the runtime's are: no complex
    # intermediate, which could become real again further on (sqrt(x)^2 at x < 0).
    def rpow(x, e):
        if x < 0 or (x == 0 and e < 0):
            raise ValueError("outside the domain")
        return mpmath.power(x, e)

    def rlog(x):
        if x <= 0:
            raise ValueError("outside the domain")
        return mpmath.log(x)

    def arc(f):
        def g(x):
            if abs(x) > 1:
                raise ValueError("outside the domain")
            return f(x)
        return g

    real = {"rpow": rpow, "log": rlog, "asin": arc(mpmath.asin), "acos": arc(mpmath.acos)}
    RealPow = sp.Function("rpow")

    def realised(g):  # x**r with r not an integer (sqrt among them): defined for x >= 0 only
        return g.replace(lambda e: e.is_Pow and not e.exp.is_integer, lambda e: RealPow(e.base, e.exp))

    fs = [sp.lambdify(symbols, realised(c.g), modules=[real, "mpmath"]) for c in arch.constraints]

    def values(point):
        out = []
        with mpmath.workdps(40):
            args = [mpmath.mpf(float(x)) for x in point]
            for f in fs:
                try:
                    v = f(*args)
                except (ValueError, ZeroDivisionError, TypeError):  # (TypeError: a comparison with a complex)
                    out.append(np.nan)
                    continue
                out.append(np.nan if isinstance(v, mpmath.mpc) and v.imag != 0 else float(mpmath.re(v)))
        return np.array(out)
    return values


def feasible_samples(outcome, rng, boxes: int) -> list[np.ndarray]:
    """Designs to check in the feasible boxes of a solve: a random corner and a random point of each of
    `boxes` boxes drawn at random (all of them when there are fewer)."""
    lo, hi = outcome.solver.paving.boxes("feasible")
    out = []
    for k in rng.choice(len(lo), size=min(boxes, len(lo)), replace=False):
        out.append(np.where(rng.integers(0, 2, lo.shape[1]) == 1, hi[k], lo[k]))
        out.append(lo[k] + rng.uniform(size=lo.shape[1]) * (hi[k] - lo[k]))
    return out


def witnessed_samples(outcome, rng, count: int) -> tuple[list, np.ndarray]:
    """(design, pose) pairs to check against the infeasible boxes of a solve: a random design of each of
    `count` boxes with a witness pose box, drawn at random, and a random pose of its witness; and the
    indices of the infeasible boxes without one."""
    xlo, xhi = outcome.solver.paving.boxes("infeasible")
    wlo, whi = outcome.solver.paving.witnesses()
    have = ~np.isnan(wlo[:, 0])
    pairs = []
    for k in rng.choice(np.flatnonzero(have), size=min(count, int(have.sum())), replace=False):
        pairs.append((xlo[k] + rng.uniform(size=xlo.shape[1]) * (xhi[k] - xlo[k]),
                      wlo[k] + rng.uniform(size=wlo.shape[1]) * (whi[k] - wlo[k])))
    return pairs, np.flatnonzero(~have)
