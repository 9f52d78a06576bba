"""`ivdesign report RESULTS`: one self-contained HTML file (PNG figures inlined) about a results file.

- the run: architecture, pose set, epsilon, requirements, volumes and counts, versions;
- a bar of the shares of the allowed box (feasible, neglected, infeasible, pending);
- 2-D projections of the paving onto pairs of design parameters (feasible green, neglected amber,
  infeasible red, drawn in that order from the back: a point of the plane is green where some feasible
  box projects onto it), as a matrix of every pair, and one larger figure per --pair;
- with criteria in the architecture file: the criteria of the box centres of the valid boxes as a
  scatter, with the Pareto-optimal designs marked.
Each projected rectangle is drawn once; beyond --max-boxes of a category, the largest ones.
"""
from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import numpy as np

from .designs import write_atomically

COLOURS = {"infeasible": "#d62728", "neglected": "#f2b134", "feasible": "#2ca02c", "pending": "#7f7f7f"}
ORDER = ("infeasible", "neglected", "feasible")


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _project(ax, boxes: dict, i: int, j: int, names, apb_lo, apb_hi, max_boxes: int) -> None:
    from matplotlib.collections import PolyCollection

    for c in ORDER:
        lo, hi = boxes[c]
        # many boxes share a projection: draw each rectangle once (the largest first if still too many)
        rect = np.unique(np.column_stack([lo[:, i], hi[:, i], lo[:, j], hi[:, j]]), axis=0) if len(lo) else np.empty((0, 4))
        if len(rect) > max_boxes:
            rect = rect[np.argsort(-(rect[:, 1] - rect[:, 0]) * (rect[:, 3] - rect[:, 2]), kind="stable")[:max_boxes]]
        if len(rect):
            x0, x1, y0, y1 = rect.T
            verts = np.stack([np.stack([x0, y0], 1), np.stack([x1, y0], 1), np.stack([x1, y1], 1),
                              np.stack([x0, y1], 1)], axis=1)
            ax.add_collection(PolyCollection(verts, facecolors=COLOURS[c], edgecolors="none", label=c))
    ax.set_xlim(apb_lo[i], apb_hi[i])
    ax.set_ylim(apb_lo[j], apb_hi[j])
    ax.set_xlabel(names[i])
    ax.set_ylabel(names[j])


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
        span = np.nanmax(allp, axis=0) - np.nanmin(allp, axis=0)
        ax.set_box_aspect(np.where(span > 0, span, 1))
    fig.suptitle(title, fontsize=9)
    return fig


