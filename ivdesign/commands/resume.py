"""The problem options of `ivdesign solve`, and how `--resume` reconciles them with a checkpoint.

A checkpoint carries its problem (pose set, epsilon scale, pose threshold, requirements, accuracy test
and bounds, form; kernel/session.py records them in its meta). Repeating an interrupted command with
`--resume FILE` added must work: an option left out, or given with the checkpoint's value (numbers as
numbers: --eps-scale 1 is 1.0), is accepted; one given with another value is an error naming the option
and both values. The options' argparse defaults are None so that "given" can be told from "default";
DEFAULTS apply after the reconciliation.

A checkpoint also says where its results go (`recorded_results`): a resume without --out writes there,
where the interrupted run would have written.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from generator.form_option import BOX_FORM, DEFAULT_FORM

from ..errors import UsageError
from .common import positive

# --contract's default: the fastest combination at least as tight as the tightest form without
# contraction (docs/method.md, "Contraction"; the kernel's Features default to none)
DEFAULT_CONTRACT = "outer+inner+auto"
DEFAULTS = {"poses": "box", "eps_scale": 1.0, "varpi": None, "require": None, "accuracy_test": "certified",
            "delta_x": None, "delta_rho": None, "form": None, "contract": DEFAULT_CONTRACT}  # form: per pose set
NOT_GIVEN = {"varpi": "the pose set's default", "require": "every constraint", "delta_x": "the file's bounds",
             "delta_rho": "the file's bound", "form": f"{DEFAULT_FORM}, {BOX_FORM} on the box",
             "contract": DEFAULT_CONTRACT}


def _parse_delta_x(text: str | None) -> dict | None:
    if text is None:
        return None
    out = {}
    for part in text.split(","):
        name, eq, value = part.partition("=")
        if not eq:
            raise UsageError(f"--delta-x wants NAME=VALUE,..., not {part!r}")
        out[name.strip()] = positive(value, f"--delta-x {name.strip()}")
    return out


def _parse_delta_rho(text: str | None) -> float | list[float] | None:
    if text is None:
        return None
    values = [positive(v, "--delta-rho") for v in text.split(",")]
    return values[0] if len(values) == 1 else values


def given_problem(args: argparse.Namespace) -> dict:
    """The problem options as given on the command line (None where left out), numbers parsed."""
    return {"poses": args.poses, "eps_scale": args.eps_scale, "varpi": args.varpi, "require": args.require,
            "accuracy_test": args.accuracy_test, "delta_x": _parse_delta_x(args.delta_x),
            "delta_rho": _parse_delta_rho(args.delta_rho), "form": args.form,
            "contract": getattr(args, "contract", None)}


def _recorded(meta: dict) -> dict:
    """The same options as a checkpoint records them; None where the option changes nothing in its
    problem (varpi for check points, the accuracy test without an accuracy requirement)."""
    poses = meta["poses"]["kind"]
    return {"poses": poses, "eps_scale": meta["eps_scale"],
            "varpi": None if poses == "points" else meta["poses"]["varpi_fraction"],
            "require": meta.get("require"), "accuracy_test": meta.get("accuracy_test"),
            "delta_x": meta.get("delta_x"), "delta_rho": meta.get("delta_rho"), "form": meta.get("form", "natural"),
            "contract": meta.get("contract", "none")}


def _numbers(value) -> list[float]:
    return [float(v) for v in (value if isinstance(value, (list, tuple)) else [value])]


def _same(key: str, given, recorded) -> bool:
    if key in ("eps_scale", "varpi", "delta_rho"):
        return recorded is not None and _numbers(given) == _numbers(recorded)
    if key == "delta_x":
        return recorded is not None and set(given) == set(recorded) and all(
            float(given[k]) == float(recorded[k]) for k in given)
    if key == "contract":
        from kernel.contraction import parse
        from kernel.errors import SolveError

        try:
            return parse(given) == parse(recorded)
        except SolveError:
            return False
    if key == "require":
        return recorded is not None and [p.strip() for p in given.split(",")] == [
            p.strip() for p in recorded.split(",")]
    return given == recorded


def _text(key: str, value) -> str:
    if value is None:
        return f"(not given: {NOT_GIVEN[key]})"
    if key == "delta_x":
        return ",".join(f"{k}={_number_text(v)}" for k, v in value.items())
    if key in ("eps_scale", "varpi", "delta_rho"):
        return ",".join(_number_text(v) for v in _numbers(value))
    return str(value)


def _number_text(v: float) -> str:
    text = repr(float(v))
    return text[:-2] if text.endswith(".0") else text


def _differs(option: str, given: str, recorded: str) -> UsageError:
    return UsageError(f"{option} {given} differs from the checkpoint's {option} {recorded}; leave {option} out "
                      "to continue the checkpoint's problem, or solve again without --resume")


def read_checkpoint(checkpoint: Path) -> dict:
    """The meta of a checkpoint (UsageError when the file is not one), its arrays left on disk."""
    from kernel.paving import read_meta, read_npz
    from kernel.files import CHECKPOINT_KIND

    from .common import refuse_other_kind

    refuse_other_kind(checkpoint, "checkpoint", "--resume")
    meta = read_meta(checkpoint)
    if meta is None:
        read_npz(checkpoint, "checkpoint")  # (says why: not found, not readable, no meta)
        raise UsageError(f"{checkpoint}: not an ivdesign checkpoint")
    if meta.get("kind") != CHECKPOINT_KIND:
        raise UsageError(f"{checkpoint}: not an ivdesign checkpoint")
    return meta


def recorded_results(meta: dict, checkpoint: Path) -> Path | None:
    """The results file the run that wrote `checkpoint` was writing (recorded relative to the checkpoint's
    folder, so that a folder moved with both still pairs them); None for checkpoints of older versions."""
    import os

    recorded = meta.get("results_file")
    if not recorded:
        return None
    return Path(os.path.normpath(checkpoint.parent / recorded))


def resumed_problem(given: dict, meta: dict, checkpoint: Path, refine: Path | None) -> dict:
    """The problem to solve when resuming `checkpoint` (its `meta`): its own options (a refinement
    included), after checking that every option given, and --refine, agree with them (UsageError
    otherwise)."""
    try:
        recorded = _recorded(meta)
    except (KeyError, TypeError):
        raise UsageError(f"{checkpoint}: a checkpoint this version of ivdesign cannot read (its options are "
                         "not recorded); solve again without --resume") from None
    given = dict(given)
    if refine is not None:
        _check_refine(meta, refine, given.pop("eps_scale"))
    for key, value in given.items():
        if value is None or (recorded[key] is None and key in ("varpi", "accuracy_test")):
            continue  # left out, or an option that changes nothing in the checkpoint's problem
        if not _same(key, value, recorded[key]):
            option = "--" + key.replace("_", "-")
            raise _differs(option, _text(key, value), _text(key, recorded[key]))
    return recorded


def _check_refine(meta: dict, refine: Path, eps_scale: float | None) -> None:
    """--refine PREVIOUS [--eps-scale K] on --resume: the run that wrote the checkpoint refined
    PREVIOUS with K (its meta records PREVIOUS and the product of the two runs' scales)."""
    from kernel.paving import read_npz

    refined = meta.get("refined_from")
    if refined is None:
        raise UsageError(f"--refine {refine}: the checkpoint was not made by a --refine run; leave --refine out")
    if Path(refined["file"]).resolve() != refine.resolve():
        raise _differs("--refine", str(refine), refined["file"])
    _, previous = read_npz(refine, "results file")
    if eps_scale is not None and previous["eps_scale"] * eps_scale != meta["eps_scale"]:
        raise _differs("--eps-scale", _text("eps_scale", eps_scale),
                       _text("eps_scale", meta["eps_scale"] / previous["eps_scale"]))
