"""Stage 5, building and caching: the C compiler and its flags, generated C compiled into a module (objects
and modules cached by key), the cache's indexes and signatures, and a compiled module seen from numpy,
loaded here or by a cluster worker.

Importing this package imports nothing: the kernel and a cached solve load modules through `module`,
`cache` and `workers` without sympy.
"""
