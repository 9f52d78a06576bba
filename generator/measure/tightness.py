"""How tight each form of each constraint is: enclosure width over an inner estimate of the true range.

On random sub-boxes of APB x workspace of several relative sizes (each side a given fraction of its
range), every form's enclosure (from its compiled module) is compared with an inner estimate of the
exact range of g over the box: the extremes of g found by dense sampling followed by a local
pattern search from the best samples. The ratio width(enclosure) / width(inner estimate) is >= the
true overestimation ratio and >= 1; its median and worst over the boxes of each size are reported.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..build.cache import cache_folder
from ..build.compile import build
from ..cores import fork_map, usable_cpus
from ..emit.render import generate
from ..form_option import split_form
from ..program.schedule import constraints_tape
from ..symbolic.forms import REWRITES, find_forms, form_of, selection
from .best_form import measured_choice, random_boxes

SIZES = (1.0, 1 / 4, 1 / 16, 1 / 64)


@dataclass
class Row:
    """One form of one constraint: ratios per box size."""

    form: str
    equivalence: str
    median: list[float] = field(default_factory=list)
    worst: list[float] = field(default_factory=list)


def inner_range(module, lo: np.ndarray, hi: np.ndarray, samples: int, rng: np.random.Generator):
    """(min, max) of every constraint over each box (rows of lo, hi), from inside: sampling, then a
    pattern search from the best points. Arrays of shape (n_boxes, n_constraints). Every box's samples
    are evaluated in one call, and every search (box, constraint, direction) takes its steps together."""
    nd = module.n_design
    n, dim = lo.shape
    nc = module.n_constraints
    out_lo = np.full((n, nc), np.inf)
    out_hi = np.full((n, nc), -np.inf)
    pts = []
    for b in range(n):  # the draws in the order of the boxes (the same random stream as one box at a time)
        inside = lo[b] + rng.uniform(size=(samples, dim)) * (hi[b] - lo[b])
        corners = np.where(rng.uniform(size=(64, dim)) < 0.5, lo[b], hi[b])
        pts.append(np.vstack([inside, corners]))
    pts = np.stack(pts)                                  # (n, samples + 64, dim)
    g = module.point(pts.reshape(-1, dim)[:, :nd], pts.reshape(-1, dim)[:, nd:]).reshape(n, -1, nc)
    starts, box, column, signs = [], [], [], []
    for b in range(n):
        for j in range(nc):
            col = g[b, :, j]
            ok = ~np.isnan(col)
            if not ok.any():
                continue
            out_lo[b, j] = np.nanmin(col)
            out_hi[b, j] = np.nanmax(col)
            for sign in (1, -1):
                order = np.argsort(sign * np.where(ok, col, np.inf * sign))[:8]
                starts.append(pts[b, order])
                box += [b] * len(order)
                column += [j] * len(order)
                signs += [sign] * len(order)
    if not starts:
        return out_lo, out_hi
    box, column, signs = np.array(box), np.array(column), np.array(signs, dtype=float)
    best = _pattern_search(module, np.vstack(starts), column, signs, lo[box], hi[box])
    for sign, out, reduce in ((1, out_lo, np.fmin), (-1, out_hi, np.fmax)):
        sel = signs == sign
        found = np.full((n, nc), np.nan)  # the best of each search's starts (NaN: none defined)
        reduce.at(found, (box[sel], column[sel]), sign * best[sel])
        out[:] = reduce(out, found)
    return out_lo, out_hi


def _pattern_search(module, x: np.ndarray, column: np.ndarray, sign: np.ndarray, lo: np.ndarray,
                    hi: np.ndarray) -> np.ndarray:
    """Per row, the least value of sign * g_column reachable from x by coordinate steps halving from a
    quarter of the box's width (rows: independent searches in the boxes lo, hi; NaN where undefined)."""
    nd = module.n_design
    rows = np.arange(len(x))
    x = x.copy()
    fx = sign * module.point(x[:, :nd], x[:, nd:])[rows, column]
    step = (hi - lo) / 4
    for _ in range(24):
        for k in range(x.shape[1]):
            for d in (-1, 1):
                y = x.copy()
                y[:, k] = np.clip(y[:, k] + d * step[:, k], lo[:, k], hi[:, k])
                fy = sign * module.point(y[:, :nd], y[:, nd:])[rows, column]
                better = fy < fx
                x[better], fx[better] = y[better], fy[better]
        step = step / 2
    return fx


def form_names(arch, constraints) -> list[str]:
    """natural, the generated rewrites, the file's forms of the constraints, the derivative forms (a
    rewrite that changes none of the constraints is left out of the table when it is measured)."""
    names = ["natural"] + [n for n in REWRITES if not n.startswith("horner")]
    names += [f"horner-{s.name}" for s in arch.design_symbols + arch.pose_symbols
              if any(c.g.has(s) for c in constraints)]
    for c in constraints:
        for name in arch.forms.get(c.name, {}):
            if name not in names:
                names.append(name)
    return names + ["centered", "monotone", "natural+best"]


_JOB: list = []  # (architecture, constraints) for _prepare in forked workers


