"""What the sub-commands share: the FILE/--cache-dir/--cflags arguments, number and box parsing,
paths as shown to a user, the compiled module of FILE, and the architecture of a results file."""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

from generator.errors import IvdesignError
from generator.form_option import DEFAULT_FORM, shape_form

from ..errors import UsageError


def add_file_arguments(p: argparse.ArgumentParser) -> None:
    """FILE and the options that say where its compiled module lives and how it is compiled."""
    p.add_argument("file", metavar="FILE", help="architecture file, or the name of a bundled one")
    p.add_argument("--cache-dir", metavar="DIR", default=None,
                   help="cache of compiled modules (default: $IVDESIGN_CACHE_DIR or ~/.cache/ivdesign)")
    p.add_argument("--cflags", metavar="FLAGS", default=None,
                   help="extra C compiler flags, e.g. '-march=native' (also $IVDESIGN_CFLAGS)")


def add_results_arguments(p: argparse.ArgumentParser, *, arch: bool) -> None:
    """RESULTS (a results file of solve) and, for commands that need its architecture, --arch."""
    p.add_argument("results", metavar="RESULTS", help="a results file (.npz) of ivdesign solve")
    if arch:
        p.add_argument("--arch", metavar="FILE", default=None, help="the architecture file, if it moved")


def cflags(args: argparse.Namespace) -> list[str]:
    """--cflags, each flag checked (generator/build/toolchain.py: only flags that keep IEEE semantics)."""
    from generator.build.toolchain import check_flags

    flags = args.cflags.split() if getattr(args, "cflags", None) else []
    check_flags(flags, "--cflags")
    return flags


def number(text: str, item: str) -> float:
    """A finite number, in radians when written with a 'deg' suffix."""
    text = text.strip()
    scale = 1.0
    if text.endswith("deg"):
        text, scale = text[:-3], math.pi / 180
    try:
        value = float(text) * scale
    except ValueError:
        raise UsageError(f"{item}: {text!r} is not a number (write 12.5, 1e3 or 15deg)") from None
    if not math.isfinite(value):
        raise UsageError(f"{item}: {text!r} is not finite")
    return value


def positive(text: str, what: str) -> float:
    v = number(text, what)
    if not v > 0:
        raise UsageError(f"{what}: must be a positive number, not {text}")
    return v


def parse_box(spec: str | None, params: list[dict], option: str) -> tuple[list[float], list[float]]:
    """NAME=LO:HI (or NAME=VALUE) items separated by commas; unnamed parameters take their full range."""
    lo = [p["lo"] for p in params]
    hi = [p["hi"] for p in params]
    if not spec:
        return lo, hi
    names = [p["name"] for p in params]
    for item in spec.split(","):
        if not item.strip():
            continue
        if "=" not in item:
            raise UsageError(f"{option}: {item!r} should read NAME=LO:HI or NAME=VALUE")
        name, value = (s.strip() for s in item.split("=", 1))
        if name not in names:
            raise UsageError(f"{option}: {name!r} is not a parameter here (parameters: {', '.join(names)})")
        k = names.index(name)
        if ":" in value:
            a, b = value.split(":", 1)
            lo[k], hi[k] = number(a, f"{option} {name}"), number(b, f"{option} {name}")
        else:
            lo[k] = hi[k] = number(value, f"{option} {name}")
        if lo[k] > hi[k]:
            raise UsageError(f"{option} {name}: reversed range {lo[k]:g} > {hi[k]:g}")
    return lo, hi


def parse_point(text: str, params: list[dict], option: str = "--design") -> list[float]:
    """NAME=V,...: one value for every parameter (params: their names and ranges), as parse_box reads it."""
    lo, hi = parse_box(text, params, option)
    missing = [p["name"] for p, a, b in zip(params, lo, hi) if a != b]
    if missing:
        raise UsageError(f"{option}: give one value for each parameter (missing or a range: {', '.join(missing)})")
    return lo


def check_writable(path: Path, what: str) -> None:
    """Before any work: fail now, in one line naming `path`, if the `what` cannot be written there
    (rather than after the work). See check_folder."""
    if path.is_dir():
        raise UsageError(f"{path}: is a folder; give a file name for the {what}")
    check_folder(path.parent, what, path)


