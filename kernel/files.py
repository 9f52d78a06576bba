"""The files of a solve, side by side: the results file and the checkpoint of an interrupted run.

Both are .npz files written atomically (paving.write_npz) that load with plain `numpy.load` (no pickle):
- results: per category (feasible, neglected, infeasible, pending) the boxes `<category>_lo`,
  `<category>_hi` of shape (n, n_design), in the architecture's parameter order (radians for angles),
  `design_names`, and `meta` (JSON: the problem, the volumes, the statistics, versions);
- a checkpoint: the same classified boxes, the pending work (`work_*`: boxes, their pairs with pose
  pieces by index, blocks) and the pose pieces (`piece_*`), and `meta` with kind "ivdesign checkpoint";
  `restore` gives a solver its state back, so that resuming gives the same paving.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import SolveError
from .paving import write_npz
from .solver import Solver, Work

CHECKPOINT_KIND = "ivdesign checkpoint"
RESULTS_KIND = "ivdesign results"


def checkpoint_arrays(solver: Solver) -> dict[str, np.ndarray]:
    """The pending work as flat arrays (no pickle): boxes, pairs (global owners), block sizes. Work held
    by worker processes is included as it was handed out (it is done again after a resume)."""
    from .parallel import adopt

    blocks = list(solver.stack) + [adopt(solver, t) for t in solver.outside]
    if blocks:
        work = Work.concat(blocks)
        sizes = np.array([w.n_boxes for w in blocks], dtype=np.int64)
    else:
        n = solver.module.n_design
        work = Work(np.empty((n, 0)), np.empty((n, 0)), np.empty(0, bool), np.empty(0, np.int64),
                    np.empty(0, np.int64), np.empty((solver.problem.mask_words, 0), np.uint64))
        sizes = np.empty(0, dtype=np.int64)
    arrays = {"work_lo": work.lo, "work_hi": work.hi, "work_fresh": work.fresh, "work_owner": work.owner,
              "work_piece": work.piece, "work_mask": work.mask, "work_blocks": sizes}
    if solver.contractor is not None:  # the cells of the pending regions
        if work.node is None:
            n = solver.module.n_design
            work.clo, work.chi, work.node = np.empty((n, 0)), np.empty((n, 0)), np.empty(0, np.uint64)
        arrays.update(work_clo=work.clo, work_chi=work.chi, work_node=work.node)
    arrays.update(solver.table.state())
    arrays.update(solver.paving.arrays())
    return arrays


def restore(solver: Solver, arrays: dict[str, np.ndarray]) -> None:
    solver.table.restore(arrays)
    cells = {k: arrays[f"work_{k}"] for k in ("clo", "chi", "node") if f"work_{k}" in arrays}
    if bool(cells) != (solver.contractor is not None):
        raise SolveError("the checkpoint was made with another --contract: resume it with the same")
    work = Work(arrays["work_lo"], arrays["work_hi"], arrays["work_fresh"], arrays["work_owner"],
                arrays["work_piece"], arrays["work_mask"], **cells)
    start = 0
    for size in arrays["work_blocks"]:
        solver.stack.append(work.boxes(np.arange(start, start + int(size))))
        start += int(size)
    solver.paving.add_arrays(arrays)


def write_results(outcome, path: Path) -> Path:
    """The results file: box arrays per category, parameter names and meta (plain numpy.load)."""
    solver = outcome.solver
    arrays = {"design_names": np.array(outcome.meta["design_names"])}
    arrays.update(solver.paving.arrays())
    pending = [(w.lo, w.hi) for w in solver.stack]
    n = solver.module.n_design
    arrays["pending_lo"] = np.concatenate([lo.T for lo, _ in pending]) if pending else np.empty((0, n))
    arrays["pending_hi"] = np.concatenate([hi.T for _, hi in pending]) if pending else np.empty((0, n))
    return write_npz(path, arrays, outcome.meta)
