"""`--form best`, the default: each constraint in the form measured tightest (generator/measure/best_form.py)."""
from __future__ import annotations

import numpy as np

from generator.build.compile import tape_runner
from generator.measure.best_form import choose
from generator.model.files import resolve
from generator.model.loader import load_architecture
from generator.program.schedule import constraints_tape
from generator.symbolic import forms as forms_module
from generator.symbolic.forms import selection
from test_cli import ivdesign
from test_solve_cli import load


def test_the_tape_runner_gives_the_modules_enclosures(wrist_arch, wrist, module_cache):
    """The runner linked from the fixed C alone encloses as the compiled module does, bit for bit."""
    tape = constraints_tape(wrist_arch, selection(wrist_arch, "natural"))
    rng = np.random.default_rng(3)
    meta = wrist.meta
    lo0 = np.array([p["lo"] for p in meta["design"] + meta["pose"]])
    hi0 = np.array([p["hi"] for p in meta["design"] + meta["pose"]])
    w = (hi0 - lo0) * 10.0 ** rng.uniform(-3, 0, size=(100, 12))
    lo = lo0 + rng.uniform(size=(100, 12)) * (hi0 - lo0 - w)
    ours = tape_runner(module_cache).run_tape(tape, lo, lo + w)
    theirs = wrist.run_tape(tape, lo, lo + w)
    for a, b in zip(ours, theirs):
        assert np.array_equal(a, b, equal_nan=True)
    assert np.isfinite(ours[0]).all()


def test_the_wrist_gets_the_conjugate_rewrite_where_it_is_tighter(wrist_arch, module_cache):
    """The leg-length limits (sqrt(a) - sqrt(b) inside) are rationalized, the assembly conditions stay
    natural; the choice is the same on every run (seeded), and each chosen form is narrower than natural
    on boxes of its own, drawn with another seed, at the sizes a solve spends its time on."""
    choice = choose(wrist_arch, tape_runner(module_cache), module_cache)
    assert choice == choose(wrist_arch, tape_runner(module_cache), module_cache)
    for name, form in choice.forms.items():
        assert form == ("natural" if name.endswith("_assembly") else "rationalized"), name
        assert choice.scores[name][form] <= 1.0
    tapes = {"natural": constraints_tape(wrist_arch, selection(wrist_arch, "natural")),
             "best": constraints_tape(wrist_arch, selection(wrist_arch, "best", choice))}
    rng = np.random.default_rng(77)
    lo0 = np.array([float(p.lo) for p in wrist_arch.design + wrist_arch.pose])
    hi0 = np.array([float(p.hi) for p in wrist_arch.design + wrist_arch.pose])
    w = (hi0 - lo0) / rng.choice([8.0, 32.0, 128.0], size=(300, 1))
    lo = lo0 + rng.uniform(size=(300, 12)) * (hi0 - lo0 - w)
    runner = tape_runner(module_cache)
    width = {f: np.subtract(*runner.run_tape(t, lo, lo + w)[1::-1]) for f, t in tapes.items()}
    rho = [j for j, c in enumerate(wrist_arch.constraints) if not c.name.endswith("_assembly")]
    ratio = width["best"][:, rho] / width["natural"][:, rho]
    defined = np.isfinite(width["natural"][:, rho])   # (a leg's reach may be < 0 in part of a box)
    assert np.array_equal(defined, np.isfinite(width["best"][:, rho])) and defined.mean() > 0.5
    assert np.median(ratio[defined]) < 0.8 and np.mean(ratio[defined] <= 1) > 0.9


def test_no_rewrite_tighter_keeps_natural(module_cache):
    """The planar 3-RPR's legs have no sqrt difference: every rewrite measured is wider, natural stays."""
    arch = load_architecture("planar_3rpr")
    choice = choose(arch, tape_runner(module_cache), module_cache)
    assert set(choice.forms.values()) == {"natural"}
    assert all(score > 1.0 for row in choice.scores.values() for f, score in row.items() if f != "natural")


def test_an_edit_of_the_ranges_measures_again_without_sympy(tmp_path, monkeypatch):
    """The candidates' tapes are cached: with other ranges the choice is measured again from them, no
    rewrite is written; and the pipeline finds the module again when the choice is the same."""
    from generator.pipeline import obtain_module

    source = resolve("planar_3rpr").read_text()
    path = tmp_path / "planar.py"
    path.write_text(source)
    first = obtain_module(path, "best", cache_dir=tmp_path / "cache")
    assert first.way == "built" and first.module.meta["forms"]
    edited = source.replace("R: (200, 300)", "R: (200, 310)", 1)
    assert edited != source
    path.write_text(edited)

    def no_rewrites(*args, **kwargs):
        raise AssertionError("the rewrites were written again")

    monkeypatch.setattr(forms_module, "find_forms", no_rewrites)
    again = obtain_module(path, "best", cache_dir=tmp_path / "cache")
    assert again.way == "shape" and again.module.key == first.module.key


def test_the_default_solve_records_each_constraints_form(tmp_path):
    """`ivdesign solve` without --form solves in best: the results say which form each constraint took,
    and the wrist's paving on its check points is the rationalized one, tighter than natural's."""
    best = ivdesign("solve", "active_wrist", "--poses", "points", "--eps-scale", "2", "-q", "--out", "b.npz",
                    cwd=tmp_path)
    assert best.returncode == 0, best.stderr
    natural = ivdesign("solve", "active_wrist", "--poses", "points", "--eps-scale", "2", "-q", "--out", "n.npz",
                       "--form", "natural", cwd=tmp_path)
    assert natural.returncode == 0, natural.stderr
    (b, bmeta), (n, nmeta) = load(tmp_path / "b.npz"), load(tmp_path / "n.npz")
    assert bmeta["form"] == "best" and nmeta["forms"] is None
    assert sorted(set(bmeta["forms"].values())) == ["natural", "rationalized"]
    assert bmeta["volumes"]["feasible"] > 1.05 * nmeta["volumes"]["feasible"]
    # and they never disagree: a design feasible in one is never infeasible in the other
    rng = np.random.default_rng(5)
    lo, hi = np.array(bmeta["apb_lo"]), np.array(bmeta["apb_hi"])
    pts = lo + rng.uniform(size=(1000, 6)) * (hi - lo)

    def inside(arrays, category):
        a, z = arrays[f"{category}_lo"], arrays[f"{category}_hi"]
        return np.array([np.any(np.all((a <= p) & (p <= z), axis=1)) for p in pts])

    assert not np.any(inside(b, "feasible") & inside(n, "infeasible"))
    assert not np.any(inside(n, "feasible") & inside(b, "infeasible"))
