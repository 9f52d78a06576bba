"""The command line as a user runs it: `ivdesign gen`, `ivdesign eval`, `ivdesign list`, and clean
one-line errors (exit status 2, no traceback) that leave earlier output untouched."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

GOOD = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, q = sp.symbols("a q")
    architecture = Architecture(name="clitoy", design={a: (1, 2)}, epsilon={a: 0.1}, pose={q: (-1, 1)},
                                constraints={"c": a * q <= 1, "d": a <= sp.Rational(3, 2)})
    """)


def ivdesign(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ivdesign", *args], cwd=cwd, capture_output=True,
                          text=True, env=dict(os.environ, **(env or {})), timeout=300)


def assert_clean_error(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 2, result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.startswith("ivdesign: error: ")
    for w in words:
        assert w in result.stderr, result.stderr


def test_gen_writes_readable_c_then_hits_the_cache(tmp_path):
    (tmp_path / "toy.py").write_text(GOOD)
    own = {"IVDESIGN_CACHE_DIR": str(tmp_path / "cache")}  # (other tests build the same file in the session's)
    first = ivdesign("gen", "toy.py", cwd=tmp_path, env=own)
    assert first.returncode == 0, first.stderr
    c_file = tmp_path / "build" / "clitoy" / "clitoy.c"
    assert c_file.is_file() and (c_file.parent / "ivruntime.h").is_file()
    assert "build/clitoy/clitoy.c" in first.stdout
    assert "constraints    2 (1 design, 1 mixed)" in first.stdout
    assert "operations" in first.stdout and "generation" in first.stdout and ".so" in first.stdout
    assert "cache hit" not in first.stdout
    second = ivdesign("gen", "toy.py", cwd=tmp_path, env=own)
    assert second.returncode == 0 and "cache hit" in second.stdout
    custom = ivdesign("gen", "toy.py", "--build-dir", "out", "-q", cwd=tmp_path, env=own)
    assert custom.returncode == 0 and custom.stdout == "" and (tmp_path / "out" / "clitoy.c").is_file()


def test_gen_builds_the_points_module_and_the_first_box_solve_the_box_module(tmp_path):
    """Without --form, gen builds best (solve's default on the check points and segments: `gen FILE &&
    solve FILE --poses points` compiles nothing) and says how the box module (best+monotone) comes: the
    first solve on the box builds it, and says so; after that gen finds it in the cache. gen --regenerate
    builds both (the index would otherwise give a box solve a module of the file's old helpers)."""
    (tmp_path / "toy.py").write_text(GOOD.replace("constraints=", "checkpoints=[{q: -1}, {q: 1}], constraints="))
    own = {"IVDESIGN_CACHE_DIR": str(tmp_path / "cache")}  # (other tests build the same file in the session's)
    gen = ivdesign("gen", "toy.py", cwd=tmp_path, env=own)
    assert gen.returncode == 0, gen.stderr
    assert "form best\n" in gen.stdout
    assert ("box module     form best+monotone (solve's default on the whole workspace box): built when a solve "
            "on the box first needs it (or now: ivdesign gen toy.py --form best+monotone)") in gen.stdout, gen.stdout
    for poses, form, how in (("segments", "best", "cache hit"), ("points", "best", "cache hit"),
                             ("box", "best+monotone", "code generated and compiled"), ("box", "best+monotone", "cache hit")):
        solved = ivdesign("solve", "toy.py", "--poses", poses, "--out", f"{poses}.npz", "--force", cwd=tmp_path,
                          env=own)
        assert solved.returncode == 0, solved.stderr
        assert f"form {form}, contract outer+inner+auto" in solved.stdout and how in solved.stdout, solved.stdout
    elsewhere = ivdesign("gen", "toy.py", "--cache-dir", "other cache", "--cflags=-Wall", cwd=tmp_path)
    assert ("(or now: ivdesign gen toy.py --form best+monotone --cache-dir 'other cache' "
            "--cflags=-Wall)") in elsewhere.stdout, elsewhere.stdout + elsewhere.stderr
    again = ivdesign("gen", "toy.py", cwd=tmp_path, env=own)
    assert "(solve's default on the whole workspace box): in the cache" in again.stdout, again.stdout
    regenerated = ivdesign("gen", "toy.py", "--regenerate", cwd=tmp_path, env=own)
    box_line = next(line for line in regenerated.stdout.splitlines() if line.startswith("  box module"))
    assert "generating the code" in box_line or "code generated" in box_line, box_line
    helped = " ".join(ivdesign("solve", "--help", cwd=tmp_path).stdout.split())
    assert "Default: best on the check points and segments, best+monotone on the whole workspace box" in helped


def test_gen_bundled_architecture_by_name(tmp_path):
    result = ivdesign("gen", "active_wrist", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "constraints    18 (18 mixed)" in result.stdout
    assert (tmp_path / "build" / "active_wrist" / "active_wrist.c").is_file()


def test_errors_stop_before_anything_is_overwritten(tmp_path):
    toy = tmp_path / "toy.py"
    toy.write_text(GOOD)
    assert ivdesign("gen", "toy.py", cwd=tmp_path).returncode == 0
    c_file = tmp_path / "build" / "clitoy" / "clitoy.c"
    before = c_file.read_bytes()
    toy.write_text(GOOD.replace("(1, 2)", "(2, 1)").replace("a <= sp", "a + 1 <= sp"))
    assert_clean_error(ivdesign("gen", "toy.py", cwd=tmp_path), "toy.py:", "design range of 'a'", "reversed")
    toy.write_text(GOOD.replace("a <= sp", "a + 1 <= sp"))
    failed = ivdesign("gen", "toy.py", cwd=tmp_path, env={"IVDESIGN_CFLAGS": "-march=nonexistent"})
    assert_clean_error(failed, "the C compiler failed", "command:", "nonexistent", "source kept at")
    assert c_file.read_bytes() == before


def test_user_errors_are_one_line_without_traceback(tmp_path):
    assert_clean_error(ivdesign("gen", "missing.py", cwd=tmp_path), "missing.py: file not found")
    (tmp_path / "bad.py").write_text("architecture = 3\n")
    assert_clean_error(ivdesign("gen", "bad.py", cwd=tmp_path), "bad.py", "not an Architecture")
    assert_clean_error(ivdesign("gen", "active_wrist", cwd=tmp_path, env={"CC": "/nonexistent/cc"}),
                       "C compiler", "not found")
    assert_clean_error(ivdesign("eval", "active_wrist", "--design", "R=9:1", cwd=tmp_path), "reversed")
    assert_clean_error(ivdesign("eval", "active_wrist", "--pose", "w=1", cwd=tmp_path),
                       "'w' is not a parameter")


def test_a_refused_compiler_flag_is_one_line_naming_it(tmp_path):
    """A flag that may break IEEE semantics stops gen and solve before anything is built, in one line that
    names the flag and where it came from."""
    for command, how in ((["gen", "planar_3rpr", "--cflags=-O3 -fsingle-precision-constant"], {}),
                         (["solve", "planar_3rpr", "--poses", "points"], {"IVDESIGN_CFLAGS": "-mfpmath=387"})):
        result = ivdesign(*command, cwd=tmp_path, env=how)
        flag = "-fsingle-precision-constant" if not how else "-mfpmath=387"
        origin = "--cflags" if not how else "IVDESIGN_CFLAGS"
        assert_clean_error(result, f"{origin}: {flag} is refused", "IEEE", "-march=")
        assert result.stderr.count("\n") == 1 and result.stdout == ""
    assert not (tmp_path / "build").exists() and not (tmp_path / "results").exists()


def test_eval_prints_every_constraint(tmp_path):
    (tmp_path / "toy.py").write_text(GOOD)
    result = ivdesign("eval", "toy.py", "--design", "a=1:1.25", "--pose", "q=0.5", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    lines = {line.split()[0]: line.split() for line in result.stdout.splitlines()[4:] if line.strip()}
    # c: a q - 1 over a in [1, 1.25], q = 0.5 -> [-0.5, -0.375]; d: a - 3/2 -> [-0.5, -0.25]
    assert float(lines["c"][1]) == -0.5 and float(lines["c"][2]) == -0.375 and lines["c"][3] == "satisfied"
    assert float(lines["d"][2]) == -0.25 and lines["d"][3] == "satisfied"
    assert "pair: satisfied" in result.stdout
    # negative values and degrees (q = -0.5 and -28.6479 deg = -0.5 rad give the same enclosure of a q)
    for q in ("q=-0.5", "q=-28.64788975654116deg"):
        result = ivdesign("eval", "toy.py", "--design", "a=1:1.25", "--pose", q, cwd=tmp_path)
        assert result.returncode == 0, result.stderr
        c = next(line.split() for line in result.stdout.splitlines() if line.split()[:1] == ["c"])
        assert abs(float(c[1]) - (-1.625)) < 1e-9 and abs(float(c[2]) - (-1.5)) < 1e-9


def test_help_and_list(tmp_path):
    help_text = ivdesign("--help", cwd=tmp_path).stdout
    assert "gen" in help_text and "eval" in help_text and "Python and run when loaded" in help_text
    assert "active_wrist" in ivdesign("list", cwd=tmp_path).stdout
    assert ivdesign("--version", cwd=tmp_path).stdout.startswith("ivdesign ")


SQUARE = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, q = sp.symbols("a q")
    architecture = Architecture(name="clisquare", design={a: (-1, 1)}, epsilon={a: 0.5}, pose={q: (0, 1)},
                                constraints={"f": a**2 + a + q <= 4},
                                forms={"f": {"square": (a + sp.Rational(1, 2))**2 - sp.Rational(17, 4) + q}})
    """)


def _row(result: subprocess.CompletedProcess, name: str) -> list[str]:
    return next(line.split() for line in result.stdout.splitlines() if line.split()[:1] == [name])


def test_eval_form_is_solves_form_and_shares_its_module(tmp_path):
    """--form square encloses x^2 + x on [-1, 1] as (x + 1/2)^2 - 1/4: [-1/4, 2], not the natural [-1, 2];
    the module built by `solve --form square` is the one eval finds (same cache index); the default form
    (best) measures the file's form tighter and takes it."""
    (tmp_path / "sq.py").write_text(SQUARE)
    natural = ivdesign("eval", "sq.py", "--pose", "q=0", "--form", "natural", cwd=tmp_path)
    assert natural.returncode == 0, natural.stderr
    assert [float(v) for v in _row(natural, "f")[1:3]] == [-5.0, -2.0]
    assert "(module built)" in natural.stdout
    best = ivdesign("eval", "sq.py", "--pose", "q=0", cwd=tmp_path)
    assert best.returncode == 0, best.stderr
    assert [float(v) for v in _row(best, "f")[1:3]] == [-4.25, -2.0]
    assert "form best" in best.stdout
    gen = ivdesign("gen", "sq.py", cwd=tmp_path)
    assert "forms          square (1): f" in gen.stdout, gen.stdout
    assert ivdesign("solve", "sq.py", "--form", "square", "-q", "--out", "r.npz", cwd=tmp_path).returncode == 0
    square = ivdesign("eval", "sq.py", "--pose", "q=0", "--form", "square", cwd=tmp_path)
    assert square.returncode == 0, square.stderr
    assert [float(v) for v in _row(square, "f")[1:3]] == [-4.25, -2.0]
    assert "(module cached, form square)" in square.stdout
    assert_clean_error(ivdesign("eval", "sq.py", "--form", "cubed", cwd=tmp_path), "unknown form 'cubed'")


def test_every_command_explains_itself(capsys):
    """Each sub-command's --help (now assembled from ivdesign/commands/) keeps its defaults and units."""
    import pytest

    from ivdesign.cli import main

    expected = {"list": ["shipped with ivdesign"], "gen": ["--build-dir", "default: build/<name>/"],
                "eval": ["'deg'", "--form"], "solve": ["(default: box)", "(default 1)", "--resume FILE added",
                                                      "pose sets:", "numpy.load"],
                "forms": ["(default 20)"], "sample": ["(default 10)", "epsilon/2"],
                "verify": ["Exit status 0"], "select": ["(default 0.1)", "--arch FILE"],
                "report": ["(default 40", "RESULTS.html"]}
    for command, words in expected.items():
        with pytest.raises(SystemExit) as done:
            main([command, "--help"])
        assert done.value.code == 0
        text = " ".join(capsys.readouterr().out.split())
        assert text.startswith(f"usage: ivdesign {command}")
        for w in words:
            assert w in text, (command, w)
