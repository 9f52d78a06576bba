"""How a process obtains a module it was not given: cluster workers (kernel/parallel.py) get a Recipe
with the module's key and description, and load it from a shared cache or build it once into their own
from the generated sources it carries. Neither needs sympy.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import BuildError
from ..model.description import Description
from .cache import default_cache_dir
from .module import CompiledModule, load_module


@dataclass(frozen=True)
class Recipe:
    """How another process obtains a module by its key: loaded from the folder it was built in (a
    shared cache), else built once into its own cache from the generated sources carried here (the
    same sources, compiler command and flags give the same key). Plain strings: it travels to
    cluster workers."""

    key: str
    module_name: str
    folder: str
    name: str = ""
    files: tuple[tuple[str, str], ...] = ()
    cc: tuple[str, ...] = ()
    cflags: tuple[str, ...] = ()
    description: str = ""    # the numbers the module is used with (description.Description, JSON)


def recipe_of(module: CompiledModule) -> Recipe:
    folder = module.path.parent
    name = module.path.name.split(".")[0]
    description = module.description.to_json() if module.description is not None else ""
    shared_only = Recipe(module.key, name, str(folder), description=description)  # an entry from before recipes
    info = module.build_info()
    if info is None:
        return shared_only
    try:
        files = tuple((f, (folder / f).read_text()) for f in info["files"])
        return Recipe(module.key, name, str(folder), info["name"], files, tuple(info["cc"]), tuple(info["cflags"]),
                      description)
    except (OSError, KeyError):
        return shared_only


def obtain(recipe: Recipe, *, cache_dir: str | os.PathLike | None = None) -> CompiledModule:
    """The module of a recipe (see Recipe), with its description; BuildError if neither way works."""
    module = _module_of(recipe, cache_dir)
    return module.with_description(Description.from_json(recipe.description)) if recipe.description else module


def _module_of(recipe: Recipe, cache_dir) -> CompiledModule:
    try:
        return load_module(recipe.folder, recipe.module_name, recipe.key)
    except BuildError as exc:
        if not recipe.files:
            raise BuildError(f"{exc}; and the recipe carries no sources to build it here (the cache entry "
                             f"{recipe.folder} predates this version: run `ivdesign gen` with a fresh "
                             f"IVDESIGN_CACHE_DIR)") from None
    from .compile import obtain_spec, spec_of  # only now: building needs the compiler

    spec = spec_of(recipe.name, dict(recipe.files), cc=recipe.cc, cflags=recipe.cflags, key=recipe.key)
    if spec.module_name != recipe.module_name:
        raise BuildError(f"recipe for {recipe.module_name} does not match its key")
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    module, _ = obtain_spec(spec, cache)
    return module
