"""Certified criteria (section 7 of the paper, issue 25 section 3): each design's criteria bounded over its
tolerance box (the design +- a half-width per parameter: epsilon / 2 by default) and over the check points,
for `ivdesign select` to rank designs by their certified worst case rather than by values at points.

- The file's criteria: enclosed by the compiled code of generator.model.criteria.criteria_architecture (each
  criterion printed as a constraint's interval program, outward rounded): the upper bound of a criterion
  to minimise, the lower bound of one to maximise, at its worst over the check points when it depends on
  the pose. An enclosure covers the points of the box where the expression is defined.
- pose_error: max over check points and error coordinates k of sum_i |J_ki| Delta rho^m_i / DeltaX_k, from
  the certified accuracy test's enclosure of the pose error (ivd_accuracy), so an upper bound of the point
  value at every design of the tolerance box; `errors` keeps it per coordinate, in the pose's units.
- conditioning: an upper bound of the 2-norm condition number ||J^-1||_2 ||J||_2 over the tolerance box at
  each check point, from the enclosures of J^-1 and J: for every matrix M of an interval matrix with entry
  magnitudes |M|, ||M||_2 <= || |M| ||_2 <= min(sqrt(|| |M| ||_1 || |M| ||_inf), || |M| ||_F).
Where no bound is proved (J^-1 not proved regular over the box, a criterion defined nowhere), the worst
case is +inf (-inf for a criterion to maximise): such designs rank last. The bounds are computed in double
precision from outward-rounded enclosures; the few roundings after them (a quotient, the norms' sums of at
most n^2 terms) are covered by rounding each result up by one part in 10^12 (their relative error is below
50 units in the last place, about 10^-14).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MARGIN = 1e-12  # relative rounding allowance of the bounds computed here in double precision


@dataclass
class Certified:
    """Per design (rows): each criterion's certified worst case (worst[name]), with its direction, and the
    certified upper bound of the pose error per error coordinate (errors, (n, n_error); None without
    accuracy bounds)."""

    worst: dict
    directions: dict
    errors: np.ndarray | None
    error_names: list
    half_width: np.ndarray


def _up(x: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(x), x + np.abs(x) * MARGIN, x)


def _norm_bound(mag: np.ndarray) -> np.ndarray:
    """(n,) upper bounds of ||M||_2 for the matrices with entry magnitudes at most mag (n, r, c)."""
    one = mag.sum(axis=1).max(axis=1)
    inf = mag.sum(axis=2).max(axis=1)
    frob = np.sqrt((mag ** 2).sum(axis=(1, 2)))
    return np.minimum(np.sqrt(one * inf), frob)


def certify(designs: np.ndarray, half: np.ndarray, points: np.ndarray, criteria: list, *,
            criteria_module=None, accuracy_module=None, bounds=None, built_in: tuple = (),
            reads: np.ndarray | None = None) -> Certified:
    """The certified criteria of designs (n, n_design) over [d - half, d + half] and the check points (k,
    n_pose): criteria [(name, direction, pose dependent)] of the file, enclosed by criteria_module (the module
    of criteria_architecture; None when there are none); built_in ("conditioning", "pose_error") from
    accuracy_module with accuracy `bounds` (its accuracy_bounds()), at the check points. reads (n_design,)
    bool: the design parameters J^-1 depends on (designs equal in those share their accuracy bounds,
    computed once; None: all)."""
    designs = np.atleast_2d(np.asarray(designs, dtype=np.float64))
    half = np.asarray(half, dtype=np.float64)
    n = len(designs)
    lo, hi = designs - half, designs + half
    worst, directions = {}, {}
    if criteria_module is not None and criteria:
        pts = points if len(points) else np.zeros((1, criteria_module.n_pose))
        k = len(pts)
        ev = criteria_module.evaluate(np.repeat(lo, k, axis=0), np.repeat(hi, k, axis=0), np.tile(pts, (n, 1)),
                                      np.tile(pts, (n, 1)))
        names = criteria_module.constraint_names
        glo = ev.lo.reshape(n, k, -1)
        ghi = ev.hi.reshape(n, k, -1)
        for name, direction, _ in criteria:
            j = names.index(name)
            if direction == "min":
                worst[name] = np.max(np.where(np.isnan(ghi[:, :, j]), np.inf, ghi[:, :, j]), axis=1)
            else:
                worst[name] = np.min(np.where(np.isnan(glo[:, :, j]), -np.inf, glo[:, :, j]), axis=1)
            directions[name] = direction
    errors, error_names = None, []
    if accuracy_module is not None and built_in and len(points):
        k = len(points)
        key = designs if reads is None else designs[:, np.asarray(reads, dtype=bool)]
        _, first, back = np.unique(key, axis=0, return_index=True, return_inverse=True)
        back = back.reshape(-1)
        n, lo, hi = len(first), lo[first], hi[first]
        acc = accuracy_module.accuracy_soa(
            np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T), np.ascontiguousarray(points.T),
            np.ascontiguousarray(points.T), n=n * k, bounds=bounds,
            design_index=np.repeat(np.arange(n), k).astype(np.int64),
            pose_index=np.tile(np.arange(k), n).astype(np.int64), enclosures=True, matrices=True)
        error_names = list(accuracy_module.error_names)
        if "conditioning" in built_in:
            mag_a = np.maximum(np.abs(acc.a_lo), np.abs(acc.a_hi))
            mag_j = np.maximum(np.abs(acc.j_lo), np.abs(acc.j_hi))
            cond = _up(_norm_bound(mag_a) * _norm_bound(mag_j))
            cond = np.where(np.isnan(cond), np.inf, cond).reshape(n, k)
            worst["conditioning"], directions["conditioning"] = cond.max(axis=1)[back], "min"
        if "pose_error" in built_in:
            ehi = np.where(np.isnan(acc.error_hi), np.inf, acc.error_hi).reshape(n, k, -1)
            errors = _up(ehi.max(axis=1))[back]
            rel = _up(ehi / np.asarray(bounds[0], dtype=np.float64))
            worst["pose_error"], directions["pose_error"] = rel.max(axis=(1, 2))[back], "min"
    return Certified(worst, directions, errors, error_names, half)
