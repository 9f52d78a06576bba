"""ivdesign's kernel: the bisection engine that drives a compiled module with numpy arrays in batches.

It knows nothing of sympy: it sees a compiled module (`generator.build.module.CompiledModule`, whose C interface
is templates/runtime/ivd_api.h) and numpy arrays. The stages of a solve:
  poses.py, table.py         pose sets and their pieces
  evaluator.py               the verdict on (design box, pose piece) pairs, from the module
  bisection.py               how design boxes are cut (one rule for the solver and for vpb.py)
  contraction.py             narrowing the boxes to bisect (--contract), in the module
  solver.py, bookkeeping.py  the two loops of the paper on whole frontiers of pairs
  session.py, files.py       limits, checkpoints, resume, refinement; the results and checkpoint files
  parallel.py, cluster.py    local processes, Dask
  requirements.py, vpb.py    requirements and valid boxes
  sample.py, ranking.py, verify.py   choosing designs
"""
