"""`ivdesign report RESULTS`: one self-contained HTML file (PNG figures inlined) about a results file.

- the run: architecture, pose set, epsilon, requirements, volumes and counts, versions;
- a bar of the shares of the allowed box (feasible, neglected, infeasible, pending);
- where the good designs are, per pair (a, b) of design parameters: the share of the designs with
  those values of a and b (the other parameters anywhere in their ranges) that is feasible, neglected
  or infeasible, on a grid of cells (ivdesign/shares.py, exact): the feasible share as a heat map with
  contours of the infeasible share for every pair, and one panel per category for each --pair;
- with --design: the slices of the paving through that design, per pair (a, b): the rectangles in
  which the plane of a and b, the other parameters at the design's values, cuts the boxes
  (ivdesign/slices.py, exact), coloured by category;
- with criteria in the architecture file: the criteria of the box centres of the valid boxes as a
  scatter, with the Pareto-optimal designs marked;
- with a drawing in the architecture file: one design drawn at up to four check points.
Each figure comes with a caption that says how to read it; axes and values carry the units the
architecture file declares (ivdesign/units.py).
"""
from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import numpy as np

from . import units as unit_text
from .designs import write_atomically
from .shares import CATEGORIES, all_pairs, shares
from .slices import slices

COLOURS = {"infeasible": "#d62728", "neglected": "#f2b134", "feasible": "#2ca02c", "pending": "#7f7f7f"}
ORDER = ("infeasible", "neglected", "feasible")


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _percent_axis(cbar) -> None:
    cbar.set_ticks([0, 25, 50, 75, 100])
    cbar.set_ticklabels(["0%", "25%", "50%", "75%", "100%"])


def _share_panel(ax, share: np.ndarray, a: int, b: int, labels, apb_lo, apb_hi, cmap: str):
    """A heat map of one category's share over the (a, b) cells (share indexed [a-bin, b-bin]); `labels`:
    the axis label of each parameter (with its unit)."""
    im = ax.imshow(100 * share.T, origin="lower", extent=(apb_lo[a], apb_hi[a], apb_lo[b], apb_hi[b]),
                   aspect="auto", cmap=cmap, vmin=0, vmax=100, interpolation="nearest")
    ax.set_xlabel(labels[a])
    ax.set_ylabel(labels[b])
    return im


def _contours(ax, share: np.ndarray, a: int, b: int, apb_lo, apb_hi) -> None:
    """Lines where the infeasible share is 10%, 50% (thick) and 90%."""
    import warnings

    g = share.shape[0]
    xa = apb_lo[a] + (np.arange(g) + 0.5) * (apb_hi[a] - apb_lo[a]) / g
    xb = apb_lo[b] + (np.arange(g) + 0.5) * (apb_hi[b] - apb_lo[b]) / g
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a share that never crosses a level draws no line
        ax.contour(xa, xb, 100 * share.T, levels=[10, 50, 90], colors=COLOURS["infeasible"],
                   linewidths=[0.6, 1.4, 0.6])


MATRIX_CAPTION = (
    "Each panel is the plane of two design parameters over their allowed ranges, cut into {g} x {g} cells. "
    "Colour: the share of the designs with those two values (every other parameter anywhere in its allowed "
    "range) that lie in feasible boxes, from 0 (white) to 100% (dark green). Red lines: where the infeasible "
    "share is 10%, 50% (thick) and 90%; the rest of a cell is neglected (undecided at epsilon) or pending. "
    "Why this and not a projection of the boxes: a projection is green wherever a single feasible box lies "
    "above a point ({covered} of the cells of these panels here); the share says how much of the remaining "
    "design space still works at that point, so the dark cells are where to choose the two parameters, and "
    "the red lines mark where choosing them already rules out much of the rest. {units}")
PAIR_CAPTION = (
    "The same {g} x {g} cells of the ({a}, {b}) plane, one panel per category: the share of the designs with "
    "those values of {a} and {b} (every other parameter anywhere in its range) that is feasible, neglected "
    "(undecided at epsilon: a finer epsilon or a tighter form may decide it) and infeasible; in every cell "
    "they add up to 100% (with the pending share of an unfinished run). The cross marks the cell with the "
    "largest feasible share. {units}")
