"""What a user sees while a solve or a report runs (kernel/progress.py, ivdesign/commands/report.py), the
report's 3-D drawing with equal axes, and its caption's fact computed from the results."""
from __future__ import annotations

import io
import re
import textwrap
import types

import numpy as np

import pytest

from ivdesign.cli import main
from kernel.progress import Progress

TINY = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, b, q = sp.symbols("a b q")
    architecture = Architecture(name="tiny_progress", design={a: (0, 1), b: (0, 1)},
        epsilon={a: sp.Rational(1, 64), b: sp.Rational(1, 64)}, pose={q: (0, sp.Rational(1, 5))},
        constraints={"inside": a**2 + b**2 + q <= 1}, checkpoints={"low": {q: 0}, "high": {q: sp.Rational(1, 5)}},
        drawing={"points": {"O": (0, 0, 0), "P": (a, 3 * b, q)}, "segments": [("O", "P")]})
    """)
STATUS = re.compile(r"^ivdesign solve: \d+\.\d s: ([\d,]+) boxes tested, [\d,]+ pending; feasible \d+\.\d%, "
                    r"neglected \d+\.\d%, infeasible \d+\.\d% of the volume; [\d,]+ boxes/s$")


@pytest.fixture()
def tiny(tmp_path, monkeypatch):
    (tmp_path / "tiny.py").write_text(TINY)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_off_a_terminal_a_status_line_every_interval_and_none_when_quiet(tiny, monkeypatch, capsys):
    # the default interval (30 s): a short solve prints no status line, only its summary
    assert main(["solve", "tiny.py", "--poses", "points", "--out", "first.npz"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.startswith("ivdesign solve: tiny_progress on 2 check points")
    # a small interval: one line a round (captured stderr is not a terminal), each a whole status line
    monkeypatch.setattr(Progress, "EVERY", 0.0)
    assert main(["solve", "tiny.py", "--poses", "points", "--out", "r.npz"]) == 0
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert len(lines) >= 3 and "\r" not in err and "\x1b" not in err, err
    tested = []
    for line in lines:
        m = STATUS.match(line)
        assert m, line
        tested.append(int(m.group(1).replace(",", "")))
    assert tested == sorted(tested) and tested[-1] > tested[0]
    total = int(re.search(r"design boxes tested +([\d,]+)", out).group(1).replace(",", ""))
    assert tested[-1] == total
    assert "feasible" in lines[-1] and out.startswith("ivdesign solve: ")
    # --quiet: nothing at all
    assert main(["solve", "tiny.py", "--poses", "points", "--out", "q.npz", "-q"]) == 0
    assert capsys.readouterr() == ("", "")


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _fake_solver(boxes: int):
    volumes = {"feasible": 0.25, "neglected": 0.125, "infeasible": 0.125}
    return types.SimpleNamespace(
        stats=types.SimpleNamespace(boxes_tested=boxes),
        problem=types.SimpleNamespace(design_lo=np.zeros(2), design_hi=np.ones(2)),
        paving=types.SimpleNamespace(volume=volumes.get), pending_boxes=lambda: 7)


def test_on_a_terminal_one_line_rewritten_and_cleared_before_the_summary(monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # (a terminal wide enough for the whole line, whatever runs the test)
    stream = _Terminal()
    with Progress(min_seconds=0.0, stream=stream) as bar:
        bar.REFRESH = 0.0
        for k in (10, 20, 30):
            bar.update(_fake_solver(k))
        shown = stream.getvalue()
    assert "\n" not in shown and shown.count("\r") == 3
    assert "30 boxes tested, 7 pending; feasible 25.0%, neglected 12.5%, infeasible 12.5% of the volume" in shown
    assert "%" in shown and "ETA" not in shown and "<" not in shown  # no estimate of the time left
    assert stream.getvalue().endswith("\r\x1b[K")  # the line cleared: the summary starts on a clean line
    quiet = _Terminal()
    with Progress(enabled=False, min_seconds=0.0, stream=quiet) as bar:
        bar.update(_fake_solver(5))
    assert quiet.getvalue() == ""


def test_report_steps_caption_and_equal_axes(tiny, monkeypatch, capsys):
    from ivdesign.commands.report import Steps
    from ivdesign.report import drawing_figure
    from kernel.paving import read_npz
    from generator import load_architecture

    assert main(["solve", "tiny.py", "--poses", "points", "-q", "--out", "r.npz"]) == 0
    capsys.readouterr()
    # a short report on few boxes: no step lines
    assert main(["report", "r.npz"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.startswith("ivdesign report: 3 figures")
    # one that takes long (here: every step counts as long): a line per step on stderr
    monkeypatch.setattr(Steps, "after", 0.0)
    assert main(["report", "r.npz", "--out", "long.html"]) == 0
    out, err = capsys.readouterr()
    steps = [re.sub(r" \(\d+\.\d s so far\)$", "", line) for line in err.splitlines()]
    arrays, meta = read_npz(tiny / "r.npz", "results file")
    n = sum(meta["counts"].values())
    assert steps == ["ivdesign report: loading the architecture file",
                     f"ivdesign report: the shares of {n:,} boxes on 40 x 40 cells of 1 pair of parameters",
                     "ivdesign report: the figure of every pair", "ivdesign report: the drawing of a design",
                     "ivdesign report: writing the HTML file"], err
    # the caption states how much of the plane a projection would colour, computed from these boxes
    text = (tiny / "long.html").read_text()
    assert "active wrist" not in text
    said = re.search(r"a single feasible box lies above a point \(([^)]*) of the cells of these panels here\)", text)
    lo, hi = arrays["feasible_lo"], arrays["feasible_hi"]
    edges = np.linspace(0, 1, 41)
    covered = np.zeros((40, 40), dtype=bool)
    for l, h in zip(lo, hi):  # a cell is covered when a feasible box overlaps it with some area
        ia = (np.minimum(h[0], edges[1:]) - np.maximum(l[0], edges[:-1])) > 0
        ib = (np.minimum(h[1], edges[1:]) - np.maximum(l[1], edges[:-1])) > 0
        covered |= ia[:, None] & ib[None, :]
    assert said and said.group(1) == f"{covered.mean():.0%}", said
    # the drawing: the three axes have the same length per unit (the design's P is at (a, 3 b, q))
    arch = load_architecture(str(tiny / "tiny.py"))
    fig = drawing_figure(arch, np.array([0.1, 0.2]), "a design")
    for ax in fig.axes:
        widths = [np.diff(ax.get_xlim3d())[0], np.diff(ax.get_ylim3d())[0], np.diff(ax.get_zlim3d())[0]]
        assert np.allclose(widths, widths[0]) and widths[0] >= 0.6, widths
        assert np.allclose(ax.get_box_aspect(), ax.get_box_aspect()[0])


def test_a_module_being_built_is_said_on_a_terminal_and_cleared(tmp_path):
    """While a command builds a module (seconds of sympy and the compiler, before any other output), one
    line on a terminal, cleared when the module is there; obtain_module calls for it only when the
    file's index has no module (never on a cache hit), and nothing is written off a terminal or when quiet."""
    from generator.pipeline import obtain_module
    from ivdesign.commands.common import BuildNote

    (tmp_path / "toy.py").write_text("import sympy as sp\nfrom generator import Architecture\na, q = sp.symbols('a q')\n"
                                     "architecture = Architecture(name='notetoy', design={a: (1, 2)}, epsilon={a: 0.1}, "
                                     "pose={q: (-1, 1)}, constraints={'c': a * q <= 1})\n")
    stream = _Terminal()
    note = BuildNote("toy.py (form best)", stream=stream)
    obtain_module(tmp_path / "toy.py", "best", cache_dir=tmp_path / "cache", building=note.show)
    note.clear()
    shown = stream.getvalue()
    assert shown.startswith("\rivdesign: loading toy.py (form best) and building its module") and shown.endswith("\r\x1b[K")
    again = _Terminal()
    note = BuildNote("toy.py (form best)", stream=again)
    assert obtain_module(tmp_path / "toy.py", "best", cache_dir=tmp_path / "cache", building=note.show).way == "index"
    note.clear()
    assert again.getvalue() == ""
    for quiet, stream in ((True, _Terminal()), (False, io.StringIO())):
        note = BuildNote("toy.py", quiet=quiet, stream=stream)
        note.show()
        note.clear()
        assert stream.getvalue() == ""
