"""Rendering: a scheduled Plan -> C source text, through the Jinja2 templates in `templates/`.

Pure functions of the architecture: no file is written and no compiler is run here, so code
generation is testable on its own. The output is deterministic (a test checks it across
PYTHONHASHSEED values).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from importlib import resources

import jinja2

from .. import __version__
from ..model.architecture import Architecture
from ..model.constants import c_double
from ..model.description import Description, describe
from ..program.accuracy import accuracy_plan
from ..program.lowering import Op
from ..program.refinement import refined
from ..program.schedule import Plan, contract_tape, plan
from ..program.tape import c_arrays
from ..symbolic.forms import selection

_WORDS = 8  # declarations per line


@dataclass(frozen=True)
class Generated:
    """The generated C of one module, ready to be written and compiled: its translation units (the fixed C
    they include and link with is generator/emit/runtime.py's)."""

    name: str
    files: dict[str, str]  # file name -> text: the constraints (name.c), J^-1 and its derivative programs
    plan: Plan | None
    seconds: float
    description: Description | None = None   # the numbers the C does not hold
    accuracy: bool = False                   # J^-1's units are among the files
    range_dependent: bool = False            # the C depends on the ranges (forms.selection)

    @property
    def module_file(self) -> str:
        return f"{self.name}.c"



def _c_comment(text: str) -> str:
    return " ".join(str(text).replace("*/", "* /").split())


def _declarations(names, ctype: str, init: str = "") -> list[str]:
    names = list(names)
    return [f"{ctype} " + ", ".join(n + init for n in names[i:i + _WORDS]) + ";"
            for i in range(0, len(names), _WORDS)]


def _guard(users) -> str:
    words: dict[int, int] = {}
    for j in users:
        words[j // 64] = words.get(j // 64, 0) | (1 << (j % 64))
    return " || ".join(f"(mask[{w}] & {bits:#x}ULL)" for w, bits in sorted(words.items()))


def _word_bits(indices, word: int) -> str:
    """The bits of `indices` that fall in 64-bit word `word`, in hex."""
    return hex(sum(1 << (i % 64) for i in indices if i // 64 == word))


def _iv_statement(op: Op) -> str:
    args = list(op.args)
    if op.func == "sincos":
        s, c = op.targets
        return f"iv_sincos({args[0]}, &{s}, &{c});"
    if op.power is not None:
        args.append(str(op.power))
    if op.flag is not None:
        args.append("&" + op.flag)
    return f"{op.targets[0]} = iv_{op.func}({', '.join(args)});"


class _PointNames:
    """Operand names in the point evaluator: constants are their nearest doubles (K3 -> K3p)."""

    def __init__(self, plan_: Plan):
        self.constants = {k.name for k in plan_.constants}

    def operand(self, name: str) -> str:
        return name + "p" if name in self.constants else name

    def statement(self, op: Op) -> str:
        args = [self.operand(a) for a in op.args]
        if op.func == "sincos":
            s, c = op.targets
            return f"double {s}, {c}; pt_sincos({args[0]}, &{s}, &{c});"
        if op.power is not None:
            args.append(str(op.power))
        return f"const double {op.targets[0]} = pt_{op.func}({', '.join(args)});"


def _environment() -> jinja2.Environment:
    folder = resources.files("templates")
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(folder)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters.update(c_double=c_double, c_comment=_c_comment, declarations=_declarations,
                       guard=_guard, iv_statement=_iv_statement, word_bits=_word_bits,
                       form_name=lambda bits: {0: "none: for contraction's gradient step", 1: "centred", 2: "monotonicity", 3: "centred and monotonicity"}[bits])
    return env


def metadata(arch: Architecture, plan_: Plan, accuracy: dict | None = None) -> dict:
    """What a compiled module says about itself (`CompiledModule.meta`, with the numbers of its
    description.Description): only what shapes its C, so that editing a range, an epsilon or a check point
    does not change it. The key "accuracy" (AccuracyUnits.meta) only for modules with an inverse Jacobian,
    "forms" only for --form best, "cut" only when a rewrite was over its budget, "rough" (the constraints
    whose derivatives cannot be enclosed) only for a derivative form with some."""
    meta = {
        "name": arch.name,
        "ivdesign": __version__,
        "design": [{"name": p.name} for p in arch.design],
        "pose": [{"name": p.name} for p in arch.pose],
        "constraints": [{"name": o.name, "text": o.text, "g": o.g_text, "kind": o.kind,
                         "strict": o.strict,
                         # how often each parameter occurs in g: a pose parameter occurring once cannot
                         # tighten g's enclosure by being bisected
                         "occurrences": {s.name: int(c.g.count(s)) for s in arch.design_symbols + arch.pose_symbols}}
                        for o, c in zip(plan_.outputs, arch.constraints)],
        "operations": plan_.n_ops,
        "form": plan_.selection,
    }
    if plan_.forms is not None:  # --form best: what was chosen for each constraint
        meta["forms"] = {c.name: f for c, f in zip(arch.constraints, plan_.forms)}
    if plan_.cut:  # [constraint, rewrite] not tried, over the budget (budget.py)
        meta["cut"] = [list(pair) for pair in plan_.cut]
    if plan_.gradient is not None and plan_.gradient.program.rough:  # no derivative for the gradient step
        meta["rough"] = [arch.constraints[j].name for j in sorted(plan_.gradient.program.rough)]
    if accuracy is not None:
        meta["accuracy"] = accuracy
    return meta


@dataclass(frozen=True)
class AccuracyUnits:
    """The translation units of J^-1 and of its derivative programs, and what the module says of them.
    They depend on neither the form nor the constraints, so they are generated once per J^-1 (the
    cache keeps them: signature.jinv_key)."""

    files: dict[str, str]
    meta: dict


def accuracy_units(arch: Architecture) -> AccuracyUnits | None:
    """J^-1's units for `arch` (None without actuators nor an explicit J^-1)."""
    acc = accuracy_plan(arch)
    if acc is None:
        return None
    env = _environment()
    common = {"version": __version__, "name": arch.name}
    files = {f"{arch.name}_accuracy.c": env.get_template("accuracy.c.j2").render(**common, acc=acc)}
    for g in acc.gradients:
        files[f"{arch.name}_jinv_{g.cname}.c"] = env.get_template("jinv_gradient.c.j2").render(**common, acc=acc, g=g)
    meta = {"actuators": [str(rho) for rho in arch.actuators], "error_coordinates": list(arch.error_coordinates),
            "inverse_jacobian": "explicit" if acc.explicit else "derived", "rows": acc.n_act,
            "operations": acc.n_ops}
    return AccuracyUnits(files, meta)


def _c_string_chunks(text: str, width: int = 96) -> list[str]:
    escape = {"\\": "\\\\", '"': '\\"', "?": "\\?"}
    return ["".join(escape.get(ch, ch) for ch in text[i:i + width]) for i in range(0, len(text), width)]


def _derivative_programs(plan_: Plan) -> dict:
    """The programs of the derivative-based forms: {C function: (Owned program, its input array, what it
    computes)}, each printed in a unit of its own."""
    if plan_.gradient is None:
        return {}
    out = {"value_pair": (plan_.gradient.value, "X", "g_j over the pair X, owner by owner (the forms' centres and faces)"),
           "grad_pair": (plan_.gradient.program, "X", "d g_j / d x_v over the pair X (design then pose)"),
           "grad_design": (plan_.gradient.design, "X", "d g_j / d p_v over the pair X (the pose slots 0)")}
    gd = plan_.guards
    if gd is not None:
        out |= {"guard_args": (gd.args, "X", "the arguments b_k of the guarded sub-expressions w_k = f_k(b_k)"),
                "guard_args_grad": (gd.args_grad, "X", "d b_k / d x_v"),
                "guard_args_grad_design": (gd.args_grad_design, "X", "d b_k / d p_v (the pose slots 0)"),
                "guard_apply": (gd.apply, "B", "u_k = f_k(b_k) from the enclosures B of the arguments"),
                "guard_h": (gd.h, "X", "H_j(x, u): the constraints with the guarded sub-expressions as variables"),
                "guard_h_grad": (gd.h_grad, "X", "d H_j / d (x, u)"),
                "guard_h_grad_design": (gd.h_grad_design, "X", "d H_j / d (p, u) (the pose slots 0)")}
    return out


def generate(arch: Architecture, form: str = "natural", *, accuracy: AccuracyUnits | None = None,
             with_accuracy: bool = True, choice=None) -> Generated:
    """The C sources for `arch`, its constraints written in `form` (see forms.selection); raises
    UnsupportedExpressionError for an unprintable expression. `accuracy`: J^-1's units when already
    generated (else generated here); `with_accuracy=False`: a module of the constraints only; `choice`:
    what --form best chose (best_form.choose), for that form."""
    start = time.perf_counter()
    chosen = selection(arch, form, choice)
    plan_ = refined(arch, chosen, plan(arch, chosen))
    if accuracy is None and with_accuracy:
        accuracy = accuracy_units(arch)
    env = _environment()
    point = _PointNames(plan_)
    env.filters.update(pt_statement=point.statement, pt_operand=point.operand)
    meta = json.dumps(metadata(arch, plan_, accuracy.meta if accuracy else None), sort_keys=True,
                      separators=(",", ":"))
    common = {"version": __version__, "name": arch.name}
    derivatives = _derivative_programs(plan_)
    files = {f"{arch.name}.c": env.get_template("module.c.j2").render(**common, plan=plan_),
             f"{arch.name}_form.c": env.get_template("form.c.j2").render(
                 **common, plan=plan_, meta_chunks=_c_string_chunks(meta), derivatives=list(derivatives))}
    sizes, arrays = c_arrays(contract_tape(arch, chosen))
    files[f"{arch.name}_contract.c"] = env.get_template("contract_tape.c.j2").render(
        **common, form=form, sizes=sizes, arrays=arrays)
    for function, (program, array, what) in derivatives.items():
        files[f"{arch.name}_d_{function}.c"] = env.get_template("derivative.c.j2").render(
            **common, function=function, program=program, array=array, what=what)
    if accuracy is not None:
        files.update(accuracy.files)
    return Generated(arch.name, files, plan_, time.perf_counter() - start, describe(arch), accuracy is not None,
                     chosen.range_dependent)
