"""The files the commands write, and the rule that keeps a user's file: an existing output stops the
command, before any work, in one line naming the file, what it holds and the ways out (`--force` to
replace it, `--out NEW` to keep it); only a resumed solve writes over files without being asked, its
own checkpoint and its own run's partial results (kernel/session.py: run chains).

Also: the default results names (they carry the options that change the paving, so that runs with
other options do not meet), the architecture's name read from its file without running it (so that
a default name is checked before compiling), and the sha256 that derived files record of the results
file they come from.
"""
from __future__ import annotations

import ast
import hashlib
import json
import re
from pathlib import Path

from ..errors import UsageError
from .common import check_writable, shown

RESULTS_KIND, CHECKPOINT_KIND = "ivdesign results", "ivdesign checkpoint"  # (kernel/files.py, not imported: numpy)
POSE_TEXT = {"box": "the whole workspace box", "points": "the check points", "segments": "the check segments"}


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# -- what a file holds, in a few words ---------------------------------------------------------------
def solve_facts(meta: dict, source: Path | None = None) -> str:
    """'planar_3rpr (architectures/planar_3rpr.py) on the check points at epsilon x 4' from a results or
    checkpoint meta; `source`: the architecture file of the run that meets it, to say when the meta's is
    another file of the same name=."""
    recorded = (meta.get("source") or {}).get("file")
    who = f"{meta.get('architecture')}" + (f" ({shown(Path(recorded))})" if recorded else "")
    if source is not None and recorded and Path(recorded).resolve() != source.resolve():
        who = (f"another architecture file with the same name={meta.get('architecture')!r} "
               f"({shown(Path(recorded))}; this run's is {shown(source)})")
    poses = (meta.get("poses") or {}).get("kind")
    eps = meta.get("eps_scale")
    at = f" at epsilon x {eps:g}" if isinstance(eps, (int, float)) else ""
    return f"{who} on {POSE_TEXT.get(poses, poses)}{at}"


def _pending(meta: dict) -> str:
    try:
        return f"{meta['volumes']['pending'] / meta['apb_volume']:.1%} of the allowed box pending"
    except (KeyError, TypeError, ZeroDivisionError):
        return "pending work"


def contents(path: Path, source: Path | None = None) -> str | None:
    """What an existing file that ivdesign wrote holds ('the results of ... (complete)'); None for a file
    ivdesign did not write. `source`: see solve_facts."""
    from kernel.paving import read_meta

    meta = read_meta(path)
    if meta is None:
        return derived_origin(path)
    kind = meta.get("kind")
    if kind == CHECKPOINT_KIND:
        return f"the pending work of an interrupted run of {solve_facts(meta, source)} ({_pending(meta)})"
    if kind == RESULTS_KIND:
        state = "complete" if meta.get("complete") else f"stopped, {_pending(meta)}"
        return f"the results of {solve_facts(meta, source)} ({state})"
    return None


def holds(path: Path, source: Path | None = None) -> str:
    """'holds ...' or 'is not an ivdesign file', after 'PATH: exists and '."""
    text = contents(path, source)
    return f"holds {text}" if text else "is not a file of ivdesign"


def kind_of(path: Path) -> tuple[str, str]:
    """(kind, what it is in a few words) of an existing file, read without running or loading it whole:
    kind is one of results, checkpoint, npz, npy, designs, report, architecture, binary, text, folder.
    For the errors of a command given one kind of file where it wants another (common.refuse_other_kind)."""
    from kernel.paving import read_meta

    if path.is_dir():
        return "folder", "a folder"
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 16)
    except OSError as exc:
        return "binary", f"a file that cannot be read ({exc.strerror or exc})"
    if head.startswith(b"PK\x03\x04"):  # a zip archive: an .npz
        meta = read_meta(path)
        kind = (meta or {}).get("kind")
        if kind in (RESULTS_KIND, CHECKPOINT_KIND):
            poses = (meta.get("poses") or {}).get("kind")
            eps = meta.get("eps_scale")
            facts = (f"{meta.get('architecture')} on {POSE_TEXT.get(poses, poses)}"
                     + (f" at epsilon x {eps:g}" if isinstance(eps, (int, float)) else ""))
            if kind == RESULTS_KIND:
                return "results", f"a results file of ivdesign solve ({facts})"
            return "checkpoint", f"a checkpoint of an interrupted ivdesign solve ({facts})"
        return "npz", "a zip archive (an .npz?) that ivdesign did not write"
    if head.startswith(b"\x93NUMPY"):
        return "npy", "a numpy array file (.npy) that ivdesign did not write"
    info = derived_info(path)
    if info is not None:
        command, data = info
        of = f" of {data['results']}" if data.get("results") else ""
        if command == "report":
            return "report", f"an HTML report of ivdesign{of}"
        return "designs", f"a design table (CSV) of ivdesign {command}{of}"
    if b"\0" in head:
        return "binary", "a binary file"
    text = head.decode("utf-8", "replace")
    if path.suffix == ".py" or "Architecture(" in text:
        name = architecture_name(str(path))
        return "architecture", "an architecture file (Python" + (f", name={name!r})" if name else ")")
    return "text", "a text file"


