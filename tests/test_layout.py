"""The layout shows the pipeline: the generator's stages (subpackages, in pipeline order) import only from
their own stage, earlier stages and the shared modules; no import circle; no private helper reached into
from beside; generator/__init__.py's map lists every module; the subpackages import nothing on their own
and the kernel never imports sympy."""
from __future__ import annotations

import ast
import re
from pathlib import Path

from conftest import REPO

# The generator's stages in pipeline order; the shared modules (and the package itself: __version__) first.
SHARED = {"generator", "generator.errors", "generator.cores", "generator.form_option"}
STAGES = ["model", "symbolic", "program", "emit", "build", "measure", "pipeline"]
# The one import of a later stage, lazy: Architecture.inverse_jacobian_matrix() has the symbolic stage
# derive J^-1 (d rho / d X) on first use and keeps it (the model validates without derivatives).
LATER = {("generator.model.architecture", "generator.symbolic.analysis")}


def _modules(package: str) -> dict[str, Path]:
    """dotted name -> path of every module of `package`, its subpackages too (a package is its __init__)."""
    out = {}
    for path in sorted((REPO / package).rglob("*.py")):
        parts = path.relative_to(REPO).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imports(package: str) -> dict[str, list[tuple[str, list[str]]]]:
    """module -> [(imported module of `package`, names)] for every `from ... import` of the package
    (anywhere in the file: lazy imports too), relative imports resolved."""
    modules = _modules(package)
    out = {}
    for name, path in modules.items():
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = []
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = here.rsplit(".", node.level - 1)[0] if node.level > 1 else here
                target = f"{base}.{node.module}" if node.module else base
            elif node.module and node.module.split(".")[0] == package:
                target = node.module
            else:
                continue
            names = [a.name for a in node.names]
            submodules = [n for n in names if f"{target}.{n}" in modules]  # from .build import signature
            for n in submodules:
                found.append((f"{target}.{n}", []))
            if len(submodules) < len(names):
                assert target in modules, f"{path}: import from unknown {target}"
                found.append((target, [n for n in names if n not in submodules]))
        out[name] = found
    return out


def _stage(module: str) -> int:
    """0 for the shared modules, then 1, 2, ... in pipeline order."""
    if module in SHARED:
        return 0
    first = module.split(".")[1]
    assert first in STAGES, f"{module} is in no stage: place it in STAGES (and in generator/__init__.py's map)"
    return 1 + STAGES.index(first)


def test_generator_modules_form_no_import_circle():
    graph = {m: sorted({t for t, _ in deps if t != m}) for m, deps in _imports("generator").items()}
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        if state.get(m) == 2:
            return
        assert state.get(m) != 1, "import circle: " + " -> ".join(path + [m])
        state[m] = 1
        for t in graph.get(m, []):
            visit(t, path + [m])
        state[m] = 2

    for m in graph:
        visit(m, [])


def test_each_stage_imports_only_from_itself_and_earlier_stages():
    imports = _imports("generator")
    assert len(imports) > 30
    for module, deps in imports.items():
        for target, _ in deps:
            assert _stage(target) <= _stage(module) or target == "generator" or (module, target) in LATER, \
                f"{module} (stage {_stage(module)}) imports {target} (stage {_stage(target)}), a later stage"
            if module in SHARED and module != "generator":
                assert target == "generator", f"shared module {module} imports {target}"


def test_no_private_helper_is_imported_across_modules():
    for package in ("generator", "kernel"):
        for module, deps in _imports(package).items():
            for target, names in deps:
                private = [n for n in names if n.startswith("_") and not (n.startswith("__") and n.endswith("__"))]
                assert not private, f"{module} imports private {private} from {target}"


def test_the_map_lists_every_module():
    """generator/__init__.py's docstring: one line per subpackage (`name/`) and per module (`name.py`),
    modules of a subpackage under it, indented."""
    doc = ast.get_docstring(ast.parse((REPO / "generator" / "__init__.py").read_text()))
    listed, package = set(), None
    for line in doc.splitlines():
        if m := re.match(r"^  (\w+)/\s", line):
            package = m.group(1)
        elif m := re.match(r"^  (\S+)", line):
            package = None
            if re.fullmatch(r"\w+\.py", m.group(1)):
                listed.add(m.group(1))
        elif m := re.match(r"^    (\w+\.py)\s", line):
            listed.add(f"{package}/{m.group(1)}" if package else m.group(1))
    on_disk = {p.relative_to(REPO / "generator").as_posix() for p in (REPO / "generator").rglob("*.py")
               if p.name != "__init__.py"}
    assert listed == on_disk, f"not in the map: {sorted(on_disk - listed)}; in the map only: {sorted(listed - on_disk)}"
    assert {p.parent.name for p in (REPO / "generator").glob("*/__init__.py")} == set(STAGES) - {"pipeline"}


def test_subpackages_import_nothing_on_their_own():
    """Importing generator.build (to reach generator.build.module) must not import sympy, nor anything."""
    for path in sorted((REPO / "generator").rglob("__init__.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                assert isinstance(node, ast.ImportFrom) and node.module == "__future__", f"{path} imports at load"


def test_the_cache_key_covers_every_generator_module():
    """generator_digest (what shapes the C, in every cache key) reads every Python file of every stage: an
    edit in a subfolder makes new modules."""
    from generator.build.cache import generator_sources

    read = {path.resolve() for _, path in generator_sources()}
    every = {p.resolve() for p in (REPO / "generator").rglob("*.py")}
    assert every <= read, sorted(str(p) for p in every - read)
    names = [name for name, _ in generator_sources()]
    assert "generator/program/lowering.py" in names and "templates/module.c.j2" in names
    assert len(names) == len(set(names))


def test_the_kernel_never_imports_sympy():
    for path in sorted((REPO / "kernel").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            assert not any(n.split(".")[0] == "sympy" for n in names), f"{path.name} imports sympy"
