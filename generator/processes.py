"""Generation work spread over the cores: forked processes that inherit the sympy expressions.

sympy work (derivatives, rewrites, common subexpressions) is most of the time of generating a module;
independent pieces of it run in forked processes, one per core. Each piece is a function of its task
and of what the parent set up before forking, so the results do not depend on how they are shared out.
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor


def fork_map(fn, tasks: list) -> list:
    """[fn(t) for t in tasks], by forked processes when the machine has several cores (the results come
    back pickled); in this process when it has one, or where fork is not available."""
    jobs = min(len(tasks), os.cpu_count() or 1)
    if jobs < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(fn, tasks))
