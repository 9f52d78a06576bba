"""ivdesign: certified optimal design of parallel robots with interval analysis.

The pipeline, one package a stage: architectures/ (sympy files) -> generator/ (C interval code, compiled
with cffi) -> kernel/ (bisection over design and pose boxes) -> ivdesign/ (this command line).
"""
from generator import __version__

__all__ = ["__version__"]