def figures(arrays: dict, meta: dict, *, pairs=None, max_boxes: int = 20000, arch=None,
            design=None) -> list[tuple[str, str]]:
    """[(title, base64 PNG)]: the figures of the report."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(meta["design_names"])
    apb_lo, apb_hi = np.array(meta["apb_lo"]), np.array(meta["apb_hi"])
    boxes = {c: (arrays.get(f"{c}_lo", np.empty((0, len(names)))), arrays.get(f"{c}_hi", np.empty((0, len(names)))))
             for c in ORDER}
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
    out.append(("Shares of the allowed box", _png(fig)))
    d = len(names)
    if d >= 2:
        fig, axes = plt.subplots(d - 1, d - 1, figsize=(2.4 * (d - 1), 2.4 * (d - 1)), squeeze=False)
        for r in range(1, d):
            for c in range(d - 1):
                ax = axes[r - 1][c]
                if c >= r:
                    ax.axis("off")
                    continue
                _project(ax, boxes, c, r, names, apb_lo, apb_hi, max_boxes)
                if r != d - 1:
                    ax.set_xlabel("")
                if c != 0:
                    ax.set_ylabel("")
        fig.suptitle("projections of the paving onto every pair of design parameters")
        fig.tight_layout()
        out.append(("Projections onto every pair", _png(fig)))
    for i, j in pairs or []:
        fig, ax = plt.subplots(figsize=(6, 5))
        _project(ax, boxes, i, j, names, apb_lo, apb_hi, max_boxes)
        ax.legend(loc="upper right")
        ax.set_title(f"paving projected onto ({names[i]}, {names[j]})")
        out.append((f"Projection onto {names[i]}, {names[j]}", _png(fig)))
    if arch is not None and arch.criteria and len(boxes["feasible"][0]):
        from generator.criteria import evaluate
        from kernel.ranking import pareto

        centres = (boxes["feasible"][0] + boxes["feasible"][1]) / 2
        crit = evaluate(arch, centres)
        cn = list(crit)
        if len(cn) >= 2:
            v = np.column_stack([crit[c][0] for c in cn])
            front = pareto(v, [crit[c][1] for c in cn])
            fig, ax = plt.subplots(figsize=(6, 5))
            ax.scatter(v[:, 0], v[:, 1], s=4, color="#999999", label="valid box centres")
            ax.scatter(v[front, 0], v[front, 1], s=18, color="#1f77b4", label=f"Pareto-optimal ({len(front)})")
            ax.set_xlabel(f"{cn[0]} ({crit[cn[0]][1]})")
            ax.set_ylabel(f"{cn[1]} ({crit[cn[1]][1]})")
            ax.legend()
            ax.set_title("criteria of the valid designs" + (f" (Pareto over {', '.join(cn)})" if len(cn) > 2 else ""))
            out.append(("Criteria and Pareto front", _png(fig)))
            if design is None:
                design, why = centres[front[0]], "a Pareto-optimal design"
    if arch is not None and arch.drawing is not None and (design is not None or len(boxes["feasible"][0])):
        if design is None:
            lo, hi = boxes["feasible"]
            big = int(np.argmax(np.prod(hi - lo, axis=1)))
            design, why = (lo[big] + hi[big]) / 2, "the centre of the largest feasible box"
        elif "why" not in locals():
            why = "the design given"
        text = ", ".join(f"{n}={v:.4g}" for n, v in zip(names, design))
        out.append(("Drawing of a design", _png(drawing_figure(arch, np.asarray(design, dtype=float),
                                                               f"{why}: {text}"))))
    return out


def write_report(path: Path, arrays: dict, meta: dict, figs: list[tuple[str, str]], notes: list[str]) -> Path:
    v, total = meta["volumes"], meta["apb_volume"]
    rows = "".join(f"<tr><td>{c}</td><td>{meta['counts'][c]:,}</td><td>{v[c]:.6g}</td><td>{v[c] / total:.1%}</td></tr>"
                   for c in ("feasible", "neglected", "infeasible", "pending"))
    facts = {
        "architecture": meta.get("architecture"), "pose set": meta["poses"]["kind"],
        "epsilon": ", ".join(f"{n} {e:.4g}" for n, e in zip(meta["design_names"], meta["epsilon"])),
        "requirements": ", ".join(meta.get("requirements") or ["all constraints"]),
        "form": meta.get("form"), "engine": meta.get("engine"), "seconds": f"{meta.get('seconds', 0):.2f}",
        "design boxes tested": f"{meta['stats']['boxes_tested']:,}",
        "versions": f"ivdesign {meta.get('ivdesign')}, Python {meta.get('python')}, numpy {meta.get('numpy')}",
    }
    body = ["<h1>ivdesign report: " + html.escape(str(meta.get("architecture"))) + "</h1>",
            "<table>" + "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(x))}</td></tr>"
                                for k, x in facts.items()) + "</table>",
            "<h2>Paving</h2><table><tr><th>category</th><th>boxes</th><th>volume</th><th>share</th></tr>" + rows + "</table>"]
    for n in notes:
        body.append(f"<p><em>{html.escape(n)}</em></p>")
    for title, png in figs:
        body.append(f"<h2>{html.escape(title)}</h2><img alt=\"{html.escape(title)}\" src=\"data:image/png;base64,{png}\">")
    body.append("<h2>Run metadata</h2><pre>" + html.escape(json.dumps(meta, indent=1)[:20000]) + "</pre>")
    text = ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>ivdesign report</title><style>"
            "body{font-family:sans-serif;max-width:1100px;margin:auto}td,th{padding:2px 8px;text-align:left}"
            "img{max-width:100%}</style></head><body>" + "\n".join(body) + "</body></html>\n")
    return write_atomically(path, [text])


def parse_pairs(text: str | None, names: list[str]) -> list[tuple[int, int]]:
    out = []
    for part in (text.split(",") if text else []):
        a, sep, b = part.partition(":")
        if not sep or a not in names or b not in names or a == b:
            raise ValueError(f"--pair {part!r}: write NAME:NAME with two different parameters of {', '.join(names)}")
        out.append((names.index(a), names.index(b)))
    return out

