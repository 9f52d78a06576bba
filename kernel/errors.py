"""Errors of the solve stage that a user can cause (bad options, incompatible files)."""
from __future__ import annotations

from generator.errors import IvdesignError


class SolveError(IvdesignError):
    """A bad solver option, or a results / checkpoint file that does not fit the problem."""
