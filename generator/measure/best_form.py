"""`--form best`: for each constraint, the form whose enclosures are the narrowest, measured.

The candidates are the constraint as written, the file's own forms of it and the generated rewrites of
CANDIDATES, each where it is proved equivalent (symbolically: not at sampled points only). Horner's
schemes (one per parameter) and the trigonometric expansions are left to `ivdesign forms`: together
they take most of its half minute of sympy on the active wrist, and none of them is the tightest form
of any constraint of the bundled mechanisms (see its table). A candidate over its budget (budget.py:
decided from the expression, the same on every machine) is not measured; the choice records it.

The measurement is `ivdesign forms`' (tapes: the primitives of the compiled code, in its order) without
the inner estimate of the true range, which is the same for every form of a constraint: on BOXES seeded
random sub-boxes of APB x workspace of each relative size of SIZES (the sizes a solve spends its time
on), the geometric mean of each form's enclosure width over the natural one. The least wins when it is
below 1 - MARGIN; otherwise the constraint keeps its natural form. The choice depends on the ranges (the
boxes are drawn in them): it is part of what shapes a module (pipeline.py), and after an edit of the
numbers it is measured again, from the candidates' tapes the cache keeps (no sympy).
"""
from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..program.tape import Tape

CANDIDATES = ("rationalized", "factored", "expanded", "collected", "trig-contracted")
SIZES = (1 / 4, 1 / 16, 1 / 64)
BOXES = 32
SEED = 20050101
MARGIN = 0.02


@dataclass(frozen=True)
class Choice:
    """The form chosen per constraint (by name, in the architecture's order), every candidate's score
    (geometric mean of its width over natural's; inf where it is unbounded and natural is not) and the
    candidates not measured because they were over their budget ((constraint, rewrite): budget.py)."""

    forms: dict[str, str]
    scores: dict[str, dict[str, float]]
    cut: tuple[tuple[str, str], ...] = ()


def candidates(arch) -> list[str]:
    names = ["natural", *CANDIDATES]
    for forms in arch.forms.values():
        names += [n for n in forms if n not in names]
    return names


def random_boxes(arch, size: float, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """`count` random sub-boxes of APB x workspace (rows: design, then pose), each side `size` of its
    range (also the boxes of `ivdesign forms`, tightness.py)."""
    params = arch.design + arch.pose
    lo = np.array([float(p.lo) for p in params])
    hi = np.array([float(p.hi) for p in params])
    width = (hi - lo) * size
    a = lo + rng.uniform(size=(count, len(lo))) * (hi - lo - width)
    return a, a + width


# -- the candidates' tapes (sympy work), kept in the cache -----------------------------------------------
_TAPE_FIELDS = ("ops", "klo", "khi", "out_slot", "flag_start", "flag_index")


def _tapes(arch, cache: Path | None = None) -> list[tuple[str, list[int], Tape]]:
    """[(candidate, the constraints it changes, the tape of the constraints in it)]: the rewrites and
    their equivalence checks (sympy, one process per core). Only a form proved equivalent (symbolically)
    is a candidate: one that agrees at sampled points only may differ elsewhere, and which forms are
    candidates must not depend on the ranges (the tapes are kept across edits of the numbers). With
    `cache`, each constraint's rewrites are kept there too (rewrite_cache.py)."""
    from ..program.schedule import constraints_tape
    from ..symbolic.forms import find_forms, proved_form, selection

    names = candidates(arch)
    find_forms(arch, arch.constraints, names[1:], cache)
    out = []
    for name in names:
        changed = [j for j, c in enumerate(arch.constraints) if name == "natural" or proved_form(arch, c, name)]
        if changed:
            out.append((name, changed, constraints_tape(arch, selection(arch, name))))
    return out


def _save(path: Path, tapes) -> None:
    arrays = {"names": np.array([name for name, _, _ in tapes])}
    for k, (name, changed, tape) in enumerate(tapes):
        arrays[f"changed_{k}"] = np.array(changed, dtype=np.int64)
        arrays[f"inputs_{k}"] = np.array(tape.inputs)
        arrays[f"sizes_{k}"] = np.array([tape.n_slots, tape.n_flags], dtype=np.int64)
        for field in _TAPE_FIELDS:
            arrays[f"{field}_{k}"] = getattr(tape, field)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def _load(path: Path):
    try:
        with np.load(path, allow_pickle=False) as z:
            out = []
            for k, name in enumerate(z["names"]):
                n_slots, n_flags = (int(v) for v in z[f"sizes_{k}"])
                tape = Tape(tuple(str(i) for i in z[f"inputs_{k}"]), n_slots=n_slots, n_flags=n_flags,
                            **{field: z[f"{field}_{k}"] for field in _TAPE_FIELDS})
                out.append((str(name), [int(j) for j in z[f"changed_{k}"]], tape))
            return out
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):  # (then written again)
        return None