SLICE_CAPTION = (
    "Each panel is the plane of two design parameters over their allowed ranges, every other design parameter "
    "fixed at its value in the design {design} (the cross). Each rectangle is where that plane cuts a box of "
    "the paving, coloured by the box's category: green feasible (every design of the rectangle, the other "
    "parameters at the design's values, is proved to meet the requirements), orange neglected (undecided at "
    "epsilon), red infeasible{pending}. Unlike the shares, nothing is averaged over the other parameters: this "
    "is the paving itself through this design, so the green around the cross shows how far {which} can move, "
    "the others kept, with the design still proved feasible. Where the design lies on a face between boxes, the "
    "boxes on both sides are drawn. {units}")


def _pair_matrix(d: int, extra_height: float = 0.0):
    """(figure, axes, panels): the lower-triangular matrix of panels of every pair of d design parameters
    (the panels above the diagonal switched off); panels: (axes, c, r) of each pair c < r."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(d - 1, d - 1, figsize=(2.4 * (d - 1) + 1.2, 2.4 * (d - 1) + extra_height),
                             squeeze=False, constrained_layout=True)
    panels = []
    for r in range(1, d):
        for c in range(d - 1):
            if c >= r:
                axes[r - 1][c].axis("off")
            else:
                panels.append((axes[r - 1][c], c, r))
    return fig, axes, panels


def _share_matrix(sh: dict, names, labels, apb_lo, apb_hi, grid: int):
    d = len(names)
    fig, axes, panels = _pair_matrix(d)
    im = None
    for ax, c, r in panels:
        im = _share_panel(ax, sh[(c, r)]["feasible"], c, r, labels, apb_lo, apb_hi, "Greens")
        _contours(ax, sh[(c, r)]["infeasible"], c, r, apb_lo, apb_hi)
        if r != d - 1:
            ax.set_xlabel("")
        if c != 0:
            ax.set_ylabel("")
    label = "feasible share of the designs with these two values"
    if d >= 3:  # the colour scale and the lines' legend in the empty upper-right panel
        key = axes[0][d - 2]
        cbar = fig.colorbar(im, cax=key.inset_axes([0.0, 0.62, 1.0, 0.12]), orientation="horizontal", label=label)
        from matplotlib.lines import Line2D

        key.legend([Line2D([], [], color=COLOURS["infeasible"], linewidth=w) for w in (1.4, 0.6)],
                   ["infeasible share 50%", "infeasible share 10%, 90%"], loc="lower center", frameon=False,
                   fontsize=8)
    else:
        cbar = fig.colorbar(im, ax=axes, shrink=0.8, label=label)
    _percent_axis(cbar)
    fig.suptitle(f"where the feasible designs are ({grid} x {grid} cells a pair)")
    return fig


def _pair_figure(sh: dict, a: int, b: int, names, labels, units: dict, apb_lo, apb_hi, grid: int):
    import matplotlib.pyplot as plt

    shown = [("feasible", "Greens"), ("neglected", "Oranges"), ("infeasible", "Reds")]
    if sh.get("pending") is not None and sh["pending"].max() > 0:
        shown.append(("pending", "Greys"))
    fig, axes = plt.subplots(1, len(shown), figsize=(4.6 * len(shown), 4.2), squeeze=False,
                             constrained_layout=True)
    f = sh["feasible"]
    ga, gb = np.unravel_index(int(np.argmax(f)), f.shape)
    at_a = apb_lo[a] + (ga + 0.5) * (apb_hi[a] - apb_lo[a]) / grid
    at_b = apb_lo[b] + (gb + 0.5) * (apb_hi[b] - apb_lo[b]) / grid
    for ax, (c, cmap) in zip(axes[0], shown):
        im = _share_panel(ax, sh[c], a, b, labels, apb_lo, apb_hi, cmap)
        ax.plot([at_a], [at_b], marker="x", color="black", markersize=9)
        ax.set_title(f"{c} share")
        _percent_axis(fig.colorbar(im, ax=ax, shrink=0.85))
    fig.suptitle(f"({names[a]}, {names[b]}): largest feasible share {f[ga, gb]:.0%} at {names[a]} = "
                 f"{unit_text.after(f'{at_a:.4g}', names[a], units)}, "
                 f"{names[b]} = {unit_text.after(f'{at_b:.4g}', names[b], units)}")
    return fig


def _slice_panel(ax, rects: dict, a: int, b: int, labels, units: dict, names, apb_lo, apb_hi, design) -> None:
    """The rectangles of one pair's slice, by category, and the design's cross; the same length per unit
    on both axes when a and b share a declared unit and their ranges are of comparable widths."""
    from matplotlib.collections import PolyCollection

    for c in ("pending", "neglected", "infeasible", "feasible"):  # (what is proved on top, where two overlap)
        lo, hi = rects.get(c, (np.empty((0, 2)), np.empty((0, 2))))
        if not len(lo):
            continue
        corners = np.stack([lo, np.column_stack([hi[:, 0], lo[:, 1]]), hi, np.column_stack([lo[:, 0], hi[:, 1]])],
                           axis=1)  # (n, 4, 2)
        ax.add_collection(PolyCollection(corners, facecolors=COLOURS[c], edgecolors=(1, 1, 1, 0.6), linewidths=0.2))
    ax.plot([design[a]], [design[b]], marker="x", color="black", markersize=9, markeredgewidth=2)
    ax.set_xlim(apb_lo[a], apb_hi[a])
    ax.set_ylim(apb_lo[b], apb_hi[b])
    ax.set_xlabel(labels[a])
    ax.set_ylabel(labels[b])
    wa, wb = apb_hi[a] - apb_lo[a], apb_hi[b] - apb_lo[b]
    same = units.get(names[a]) and units.get(names[a]) == units.get(names[b])
    if same and 1 / 3 <= wa / wb <= 3:
        ax.set_aspect("equal")


def _slice_figure(cut: dict, pairs, matrix: bool, names, labels, units: dict, apb_lo, apb_hi, design):
    """The slices through `design`: a lower-triangular matrix of every pair (`matrix`), or one panel per
    pair of `pairs`."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    d = len(names)
    shown = [c for c in CATEGORIES if c != "pending" or any(len(cut[p]["pending"][0]) for p in cut)]
    handles = [Patch(facecolor=COLOURS[c], label=c) for c in shown]
    if matrix and d >= 3:
        fig, axes, panels = _pair_matrix(d, extra_height=0.4)
        for ax, c, r in panels:
            _slice_panel(ax, cut[(c, r)], c, r, labels, units, names, apb_lo, apb_hi, design)
        axes[0][d - 2].legend(handles=handles, loc="center", frameon=False, title="the boxes cut")
    else:
        fig, axes = plt.subplots(1, len(pairs), figsize=(4.6 * len(pairs), 4.4), squeeze=False,
                                 constrained_layout=True)
        for ax, (i, j) in zip(axes[0], pairs):
            _slice_panel(ax, cut[(i, j)], i, j, labels, units, names, apb_lo, apb_hi, design)
            ax.set_title(f"({names[i]}, {names[j]})")
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
    fig.suptitle("slices of the paving through the design (every other parameter at its value)" if d > 2 else
                 "the paving (two design parameters: the slice through any design is the whole paving)")
    return fig


