"""Errors a user can cause, each with a one-line message that names the file and the item.

The command line prints these without a traceback; anything else escaping is a bug of ours.
This module imports nothing heavy, so the kernel can use it without sympy.
"""
from __future__ import annotations


class IvdesignError(Exception):
    """Base of every error caused by the user's input or environment (not by a bug of ours)."""


class ArchitectureError(IvdesignError):
    """A malformed architecture: names the file (when known), the item and what is wrong."""

    def __init__(self, message: str, *, item: str | None = None, file: str | None = None,
                 line: int | None = None):
        self.message = message
        self.item = item
        self.file = file
        self.line = line
        super().__init__(self._render())

    def located(self, file: str, line: int | None = None) -> "ArchitectureError":
        """The same error, attributed to a file (and line)."""
        return ArchitectureError(self.message, item=self.item, file=file,
                                 line=line if self.line is None else self.line)

    def _render(self) -> str:
        where = ""
        if self.file is not None:
            where = self.file + (f":{self.line}" if self.line is not None else "") + ": "
        what = f"{self.item}: " if self.item else ""
        return f"{where}{what}{self.message}"


class UnsupportedExpressionError(ArchitectureError):
    """An expression the interval generator cannot print (names the constraint and sub-expression)."""


class BuildError(IvdesignError):
    """Compiling or loading a generated module failed."""


class CompilerNotFoundError(BuildError):
    """No C compiler on this machine (or $CC points at nothing)."""


class CompilerError(BuildError):
    """The C compiler rejected the generated code: carries the command, its stderr and the kept source."""

    def __init__(self, command: list[str], stderr: str, source: str):
        self.command = command
        self.stderr = stderr
        self.source = source
        text = stderr.strip() or "(the compiler printed nothing)"
        super().__init__(
            f"the C compiler failed (source kept at {source})\n"
            f"  command: {' '.join(command)}\n"
            f"  compiler output:\n    " + "\n    ".join(text.splitlines()))
