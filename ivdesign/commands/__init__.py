"""The sub-commands of `ivdesign`, one module per group, each with its arguments next to its handler.

Every module has `add_parser(subparsers)`, which registers its sub-command(s) with their handlers
(`set_defaults(func=...)`); `ivdesign.cli` assembles them in the order of GROUPS.
"""
from __future__ import annotations

from . import build, choose, forms, report, solve

GROUPS = (build, solve, forms, choose, report)