def _prepare(spec: str):
    """One form's part of the table: (spec, derivative forms or not, {constraint: how it is equivalent}
    for the constraints it changes, and the tape (generator/program/tape.py) of its constraints, or for a
    derivative form the generated C of its module (constraints only)."""
    arch, constraints, choice = _JOB[0]
    base, deriv = split_form(spec)
    choice = choice if base == "best" else None
    sel = selection(arch, spec, choice)
    usable = {}
    for c in constraints:
        if base == "natural":
            usable[c.name] = "derivatives" if deriv else "identical"
        elif base == "best":
            usable[c.name] = f"best: {choice.forms[c.name]}"
        else:
            f = form_of(arch, c, base)
            if f is not None:
                usable[c.name] = f.equivalence
    if not usable:
        return spec, False, usable, None
    if sel.derivatives:
        return spec, True, usable, generate(arch, spec, with_accuracy=False, choice=choice)
    return spec, False, usable, constraints_tape(arch, sel)


def measure(arch, constraint_names: list[str] | None = None, forms: list[str] | None = None, *,
            sizes=SIZES, boxes: int = 20, samples: int = 2000, seed: int = 1, cache_dir=None,
            say=lambda text: None) -> dict[str, list[Row]]:
    """The tightness table: {constraint name: [Row per form]}. The forms are written (sympy) by one
    process per core; their enclosures come from tapes run by the natural module (the same primitives
    as compiled code: nothing to compile), but for the derivative forms, whose modules (constraints
    only) compile while the true ranges are estimated."""
    constraints = [arch.constraint(n) for n in constraint_names] if constraint_names else list(arch.constraints)
    forms = forms or form_names(arch, constraints)
    rng = np.random.default_rng(seed)
    say(f"writing {len(forms)} forms of {len(constraints)} constraint(s)")
    find_forms(arch, constraints, [split_form(spec)[0] for spec in forms], cache_folder(cache_dir))
    choice = None
    if any(split_form(spec)[0] == "best" for spec in forms):  # (measured here, once, for the workers)
        choice = measured_choice(arch, cache_dir)
    _JOB[:] = [(arch, constraints, choice)]
    try:
        prepared = [p for p in fork_map(_prepare, forms) if p[2]]
    finally:
        _JOB.clear()
    natural_module = build(generate(arch, "natural", with_accuracy=False), cache_dir=cache_dir)
    with ThreadPoolExecutor(max_workers=usable_cpus()) as pool:
        compiled = {spec: pool.submit(build, what, cache_dir=cache_dir)
                    for spec, derivative, _, what in prepared if derivative}
        if compiled:
            say(f"compiling the modules of {', '.join(compiled)}")
        box_sets = [random_boxes(arch, size, boxes, rng) for size in sizes]
        inner = []
        for size, (lo, hi) in zip(sizes, box_sets):
            say(f"inner estimates of the true ranges on {boxes} boxes of relative size {size:g}")
            inner.append(inner_range(natural_module, lo, hi, samples, rng))
        modules = {spec: f.result() for spec, f in compiled.items()}
    index = {c.name: arch.constraint_names.index(c.name) for c in constraints}
    table: dict[str, list[Row]] = {c.name: [] for c in constraints}
    nd = len(arch.design)
    for spec, derivative, usable, what in prepared:
        rows = {name: Row(spec, how) for name, how in usable.items()}
        for (lo, hi), (ilo, ihi) in zip(box_sets, inner):
            if derivative:
                ev = modules[spec].evaluate(lo[:, :nd], hi[:, :nd], lo[:, nd:], hi[:, nd:], refine_all=True)
                elo, ehi = ev.lo, ev.hi
            else:
                elo, ehi, _ = natural_module.run_tape(what, lo, hi)
            for name, row in rows.items():
                j = index[name]
                width = ehi[:, j] - elo[:, j]
                true = ihi[:, j] - ilo[:, j]
                ok = np.isfinite(true) & (true > 0)
                ratio = np.where(np.isfinite(width), width, np.inf)[ok] / true[ok]
                row.median.append(float(np.median(ratio)) if len(ratio) else float("nan"))
                row.worst.append(float(np.max(ratio)) if len(ratio) else float("nan"))
        for name, row in rows.items():
            table[name].append(row)
    return table


def render_table(table: dict[str, list[Row]], sizes=SIZES) -> str:
    head = "  ".join(f"{'size ' + format(s, 'g'):>17s}" for s in sizes)
    lines = []
    for name, rows in table.items():
        lines.append(f"constraint {name}: overestimation ratio, median / worst (1 = exact)")
        lines.append(f"  {'form':28s}{head}")
        for row in sorted(rows, key=lambda r: (r.median[-2] if len(r.median) > 1 else r.median[0])):
            cells = "  ".join(f"{m:8.3g} / {w:<8.3g}"[:17].rjust(17) for m, w in zip(row.median, row.worst))
            note = " (equivalence numerical only)" if row.equivalence == "numerical" else ""
            lines.append(f"  {row.form:28s}{cells}{note}")
        lines.append("")
    return "\n".join(lines)


def plot(table: dict[str, list[Row]], folder, sizes=SIZES) -> list:
    """One log-log PNG per constraint: median ratio (solid) and worst (dotted) against box size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pathlib import Path

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, rows in table.items():
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        for row in rows:
            line, = ax.loglog(sizes, row.median, marker="o", label=row.form)
            ax.loglog(sizes, row.worst, linestyle=":", color=line.get_color())
        ax.set_xlabel("relative box size (each side, fraction of its range)")
        ax.set_ylabel("enclosure width / true width")
        ax.set_title(f"{name}: median (solid), worst (dotted)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        path = folder / f"forms-{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