def check_folder(folder: Path, what: str, path: Path | None = None) -> None:
    """`folder` can hold the `what`: missing folders are created, a temporary file is made and
    removed in it, and the folders created are removed again (the writer creates them; a command
    that fails later leaves nothing behind). The error names `path`, else the folder."""
    name = path if path is not None else folder
    blocker = next((p for p in (folder, *folder.parents) if p.exists() and not p.is_dir()), None)
    if blocker is not None:
        raise UsageError(f"{name}: cannot write the {what}: {blocker} is a file, not a folder")
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".ivdesign-check.", suffix=".tmp", dir=folder)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise UsageError(f"{name}: cannot write the {what} there ({exc.strerror or exc})") from None
    finally:
        for p in missing:  # the deepest first
            try:
                p.rmdir()
            except OSError:
                pass


def cut_text(cut) -> str:
    """The rewrites not tried, over their budget ([(constraint, rewrite)], a module's meta "cut"), in one
    line: 'expanded, factored of c1, c2; trig-contracted of c3'."""
    by_rewrite: dict[str, list[str]] = {}
    for constraint, rewrite in cut:
        by_rewrite.setdefault(rewrite, []).append(constraint)
    groups: dict[tuple[str, ...], list[str]] = {}
    for rewrite, constraints in by_rewrite.items():
        groups.setdefault(tuple(constraints), []).append(rewrite)
    return "; ".join(f"{', '.join(rewrites)} of {', '.join(cs)}" for cs, rewrites in groups.items())


def say(quiet: bool, text: str = "") -> None:
    if not quiet:
        print(text)


def warn_check_points(module, command: str) -> None:
    """One warning line (stderr, even with -q) for each check point the workspace shape excludes."""
    import sys

    from kernel.workspace import check_points_outside

    for line in check_points_outside(module):
        print(f"ivdesign {command}: warning: {line}", file=sys.stderr)


def warn_wide_epsilon(module, command: str, epsilon=None, scale: float = 1.0) -> None:
    """One warning line (stderr, even with -q) when an epsilon exceeds the width of its parameter's allowed
    range: that parameter is never bisected (a box is cut along the side widest relative to its epsilon, and
    neglected once every side is narrower than its epsilon), so the neglected share grows. `epsilon`: the
    run's (default: the file's, times `scale`)."""
    import sys

    params = module.meta["design"]
    eps = [p["epsilon"] * scale for p in params] if epsilon is None else list(epsilon)
    wide = [(p, e) for p, e in zip(params, eps) if e > p["hi"] - p["lo"]]
    if not wide:
        return
    times = f" (x {scale:g} of the file's)" if scale != 1.0 else ""
    items = ", ".join(f"{p['name']} {e:g} > {p['hi'] - p['lo']:g} (range [{p['lo']:g}, {p['hi']:g}])" for p, e in wide)
    print(f"ivdesign {command}: warning: epsilon{times} larger than the parameter's allowed range: {items}; "
          f"{'this parameter is' if len(wide) == 1 else 'these parameters are'} never bisected and the neglected "
          "share grows (give an epsilon below the range's width)", file=sys.stderr)


def warn_pose_outside(module, qlo, qhi, status, command: str) -> None:
    """One warning line (stderr) when a pose box leaves the workspace: beyond a pose parameter's range, or
    where a constraint on pose parameters alone (the workspace shape) fails over the whole box (`status`:
    the evaluation's status per constraint)."""
    import sys

    from generator.build.module import VIOLATED

    out = [f"{p['name']} [{a:g}, {b:g}] beyond [{p['lo']:g}, {p['hi']:g}]"
           for p, a, b in zip(module.meta["pose"], qlo, qhi) if a < p["lo"] or b > p["hi"]]
    shape = [c["name"] for c, s in zip(module.meta["constraints"], status) if c["kind"] == "pose" and s == VIOLATED]
    if shape:
        out.append(f"{', '.join(shape)} {'fails' if len(shape) == 1 else 'fail'} at every pose of the box")
    if out:
        print(f"ivdesign {command}: warning: the pose box lies outside the workspace ({'; '.join(out)}): "
              "evaluated there all the same", file=sys.stderr)