def candidate_tapes(arch, cache: Path | None = None) -> list[tuple[str, list[int], Tape]]:
    """_tapes, from the cache folder `cache` (`forms/`) when it has them, and kept there otherwise, so that
    after an edit of the numbers only the measurement runs."""
    from ..build.signature import candidates_key

    path = None if cache is None else Path(cache) / "forms" / f"{candidates_key(arch, candidates(arch))[:32]}.npz"
    tapes = None if path is None or not path.is_file() else _load(path)
    if tapes is None:
        tapes = _tapes(arch, cache)
        if path is not None:
            _save(path, tapes)
    return tapes


def choose(arch, runner, cache: Path | None = None) -> Choice:
    """The choice for `arch`, its enclosures computed by `runner` (a module, or compile.tape_runner()), the
    candidates' tapes kept in the cache folder `cache` (candidate_tapes). measured_choice gives both from
    a cache folder."""
    return _measured(arch, candidate_tapes(arch, cache), runner)


def _measured(arch, tapes, runner) -> Choice:
    from ..symbolic.forms import over_budget_rewrites

    rng = np.random.default_rng(SEED)
    lo, hi = (np.vstack(b) for b in zip(*(random_boxes(arch, size, BOXES, rng) for size in SIZES)))
    natural = None
    scores = {c.name: {} for c in arch.constraints}
    for name, changed, tape in tapes:
        elo, ehi, _ = runner.run_tape(tape, lo, hi)
        width = ehi - elo
        if natural is None:  # (the first candidate)
            natural = width
        for j in changed:
            ref, w = natural[:, j], width[:, j]
            ok = np.isfinite(ref) & (ref > 0)
            if not ok.any():
                continue
            ratio = np.maximum(np.where(np.isfinite(w[ok]), w[ok], np.inf) / ref[ok], 1e-300)
            scores[arch.constraints[j].name][name] = (float(np.exp(np.mean(np.log(ratio))))
                                                      if np.all(np.isfinite(ratio)) else float("inf"))
    order = [name for name, _, _ in tapes]
    forms = {}
    for c in arch.constraints:
        row = scores[c.name]
        best = min((n for n in row if n != "natural"), key=lambda n: (row[n], order.index(n)), default=None)
        forms[c.name] = best if best is not None and row[best] < 1 - MARGIN else "natural"
    return Choice(forms, scores, over_budget_rewrites(arch, arch.constraints, candidates(arch)[1:]))


def measured_choice(arch, cache_dir: str | os.PathLike | None = None, ready=None):
    """--form best's choice for `arch` (`choose`), measured by the tape runner of the cache folder
    `cache_dir` (default the user's), which keeps the candidates' tapes. `ready()`, when given, is called
    between the sympy work and the tape runner's first use (the pipeline waits there for the objects
    compiled in the background)."""
    from ..build.cache import cache_folder
    from ..build.compile import tape_runner

    tapes = candidate_tapes(arch, cache_folder(cache_dir))
    if ready is not None:
        ready()
    return _measured(arch, tapes, tape_runner(cache_dir))
