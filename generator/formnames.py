"""The names of the forms, without sympy (the command line and the kernel read them on a cached solve,
which never imports sympy)."""

DERIVATIVE_FORMS = ("centered", "monotone", "best")
# NAME+gradient: the derivative programs without refining the evaluation (for contraction's gradient step)
DERIVATIVE_PROGRAMS = DERIVATIVE_FORMS + ("gradient",)
# The default of every command: per constraint, the form measured tightest (choice.py). It is the active
# wrist's rationalized form (tighter and faster than natural), and natural where no rewrite is tighter.
DEFAULT_FORM = "best"


def split_form(spec: str) -> tuple[str, str | None]:
    """(base form, derivative refinement or None) of a form specification: 'rationalized+best' ->
    ('rationalized', 'best'); a bare 'centered' or 'monotone' is natural refined so; a bare 'best' is the
    base form chosen per constraint, unrefined."""
    base, _, deriv = spec.partition("+")
    if not deriv and base in ("centered", "monotone", "gradient"):
        return "natural", base
    return base, deriv or None


def shape_form(form: str, forms: dict[str, str] | None) -> str:
    """The form as it shapes a module's C (signature.shape_key): with --form best, the choice made for
    each constraint ({constraint: form}, as the module's meta and the results record it)."""
    if not forms:
        return form
    return f"{form}|best:" + ",".join(f"{c}={f}" for c, f in forms.items())
