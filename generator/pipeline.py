"""From an architecture file to a loaded module, by the cheapest way that gives the right one.

1. The file is unchanged since a module was made from it (cache index by the file's bytes): the module
   and its description are loaded; the file is not run, sympy is not imported.
2. The file changed, but not what shapes the C (signature.shape_key: only ranges, epsilon, the
   workspace, check points, accuracy bounds, criteria or drawings were edited): the file runs (it is
   Python, with sympy) and its new numbers are used with the module already built. With --form best,
   the choice of each constraint's form (best_form.py: measured in the ranges, from tapes the cache
   keeps) is part of what shapes the C: a module is found again when the new ranges choose the same.
3. Otherwise the C is generated (J^-1's units are taken from the cache when only the constraints or the
   form changed) and compiled: units already compiled are not compiled again.
Every command that needs a module (gen, eval, solve, verify) obtains it here.
"""
from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .build.cache import cache_folder, find_cached, find_shape, find_units, write_index, write_shape, write_units
from .build.module import CompiledModule
from .form_option import shape_form, split_form
from .model.files import resolve, source_digest

WAYS = {
    "index": "cache hit: the file is unchanged, nothing generated",
    "shape": "cache hit: only numbers changed, nothing generated or compiled",
    "cache": "cache hit after generating the code",
    "built": "code generated and compiled",
}


@dataclass
class Obtained:
    """A module, and how it was obtained (`way`: a key of WAYS; `seconds` by stage)."""

    module: CompiledModule
    file: Path
    way: str
    arch: object = None            # the Architecture, when the file was run
    generated: object = None       # render.Generated, when the C was generated
    seconds: dict = field(default_factory=dict)

    @property
    def how(self) -> str:
        total = sum(self.seconds.values())
        return WAYS[self.way] + (f" ({total:.1f} s)" if self.way in ("cache", "built") else "")


def obtain_module(file: str | os.PathLike, form: str = "natural", *, extra_cflags=(), cache_dir=None,
                  regenerate: bool = False, building=None) -> Obtained:
    """The module of an architecture file in a form (see the module doc). `regenerate` skips both indexes
    (for a file whose helpers changed: the index knows only the file's own bytes). `building()`, when
    given, is called once the file's index has no module: the file runs, and the C may be generated and
    compiled (seconds)."""
    path = resolve(file)
    cache = cache_folder(cache_dir)
    extra_cflags = tuple(extra_cflags)
    start = time.perf_counter()
    if not regenerate:
        module = find_cached(source_digest(path), cache_dir=cache, extra_cflags=extra_cflags, form=form)
        if module is not None:
            return Obtained(module, path, "index", seconds={"load": time.perf_counter() - start})
    from .build.compile import FixedInBackground

    if building is not None:
        building()
    fixed = FixedInBackground(cache, extra_cflags)  # the fixed C's objects, compiled while sympy works
    try:
        return _generated_module(file, path, form, cache, extra_cflags, regenerate, fixed, start)
    finally:
        fixed.close()


def _generated_module(file, path: Path, form: str, cache: Path, extra_cflags: tuple, regenerate: bool, fixed,
                      start: float) -> Obtained:
    """obtain_module's ways 2 and 3 (`fixed`: the FixedInBackground compiling the fixed C meanwhile)."""
    from .build import signature
    from .build.compile import TAPE_SOURCES, build
    from .emit.render import AccuracyUnits, accuracy_units, generate
    from .model.description import describe
    from .model.loader import load_architecture
    from .symbolic.forms import recall

    seconds: dict[str, float] = {}
    arch = load_architecture(file)
    choice = None
    if split_form(form)[0] == "best":  # the choice first (cheap when its tapes are cached): it shapes the C
        from .measure.best_form import measured_choice

        # (the tape runner is linked with the default flags: with others, the background's are not its own)
        choice = measured_choice(arch, cache, ready=None if extra_cflags else lambda: fixed.wait(TAPE_SOURCES))
    shape = signature.shape_key(arch, shape_form(form, None if choice is None else choice.forms))
    description = dataclasses.replace(describe(arch), shape_key=shape)
    ranges = signature.ranges_key(description)
    seconds["load"] = time.perf_counter() - start
    if not regenerate:
        module = find_shape(cache, shape, description, ranges, extra_cflags)
        if module is not None:
            write_index(cache, module, extra_cflags, form)
            return Obtained(module, path, "shape", arch, seconds=seconds)
    start = time.perf_counter()
    accuracy = None
    jkey = signature.jinv_key(arch)
    if jkey is not None:
        found = None if regenerate else find_units(cache, jkey)
        if found is not None:
            accuracy = AccuracyUnits(found["files"], found["meta"])
        else:
            accuracy = accuracy_units(arch)
            write_units(cache, jkey, accuracy.files, accuracy.meta)
    recall(arch, form, choice, cache)  # the rewrites it uses, from the cache where it has them
    generated = dataclasses.replace(generate(arch, form, accuracy=accuracy, choice=choice), description=description)
    seconds["generate"] = time.perf_counter() - start
    start = time.perf_counter()
    fixed.wait()  # (what the compilers in the background have left: part of compiling)
    waited = time.perf_counter() - start
    module = build(generated, cache_dir=cache, extra_cflags=extra_cflags)
    seconds["compile"] = waited + (module.build_seconds or 0.0)
    write_shape(cache, shape, module, generated.range_dependent, ranges, extra_cflags)
    return Obtained(module, path, "cache" if module.cache_hit else "built", arch, generated, seconds)


def compile_architecture(arch, *, cache_dir: str | os.PathLike | None = None,
                         extra_cflags: list[str] | tuple[str, ...] = (), form: str = "natural") -> CompiledModule:
    """Generate the C for an Architecture (its constraints in `form`) and return its compiled module."""
    from .build.compile import build
    from .build import signature
    from .emit.render import generate
    from .measure.best_form import measured_choice

    choice = None
    if split_form(form)[0] == "best":
        choice = measured_choice(arch, cache_dir)
    generated = generate(arch, form, choice=choice)
    # the shape key obtain_module gives the same file: a module built here and indexed by the file's bytes
    # is found again by `ivdesign solve`, and its results must still say which module shape they came from
    shape = signature.shape_key(arch, shape_form(form, None if choice is None else choice.forms))
    generated = dataclasses.replace(generated, description=dataclasses.replace(generated.description, shape_key=shape))
    return build(generated, cache_dir=cache_dir, extra_cflags=extra_cflags)
