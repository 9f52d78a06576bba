"""Stage 1, the user's model: the `Architecture` of a sympy file, what its expressions may contain, how a
file is found and loaded, and the numbers no generated C reads.

Importing this package imports nothing: `files` and `description` (no sympy) are read by the kernel and
by a cached solve, which never import sympy.
"""