def equal_axes(ax, points: np.ndarray) -> None:
    """The same length per unit on the three axes of a 3-D plot: limits of equal width around the points'
    bounding box, and a cubic box (a mechanism drawn with unequal axes is distorted)."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    if not len(finite):
        return
    lo, hi = finite.min(axis=0), finite.max(axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-9) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))


def covered_share(sh: dict, pairs) -> float:
    """The share of the cells of the pairs' planes above which some feasible box lies (where a projection
    of the feasible boxes would be coloured)."""
    cells = [sh[p]["feasible"] > 0 for p in pairs]
    return float(np.mean(np.concatenate([c.ravel() for c in cells]))) if cells else 0.0


def drawing_figure(arch, design: np.ndarray, title: str):
    """The architecture's declared points and segments for one design at up to four poses (3-D)."""
    import matplotlib.pyplot as plt
    import sympy

    symbols = arch.design_symbols + arch.pose_symbols
    pts = arch.drawing["points"]
    fns = {n: sympy.lambdify(symbols, list(xyz), "numpy") for n, xyz in pts.items()}
    if arch.checkpoints:
        poses = [[(lo + hi) / 2 for lo, hi in zip(c.lo, c.hi)] for c in arch.checkpoints[:4]]
    else:
        poses = [[(p.lo + p.hi) / 2 for p in arch.pose]]
    fig = plt.figure(figsize=(4.2 * len(poses), 4.4))
    for k, q in enumerate(poses):
        ax = fig.add_subplot(1, len(poses), k + 1, projection="3d")
        with np.errstate(all="ignore"):
            at = {n: np.array(f(*design, *q), dtype=float) for n, f in fns.items()}
        for a, b in arch.drawing["segments"]:
            xyz = np.stack([at[a], at[b]])
            ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color="#1f77b4", linewidth=1.5)
        allp = np.array(list(at.values()))
        ax.scatter(allp[:, 0], allp[:, 1], allp[:, 2], s=6, color="#333333")
        words = [f"{p.name}={v:.3g}" for p, v in zip(arch.pose, q)]
        ax.set_title(",\n".join(", ".join(words[i:i + 3]) for i in range(0, len(words), 3)), fontsize=7)
        equal_axes(ax, allp)
    fig.suptitle(title, fontsize=9)
    return fig


