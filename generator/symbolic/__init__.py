"""Stage 2, the symbolic analyses and forms (sympy): derivatives, domain guards and J^-1 of the model's
expressions, and the rewritten forms of each constraint (within a budget, kept in the cache), which the
`Selection` a module computes is made of.

Importing this package imports nothing.
"""
