"""Choosing among valid designs (section 7 of the paper), on criterion values already computed.

- sorted lists (the paper's Fig. 4): per criterion, the designs best first;
- the intersection of the top fraction of every list, and the smallest fraction for which that
  intersection is not empty (section 7.2);
- the Pareto-optimal set: the designs no other design beats on every criterion.
Values are an (n, c) array with a direction per criterion ("min" or "max"); NaN counts as worst.
"""
from __future__ import annotations

import math

import numpy as np


def _as_costs(values: np.ndarray, directions) -> np.ndarray:
    """Every criterion turned into one to minimise (NaN worst)."""
    v = np.asarray(values, dtype=float).reshape(len(values), -1).copy()
    for k, d in enumerate(directions):
        if d == "max":
            v[:, k] = -v[:, k]
    return np.where(np.isnan(v), np.inf, v)


def ranks(values: np.ndarray, directions) -> np.ndarray:
    """(n, c): the position of each design in each criterion's sorted list (0 is the best; ties keep
    the designs' order)."""
    cost = _as_costs(values, directions)
    out = np.empty(cost.shape, dtype=np.int64)
    for k in range(cost.shape[1]):
        order = np.argsort(cost[:, k], kind="stable")
        out[order, k] = np.arange(len(order))
    return out


def sorted_lists(values: np.ndarray, directions) -> list[np.ndarray]:
    cost = _as_costs(values, directions)
    return [np.argsort(cost[:, k], kind="stable") for k in range(cost.shape[1])]


def top_intersection(values: np.ndarray, directions, fraction: float) -> np.ndarray:
    """Indices of the designs in the first ceil(fraction n) of every sorted list."""
    if not 0 < fraction <= 1:
        raise ValueError(f"the fraction must be in (0, 1], not {fraction}")
    n = len(values)
    top = math.ceil(fraction * n)
    return np.flatnonzero(np.all(ranks(values, directions) < top, axis=1))


def smallest_fraction(values: np.ndarray, directions) -> tuple[float, np.ndarray]:
    """The smallest fraction f (a multiple of 1/n) whose top-f intersection is not empty, and it."""
    n = len(values)
    worst = ranks(values, directions).max(axis=1) + 1
    f = int(worst.min())
    return f / n, np.flatnonzero(worst <= f)


def pareto(values: np.ndarray, directions, chunk: int = 1024) -> np.ndarray:
    """Indices of the Pareto-optimal designs (not dominated: no design at least as good on every
    criterion and better on one). Equal designs are all kept.

    In lexicographic order a design can only be dominated by designs before it, and a dominated design
    is dominated by some Pareto-optimal one: so each chunk is checked against itself and the front so far."""
    cost = _as_costs(values, directions)
    order = np.lexsort(cost.T[::-1])
    front = np.empty((0, cost.shape[1]))
    keep: list[np.ndarray] = []

    def dominated_by(c, others):
        if len(others) == 0:
            return np.zeros(len(c), dtype=bool)
        le = np.all(others[None, :, :] <= c[:, None, :], axis=2)
        lt = np.any(others[None, :, :] < c[:, None, :], axis=2)
        return np.any(le & lt, axis=1)

    for a in range(0, len(order), chunk):
        idx = order[a:a + chunk]
        c = cost[idx]
        ok = ~dominated_by(c, front)
        idx, c = idx[ok], c[ok]
        ok = ~dominated_by(c, c)
        keep.append(idx[ok])
        front = np.vstack([front, c[ok]])
    return np.sort(np.concatenate(keep)) if keep else np.empty(0, dtype=np.int64)
