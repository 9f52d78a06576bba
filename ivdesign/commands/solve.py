"""`ivdesign solve`: the feasible design boxes of an architecture, with limits, checkpoints and resume."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from generator.cores import usable_cpus
from generator.form_option import BOX_FORM, DEFAULT_FORM

from ..errors import UsageError
from .common import FORM_HELP, add_file_arguments, refuse_other_kind, shown
from .resume import recorded_results

EPILOG = """\
pose sets:
  box       the whole workspace box (the requirement itself; the slowest)
  points    the architecture's check points
  segments  the check segments joining every pair of check points (section 8)
The check points, and the points of the segments between them, are poses you give: every pose set
requires them, inside the workspace shape (the constraints on pose parameters alone) or not.

results: an .npz file (numpy.load, no pickle): feasible_lo, feasible_hi, neglected_lo, ...,
infeasible_witness_lo, _hi (per infeasible box, a pose box at every pose of which it violates;
NaN where none is needed or known),
design_names, and meta (JSON: architecture, epsilon, pose set, volumes, statistics)."""


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "solve", help="find the feasible design boxes (every design satisfies every constraint at every pose)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Bisect the allowed design box into boxes proved feasible (every design in them "
                    "satisfies every constraint at every pose of the pose set), boxes proved infeasible, "
                    "and neglected boxes (narrower than epsilon, undecided), as in section 4.2 of Hao & "
                    "Merlet (2005). Builds the compiled module when the cache lacks it.",
        epilog=EPILOG)
    add_file_arguments(p)
    p.add_argument("--poses", choices=["box", "points", "segments"], default=None,
                   help="the pose set (default: box)")
    p.add_argument("--eps-scale", type=float, default=None, metavar="K",
                   help="multiply every epsilon of the architecture by K (default 1); with --refine, the "
                        "previous run's epsilon")
    p.add_argument("--form", default=None, metavar="FORM",
                   help=FORM_HELP + f". Default: {DEFAULT_FORM} on the check points and segments, {BOX_FORM} on "
                        "the whole workspace box (there a pose parameter in which the pending constraints are "
                        "monotone is not bisected: with the default --contract it neglects less than any form "
                        "alone, in less time than the tightest)")
    p.add_argument("--varpi", type=float, default=None, metavar="F",
                   help="pose threshold as a fraction of each pose range (default 1/8 for box, 1/32 for "
                        "segments)")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="results file (default results/<name>-<poses>.npz, with a tag for each option that "
                        "changes the paving and is not at its default, e.g. results/<name>-box-eps2-contract-none.npz; "
                        "with --resume, where the interrupted run was writing)")
    p.add_argument("--force", action="store_true",
                   help="replace the results file and checkpoint if they exist (without it, an existing one stops "
                        "the run before any work)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help=f"processes to use (default 1; this process may use {usable_cpus()} CPUs); the paving "
                        "is the same whatever N; with --dask local, the number of workers (default: "
                        "the CPUs this process may use: its affinity, within its cgroup's quota)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (default: none, no "
                        "network); its workers need ivdesign installed")
    p.add_argument("--dask", choices=["local"], default=None,
                   help="'local': start a Dask cluster of local worker processes for this run")
    p.add_argument("--require", metavar="LIST", default=None,
                   help="the requirements to meet, comma-separated: constraint groups of the architecture "
                        "file (e.g. workspace) and, for files with actuators=, accuracy and singularity; "
                        "NAME@points checks one at the check points only (default: every constraint)")
    p.add_argument("--vpb", choices=["simultaneous", "sequential", "intersection"], default="simultaneous",
                   help="how several requirements are combined into valid boxes (section 6 of the paper): "
                        "all in one run (default), each run on the feasible boxes of the previous one, or "
                        "each on its own and the results intersected")
    p.add_argument("--accuracy-test", choices=["certified", "paper"], default=None,
                   help="certified (default): proves the pose error bound through an enclosure of J; "
                        "paper: the paper's F_a (a necessary condition only)")
    p.add_argument("--delta-x", metavar="NAME=V,...", default=None,
                   help="pose error bounds per error coordinate (mm, rad), overriding the file's")
    p.add_argument("--delta-rho", metavar="V", default=None,
                   help="actuator sensor error bound (one number, or V1,V2,... per actuator)")
    p.add_argument("--contract", metavar="C", default=None,
                   help="contract the boxes to bisect before cutting them: none, or some of outer (prove parts "
                        "infeasible), inner (prove parts feasible), witness (also at each pose piece's centre), "
                        "counterexample (also at a pose of each piece searched where the box's centre design "
                        "violates most; along a segment on the segments), vertex (also at each of the 2^n corners of "
                        "each pose piece; a segment piece's two ends), gradient (also with each constraint's mean-value enclosure and its root in "
                        "each parameter it is monotone in; builds the form's derivative programs, FORM+gradient, "
                        "when it has none) and shave (cut what is about to be neglected by slabs proved feasible or "
                        "infeasible, with inner) and auto (the witness kinds not given -- witness, counterexample, "
                        "vertex -- and, where the form has derivative programs, gradient, tried on the first 512 "
                        "boxes contracted and kept where what they prove pays; solve prints what it chose) joined by '+' (default: outer+inner+auto; "
                        "outer+inner+gradient: tighter, in 1.5-2x its time; +shave: tighter still, in 2-4x that; "
                        "none: the paper's bisection only)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="stop after S seconds, saving the pending work")
    p.add_argument("--max-boxes", type=int, default=None, metavar="N",
                   help="stop after testing N design boxes, saving the pending work")
    p.add_argument("--checkpoint", metavar="FILE", default=None,
                   help="checkpoint file (default: the results path with .checkpoint.npz; with --resume, the "
                        "checkpoint resumed)")
    p.add_argument("--checkpoint-every", type=float, default=60.0, metavar="S",
                   help="write a checkpoint every S seconds (default 60)")
    p.add_argument("--resume", metavar="FILE", default=None,
                   help="continue from a checkpoint: repeat the interrupted command with --resume FILE added "
                        "(--poses, --eps-scale, --varpi, --require, --accuracy-test, --delta-x, --delta-rho, "
                        "--form, --contract and --refine may be left out, or given as they were); the results "
                        "go where the interrupted run was writing them (unless --out), and FILE is replaced by "
                        "the next checkpoint")
    p.add_argument("--refine", metavar="PREVIOUS", default=None,
                   help="solve again only the neglected boxes of a previous results file, with the previous "
                        "run's epsilon multiplied by --eps-scale K < 1 (K scales the previous run's epsilon, not "
                        "the file's: 0.5 after a run at epsilon x 2 solves at x 1); default results file: "
                        "PREVIOUS-refine-eps<the file's scale>.npz beside it")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing: no progress (the status line on a terminal, a line every 30 s off one), no summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..api import run_solve

    solved = run_solve(args)  # (the API's solve: the same checks, module, session and results file)
    outcome, checkpoint = solved.outcome, solved.checkpoint
    m = outcome.meta
    if not args.quiet:
        _summary(m, solved.module, solved.name, solved.how, outcome, solved.written, solved.start)
        recorded = recorded_results(solved.saved, solved.resume) if solved.saved else None
        if recorded is not None and recorded.resolve() != solved.written.resolve():
            print(f"                       (the interrupted run was writing {shown(recorded)}: left as it was)")
    if not outcome.complete:
        print(f"ivdesign solve: stopped ({outcome.reason}); the pending work is in {shown(checkpoint)}: "
              f"continue with --resume {shown(checkpoint)}", file=sys.stderr)
        return 130 if outcome.reason == "interrupted" else 0
    return 0


def previous_results(refine: Path, eps_scale: float | None) -> dict:
    """The meta of the results file to refine, checked: an ivdesign results file, and a refinement that
    can gain (kernel.session.check_refinement; `eps_scale` None: --eps-scale not given)."""
    from kernel.paving import read_meta, read_npz
    from kernel.session import check_refinement

    refuse_other_kind(refine, "results", "--refine")
    meta = read_meta(refine)
    if meta is None:
        read_npz(refine, "results file")  # (says why: not found, not readable, no meta)
    if meta is None or meta.get("kind") != "ivdesign results":
        raise UsageError(f"{refine}: not an ivdesign results file")
    if eps_scale is None:
        was = meta.get("eps_scale")
        raise UsageError(f"{refine}: --refine needs --eps-scale K below 1, which scales the previous run's epsilon"
                         + (f" (x {was:g} of the file's)" if isinstance(was, (int, float)) else "")
                         + ": 0.5 halves it")
    check_refinement(meta, eps_scale, refine)
    return meta


def _refined(m: dict) -> str:
    """' (refining P: x K of its epsilon x S)' for a refinement: the header's epsilon is the file's."""
    r = m.get("refined_from")
    if not r:
        return ""
    was = r.get("eps_scale")
    of = f": x {m['eps_scale'] / was:g} of its epsilon x {was:g}" if was else ""
    return f" of the file's (refining the neglected boxes of {shown(Path(r['file']))}{of})"


def _summary(m: dict, module, name: str, how: str, outcome, written: Path, start: float) -> None:
    from kernel.poses import PoseSet

    from ..units import product

    total = m["apb_volume"]
    pose_text = PoseSet(m["poses"]["kind"], module.meta, None).describe_text()
    print(f"ivdesign solve: {name} on {pose_text}, epsilon x {m['eps_scale']:g}{_refined(m)}, "
          f"form {module.meta['form']}, contract {m.get('contract', 'none')}")
    print(f"  module               {how}")
    if m.get("contract_chosen"):
        print(f"  contract auto        {m['contract_chosen']}")
    rough = module.meta.get("rough")
    auto = m.get("contract_auto") or {}
    stepped = auto.get("chosen") if auto.get("chosen") is not None else auto.get("candidates", [])  # (while learning: all)
    if rough and "gradient" in set(m.get("contract", "").split("+")) | set(stepped):
        print(f"  gradient step        not on {', '.join(rough)}: their derivatives cannot be enclosed (|x|, "
              "min, max, or atan2 across its cut), HC4 alone contracts them")
    if m["engine"] != "serial":
        print(f"  ran on               {m['engine']}")
    print(f"  requirements         {', '.join(m['requirements'])}"
          + (f" (valid boxes, {m['vpb']} way)" if len(m["requirements"]) > 1 else "")
          + (f"; accuracy test: {m['accuracy_test']}" if m.get("accuracy_test") else ""))
    for run in m.get("runs", []):
        v = run["volumes"]
        print(f"    {run['requirement']:18s} on {run['poses']}: {run['boxes_tested']:,} boxes tested, feasible "
              f"{v['feasible'] / total:.1%}, neglected {v['neglected'] / total:.1%}, infeasible "
              f"{v['infeasible'] / total:.1%} ({run['seconds']:.2f} s)")
    st = m["stats"]
    print(f"  design boxes tested  {st['boxes_tested']:,} ({st['pair_evaluations']:,} box-pair evaluations)")
    unit = product(m["design_names"], m.get("units") or {})  # (the product of the design units, when declared)
    for c in ("feasible", "neglected", "infeasible", "pending"):
        v = m["volumes"][c]
        print(f"  {c:20s} {m['counts'][c]:,} boxes, volume {v:.6g}{' ' + unit if unit else ''} "
              f"({v / total:.1%} of the allowed box)")
    here = time.perf_counter() - start
    if outcome.seconds_before:
        print(f"  seconds              {outcome.seconds:.2f} solving since the interrupted run began; this resumed "
              f"run {outcome.seconds - outcome.seconds_before:.2f} solving, {here:.2f} in all")
    else:
        print(f"  seconds              {outcome.seconds:.2f} solving, {here:.2f} in all")
    print(f"  results              {shown(written)}")
