"""Every command shown in README.md and docs/*.md runs as shown.

In a fenced ```console block, a line starting with `$ ` is a command (a line ending with a backslash
continues it), and the lines after it, up to the next command, are what it prints. The test runs the
commands of one document in order, in a temporary folder holding a copy of examples/ (so the results
files of one command are there for the next, and nothing in the repository is written), with the
venv's `ivdesign` first on the PATH and a module cache of its own. Each shown line must appear in the
real output (stdout, then stderr), where numbers may differ:

- whitespace is collapsed, every number (and every run of 8 or more hex digits with a digit, a cache
  key) is compared as `#`, and an absolute path is compared as any absolute path;
- a shown line `...` stands for any number of lines; without one at the start (end), the shown lines
  must start (end) the output; other shown lines follow each other in the output as they do in the block;
- a shown line ending with ` ...` matches a line that starts with the shown words.

A command must exit with 0, unless the next command is `echo $?`, which prints its exit status (each
command runs in bash with `$?` set to the previous command's status). ```sh blocks are not run: they
hold what takes long (make demo, make test, large solves).
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

DOCUMENTS = [REPO / "README.md"] + sorted((REPO / "docs").glob("*.md"))
FENCE = re.compile(r"^```(\S*)\s*$")
BIN = Path(sys.executable).parent


# -- reading the blocks ------------------------------------------------------------------------------------
def blocks(text: str, kind: str) -> list[tuple[int, list[str]]]:
    """(line number of the opening fence, the lines) of every fenced block of `kind`."""
    out, current, start = [], None, 0
    for number, line in enumerate(text.splitlines(), 1):
        fence = FENCE.match(line)
        if fence and current is None:
            current, start, wanted = [], number, fence.group(1) == kind
        elif line.strip() == "```" and current is not None:
            if wanted:
                out.append((start, current))
            current = None
        elif current is not None:
            current.append(line)
    return out


def commands(lines: list[str]) -> list[tuple[str, list[str]]]:
    """(command, the lines shown below it) of a console block."""
    out: list[tuple[str, list[str]]] = []
    k = 0
    while k < len(lines):
        line = lines[k]
        if not line.startswith("$ "):
            if out:
                out[-1][1].append(line)
            elif line.strip():
                raise ValueError(f"console block: output before any command: {line!r}")
            k += 1
            continue
        command = line[2:]
        while command.endswith("\\") and k + 1 < len(lines):
            k += 1
            command = command[:-1] + " " + lines[k].strip()
        out.append((command, []))
        k += 1
    return out


# -- comparing -----------------------------------------------------------------------------------------------
NUMBER = re.compile(r"[-+]?(?:\d[\d,]*\.?\d*|\.\d+)(?:e[-+]?\d+)?|(?<![A-Za-z])(?:nan|inf)(?![A-Za-z])",
                    re.IGNORECASE)
HEX = re.compile(r"(?=[0-9a-f]*\d)[0-9a-f]{8,}")


def words(line: str) -> list[str]:
    out = []
    for word in line.split():
        if word.lstrip("(").startswith(("/", "~/")):
            out.append("<path>")
            continue
        out.append(NUMBER.sub("#", HEX.sub("#", word)))
    return out


def _line_matches(shown: str, real: str) -> bool:
    want, got = words(shown), words(real)
    if want and want[-1] == "...":
        return got[:len(want) - 1] == want[:-1]
    return want == got


def mismatch(shown: list[str], real: list[str]) -> str | None:
    """None when the shown lines are in the real output (see the module's docstring), else why not."""
    while shown and not shown[-1].strip():
        shown = shown[:-1]
    real = [line for line in real if line.strip()]
    if not shown:
        return None
    groups: list[list[str]] = [[]]
    for line in shown:
        if line.strip() == "...":
            groups.append([])
        elif line.strip():
            groups[-1].append(line)
    anchored_start = shown[0].strip() != "..."
    anchored_end = shown[-1].strip() != "..."
    at = 0
    for g, group in enumerate(groups):
        if not group:
            continue
        last = g == len(groups) - 1
        starts = [at] if (g == 0 and anchored_start) else range(at, len(real) - len(group) + 1)
        for s in starts:
            if s + len(group) <= len(real) and all(_line_matches(a, b) for a, b in zip(group, real[s:s + len(group)])):
                if last and anchored_end and s + len(group) != len(real):
                    continue
                at = s + len(group)
                break
        else:
            return f"not found in order: {group[0]!r}" + (f" (and {len(group) - 1} line(s) after it)" if len(group) > 1 else "")
    return None


def test_the_comparison_masks_numbers_and_nothing_else():
    real = ["ivdesign solve: toy on 4 check points, epsilon x 1",
            "  feasible             256 boxes, volume 0.105879 (21.6% of the allowed box)",
            "  module         /tmp/x/toy-5d154ed06800e7b5/_iv_5d154ed06800e7b5.so",
            "  seconds              0.04 solving, 0.10 in all"]
    assert mismatch(["ivdesign solve: toy on 8 check points, epsilon x 2", "...",
                     "  seconds  1.5 solving, 2 in all"], real) is None
    assert mismatch(["...", "  feasible 1,234 boxes, volume 1.2e+08 (72.2% of the allowed box)", "..."], real) is None
    assert mismatch(["...", "  module  /home/you/.cache/ivdesign/toy-0123456789abcdef/_iv_0123456789abcdef.so", "..."],
                    real) is None
    assert mismatch(["ivdesign solve: toy on ..."] + ["..."], real) is None
    assert mismatch(["...", "  infeasible 256 boxes, volume 0.1 (21.6% of the allowed box)", "..."], real)
    assert mismatch(["ivdesign solve: toy on 4 check points, epsilon x 1"], real), "the rest is not trimmed"
    assert mismatch(["...", "  feasible 256 boxes, volume 0.105879 (21.6% of the allowed box)"], real)
    assert mismatch(["  seconds 0.04 solving, 0.10 in all", "..."], real), "the first line is not the output's"


# -- running -------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def docs_cache(tmp_path_factory) -> Path:
    """One module cache for every document: the first build of each module is what a new user sees."""
    return tmp_path_factory.mktemp("docs-cache")


def run_document(path: Path, folder: Path, cache: Path) -> list[str]:
    problems = []
    shutil.copytree(REPO / "examples", folder / "examples")
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", IVDESIGN_CACHE_DIR=str(cache),
               COLUMNS="100", MPLBACKEND="Agg")
    env.pop("IVDESIGN_CFLAGS", None)
    text = path.read_text()
    status = 0
    for start, lines in blocks(text, "console"):
        listed = commands(lines)
        for k, (command, shown) in enumerate(listed):
            done = subprocess.run(["bash", "-c", f"( exit {status} ); {command}"], cwd=folder, env=env,
                                  capture_output=True, text=True, timeout=600)
            status = done.returncode
            where = f"{path.name}, block at line {start}: $ {command}"
            told = k + 1 < len(listed) and listed[k + 1][0].strip() == "echo $?"
            if status != 0 and not told:
                problems.append(f"{where}\n  exit status {status}\n  {done.stderr.strip()[-2000:]}")
                continue
            why = mismatch(shown, (done.stdout + done.stderr).splitlines())
            if why:
                problems.append(f"{where}\n  {why}\n  real output:\n    " + "\n    ".join(
                    (done.stdout + done.stderr).splitlines()[:60]))
    return problems


SHOWN = [p for p in DOCUMENTS if blocks(p.read_text(), "console")]  # (the documents with commands to run)


def test_the_readme_and_the_docs_show_commands():
    assert REPO / "README.md" in SHOWN and len(SHOWN) >= 3, [p.name for p in SHOWN]


@pytest.mark.parametrize("path", SHOWN, ids=[p.name for p in SHOWN])
def test_console_blocks_run_as_shown(path, tmp_path, docs_cache):
    assert (BIN / "ivdesign").is_file(), f"no ivdesign beside {sys.executable} (install the project into it)"
    problems = run_document(path, tmp_path, docs_cache)
    assert not problems, "\n\n".join(problems)


def test_the_readme_shows_the_example_file_as_it_is():
    """The README's architecture file is examples/planar_2r.py, byte for byte, so what it shows is what
    the commands run."""
    shown = ["\n".join(lines) + "\n" for _, lines in blocks((REPO / "README.md").read_text(), "python")]
    assert (REPO / "examples" / "planar_2r.py").read_text() in shown


def test_every_document_the_readme_links_to_exists():
    text = (REPO / "README.md").read_text()
    for target in re.findall(r"\]\((docs/[^)#]+)", text):
        assert (REPO / target).is_file(), target
