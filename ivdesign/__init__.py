"""ivdesign: certified optimal design of parallel robots with interval analysis.

The pipeline, one package a stage: architectures/ (sympy files) -> generator/ (C interval code, compiled
with cffi) -> kernel/ (bisection over design and pose boxes) -> ivdesign/ (this command line, and its
Python API: ivdesign/api.py, docs/api.md).

    import ivdesign
    res = ivdesign.solve(ivdesign.load("planar_3rpr"), poses="points")
    res.shares, res.boxes("feasible"), res.save("planar.npz")
"""
from generator import __version__
from generator.errors import ArchitectureError, BuildError, IvdesignError
from kernel.errors import SolveError

from .api import (CATEGORIES, Results, Samples, Selection, Verification, certified_criteria, load, open_results,
                  rank, solve, verify)
from .errors import UsageError

__all__ = ["__version__", "load", "solve", "open_results", "verify", "rank", "certified_criteria", "Results", "Samples", "Selection",
           "Verification", "CATEGORIES", "IvdesignError", "ArchitectureError", "BuildError", "SolveError",
           "UsageError"]
