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

from . import __version__
from .architecture import Architecture
from .constants import c_double
from .accuracy import AccuracyPlan, accuracy_plan
from .forms import selection
from .lowering import Op
from .refinement import refined
from .schedule import Plan, plan

_WORDS = 8  # declarations per line


@dataclass(frozen=True)
class Generated:
    """The C sources of one module, ready to be written and compiled."""

    name: str
    files: dict[str, str]  # file name -> text: the module, the runtime header, the API header
    cdef: str  # the declarations cffi needs
    plan: Plan
    seconds: float
    source_sha256: str | None = None
    accuracy: AccuracyPlan | None = None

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
                       form_name=lambda bits: {1: "centred", 2: "monotonicity", 3: "centred and monotonicity"}[bits])
    return env


def _accuracy_meta(arch: Architecture, acc: AccuracyPlan) -> dict:
    defaults = arch.accuracy
    return {
        "actuators": [str(rho) for rho in arch.actuators],
        "error_coordinates": list(arch.error_coordinates),
        "inverse_jacobian": "explicit" if acc.explicit else "derived",
        "rows": acc.n_act,
        "operations": acc.n_ops,
        "delta_x": None if defaults is None else [
            {"name": c, "value": str(v), "lo": b[0], "hi": b[1]}
            for c, v, b in zip(arch.error_coordinates, defaults.delta_x, defaults.delta_x_bounds)],
        "delta_rho": None if defaults is None else [
            {"value": str(v), "lo": b[0], "hi": b[1]} for v, b in zip(defaults.delta_rho, defaults.delta_rho_bounds)],
    }


def metadata(arch: Architecture, plan_: Plan, acc: AccuracyPlan | None = None) -> dict:
    """What a compiled module says about itself (read back by `CompiledModule.meta`); the key
    "accuracy" only for modules with an inverse Jacobian."""
    meta = {
        "name": arch.name,
        "ivdesign": __version__,
        "source_sha256": arch.source_sha256,
        "design": [{"name": p.name, "lo": p.lo, "hi": p.hi, "epsilon": p.epsilon} for p in arch.design],
        "pose": [{"name": p.name, "lo": p.lo, "hi": p.hi} for p in arch.pose],
        "checkpoints": [{"name": c.name, "lo": list(c.lo), "hi": list(c.hi)} for c in arch.checkpoints],
        "constraints": [{"name": o.name, "text": o.text, "g": o.g_text, "kind": o.kind,
                         "strict": o.strict,
                         # how often each parameter occurs in g: a pose parameter occurring once cannot
                         # tighten g's enclosure by being bisected
                         "occurrences": {s.name: int(c.g.count(s)) for s in arch.design_symbols + arch.pose_symbols}}
                        for o, c in zip(plan_.outputs, arch.constraints)],
        "operations": plan_.n_ops,
        "form": plan_.selection,
    }
    if acc is not None:
        meta["accuracy"] = _accuracy_meta(arch, acc)
    if arch.requirements is not None:
        meta["requirements"] = arch.requirements
    return meta


def _c_string_chunks(text: str, width: int = 96) -> list[str]:
    escape = {"\\": "\\\\", '"': '\\"', "?": "\\?"}
    return ["".join(escape.get(ch, ch) for ch in text[i:i + width]) for i in range(0, len(text), width)]


def generate(arch: Architecture, form: str = "natural") -> Generated:
    """The C sources for `arch`, its constraints written in `form` (see forms.selection); raises
    UnsupportedExpressionError for an unprintable expression."""
    start = time.perf_counter()
    chosen = selection(arch, form)
    plan_ = refined(arch, chosen, plan(arch, chosen))
    acc = accuracy_plan(arch)
    env = _environment()
    point = _PointNames(plan_)
    env.filters.update(pt_statement=point.statement, pt_operand=point.operand)
    meta = json.dumps(metadata(arch, plan_, acc), sort_keys=True, separators=(",", ":"))
    common = {"version": __version__}
    runtime = (resources.files("templates") / "runtime" / "ivruntime.h").read_text()
    api = env.get_template("ivd_api.h.j2").render(**common, cdef=False, accuracy=acc is not None)
    cdef = env.get_template("ivd_api.h.j2").render(**common, cdef=True, accuracy=acc is not None)
    module = env.get_template("module.c.j2").render(
        **common, name=arch.name, plan=plan_, acc=acc, meta_chunks=_c_string_chunks(meta),
        source_name=(arch.file or "<memory>").replace("\\", "/").rsplit("/", 1)[-1],
        source_sha256=arch.source_sha256 or "-")
    files = {f"{arch.name}.c": module, "ivruntime.h": runtime, "ivd_api.h": api}
    return Generated(arch.name, files, cdef, plan_, time.perf_counter() - start, arch.source_sha256, acc)
