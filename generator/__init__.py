"""ivdesign's generator: architecture files -> specialised C interval code -> a compiled module.

Stages, one module each:
  architecture.py  the `Architecture` a user writes, validated on construction
  loader.py        loading an architecture file (a path or a bundled name), with located errors
  constants.py     outward-rounded enclosures of exact constants
  lowering.py      sympy -> a straight-line program of interval operations
  schedule.py      common subexpressions across constraints, operations grouped by the constraints using them
  render.py        the program -> C text through the Jinja2 templates in templates/
  toolchain.py     the C compiler and its flags
  build.py         compiling with the C compiler and cffi, cached on disk
  cache.py         the cache folder and its index by architecture source (no sympy)
  module.py        a compiled module seen from numpy (no sympy: the kernel uses it)
  locate.py        finding an architecture file by path or bundled name (no sympy)

Heavy imports (sympy) happen only when an attribute that needs them is used, so that the kernel can load
a compiled module without paying for sympy.
"""
from __future__ import annotations

__version__ = "0.1.0"

_LAZY = {
    "Architecture": "architecture",
    "load_architecture": "loader",
    "bundled_architectures": "locate",
    "find_cached": "cache",
    "generate": "render",
    "compile_architecture": "pipeline",
    "load_module": "module",
    "CompiledModule": "module",
    "Evaluation": "module",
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
