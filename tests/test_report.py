"""`ivdesign report`: one self-contained HTML file with a PNG of each figure type (shares, the matrix of
projections, a --pair projection, the criteria with the Pareto front)."""
from __future__ import annotations

import base64
import re
import subprocess
import sys

from test_select import TOY


def test_report_renders_every_figure_type(tmp_path):
    (tmp_path / "toy.py").write_text(TOY)
    run = lambda *args: subprocess.run([sys.executable, "-m", "ivdesign", *args], capture_output=True,  # noqa: E731
                                       text=True, cwd=tmp_path)
    assert run("solve", "toy.py", "-q", "--out", "r.npz").returncode == 0
    result = run("report", "r.npz", "--pair", "a:b")
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "r.html").read_text()
    titles = re.findall(r'<img alt="([^"]+)"', text)
    assert titles == ["Shares of the allowed box", "Projections onto every pair", "Projection onto a, b",
                      "Criteria and Pareto front"]
    for png in re.findall(r"base64,([A-Za-z0-9+/=]+)", text):
        data = base64.b64decode(png)
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000
    assert "toy_select" in text and "feasible" in text
    bad = run("report", "r.npz", "--pair", "a:z")
    assert bad.returncode == 2 and "--pair" in bad.stderr and "Traceback" not in bad.stderr