def derived_origin(path: Path) -> str | None:
    """'the ivdesign sample of r.npz' for a CSV or HTML file that ivdesign wrote (None otherwise)."""
    info = derived_info(path)
    if info is None:
        return None
    command, data = info
    results = data.get("results")
    return f"the ivdesign {command} of {results}" if results else f"an ivdesign {command} table"


REPORT_MARK = re.compile(r'<meta name="ivdesign-results" content="([^"]*)" data-sha256="([0-9a-f]*)">')


def derived_info(path: Path) -> tuple[str, dict] | None:
    """(command, what it recorded) of a file written by sample, select or report; None for any other."""
    try:
        with open(path, "rb") as f:
            first = f.readline(1 << 20).decode("utf-8", "replace").rstrip("\r\n")
            f.seek(0)
            head = f.read(4096).decode("utf-8", "replace")
    except OSError:
        return None
    match = re.match(r"# ivdesign (\w+) (\{.*\})$", first)
    if match:
        try:
            return match.group(1), json.loads(match.group(2))
        except ValueError:
            return None
    mark = REPORT_MARK.search(head)
    if mark:
        import html

        return "report", {"results": html.unescape(mark.group(1)), "results_sha256": mark.group(2)}
    return None


# -- the rule ----------------------------------------------------------------------------------------
def check_new(path: Path, what: str, force: bool, option: str = "--out") -> None:
    """Before any work: `path` can be written (common.check_writable) and holds nothing yet, unless
    `force` (refuse_existing)."""
    check_writable(path, what)
    refuse_existing(path, what, force, option)


def refuse_existing(path: Path, what: str, force: bool, option: str = "--out") -> None:
    """UsageError naming `path`, what it holds and the ways out, when it exists and not `force`."""
    if path.exists() and not force:
        raise UsageError(f"{shown(path)}: exists and {holds(path)}; give --force to replace it, or {option} NEW "
                         f"for the {what}")


def check_solve_paths(out: Path | None, checkpoint: Path | None, *, force: bool, source: Path | None,
                      resumed: Path | None = None, chain: str | None = None, refine: Path | None = None) -> None:
    """Before any work, the results file and checkpoint of a solve: writable, and holding nothing of
    someone else's. `resumed`: the checkpoint being resumed (replaced by this run); `chain`: its run_id
    (files that hold it are this run chain's, replaced too); `checkpoint` None: the way writes none;
    `out` None: no results file (a solve from Python without out=)."""
    if out is not None:
        check_writable(out, "results file")
    if checkpoint is not None:
        check_writable(checkpoint, "checkpoint")
    if force:
        return
    ways = "give --out NEW for this run's results, or --force to replace it"

    def ours(path: Path) -> bool:
        from kernel.paving import read_meta

        meta = read_meta(path)
        return chain is not None and meta is not None and meta.get("run_id") == chain

    if checkpoint is not None and checkpoint.exists() and not (resumed and checkpoint.resolve() == resumed.resolve()) \
            and not ours(checkpoint):
        text = holds(checkpoint, source)
        if text.startswith("holds the pending work"):
            raise UsageError(f"{shown(checkpoint)}: {text}; continue it with --resume {shown(checkpoint)}, or give "
                             "--force to start again (replacing it)")
        raise UsageError(f"{shown(checkpoint)}: exists and {text}; give --checkpoint NEW to keep it, or --force to "
                         "replace it")
    if out is None or not out.exists() or ours(out):
        return
    if refine is not None and out.resolve() == refine.resolve():
        raise UsageError(f"{shown(out)}: is the file --refine reads ({contents(out, source)}); give --out NEW for "
                         "the refinement (or --force to replace it)")
    if resumed is not None and chain is None:  # (a checkpoint of a version before run chains)
        raise UsageError(f"{shown(out)}: exists and {holds(out, source)}, and {shown(resumed)} (of an older ivdesign) "
                         f"does not say whether its run wrote it; {ways}")
    if resumed is not None:
        raise UsageError(f"{shown(out)}: exists and was not written by the run {shown(resumed)} continues (it "
                         f"{holds(out, source)}); {ways}")
    raise UsageError(f"{shown(out)}: exists and {holds(out, source)}; {ways}")


# -- default names -----------------------------------------------------------------------------------
def _num(value) -> str:
    return "+".join(f"{float(v):g}" for v in (value if isinstance(value, (list, tuple)) else [value]))


