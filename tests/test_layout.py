"""The layout shows the pipeline: the generator's stages import only stages below them (no import circle,
no private helper reached into from beside), and the kernel never imports sympy."""
from __future__ import annotations

import ast
from pathlib import Path

from conftest import REPO


def _imports(package: str) -> dict[str, list[tuple[str, list[str]]]]:
    """module -> [(imported sibling module, names)] for every `from .x import ...` (anywhere in the file)."""
    out = {}
    for path in sorted((REPO / package).glob("*.py")):
        found = []
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
                found.append((node.module.split(".")[0], [a.name for a in node.names]))
        out[path.stem] = found
    return out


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


def test_no_private_helper_is_imported_across_modules():
    for package in ("generator", "kernel"):
        for module, deps in _imports(package).items():
            for target, names in deps:
                private = [n for n in names if n.startswith("_")]
                assert not private, f"{package}/{module}.py imports private {private} from {target}"


def test_the_kernel_never_imports_sympy():
    for path in sorted((REPO / "kernel").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            assert not any(n.split(".")[0] == "sympy" for n in names), f"{path.name} imports sympy"
