"""The --form option: the names of the forms, the defaults and how a specification splits into a base form
and a refinement, without sympy (the command line and the kernel read them on a cached solve, which never
imports sympy)."""

DERIVATIVE_FORMS = ("centered", "monotone", "best")
# NAME+gradient: the derivative programs without refining the evaluation (for contraction's gradient step)
DERIVATIVE_PROGRAMS = DERIVATIVE_FORMS + ("gradient",)
# The default of every command: per constraint, the form measured tightest (best_form.py). It is the active
# wrist's rationalized form (tighter and faster than natural), and natural where no rewrite is tighter.
DEFAULT_FORM = "best"
# solve's default on the whole workspace box (--poses box): best refined by monotonicity. There a pose
# parameter in which the pending constraints are monotone over a pair is not bisected (the extremes lie on
# its faces): with solve's default contraction it neglects less of the allowed box than any form alone
# does, in less time than the tightest of them (docs/method.md, "Contraction"). On the check points and segments
# the derivative forms cost more than they give there, and best is the default.
BOX_FORM = "best+monotone"


def default_form(poses: str) -> str:
    """solve's form when --form is left out, for the pose set `poses`."""
    return BOX_FORM if poses == "box" else DEFAULT_FORM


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
