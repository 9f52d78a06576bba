"""ivdesign's kernel: the bisection engine that drives a compiled module with numpy arrays in batches.

It knows nothing of sympy: it sees a compiled module (`generator.module.CompiledModule`, whose C interface
is documented in templates/ivd_api.h.j2) and numpy arrays. The solver itself (paper section 4.2) is the
next stage of the project.
"""
