"""The names of the derivative-based forms, without sympy (the command line and the kernel read them on a
cached solve, which never imports sympy)."""

DERIVATIVE_FORMS = ("centered", "monotone", "best")
# NAME+gradient: the derivative programs without refining the evaluation (for contraction's gradient step)
DERIVATIVE_PROGRAMS = DERIVATIVE_FORMS + ("gradient",)