def shown(path: Path) -> str:
    """A path relative to the current folder when it lies below it, else absolute."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(path) if rel.startswith("..") else rel


FORM_HELP = ("how the constraints are enclosed: best (per constraint, the form measured tightest "
             "on random boxes of the ranges, among natural, the rewrites expanded, factored, collected, "
             "trig-contracted, rationalized and the file's own forms), natural (as written), a rewrite such as "
             "rationalized (see `ivdesign forms`), centered (mean-value form), monotone (monotonicity), or "
             "FORM+centered, FORM+monotone, FORM+best (both, intersected); FORM+gradient: the derivative "
             "programs for solve's --contract ...+gradient, the evaluation unchanged")


def obtained(args: argparse.Namespace, form: str | None = None, regenerate: bool = False):
    """The module of FILE in `form` (default --form, else natural) and how it was obtained
    (generator.pipeline.Obtained): the one way every command obtains its module."""
    from generator.pipeline import obtain_module

    form = form or getattr(args, "form", None) or DEFAULT_FORM
    refuse_other_kind(args.file, "architecture")
    note = BuildNote(f"{args.file} (form {form})", quiet=bool(getattr(args, "quiet", False)))  # (on a terminal)
    try:
        return obtain_module(args.file, form, extra_cflags=cflags(args), cache_dir=args.cache_dir,
                             regenerate=regenerate, building=note.show)
    finally:
        note.clear()


class BuildNote:
    """While a command runs an architecture file and builds its module (seconds: sympy, then the C
    compiler), one line on a terminal's stderr, cleared when that is done (the command's own lines then
    say how the module was obtained); nothing off a terminal, nor when quiet."""

    def __init__(self, what: str, quiet: bool = False, stream=None):
        self.what, self.stream, self.shown = what, sys.stderr if stream is None else stream, False
        try:
            self.enabled = not quiet and bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.enabled = False

    def show(self) -> None:
        if self.enabled:
            import shutil

            text = (f"ivdesign: loading {self.what} and building its module if the cache lacks it (sympy, then "
                    "the C compiler) ...")
            columns = shutil.get_terminal_size((100, 24)).columns  # (one screen line: \r clears only that)
            self.stream.write("\r" + text[:max(columns - 1, 20)] + "\x1b[K")
            self.stream.flush()
            self.shown = True

    def clear(self) -> None:
        if self.shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self.shown = False


def compiled_module(args: argparse.Namespace, form: str | None = None):
    """(architecture path, compiled module, how it was obtained) for FILE (see `obtained`)."""
    got = obtained(args, form)
    return got.file, got.module, got.how


WANTED = {"architecture": "an architecture file (Python, or a bundled name: see ivdesign list)",
          "results": "a results file (the .npz of ivdesign solve)",
          "checkpoint": "a checkpoint (the .checkpoint.npz of an interrupted ivdesign solve)",
          "designs": "a design file (a CSV of parameter values, e.g. from ivdesign sample)"}
ACCEPTED = {"architecture": ("architecture", "text"), "results": ("results",), "checkpoint": ("checkpoint",),
            "designs": ("designs", "text")}  # (text: the reader says what is wrong in it)


def refuse_other_kind(given: str | os.PathLike, wanted: str, option: str | None = None) -> None:
    """Before any work: UsageError, in one line naming the file, what it is and what was wanted, when an
    existing file `given` (for `option`, e.g. --arch; None for the positional one) is another kind of file
    than `wanted` (a key of WANTED): a results file given as an architecture, an architecture file given
    as a results file, a checkpoint given as results... A missing file is left to the reader to report."""
    from .outputs import kind_of

    path = Path(given)
    if not path.exists() or (wanted == "architecture" and path.is_dir()):  # (resolve says so, or finds a name)
        return
    kind, what = kind_of(path)
    if kind in ACCEPTED[wanted]:
        return
    where = f"{option} {given}" if option else str(given)
    raise UsageError(f"{where}: is {what}, not {WANTED[wanted]}{_hint(path, kind, wanted)}")


def _hint(path: Path, kind: str, wanted: str) -> str:
    """What to do instead, after refuse_other_kind's message ('' when nothing useful can be said)."""
    from kernel.paving import read_meta

    meta = read_meta(path) if kind in ("results", "checkpoint") else None
    recorded = ((meta or {}).get("source") or {}).get("file")
    arch = shown(Path(recorded)) if recorded else "ARCH"
    if wanted == "architecture" and recorded:
        return f"; its architecture file: {arch}"
    if wanted == "results" and kind == "architecture":
        return f"; solve it first: ivdesign solve {path}"
    if wanted == "results" and kind == "checkpoint":
        return f"; continue its run: ivdesign solve {arch} --resume {path}"
    if wanted == "checkpoint" and kind == "results":
        if meta.get("complete"):
            return "; its run is complete: nothing to resume"
        from .outputs import checkpoint_beside

        beside = checkpoint_beside(path)
        return f"; its run's checkpoint: {shown(beside)}" if beside.is_file() else ""
    if wanted == "designs" and kind == "results":
        return f"; draw designs from it: ivdesign sample {path}"
    return ""


