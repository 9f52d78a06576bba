"""Every random draw of the suite can be replayed: the property tests draw the same examples however the
suite is collected (tests/conftest.py's Hypothesis profile), and the other draws come from fixed seeds.
"""
from __future__ import annotations

import ast
import importlib
import os
import subprocess
import sys
from pathlib import Path

from hypothesis import settings

TESTS = Path(__file__).resolve().parent

# Draws the examples of test_backward.py's binary soundness test (its strategies, 100 examples) and prints
# a digest of them; with `extra`, after importing every module of the project, as a session that collects
# more files does (Hypothesis used to draw constants from the project's imported modules).
PROBE = """
import hashlib, importlib, pkgutil, sys
sys.path.insert(0, {tests!r})
import conftest  # the profile, as pytest loads it first
if sys.argv[1] == "extra":
    for pkg in ("generator", "kernel", "ivdesign"):
        for info in pkgutil.walk_packages(importlib.import_module(pkg).__path__, pkg + "."):
            if not info.name.endswith("__main__"):
                importlib.import_module(info.name)
from hypothesis import given, settings, strategies as st
import test_backward as tb
seen = []
@settings(max_examples=100)
@given(batch=st.lists(st.tuples(tb.BINARY_ARGS, tb.BINARY_ARGS, tb.targets()), min_size=2, max_size=12))
def probe(batch):
    seen.append(repr(batch))
probe()
print(len(seen), hashlib.sha256(chr(10).join(seen).encode()).hexdigest())
"""


def test_examples_do_not_depend_on_what_else_is_imported(tmp_path):
    """The same examples with and without the project's other modules imported, and under two hash
    salts (two processes)."""
    script = tmp_path / "probe.py"
    script.write_text(PROBE.format(tests=str(TESTS)))
    out = []
    for mode, salt in (("none", "1"), ("extra", "2")):
        env = {**os.environ, "PYTHONHASHSEED": salt}
        proc = subprocess.run([sys.executable, str(script), mode], capture_output=True, text=True, env=env,
                              timeout=300, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        out.append(proc.stdout.split())
    assert out[0][0] == "100"
    assert out[0] == out[1], "the examples drawn depend on which modules are imported"


def _modules_with_given() -> list[str]:
    """The test modules that define Hypothesis tests."""
    names = []
    for path in sorted(TESTS.glob("test_*.py")):
        tree = ast.parse(path.read_text())
        if any(isinstance(n, ast.Name) and n.id == "given" for n in ast.walk(tree)):
            names.append(path.stem)
    return names


def test_every_property_test_runs_with_the_profile():
    """Every @given test of the suite: derandomized, no example database (the profile of conftest.py,
    inherited by the tests' own @settings)."""
    assert settings.default.derandomize and settings.default.database is None
    modules = _modules_with_given()
    assert "test_backward" in modules
    seen = 0
    for name in modules:
        module = importlib.import_module(name)
        for attr, obj in vars(module).items():
            used = getattr(obj, "_hypothesis_internal_use_settings", None)
            if used is None or not callable(obj):
                continue
            seen += 1
            assert used.derandomize, f"{name}.{attr} is not derandomized"
            assert used.database is None, f"{name}.{attr} reads an example database"
    assert seen >= 15, seen  # (18 in test_backward.py and test_primitives.py)


# Runs test_contract.py's sampled test on every toy and mode with its _check replaced by a recorder (no
# module is built), and prints a digest of the boxes it draws.
DRAWS = """
import hashlib, sys
sys.path.insert(0, {tests!r})
import conftest  # noqa
import test_contract as tc
seen = []
def record(arch, module, lo, hi, qlo, qhi, rng, **kw):
    seen.append(repr((arch.name, lo.tolist(), hi.tolist(), qlo.tolist(), qhi.tolist(), sorted(kw), rng.random())))
    return 1, 0
tc._check = record
for name in sorted(tc.TOYS):
    for mode in sorted(tc.MODES):
        tc.test_contraction_removes_no_design_it_should_keep(name, mode, lambda arch, form="natural": None)
print(len(seen), hashlib.sha256(chr(10).join(seen).encode()).hexdigest())
"""


def test_the_toys_boxes_do_not_depend_on_the_hash_salt(tmp_path):
    """test_contract.py's random boxes are the same in two processes with different hash salts (they
    were seeded with hash(name), which Python salts anew in every process)."""
    script = tmp_path / "draws.py"
    script.write_text(DRAWS.format(tests=str(TESTS)))
    out = []
    for salt in ("1", "2"):
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300,
                              env={**os.environ, "PYTHONHASHSEED": salt}, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        out.append(proc.stdout.split())
    assert int(out[0][0]) == 18 * 25
    assert out[0] == out[1], "the boxes drawn depend on the hash salt"
