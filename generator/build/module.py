"""A compiled module seen from numpy: batches of (design box, pose box) pairs in, enclosures out.

This module imports neither sympy nor the rest of the generator: the kernel uses it as the documented
interface of a compiled module (the C side is described in templates/ivd_api.h.j2). No Python loop runs
per pair: arrays go to C whole.
"""
from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import BuildError, IvdesignError

VIOLATED, UNDECIDED, SATISFIED, SKIPPED = -1, 0, 1, 2


@dataclass(frozen=True)
class Evaluation:
    """Results for n pairs: arrays of shape (n, n_constraints) unless said otherwise.

    lo, hi      enclosure of each g over the pair (NaN where g is defined nowhere or not evaluated)
    status      -1 violated, 0 undecided, 1 satisfied, 2 not evaluated
    pair        (n,): -1 some constraint violated, 1 all evaluated constraints satisfied, 0 otherwise
    undecided   (n, words) uint64: bit j set when constraint j was evaluated and left undecided
    monotone    (n,) uint64 or None: bit k set when every refined constraint is monotone in pose
                parameter k over the pair (modules with derivative-based forms)
    """

    lo: np.ndarray
    hi: np.ndarray
    status: np.ndarray
    pair: np.ndarray
    undecided: np.ndarray
    monotone: np.ndarray | None = None


@dataclass(frozen=True)
class Accuracy:
    """Accuracy and singularity over n pairs (modules with an inverse Jacobian, see ivd_api.h).

    paper       (n,) the paper's F_a: -1 / 0 / 1 (a necessary condition of the requirement)
    certified   (n,) the requirement itself, proved: -1 violated at every point of the pair, 1 satisfied
                at every point, 0 undecided (also when J^-1 is not proved regular)
    regular     (n,) 1 J^-1 proved regular over the pair, -1 a singularity proved for every design of
                the box, 0 undecided
    error_lo, error_hi  (n, n_error) enclosure of the worst pose error sum_i |J_ki| Delta rho^m_i
                (NaN where regularity is not proved)
    u_lo, u_hi  (n, n_actuators) the paper's U_i = sum_k |J^-1_ik| DeltaX_k
    a_lo, a_hi  (n, n_actuators, n_error) J^-1, and j_lo, j_hi (n, n_error, n_actuators) J (when asked)
    """

    paper: np.ndarray
    certified: np.ndarray
    regular: np.ndarray
    error_lo: np.ndarray
    error_hi: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    a_lo: np.ndarray | None = None
    a_hi: np.ndarray | None = None
    j_lo: np.ndarray | None = None
    j_hi: np.ndarray | None = None


def _bounds(value, count: int, what: str, names: list[str] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) arrays of `count` positive bounds from a number, a sequence, a dict by name, or
    (lo, hi) pairs; raises IvdesignError naming `what`."""
    if isinstance(value, dict):
        if names is None:
            raise IvdesignError(f"{what}: give a number or a list, not a dict")
        unknown = [k for k in value if k not in names]
        if unknown:
            raise IvdesignError(f"{what}: unknown coordinate(s) {', '.join(map(str, unknown))} "
                                f"(known: {', '.join(names)})")
        missing = [k for k in names if k not in value]
        if missing:
            raise IvdesignError(f"{what}: no bound for {', '.join(missing)}")
        value = [value[k] for k in names]
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise IvdesignError(f"{what}: not numbers: {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(count, float(arr))
    if arr.shape == (count, 2):
        lo, hi = np.ascontiguousarray(arr[:, 0]), np.ascontiguousarray(arr[:, 1])
    elif arr.shape == (count,):
        lo, hi = arr.copy(), arr.copy()
    else:
        raise IvdesignError(f"{what}: expected {count} values, got shape {arr.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo > 0) and np.all(lo <= hi)):
        raise IvdesignError(f"{what}: bounds must be finite and > 0, got {value!r}")
    return lo, hi


def _as_boxes(a, width: int, what: str) -> np.ndarray:
    """(n, width) float64 from a box array, or (1, width) from one box."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{what}: expected shape (n, {width}) or ({width},), got {np.shape(a)}")
    return arr