def refuse_other_architecture(path: Path, meta: dict, name: str | None, source: Path | str, what: str,
                              option: str) -> None:
    """UsageError when the results file or checkpoint `path` (its `meta`, given with `option`) was solved
    for another architecture than `name` (that of `source`); nothing when `name` is None (not known yet)."""
    recorded = meta.get("architecture")
    if name is None or recorded is None or recorded == name:
        return
    file = (meta.get("source") or {}).get("file")
    was = f" ({shown(Path(file))})" if file else ""
    raise UsageError(f"{option} {path}: is {what} of the architecture {recorded}{was}, not of {name} "
                     f"({shown(Path(source))}); give the architecture file it was solved with")


def results_architecture(results: Path, meta: dict, arch_option: str | None):
    """The architecture a results file was made from: the file its meta records (or --arch), checked
    against the recorded source hash."""
    from generator import load_architecture
    from generator.model.files import resolve, source_digest

    recorded = (meta.get("source") or {}).get("file")
    where = arch_option or recorded
    if not where:
        raise UsageError(f"{results}: records no architecture file; give it with --arch FILE")
    try:
        path = resolve(where)
    except IvdesignError:
        raise UsageError(f"{results}: its architecture file {where} is not there (moved?); give it with --arch FILE") from None
    if arch_option:
        refuse_other_kind(arch_option, "architecture", "--arch")
    if source_digest(path) == meta.get("source_sha256"):
        return load_architecture(str(path))
    arch = load_architecture(str(path))
    if meta.get("architecture") not in (None, arch.name):
        given = f"--arch {arch_option}" if arch_option else f"its architecture file {shown(path)}"
        was = f" (the run's was {shown(Path(recorded))})" if recorded and arch_option else ""
        raise UsageError(f"{results}: is a results file of the architecture {meta['architecture']}, but {given} "
                         f"is the architecture {arch.name}; give the file of {meta['architecture']} with --arch FILE"
                         + was)
    if not _same_problem(arch, meta):
        raise UsageError(f"{results}: the architecture file {path} changed since the run (its constraints or "
                         "numbers differ); solve again, or give the original with --arch FILE")
    return arch


def _same_problem(arch, meta: dict) -> bool:
    """Whether an edited architecture file still poses the results file's problem (only criteria, drawings,
    comments changed): the same module shape and the same numbers."""
    import dataclasses

    from generator.build import signature
    from generator.errors import BuildError
    from generator.model.description import Description, describe

    try:
        recorded = Description.from_json(meta["description"])
    except (KeyError, TypeError, BuildError):
        return False
    forms = meta.get("forms")
    if forms:  # (in the order of the constraints, as --form best chose them: the results' JSON sorts its keys)
        forms = {c.name: forms[c.name] for c in arch.constraints if c.name in forms}
    now = dataclasses.replace(describe(arch), shape_key=signature.shape_key(
        arch, shape_form(meta.get("form", "natural"), forms)))
    return now.same_problem(recorded)
