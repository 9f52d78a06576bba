"""The rewrites' verdicts kept in the cache (generator/symbolic/rewrite_cache.py): an edited constraint costs
its own rewrites only, what is recalled is the same expression, and nothing in the cache is run as code."""
from __future__ import annotations

import json

import sympy as sp

import generator.symbolic.forms as forms_module
from generator import load_architecture
from generator.emit.render import generate
from generator.model.files import resolve
from generator.pipeline import obtain_module
from generator.symbolic.forms import find_forms, form_of, recall
from generator.symbolic.rewrite_cache import Store, from_tree, to_tree

a, b, c = sp.symbols("a b c", positive=True)
t = sp.Symbol("t", real=True)


def test_a_stored_rewrite_is_the_same_expression(tmp_path):
    """Trees of sums, products, powers, functions, rationals, floats and constants come back equal, with
    the caller's symbols (their assumptions); a verdict of "none" is kept too."""
    exprs = [sp.sqrt(a) - sp.sqrt(b), (a**2 - b) / (sp.sqrt(a) + c), sp.sin(t + sp.pi / 3) * sp.atan2(a, t),
             sp.Rational(-3, 7) * sp.log(a) + sp.Float("0.1", 30) * sp.exp(-t), sp.Max(a, b) - sp.Abs(t) + sp.E]
    store = Store(tmp_path)
    for e in exprs:
        assert from_tree(json.loads(json.dumps(to_tree(e))), {s.name: s for s in e.free_symbols}) == e
        store.save(e, "factored", sp.factor(e), "symbolic")
        assert store.load(e, "factored") == (True, sp.factor(e), "symbolic")
    store.save(a + b, "expanded", None, None)
    assert store.load(a + b, "expanded") == (True, None, None)
    assert store.load(a + b, "factored")[0] is False


def test_nothing_in_the_store_is_run_as_code(tmp_path):
    """A file that names a class outside the list, or is not JSON, is not found: the verdict is found
    again (and stored again)."""
    store = Store(tmp_path)
    e = sp.sqrt(a) - sp.sqrt(b)
    store.save(e, "rationalized", (a - b) / (sp.sqrt(a) + sp.sqrt(b)), "symbolic")
    path = next(store.folder.glob("*.json"))
    path.write_text(json.dumps({"form": ["eval", ["S", "a"]], "equivalence": "symbolic"}))
    assert store.load(e, "rationalized")[0] is False
    path.write_text("{not json")
    assert store.load(e, "rationalized")[0] is False


def test_an_edited_constraint_writes_its_own_rewrites_only(tmp_path):
    """A best build stores every candidate rewrite of every constraint; after one constraint is edited,
    the next build stores the verdicts of that one only, and finds the others in the cache."""
    source = resolve("planar_3rpr").read_text()
    path = tmp_path / "planar.py"
    path.write_text(source)
    cache = tmp_path / "cache"
    obtain_module(path, "best", cache_dir=cache, regenerate=True)
    first = set((cache / "rewrites").glob("*.json"))
    assert len(first) >= 3 * len(load_architecture(path).constraints)
    edited = source.replace("x**2 + y**2 <= 40**2", "x**2 + y**2 <= 39**2")
    assert edited != source
    path.write_text(edited)
    obtain_module(path, "best", cache_dir=cache, regenerate=True)
    new = set((cache / "rewrites").glob("*.json")) - first
    assert 1 <= len(new) <= 5   # the edited constraint's candidates (rationalized, factored, ...) at most


def test_recalled_rewrites_give_the_same_c(wrist_arch, module_cache, monkeypatch):
    """The wrist's best module written from the verdicts of the cache is byte for byte the one written
    from rewrites found now, and recalling them runs no rewrite."""
    from generator.measure.best_form import measured_choice

    choice = measured_choice(wrist_arch, module_cache)          # finds and stores the verdicts
    fresh = generate(wrist_arch, "best", choice=choice, with_accuracy=False).files
    again = load_architecture("active_wrist")                   # a new object: nothing remembered

    def no_rewrite(*args, **kwargs):
        raise AssertionError("a rewrite was found again")

    monkeypatch.setattr(forms_module, "_rewrite_verdict", no_rewrite)
    recall(again, "best", choice, module_cache)
    assert form_of(again, again.constraint("rho0_max"), "rationalized") is not None
    assert generate(again, "best", choice=choice, with_accuracy=False).files == fresh


def test_find_forms_without_a_cache_stores_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("IVDESIGN_CACHE_DIR", str(tmp_path))
    arch = load_architecture("planar_3rpr")
    find_forms(arch, arch.constraints[:1], ["factored"])
    assert not (tmp_path / "rewrites").exists()
