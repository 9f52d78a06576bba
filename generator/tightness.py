"""How tight each form of each constraint is: enclosure width over an inner estimate of the true range.

On random sub-boxes of APB x workspace of several relative sizes (each side a given fraction of its
range), every form's enclosure (from its compiled module) is compared with an inner estimate of the
exact range of g over the box: the extremes of g found by dense sampling followed by a local
pattern search from the best samples. The ratio width(enclosure) / width(inner estimate) is >= the
true overestimation ratio and >= 1; its median and worst over the boxes of each size are reported.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .build import build
from .forms import DERIVATIVE_FORMS, REWRITES, form_of, selection
from .render import generate

SIZES = (1.0, 1 / 4, 1 / 16, 1 / 64)


@dataclass
class Row:
    """One form of one constraint: ratios per box size."""

    form: str
    equivalence: str
    median: list[float] = field(default_factory=list)
    worst: list[float] = field(default_factory=list)


def _boxes(arch, size: float, count: int, rng: np.random.Generator):
    params = arch.design + arch.pose
    lo = np.array([p.lo for p in params])
    hi = np.array([p.hi for p in params])
    width = (hi - lo) * size
    a = lo + rng.uniform(size=(count, len(lo))) * (hi - lo - width)
    return a, a + width


def inner_range(module, lo: np.ndarray, hi: np.ndarray, samples: int, rng: np.random.Generator):
    """(min, max) of every constraint over each box (rows of lo, hi), from inside: sampling, then a
    pattern search from the best points. Arrays of shape (n_boxes, n_constraints)."""
    nd = module.n_design
    n, dim = lo.shape
    nc = module.n_constraints
    out_lo = np.full((n, nc), np.inf)
    out_hi = np.full((n, nc), -np.inf)
    for b in range(n):  # a loop over boxes: each evaluates thousands of points at once
        pts = lo[b] + rng.uniform(size=(samples, dim)) * (hi[b] - lo[b])
        corners = np.where(rng.uniform(size=(64, dim)) < 0.5, lo[b], hi[b])
        pts = np.vstack([pts, corners])
        g = module.point(pts[:, :nd], pts[:, nd:])
        for j in range(nc):
            col = g[:, j]
            ok = ~np.isnan(col)
            if not ok.any():
                continue
            for sign, keep in ((1, "lo"), (-1, "hi")):
                order = np.argsort(sign * np.where(ok, col, np.inf * sign))[:8]
                best = _pattern_search(module, pts[order], j, sign, lo[b], hi[b])
                if keep == "lo":
                    out_lo[b, j] = min(np.nanmin(col), best)
                else:
                    out_hi[b, j] = max(np.nanmax(col), best)
    return out_lo, out_hi


def _pattern_search(module, starts: np.ndarray, j: int, sign: int, lo: np.ndarray, hi: np.ndarray) -> float:
    """Best value of sign * g_j reachable from the starts by coordinate steps halving from 1/4 width."""
    nd = module.n_design
    x = starts.copy()
    fx = sign * module.point(x[:, :nd], x[:, nd:])[:, j]
    step = (hi - lo) / 4
    for _ in range(24):
        for k in range(x.shape[1]):
            if step[k] == 0:
                continue
            for d in (-1, 1):
                y = x.copy()
                y[:, k] = np.clip(y[:, k] + d * step[k], lo[k], hi[k])
                fy = sign * module.point(y[:, :nd], y[:, nd:])[:, j]
                better = fy < fx
                x[better], fx[better] = y[better], fy[better]
        step = step / 2
    finite = fx[~np.isnan(fx)]
    return float(sign * finite.min()) if len(finite) else (np.inf if sign > 0 else -np.inf)


def form_names(arch, constraints) -> list[str]:
    """natural, the generated rewrites some of the constraints have, the file's forms, derivatives."""
    names = ["natural"]
    rewrites = [n for n in REWRITES if not n.startswith("horner")]
    rewrites += [f"horner-{s.name}" for s in arch.design_symbols + arch.pose_symbols]
    for name in rewrites:
        if any(form_of(arch, c, name) is not None for c in constraints):
            names.append(name)
    for c in constraints:
        for name in arch.forms.get(c.name, {}):
            if name not in names:
                names.append(name)
    return names + list(DERIVATIVE_FORMS)


def measure(arch, constraint_names: list[str] | None = None, forms: list[str] | None = None, *,
            sizes=SIZES, boxes: int = 20, samples: int = 2000, seed: int = 1, cache_dir=None,
            say=lambda text: None) -> dict[str, list[Row]]:
    """The tightness table: {constraint name: [Row per form]}."""
    constraints = [arch.constraint(n) for n in constraint_names] if constraint_names else list(arch.constraints)
    forms = forms or form_names(arch, constraints)
    rng = np.random.default_rng(seed)
    natural_module = build(generate(arch, "natural"), cache_dir=cache_dir)
    box_sets = [_boxes(arch, size, boxes, rng) for size in sizes]
    inner = []
    for size, (lo, hi) in zip(sizes, box_sets):
        say(f"inner estimates of the true ranges on {boxes} boxes of relative size {size:g}")
        inner.append(inner_range(natural_module, lo, hi, samples, rng))
    index = {c.name: arch.constraint_names.index(c.name) for c in constraints}
    table: dict[str, list[Row]] = {c.name: [] for c in constraints}
    nd = len(arch.design)
    for spec in forms:
        sel = selection(arch, spec)
        base = spec.partition("+")[0]
        usable = {}
        for c in constraints:
            if base in ("natural",) + DERIVATIVE_FORMS:
                usable[c.name] = "identical" if base == "natural" else "derivatives"
            else:
                f = form_of(arch, c, base)
                if f is not None:
                    usable[c.name] = f.equivalence
        if not usable:
            continue
        say(f"form {spec}: generating and compiling")
        module = build(generate(arch, spec), cache_dir=cache_dir)
        rows = {name: Row(spec, how) for name, how in usable.items()}
        for (lo, hi), (ilo, ihi) in zip(box_sets, inner):
            ev = module.evaluate(lo[:, :nd], hi[:, :nd], lo[:, nd:], hi[:, nd:], refine_all=sel.derivatives is not None)
            for name, row in rows.items():
                j = index[name]
                width = ev.hi[:, j] - ev.lo[:, j]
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
