"""The command line's own error: a bad option value or input file, reported in one line (exit 2)."""
from __future__ import annotations

from generator.errors import IvdesignError


class UsageError(IvdesignError):
    """A bad command-line value, or an input or output file that cannot be used."""
