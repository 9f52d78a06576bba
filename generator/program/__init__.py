"""Stage 3, the straight-line programs: sympy expressions lowered to interval operations, cut by side and
by owner, scheduled into guarded groups (the constraints, their derivative forms, J^-1), and the same
programs as tapes (arrays run by the fixed C without compiling).

Importing this package imports nothing.
"""