def _cells_text(share: float) -> str:
    if share == 1.0:
        return "every one"
    if share == 0.0:
        return "none"
    if share < 0.001:
        return "under 0.1%"
    return f"{share:.1%}" if share >= 0.995 or share < 0.01 else f"{share:.0%}"


def figures(arrays: dict, meta: dict, *, pairs=None, grid: int = 40, arch=None,
            design=None, say=None) -> list[tuple[str, str, str]]:
    """[(title, base64 PNG, caption)]: the figures of the report; `grid` cells per parameter for the
    shares; `design`: the design given (--design), for the slices through it and the drawing; `say(what,
    boxes)`, when given, is told each step before it begins (with the number of boxes it works on)."""
    say = say or (lambda what, boxes=0: None)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(meta["design_names"])
    units = unit_text.of(meta, arch)
    labels = [unit_text.label(n, units) for n in names]
    axes_text = unit_text.axes_text(names, units)
    apb_lo, apb_hi = np.array(meta["apb_lo"]), np.array(meta["apb_hi"])
    boxes = {c: (arrays.get(f"{c}_lo", np.empty((0, len(names)))), arrays.get(f"{c}_hi", np.empty((0, len(names)))))
             for c in CATEGORIES}
    out = []
    total = meta["apb_volume"]
    fig, ax = plt.subplots(figsize=(7, 1.2))
    left = 0.0
    for c in ORDER + ("pending",):
        share = meta["volumes"][c] / total
        ax.barh([0], [share], left=left, color=COLOURS[c], label=f"{c} {share:.1%}")
        left += share
    ax.set_xlim(0, 1)
    ax.set_yticks([])
    ax.legend(ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.3), frameon=False)
    ax.set_title("shares of the allowed box")
    out.append(("Shares of the allowed box", _png(fig),
                "The volume of each category as a share of the allowed design box."))
    d = len(names)
    n_boxes = sum(len(boxes[c][0]) for c in CATEGORIES)
    n_pairs = len(all_pairs(d))
    say(f"the shares of {n_boxes:,} boxes on {grid} x {grid} cells of {n_pairs} pair{'s' * (n_pairs != 1)} "
        "of parameters", n_boxes)
    sh = shares(boxes, apb_lo, apb_hi, all_pairs(d), grid)
    if d >= 2:
        say("the figure of every pair")
    if d >= 2:
        out.append(("Where the feasible designs are: every pair",
                    _png(_share_matrix(sh, names, labels, apb_lo, apb_hi, grid)),
                    MATRIX_CAPTION.format(g=grid, covered=_cells_text(covered_share(sh, all_pairs(d))),
                                          units=axes_text)))
    for i, j in pairs or []:
        say(f"the figure of {names[i]}, {names[j]}")
        pair = sh[(i, j)] if i < j else {c: v.T for c, v in sh[(j, i)].items()}
        out.append((f"Shares over {names[i]}, {names[j]}",
                    _png(_pair_figure(pair, i, j, names, labels, units, apb_lo, apb_hi, grid)),
                    PAIR_CAPTION.format(g=grid, a=names[i], b=names[j], units=axes_text)))
    if design is not None and d >= 2:
        x = np.asarray(design, dtype=float)
        chosen = list(pairs) if pairs else all_pairs(d)
        say(f"the slices of {n_boxes:,} boxes through the design", n_boxes)
        cut = slices(boxes, x, chosen)
        pending = any(len(cut[p]["pending"][0]) for p in cut)
        which = (f"{names[chosen[0][0]]} and {names[chosen[0][1]]}" if len(chosen) == 1 else "each pair")
        out.append(("Slices through the design",
                    _png(_slice_figure(cut, chosen, not pairs, names, labels, units, apb_lo, apb_hi, x)),
                    SLICE_CAPTION.format(design=_design_text(names, x, units), units=axes_text, which=which,
                                         pending=", grey pending (not decided yet: the run stopped)" if pending else "")))
    if arch is not None and arch.criteria and len(boxes["feasible"][0]):
        from generator.model.criteria import evaluate
        from kernel.ranking import pareto

        centres = (boxes["feasible"][0] + boxes["feasible"][1]) / 2
        say(f"the criteria of {len(centres):,} feasible box centres and their Pareto front", len(centres))
        crit = evaluate(arch, centres)
        cn = list(crit)
        if len(cn) >= 2:
            v = np.column_stack([crit[c][0] for c in cn])
            front = pareto(v, [crit[c][1] for c in cn])
            fig, ax = plt.subplots(figsize=(6, 5))
            ax.scatter(v[:, 0], v[:, 1], s=4, color="#999999", label="valid box centres")
            ax.scatter(v[front, 0], v[front, 1], s=18, color="#1f77b4", label=f"Pareto-optimal ({len(front)})")
            ax.set_xlabel(f"{cn[0]} ({crit[cn[0]][1]}" + (f", {units[cn[0]]})" if units.get(cn[0]) else ")"))
            ax.set_ylabel(f"{cn[1]} ({crit[cn[1]][1]}" + (f", {units[cn[1]]})" if units.get(cn[1]) else ")"))
            ax.legend()
            ax.set_title("criteria of the valid designs" + (f" (Pareto over {', '.join(cn)})" if len(cn) > 2 else ""))
            out.append(("Criteria and Pareto front", _png(fig),
                        "Grey: the centre of every feasible box, placed by its first two criteria; blue: the "
                        "Pareto-optimal ones (no other centre is as good on every criterion and better on one). "
                        "Criteria are point evaluations, for ranking, not certified bounds."))
            if design is None:
                design, why = centres[front[0]], "a Pareto-optimal design"
    if arch is not None and arch.drawing is not None and (design is not None or len(boxes["feasible"][0])):
        if design is None:
            lo, hi = boxes["feasible"]
            big = int(np.argmax(np.prod(hi - lo, axis=1)))
            design, why = (lo[big] + hi[big]) / 2, "the centre of the largest feasible box"
        elif "why" not in locals():
            why = "the design given"
        text = _design_text(names, design, units)
        say("the drawing of a design")
        out.append(("Drawing of a design", _png(drawing_figure(arch, np.asarray(design, dtype=float),
                                                               f"{why}: {text}")),
                    f"The architecture's drawing of {why} ({text}) at up to four of its check points."))
    return out