def tags(problem: dict, vpb: str = "simultaneous", *, skip: tuple[str, ...] = ()) -> list[str]:
    """The parts of a default results name after the architecture's name: the pose set, then each option
    that changes the paving and is not at its default (problem: the solve options, defaults applied)."""
    from generator.form_option import default_form
    from kernel.contraction import parse
    from kernel.poses import DEFAULT_VARPI

    from .resume import DEFAULT_CONTRACT

    poses = problem["poses"]
    out = [] if "poses" in skip else [poses]
    if "eps_scale" not in skip and float(problem["eps_scale"]) != 1.0:
        out.append(f"eps{_num(problem['eps_scale'])}")
    varpi = problem.get("varpi")
    if varpi is not None and poses != "points" and float(varpi) != DEFAULT_VARPI.get(poses):
        out.append(f"varpi{_num(varpi)}")
    if problem["form"] != default_form(poses):
        out.append(f"form-{problem['form']}")
    contract = "+".join(parse(problem["contract"])) or "none"
    if contract != "+".join(parse(DEFAULT_CONTRACT)):
        out.append(f"contract-{contract}")
    if problem.get("require") and "require" not in skip:
        out.append("require-" + "+".join(p.strip() for p in problem["require"].split(",")))
    if vpb != "simultaneous":
        out.append(f"vpb-{vpb}")
    if problem.get("accuracy_test") not in (None, "certified"):
        out.append(f"accuracy-{problem['accuracy_test']}")
    if problem.get("delta_x"):
        out.append("delta-x-" + "+".join(f"{k}={_num(v)}" for k, v in problem["delta_x"].items()))
    if problem.get("delta_rho") is not None:
        out.append(f"delta-rho-{_num(problem['delta_rho'])}")
    return out


def safe(text: str) -> str:
    """A file name's part: letters, digits and . _ - + = @ (anything else becomes _)."""
    return re.sub(r"[^A-Za-z0-9._+=@-]", "_", text)


def default_results_path(name: str, problem: dict, vpb: str = "simultaneous", *,
                         refine: Path | None = None, previous: dict | None = None) -> Path:
    """results/NAME-POSES[-TAG...].npz; for --refine PREV, beside PREV: PREV-refine-epsS[-TAG...].npz with S
    the file's epsilon scale of the refinement (the pose set and requirements are PREV's)."""
    if refine is not None:
        total = float(previous["eps_scale"]) * float(problem["eps_scale"]) if previous else problem["eps_scale"]
        parts = [f"refine-eps{_num(total)}"] + tags(problem, vpb, skip=("poses", "eps_scale", "require"))
        stem = refine.name[:-4] if refine.name.endswith(".npz") else refine.name
        return refine.with_name(safe(stem + "-" + "-".join(parts)) + ".npz")
    return Path("results") / (safe("-".join([name] + tags(problem, vpb))) + ".npz")


def checkpoint_beside(out: Path) -> Path:
    return out.with_name(out.name[:-4] + ".checkpoint.npz" if out.name.endswith(".npz") else out.name + ".checkpoint.npz")


def architecture_name(file: str) -> str | None:
    """The name= of an architecture file read from its text, without running it (the literal string of
    its one `Architecture(name=...)` call); None when it is not written so. A guess to check the default
    results path before compiling: the compiled module's name decides."""
    from generator.errors import IvdesignError
    from generator.model.files import resolve

    try:
        tree = ast.parse(resolve(file).read_text())
    except (IvdesignError, OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return None
    names = {kw.value.value for node in ast.walk(tree) if isinstance(node, ast.Call)
             and getattr(node.func, "id", getattr(node.func, "attr", None)) == "Architecture"
             for kw in node.keywords if kw.arg == "name" and isinstance(kw.value, ast.Constant)
             and isinstance(kw.value.value, str)}
    return names.pop() if len(names) == 1 else None


# -- derived files and the results file they come from -----------------------------------------------
def results_record(results: Path) -> dict:
    """What a derived file records of its results file: the path as given, the absolute path and sha256."""
    return {"results": str(results), "results_path": str(results.resolve()), "results_sha256": file_sha256(results)}


def sampled_from(csv: Path) -> tuple[Path, str] | None:
    """(results file, its sha256 at the time) that a CSV of `ivdesign sample` records; None for a CSV
    that records none (written by hand, or by an older version)."""
    info = derived_info(csv)
    if info is None or info[0] != "sample" or not info[1].get("results_sha256"):
        return None
    data = info[1]
    return Path(data.get("results_path") or data["results"]), data["results_sha256"]


def stale_samples(csv: Path) -> str | None:
    """Why the results file a CSV of `ivdesign sample` names no longer matches it (gone, or changed); None
    when it matches, or the CSV names none."""
    got = sampled_from(csv)
    if got is None:
        return None
    results, sha = got
    if not results.is_file():
        return f"{shown(csv)} was sampled from {shown(results)}, which is no longer there"
    if file_sha256(results) != sha:
        return (f"{shown(csv)} was sampled from {shown(results)}, which has changed since (its sha256 is not "
                f"the one {csv.name} records)")
    return None


def samples_mismatch(csv: Path, results: Path) -> str | None:
    """Why designs sampled into `csv` are not from `results` as it is now; None when its sha256 is the
    one the CSV records (or the CSV records none)."""
    got = sampled_from(csv)
    if got is None or got[1] == file_sha256(results):
        return None
    recorded = got[0]
    if recorded.resolve() == results.resolve():
        return f"{shown(csv)} was sampled from {shown(results)} before it changed (its sha256 is not the one recorded)"
    return f"{shown(csv)} was sampled from {shown(recorded)}, not from {shown(results)} (their sha256 differ)"
