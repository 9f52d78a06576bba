"""ivdesign's generator: architecture files -> specialised C interval code -> a compiled module.

The stages, in pipeline order: a module imports only from its own stage, the stages above it and the
shared modules (tests/test_layout.py checks it, and that this map lists every module):

  shared:            used by every stage and by the kernel (no sympy)
    errors.py          the errors a user can cause, each naming the file and the item
    cores.py           generation work forked over the cores; how many CPUs this process may use
    form_option.py     the --form names (natural, best, ...+monotone), their defaults and parsing
  model/             1. the user's model and its loading
    architecture.py    the `Architecture` a user writes, validated on construction
    constants.py       outward-rounded double enclosures of exact constants
    expressions.py     what an expression may contain: what the generator prints, what has no derivative
    files.py           finding an architecture file by path or bundled name, its digest (no sympy)
    loader.py          running an architecture file, with located errors
    description.py     the numbers no generated C reads: ranges, epsilon, check points, units (no sympy)
    criteria.py        relaxable criteria evaluated on sampled designs (numpy)
  symbolic/          2. the symbolic analyses and forms (sympy)
    analysis.py        derivatives, domain guards and J^-1 of the expressions
    budget.py          which rewrites of a constraint are tried, decided from the expression alone
    forms.py           rewritten forms, their equivalence proofs, the `Selection` a module computes
    rewrite_cache.py   the rewrites of each constraint kept in the cache
  program/           3. the straight-line programs, their schedule and tapes
    lowering.py        sympy -> a straight-line program of interval operations
    structure.py       programs cut by side (design, pose, both) and by owner, shared by every plan
    schedule.py        the constraints' program: common subexpressions, groups by the constraints using them
    refinement.py      the programs of the derivative forms (gradients, guarded forms)
    accuracy.py        the programs of J^-1 and its derivatives
    tape.py            a program as arrays, run by the fixed C without compiling
  emit/              4. emitting C
    render.py          the programs -> C text through the Jinja2 templates in templates/
    runtime.py         the fixed C of templates/runtime/: paths, digest, the cffi declarations (no sympy)
  build/             5. building and caching (no sympy but in signature.py)
    toolchain.py       the C compiler and its flags
    compile.py         generated C -> objects -> a module, cached by key
    cache.py           the cache folder and its indexes
    signature.py       hashes of exactly what shapes a module's C
    module.py          a compiled module seen from numpy (the kernel's interface)
    workers.py         how a cluster worker obtains a module it was not given (a Recipe)
  measure/           6. measuring forms on compiled tapes
    best_form.py       --form best: each constraint's form measured tightest
    tightness.py       `ivdesign forms`: enclosure widths over an inner estimate of the true range
  pipeline.py        an architecture file -> a loaded module, by the cheapest way (every command's entry)

Heavy imports (sympy) happen only when an attribute that needs them is used, and no subpackage imports
anything on its own, so that the kernel can load a compiled module without paying for sympy.
"""
from __future__ import annotations

__version__ = "0.1.0"

_LAZY = {
    "Architecture": "model.architecture",
    "load_architecture": "model.loader",
    "bundled_architectures": "model.files",
    "find_cached": "build.cache",
    "generate": "emit.render",
    "compile_architecture": "pipeline",
    "load_module": "build.module",
    "CompiledModule": "build.module",
    "Evaluation": "build.module",
}

__all__ = sorted(_LAZY) + ["deg", "__version__"]


def __getattr__(name: str):
    if name == "deg":
        import sympy

        return sympy.rad
    if name in _LAZY:
        import importlib

        module = importlib.import_module(f"{__name__}.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'generator' has no attribute {name!r}")