def _pairing(nd: int, nq: int):
    """n pairs from nd design rows and nq pose rows (equal counts, or one row paired with all)."""
    if nd != nq and 1 not in (nd, nq):
        raise ValueError(f"{nd} design rows and {nq} pose rows: give as many of each, or one")
    n = max(nd, nq)
    di = None if nd == n else np.zeros(n, dtype=np.int64)
    qi = None if nq == n else np.zeros(n, dtype=np.int64)
    return n, di, qi


def run_tape(lib, ffi, tape, lo, hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A tape (generator/program/tape.py) run by the fixed C of `lib` (a module, or a TapeRunner's library)."""
    lo = _as_boxes(lo, len(tape.inputs), "lo")
    hi = _as_boxes(hi, len(tape.inputs), "hi")
    n = lo.shape[0]
    xlo, xhi = np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T)
    glo, ghi = np.empty((tape.n_outputs, n)), np.empty((tape.n_outputs, n))
    dom = np.empty((tape.n_outputs, n), dtype=np.uintc)
    c = (lambda a, dtype: np.ascontiguousarray(a, dtype=dtype))
    ops, out, start, index = (c(tape.ops, np.int32), c(tape.out_slot, np.int32), c(tape.flag_start, np.int32),
                              c(tape.flag_index, np.int32))
    klo, khi = c(tape.klo, np.float64), c(tape.khi, np.float64)
    ptr = (lambda ctype, a: ffi.cast(ctype, a.ctypes.data))
    d, i32 = "double *", "int32_t *"
    lib.ivd_tape(len(ops), ptr(i32, ops), tape.n_slots, len(tape.inputs), ptr(d, klo), ptr(d, khi), len(klo),
                 tape.n_flags, tape.n_outputs, ptr(i32, out), ptr(i32, start), ptr(i32, index), n, ptr(d, xlo),
                 ptr(d, xhi), ptr(d, glo), ptr(d, ghi), ptr("unsigned *", dom))
    return glo.T, ghi.T, dom.T


class TapeRunner:
    """The fixed C's tape runner alone (prims.c and tape.c, linked once per toolchain: compile.tape_runner),
    for measuring forms before any module of the architecture is compiled."""

    def __init__(self, lib, ffi, path: Path):
        self.lib, self.ffi, self.path = lib, ffi, Path(path)

    def run_tape(self, tape, lo, hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return run_tape(self.lib, self.ffi, tape, lo, hi)


class CompiledModule:
    """The compiled evaluator of one architecture. `meta` is what the C says about itself (names,
    constraints, form) merged with the numbers of its `description` (ranges, epsilon, workspace, check
    points, accuracy bounds: generator/model/description.py), which a module is used with (`with_description`):
    the kernel reads both from `meta`."""

    def __init__(self, lib, ffi, path: Path, key: str | None):
        self.lib = lib
        self.ffi = ffi
        self.path = Path(path)
        self.key = key
        self.shape = json.loads(ffi.string(lib.ivd_meta()).decode())
        self.meta = self.shape
        self.description = None
        self.design_names = [p["name"] for p in self.meta["design"]]
        self.pose_names = [p["name"] for p in self.meta["pose"]]
        self.constraint_names = [c["name"] for c in self.meta["constraints"]]
        self.n_design = len(self.design_names)
        self.n_pose = len(self.pose_names)
        self.n_constraints = len(self.constraint_names)
        self.words = max(1, (self.n_constraints + 63) // 64)
        self.pose_part_size = int(lib.ivd_pose_part_size())
        self.pose_flags_size = int(lib.ivd_pose_flags_size())
        self.cache_hit: bool | None = None
        self.build_seconds: float | None = None
        acc = self.meta.get("accuracy")
        self.has_accuracy = acc is not None
        self.error_names: list[str] = list(acc["error_coordinates"]) if acc else []
        self.n_actuators = int(acc["rows"]) if acc else 0

    def with_description(self, description) -> "CompiledModule":
        """A view of this module with the numbers of an architecture (description.Description); BuildError
        when it does not fit (other parameters)."""
        description.check(self.shape)
        view = copy.copy(self)
        view.description = description
        view.meta = description.meta(self.shape)
        return view

    def with_build_info(self, *, cache_hit: bool, seconds: float) -> "CompiledModule":
        """A view of this module that says how this build request was served."""
        view = copy.copy(self)
        view.cache_hit = cache_hit
        view.build_seconds = seconds
        return view

    def build_info(self) -> dict | None:
        """What the build recorded beside the module (its cache entry's build.json: key, cc, cflags, the
        generated files); None for an entry without it."""
        try:
            info = json.loads((self.path.parent / "build.json").read_text())
        except (OSError, ValueError):
            return None
        return info if isinstance(info, dict) else None

    def __repr__(self) -> str:
        return f"<CompiledModule {self.meta['name']!r} {self.n_constraints} constraints at {self.path}>"

    # -- pointers -------------------------------------------------------------------------------
    def _ptr(self, ctype: str, arr: np.ndarray | None):
        return self.ffi.NULL if arr is None else self.ffi.cast(ctype, arr.ctypes.data)

    # -- interval evaluation ----------------------------------------------------------------------
    def evaluate_soa(self, plo: np.ndarray, phi: np.ndarray, qlo: np.ndarray, qhi: np.ndarray, *,
                     n: int, design_index: np.ndarray | None = None, pose_index: np.ndarray | None = None,
                     mask: np.ndarray | None = None, enclosures: bool = True,
                     status: bool = True, out: Evaluation | None = None,
                     pose_part: tuple[np.ndarray, np.ndarray] | None = None,
                     refine_all: bool = False, monotone: bool = False) -> Evaluation:
        """The kernel's entry: boxes already in C layout, (n_params, n_boxes) C-contiguous float64;
        indexes int64 (n,); mask uint64 (words, n). Arrays are used as given (no checks, no copies).
        `out`, an Evaluation of the same n returned earlier, has its arrays filled again instead of
        new ones (no allocation in a loop of batches). `pose_part`, from `pose_part()` on the same
        pose boxes, saves recomputing the operations on pose parameters alone."""
        def buffer(old, shape, dtype, wanted=True):
            if not wanted:
                return None
            if old is not None and old.size and old.T.shape == shape and old.T.flags.c_contiguous:
                return old.T
            return np.empty(shape, dtype=dtype)
        nc = self.n_constraints
        lo = buffer(out.lo if out else None, (nc, n), np.float64, enclosures)
        hi = buffer(out.hi if out else None, (nc, n), np.float64, enclosures)
        st = buffer(out.status if out else None, (nc, n), np.int8, status)
        cls = out.pair if out is not None and out.pair.shape == (n,) else np.empty(n, dtype=np.int8)
        und = buffer(out.undecided if out else None, (self.words, n), np.uint64)
        mono = np.empty(n, dtype=np.uint64) if monotone else None
        self.lib.ivd_eval(
            n,
            self._ptr("double *", plo), self._ptr("double *", phi), plo.shape[1] if plo.ndim == 2 else 0,
            self._ptr("double *", qlo), self._ptr("double *", qhi), qlo.shape[1] if qlo.ndim == 2 else 0,
            self._ptr("int64_t *", design_index), self._ptr("int64_t *", pose_index),
            self._ptr("uint64_t *", mask),
            self._ptr("double *", pose_part[0] if pose_part else None),
            self._ptr("unsigned *", pose_part[1] if pose_part else None), int(refine_all),
            self._ptr("double *", lo), self._ptr("double *", hi), self._ptr("int8_t *", st),
            self._ptr("int8_t *", cls), self._ptr("uint64_t *", und), self._ptr("uint64_t *", mono))
        empty = np.empty((n, 0))
        return Evaluation(lo.T if lo is not None else empty, hi.T if hi is not None else empty,
                          st.T if st is not None else np.empty((n, 0), dtype=np.int8), cls, und.T, mono)

    def pose_part(self, qlo: np.ndarray, qhi: np.ndarray, n: int | None = None,
                  out: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The operations on pose parameters alone for pose boxes (n_pose, stride) in C layout:
        (values (n, size, 2), flags (n, flags)), to hand to evaluate_soa(pose_part=...).
        With `out`, fills those arrays (rows 0..n-1) instead of new ones."""
        n = qlo.shape[1] if n is None else n
        if out is None:
            out = (np.empty((n, self.pose_part_size, 2)), np.empty((n, self.pose_flags_size), dtype=np.uintc))
        self.lib.ivd_pose_part(n, self._ptr("double *", qlo), self._ptr("double *", qhi), qlo.shape[1],
                               self._ptr("double *", out[0]), self._ptr("unsigned *", out[1]))
        return out

    def _pairs(self, design_lo, design_hi, pose_lo, pose_hi):
        dlo = _as_boxes(design_lo, self.n_design, "design_lo")
        dhi = _as_boxes(design_hi, self.n_design, "design_hi")
        qlo = _as_boxes(pose_lo, self.n_pose, "pose_lo")
        qhi = _as_boxes(pose_hi, self.n_pose, "pose_hi")
        if dlo.shape != dhi.shape or qlo.shape != qhi.shape:
            raise ValueError("lower and upper bounds must have the same shape")
        if not (np.all(dlo <= dhi) and np.all(qlo <= qhi)):
            raise ValueError("every box needs lo <= hi (and no NaN)")
        n, di, qi = _pairing(dlo.shape[0], qlo.shape[0])
        soa = [np.ascontiguousarray(a.T) for a in (dlo, dhi, qlo, qhi)]
        return n, soa, di, qi

    def evaluate(self, design_lo, design_hi, pose_lo, pose_hi, *, mask=None, refine_all: bool = False) -> Evaluation:
        """Enclosures and status of every constraint over n (design box, pose box) pairs.

        Boxes are rows: design_lo, design_hi of shape (n, n_design) and pose_lo, pose_hi of shape
        (n, n_pose), in the architecture's parameter order (radians for angles); one box (a 1-D
        array) is paired with every box of the other side. `mask`, a boolean (n, n_constraints)
        array, restricts the evaluation to the constraints where it is True.
        """
        n, (plo, phi, qlo, qhi), di, qi = self._pairs(design_lo, design_hi, pose_lo, pose_hi)
        bits = None if mask is None else self.pack_mask(mask, n)
        return self.evaluate_soa(plo, phi, qlo, qhi, n=n, design_index=di, pose_index=qi, mask=bits,
                                 refine_all=refine_all)

    def pack_mask(self, mask, n: int) -> np.ndarray:
        """A boolean (n, n_constraints) array as the C mask: (words, n) uint64."""
        m = np.broadcast_to(np.asarray(mask, dtype=bool), (n, self.n_constraints))
        bits = np.zeros((self.words, n), dtype=np.uint64)
        for j in range(self.n_constraints):  # a loop over constraints, not pairs
            bits[j // 64] |= m[:, j].astype(np.uint64) << np.uint64(j % 64)
        return bits

    # -- accuracy and singularity --------------------------------------------------------------------
    def accuracy_defaults(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """(dx_lo, dx_hi, drho_lo, drho_hi), the architecture file's default bounds (enclosures of its
        exact values), or None when it gives none."""
        acc = self.meta.get("accuracy")
        if not acc or acc["delta_x"] is None:
            return None
        return (np.array([d["lo"] for d in acc["delta_x"]]), np.array([d["hi"] for d in acc["delta_x"]]),
                np.array([d["lo"] for d in acc["delta_rho"]]), np.array([d["hi"] for d in acc["delta_rho"]]))

    def accuracy_bounds(self, delta_x=None, delta_rho=None) -> tuple[np.ndarray, ...]:
        """(dx_lo, dx_hi, drho_lo, drho_hi): the defaults with the given overrides. delta_x: one bound
        per error coordinate (a list, or a dict by name: missing names keep their default); delta_rho:
        one number for every actuator or one per actuator. A number is taken exactly; a (lo, hi) pair
        per item is an enclosure."""
        if not self.has_accuracy:
            raise IvdesignError(f"architecture '{self.meta['name']}' declares no actuators nor inverse "
                                "Jacobian: it has no accuracy requirement")
        defaults = self.accuracy_defaults()
        if defaults is None and (delta_x is None or delta_rho is None):
            raise IvdesignError(f"architecture '{self.meta['name']}' gives no default accuracy: give both "
                                "delta_x and delta_rho")
        if delta_x is None:
            dx = defaults[0].copy(), defaults[1].copy()
        else:
            if isinstance(delta_x, dict) and defaults is not None:
                unknown = [k for k in delta_x if k not in self.error_names]
                if unknown:
                    raise IvdesignError(f"delta_x: unknown coordinate(s) {', '.join(map(str, unknown))} "
                                        f"(known: {', '.join(self.error_names)})")
                merged = {n: (float(lo), float(hi)) for n, lo, hi in zip(self.error_names, *defaults[:2])}
                for k, v in delta_x.items():
                    merged[k] = (v, v) if np.ndim(v) == 0 else tuple(v)
                delta_x = [merged[n] for n in self.error_names]
            dx = _bounds(delta_x, len(self.error_names), "delta_x", self.error_names)
        dr = (defaults[2].copy(), defaults[3].copy()) if delta_rho is None else \
            _bounds(delta_rho, self.n_actuators, "delta_rho")
        return dx[0], dx[1], dr[0], dr[1]

    def accuracy_soa(self, plo: np.ndarray, phi: np.ndarray, qlo: np.ndarray, qhi: np.ndarray, *, n: int,
                     bounds: tuple[np.ndarray, ...], design_index: np.ndarray | None = None,
                     pose_index: np.ndarray | None = None, enclosures: bool = True,
                     matrices: bool = False) -> Accuracy:
        """The kernel's entry: boxes in C layout as for evaluate_soa; `bounds` from accuracy_bounds()
        (four contiguous float64 arrays). Statuses are int8 (n,); enclosures (n, width) views."""
        if not self.has_accuracy:
            raise IvdesignError(f"architecture '{self.meta['name']}' has no accuracy requirement")
        nx, na = len(self.error_names), self.n_actuators
        paper, cert, reg = (np.empty(n, dtype=np.int8) for _ in range(3))
        e = [np.empty((nx, n)) for _ in range(2)] if enclosures else [None, None]
        u = [np.empty((na, n)) for _ in range(2)] if enclosures else [None, None]
        a = [np.empty((na * nx, n)) for _ in range(2)] if matrices else [None, None]
        j = [np.empty((nx * na, n)) for _ in range(2)] if matrices else [None, None]
        dx_lo, dx_hi, dr_lo, dr_hi = (np.ascontiguousarray(b, dtype=np.float64) for b in bounds)
        d = "double *"
        self.lib.ivd_accuracy(
            n, self._ptr(d, plo), self._ptr(d, phi), plo.shape[1] if plo.ndim == 2 else 0,
            self._ptr(d, qlo), self._ptr(d, qhi), qlo.shape[1] if qlo.ndim == 2 else 0,
            self._ptr("int64_t *", design_index), self._ptr("int64_t *", pose_index),
            self._ptr(d, dx_lo), self._ptr(d, dx_hi), self._ptr(d, dr_lo), self._ptr(d, dr_hi),
            self._ptr("int8_t *", paper), self._ptr("int8_t *", cert), self._ptr("int8_t *", reg),
            *(self._ptr(d, x) for x in e + u + a + j))
        empty = np.empty((n, 0))
        t = (lambda x: x.T if x is not None else empty)
        mat = (lambda x, r, c: x.T.reshape(n, r, c) if x is not None else None)
        return Accuracy(paper, cert, reg, t(e[0]), t(e[1]), t(u[0]), t(u[1]),
                        mat(a[0], na, nx), mat(a[1], na, nx), mat(j[0], nx, na), mat(j[1], nx, na))

    def accuracy(self, design_lo, design_hi, pose_lo, pose_hi, *, delta_x=None, delta_rho=None,
                 matrices: bool = False) -> Accuracy:
        """The accuracy tests (paper and certified) and the singularity test over n (design box, pose
        box) pairs, boxes as rows as for evaluate(). delta_x, delta_rho override the file's default
        bounds (see accuracy_bounds); `matrices` also returns the enclosures of J^-1 and J."""
        bounds = self.accuracy_bounds(delta_x, delta_rho)
        n, (plo, phi, qlo, qhi), di, qi = self._pairs(design_lo, design_hi, pose_lo, pose_hi)
        return self.accuracy_soa(plo, phi, qlo, qhi, n=n, bounds=bounds, design_index=di, pose_index=qi,
                                 matrices=matrices)

    # -- programs given as data ----------------------------------------------------------------------
    def run_tape(self, tape, lo, hi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(lo, hi, domain flags), each (n, n_outputs), of a tape (generator/program/tape.py) over n boxes of its
        inputs (rows of lo, hi); NaN bounds where an output is defined nowhere."""
        return run_tape(self.lib, self.ffi, tape, lo, hi)

    def contract(self, plo, phi, owner, qlo, qhi, mask, outer, no_inner, passes: int = 4, enough: float = 0.1,
                 tape=None, gradient: bool = False, shave_below=None, cuts: bool = False) -> tuple:
        """Contraction of design boxes (templates/runtime/contract.c) on the module's own tape of its
        constraints, or on `tape` (a generator.program.tape.ContractTape): boxes plo, phi (n_design, m) in C
        layout, n items sorted by box (owner (n,)) with their pose boxes qlo, qhi (n_pose, n), masks
        (constraint words, n) uint64, outer (n,) bool (the piece lies inside the workspace: its
        violations prove infeasibility), no_inner (n,) uint8 (1: an undecided test the tape does not hold,
        nothing proved inside; 2: an item for the outer contraction only).
        Returns (olo, ohi) (n_design, n), each item's box after its outer contraction (+inf, -inf:
        empty), and (ilo, ihi) (n_design, m), per box the hull of its inner regions (+inf, -inf: none).
        At most `passes` forward-backward rounds an item, while a round narrows a side by more than
        `enough` of its width. `gradient`: each item is also contracted by its mean-value enclosure, from
        the module's derivative programs (has_gradient; not with a `tape` of another form). `shave_below`
        (n_design widths): a box's inner remainder narrower than it on every side is shaved (contract.c),
        where (ilo, ihi) are after the slabs proved feasible; with `cuts`, it is also cut by slabs proved
        infeasible, given as (cut_item, cut_at) (2 n_design, m): at c = 2 k + side, the item that witnesses
        the cut (-1: none) and the remainder's new bound of parameter k (side 0 its lower, 1 its upper
        bound), the cuts made in the order of c from (ilo, ihi). Returns the four arrays, and the two."""
        c = (lambda a, dtype: np.ascontiguousarray(a, dtype=dtype))
        ct, keep = (self.lib.ivd_contract_tape(), None) if tape is None else self._ctape(tape)
        nd, m, n = ct.n_design, plo.shape[1], len(owner)
        olo, ohi = np.empty((nd, n)), np.empty((nd, n))
        ilo, ihi = np.empty((nd, m)), np.empty((nd, m))
        own, plo, phi, qlo, qhi = c(owner, np.int64), c(plo, np.float64), c(phi, np.float64), \
            c(qlo, np.float64), c(qhi, np.float64)
        mask, outer, ni = c(mask, np.uint64), c(outer, np.uint8), c(no_inner, np.uint8)
        shave = None if shave_below is None else c(shave_below, np.float64)
        if shave is not None and shave.shape != (nd,):
            raise ValueError(f"shave_below: expected {nd} widths, got shape {shave.shape}")
        d = "double *"
        cut_item, cut_at = (np.empty((m, 2 * nd), np.int64), np.empty((m, 2 * nd))) if cuts else (None, None)
        self.lib.ivd_contract(ct, n, self._ptr("int64_t *", own), m, self._ptr(d, plo), self._ptr(d, phi),
                              self._ptr(d, qlo), self._ptr(d, qhi), self._ptr("uint64_t *", mask), mask.shape[0],
                              self._ptr("uint8_t *", outer), self._ptr("uint8_t *", ni), int(passes),
                              float(enough), self.lib.ivd_gradient_programs() if gradient else self.ffi.NULL,
                              self.ffi.NULL if shave is None else self._ptr(d, shave), self._ptr(d, olo),
                              self._ptr(d, ohi), self._ptr(d, ilo), self._ptr(d, ihi),
                              self._ptr("int64_t *", cut_item), self._ptr(d, cut_at))
        del keep
        if cuts:
            return olo, ohi, ilo, ihi, cut_item.T.copy(), cut_at.T.copy()
        return olo, ohi, ilo, ihi

    @property
    def has_gradient(self) -> bool:
        """Whether the module has derivative programs for contraction's gradient step (a derivative form)."""
        try:
            return self.lib.ivd_gradient_programs() != self.ffi.NULL
        except AttributeError:
            return False

    def _ctape(self, ct):
        """An ivd_ctape struct for a ContractTape made in Python, and the arrays it points into."""
        from ..program.tape import c_arrays_of

        sizes, arrays = c_arrays_of(ct)
        s = self.ffi.new("ivd_ctape *")
        (s.n_ops, s.words, s.n_slots, s.n_in, s.nk, s.n_flags, s.nc, s.ng, s.n_design) = sizes
        ctypes = {"int32_t": np.int32, "uint64_t": np.uint64, "double": np.float64}
        keep = []
        for name, ctype, values in arrays:
            a = np.ascontiguousarray(values, dtype=ctypes[ctype]).reshape(-1)
            if a.size == 0:
                a = np.zeros(1, dtype=ctypes[ctype])
            keep.append(a)
            setattr(s, name, self._ptr(f"{ctype} *", a))
        return s, (keep, s)

    # -- point evaluation -------------------------------------------------------------------------
    def point(self, design, pose) -> np.ndarray:
        """g of every constraint at n (design, pose) points in double precision: (n, n_constraints).

        Rounded to nearest: a value, not a certificate. NaN where g is undefined.
        """
        p = _as_boxes(design, self.n_design, "design")
        q = _as_boxes(pose, self.n_pose, "pose")
        n, di, qi = _pairing(p.shape[0], q.shape[0])
        ps, qs = np.ascontiguousarray(p.T), np.ascontiguousarray(q.T)
        g = np.empty((self.n_constraints, n))
        self.point_soa(ps, qs, g, n=n, design_index=di, pose_index=qi)
        return g.T

    def point_soa(self, p: np.ndarray, q: np.ndarray, g: np.ndarray, *, n: int,
                  design_index: np.ndarray | None = None, pose_index: np.ndarray | None = None) -> None:
        self.lib.ivd_point(n, self._ptr("double *", p), p.shape[1], self._ptr("double *", q),
                           q.shape[1] if q.ndim == 2 else 0, self._ptr("int64_t *", design_index),
                           self._ptr("int64_t *", pose_index), self._ptr("double *", g))


_loaded: dict[str, CompiledModule] = {}
_ffi = None


def library_name(module_name: str) -> str:
    """The file name of a module's shared library."""
    return module_name + ".so"


def _interface():
    """One cffi FFI (ABI mode) with the declarations of ivd_api.h, shared by every module of the process."""
    global _ffi
    if _ffi is None:
        import cffi

        from ..emit.runtime import cdef

        ffi = cffi.FFI()
        ffi.cdef(cdef())
        _ffi = ffi
    return _ffi


def _open(folder: Path, module_name: str, key: str | None):
    """(lib, ffi, path, key found) of a built shared library; BuildError if it does not load or is not
    the one expected (a different key)."""
    path = folder / library_name(module_name)
    ffi = _interface()
    try:
        if not path.is_file():
            raise OSError("no such file")
        lib = ffi.dlopen(str(path))
        found = ffi.string(lib.ivd_key()).decode()
    except (OSError, AttributeError) as exc:
        raise BuildError(f"cannot load the compiled module {path}: {exc}") from None
    if key is not None and found != key:
        raise BuildError(f"the compiled module {path} is not the one expected (key {found[:16]})")
    return lib, ffi, path, found


def load_module(folder: str | Path, module_name: str, key: str | None = None) -> CompiledModule:
    """Load a built module (a shared library) from its cache folder; raises BuildError if it does not
    load or is not the module expected (a different key)."""
    if module_name in _loaded:
        return _loaded[module_name]
    module = CompiledModule(*_open(Path(folder), module_name, key))
    _loaded[module_name] = module
    return module


def load_tape_runner(folder: str | Path, module_name: str, key: str) -> TapeRunner:
    """Load a tape runner (compile.tape_runner); BuildError as load_module."""
    lib, ffi, path, _ = _open(Path(folder), module_name, key)
    return TapeRunner(lib, ffi, path)
