"""`ivdesign report`: one self-contained HTML file with a PNG of each figure type (shares of the allowed
box, the matrix of each pair's feasible share, a --pair figure of every category's share, the criteria
with the Pareto front, a drawing), each with its caption."""
from __future__ import annotations

import base64
import re

import pytest
import sympy as sp
from test_select import solved_toy

from generator import Architecture
from generator.errors import ArchitectureError


def test_report_renders_every_figure_type(tmp_path):
    run = solved_toy(tmp_path)
    result = run("report", "r.npz", "--pair", "a:b")
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "r.html").read_text()
    titles = re.findall(r'<img alt="([^"]+)"', text)
    assert titles == ["Shares of the allowed box", "Where the feasible designs are: every pair", "Shares over a, b",
                      "Criteria and Pareto front", "Drawing of a design"]
    assert len(re.findall(r"<figcaption>[^<]+</figcaption>", text)) == len(titles)
    for png in re.findall(r"base64,([A-Za-z0-9+/=]+)", text):
        data = base64.b64decode(png)
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000
    assert "toy_select" in text and "feasible" in text
    drawn = run("report", "r.npz", "--design", "a=0.1,b=0.2", "--out", "d.html")
    assert drawn.returncode == 0, drawn.stderr
    assert re.findall(r'<img alt="([^"]+)"', (tmp_path / "d.html").read_text())[-1] == "Drawing of a design"
    bad = run("report", "r.npz", "--pair", "a:z")
    assert bad.returncode == 2 and "--pair" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.parametrize("drawing, words", [
    ({"points": {"O": (0, 0)}, "segments": []}, "three coordinates"),
    ({"points": {"O": (0, 0, 0)}, "segments": [("O", "Z")]}, "join two named points"),
    ({"points": {"O": (0, 0, sp.Symbol("w"))}, "segments": []}, "uses symbol 'w'"),
    ({"points": {"O": (0, 0, 0)}}, "the keys 'points' and 'segments'"),
])
def test_bad_drawings_are_clear_errors(drawing, words):
    a, q = sp.symbols("a q")
    with pytest.raises(ArchitectureError, match=words):
        Architecture(name="bad", design={a: (0, 1)}, epsilon={a: 0.1}, pose={q: (0, 1)},
                     constraints={"c": a + q <= 1}, drawing=drawing)