def _design_text(names, design, units: dict) -> str:
    """'R=525 mm, alpha=0.2618 rad, ...': a design with its units."""
    return ", ".join(f"{n}={unit_text.after(f'{v:.4g}', n, units)}" for n, v in zip(names, design))


def write_report(path: Path, arrays: dict, meta: dict, figs: list[tuple[str, str, str]], notes: list[str],
                 source: dict | None = None, units: dict | None = None) -> Path:
    """The HTML file; `source`: the results file's path and sha256 (commands/outputs.results_record),
    shown among the facts and kept in a <meta> line of the head that `ivdesign` reads back; `units`: the
    units of the design parameters (default: those the results record)."""
    units = unit_text.of(meta) if units is None else units
    v, total = meta["volumes"], meta["apb_volume"]
    rows = "".join(f"<tr><td>{c}</td><td>{meta['counts'][c]:,}</td><td>{v[c]:.6g}</td><td>{v[c] / total:.1%}</td></tr>"
                   for c in ("feasible", "neglected", "infeasible", "pending"))
    facts = {
        "architecture": meta.get("architecture"), "pose set": meta["poses"]["kind"],
        "epsilon": ", ".join(f"{n} {unit_text.after(f'{e:.4g}', n, units)}"
                             for n, e in zip(meta["design_names"], meta["epsilon"])),
        "requirements": ", ".join(meta.get("requirements") or ["all constraints"]),
        "form": meta.get("form"), "engine": meta.get("engine"), "seconds": f"{meta.get('seconds', 0):.2f}",
        "design boxes tested": f"{meta['stats']['boxes_tested']:,}",
        "versions": f"ivdesign {meta.get('ivdesign')}, Python {meta.get('python')}, numpy {meta.get('numpy')}",
    }
    volume_unit = unit_text.product(meta["design_names"], units)
    volume_unit = f" ({volume_unit})" if volume_unit else ""
    mark = ""
    if source is not None:
        facts["results file"] = f"{source['results']} (sha256 {source['results_sha256']})"
        mark = (f"<meta name=\"ivdesign-results\" content=\"{html.escape(source['results'])}\" "
                f"data-sha256=\"{source['results_sha256']}\">")
    body = ["<h1>ivdesign report: " + html.escape(str(meta.get("architecture"))) + "</h1>",
            "<table>" + "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(x))}</td></tr>"
                                for k, x in facts.items()) + "</table>",
            "<h2>Paving</h2><table><tr><th>category</th><th>boxes</th><th>volume" + html.escape(volume_unit)
            + "</th><th>share</th></tr>" + rows + "</table>"]
    for n in notes:
        body.append(f"<p><em>{html.escape(n)}</em></p>")
    for title, png, caption in figs:
        body.append(f"<h2>{html.escape(title)}</h2><figure><img alt=\"{html.escape(title)}\" "
                    f"src=\"data:image/png;base64,{png}\"><figcaption>{html.escape(caption)}</figcaption></figure>")
    body.append("<h2>Run metadata</h2><pre>" + html.escape(json.dumps(meta, indent=1)[:20000]) + "</pre>")
    text = ("<!DOCTYPE html><html><head><meta charset=\"utf-8\">" + mark + "<title>ivdesign report</title><style>"
            "body{font-family:sans-serif;max-width:1100px;margin:auto}td,th{padding:2px 8px;text-align:left}"
            "img{max-width:100%}figure{margin:0}figcaption{max-width:900px;font-size:90%;color:#333}</style></head><body>" + "\n".join(body) + "</body></html>\n")
    return write_atomically(path, [text])


def parse_pairs(text: str | None, names: list[str]) -> list[tuple[int, int]]:
    out = []
    for part in (text.split(",") if text else []):
        a, sep, b = part.partition(":")
        if not sep or a not in names or b not in names or a == b:
            raise ValueError(f"--pair {part!r}: write NAME:NAME with two different parameters of {', '.join(names)}")
        out.append((names.index(a), names.index(b)))
    return out

