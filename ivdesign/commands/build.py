"""`ivdesign list`, `gen` and `eval`: the bundled architectures, the generated C, one box pair."""
from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path

from generator.form_option import BOX_FORM, DEFAULT_FORM

from .common import (FORM_HELP, add_file_arguments, cflags, compiled_module, cut_text, obtained, parse_box, say, shown,
                     warn_check_points, warn_pose_outside, warn_wide_epsilon)


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("list", help="list the bundled architectures",
                              description="The architecture files shipped with ivdesign, by name and path: any "
                                          "command takes such a name as FILE.")
    p.set_defaults(func=run_list)

    p = subparsers.add_parser("gen", help="generate and compile the C interval code of an architecture",
                              description="Validate FILE, generate its C interval code, compile it (or reuse the "
                                          "cached module) and write the C where you can read it.")
    add_file_arguments(p)
    p.add_argument("--build-dir", metavar="DIR", default=None,
                   help="where to write the generated C (default: build/<name>/ under the current folder)")
    p.add_argument("--form", default=None, metavar="FORM",
                   help=FORM_HELP + f" (as solve --form; default: {DEFAULT_FORM}, solve's default on the check points and "
                                    f"segments; {BOX_FORM}, its default on the whole workspace box, is built by the "
                                    "first solve there, or here with --form)")
    p.add_argument("--regenerate", action="store_true",
                   help="generate the C again even when the cache has the module (after changing a file the "
                        "architecture file imports: the cache knows only the file's own bytes)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run_gen)

    p = subparsers.add_parser("eval", help="enclose every constraint over one design box and one pose box",
                              description="Evaluate the guaranteed enclosure [lower, upper] of every constraint g "
                                          "(g <= 0 means satisfied) over one design box and one pose box.")
    add_file_arguments(p)
    p.add_argument("--design", metavar="BOX", default=None,
                   help="NAME=LO:HI or NAME=VALUE items separated by commas (angles in radians, or with "
                        "a 'deg' suffix); parameters left out take their whole allowed range")
    p.add_argument("--pose", metavar="BOX", default=None,
                   help="the pose box, written the same way; left-out parameters span the workspace")
    p.add_argument("--form", default=DEFAULT_FORM, metavar="FORM",
                   help=FORM_HELP + f" (as solve --form; default {DEFAULT_FORM})")
    p.set_defaults(func=run_eval)


def run_list(args: argparse.Namespace) -> int:
    from generator.model.loader import bundled_architectures

    for name, path in bundled_architectures().items():
        print(f"{name:20s} {path}")
    return 0


def run_gen(args: argparse.Namespace) -> int:
    from generator import pipeline
    from generator.build.compile import module_sources, write_sources

    start = time.perf_counter()
    got = obtained(args, regenerate=args.regenerate)
    module, meta = got.module, got.module.meta
    files = got.generated.files if got.generated is not None else module_sources(module)
    folder = Path(args.build_dir) if args.build_dir else Path("build") / meta["name"]
    paths = write_sources(files, folder)
    kinds: dict[str, int] = {}
    for c in meta["constraints"]:
        kinds[c["kind"]] = kinds.get(c["kind"], 0) + 1
    q = args.quiet
    say(q, f"ivdesign gen: {meta['name']} ({shown(got.file)}), form {meta['form']}")
    say(q, f"  parameters     {module.n_design} design ({', '.join(module.design_names)}), "
           f"{module.n_pose} pose ({', '.join(module.pose_names) or 'none'})")
    say(q, f"  constraints    {module.n_constraints} ("
           + ", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) + ")")
    if "forms" in meta:  # --form best: the form measured tightest for each constraint
        chosen: dict[str, list[str]] = {}
        for c, f in meta["forms"].items():
            chosen.setdefault(f, []).append(c)
        for k, (f, cs) in enumerate(sorted(chosen.items(), key=lambda item: -len(item[1]))):
            say(q, f"  {'forms' if k == 0 else '':15s}{f} ({len(cs)}): {', '.join(cs)}")
    if meta.get("cut"):  # rewrites that were not tried: the same on every machine (generator/symbolic/budget.py)
        say(q, f"  not tried      {cut_text(meta['cut'])} (over the rewrite budget)")
    say(q, f"  operations     {meta['operations']} after common-subexpression elimination"
           + (f" (and {meta['accuracy']['operations']} for J^-1)" if module.has_accuracy else ""))
    say(q, f"  generated C    {shown(paths[0])}  ({len(files)} unit(s), with the fixed C they include)")
    say(q, f"  module         {module.path}")
    say(q, f"  cache          {pipeline.WAYS[got.way]}")
    for stage, label in (("load", "loading"), ("generate", "generation"), ("compile", "compilation")):
        if stage in got.seconds:
            say(q, f"  {label:14s} {got.seconds[stage]:.2f} s")
    if args.form is None and module.n_pose:  # solve's default module on the whole workspace box: built when
        # a solve there first needs it (the forms and J^-1 are in the cache by then: most of the work), so that
        # a user of the check points or segments does not wait for it; with --regenerate, now (else the
        # index would give a box solve the module of the file's old helpers)
        label = f"  box module     form {BOX_FORM} (solve's default on the whole workspace box): "
        if args.regenerate:
            say(q, label + obtained(args, BOX_FORM, regenerate=True).how)
        else:
            from generator.build.cache import find_cached
            from generator.model.files import source_digest

            box = find_cached(source_digest(got.file), cache_dir=args.cache_dir, extra_cflags=cflags(args),
                              form=BOX_FORM)
            now = ["ivdesign", "gen", str(args.file), "--form", BOX_FORM]
            now += ["--cache-dir", str(args.cache_dir)] if args.cache_dir else []
            now += [f"--cflags={args.cflags}"] if getattr(args, "cflags", None) else []
            say(q, label + ("in the cache" if box is not None else "built when a solve on the box first needs it "
                            f"(or now: {shlex.join(now)})"))
    say(q, f"  total          {time.perf_counter() - start:.2f} s")
    warn_check_points(module, "gen")
    warn_wide_epsilon(module, "gen")
    return 0


def run_eval(args: argparse.Namespace) -> int:
    import numpy as np

    from generator.build.module import SATISFIED, UNDECIDED, VIOLATED

    from .. import units as unit_text

    _, module, _ = compiled_module(args)
    dlo, dhi = parse_box(args.design, module.meta["design"], "--design")
    qlo, qhi = parse_box(args.pose, module.meta["pose"], "--pose")
    ev = module.evaluate(np.array(dlo), np.array(dhi), np.array(qlo), np.array(qhi))
    warn_pose_outside(module, qlo, qhi, ev.status[0], "eval")
    words = {VIOLATED: "violated", UNDECIDED: "undecided", SATISFIED: "satisfied"}
    form = "" if module.meta["form"] == "natural" else f", form {module.meta['form']}"
    print(f"ivdesign eval: {module.meta['name']}, one (design box, pose box) pair "
          f"(module {'cached' if module.cache_hit else 'built'}{form})")
    units = module.meta.get("units") or {}  # (declared by the file: shown, not converted)
    box = (lambda names, lo, hi: ", ".join(unit_text.after(f"{n} [{a:.6g}, {b:.6g}]", n, units)
                                           for n, a, b in zip(names, lo, hi)))
    print("  design box: " + box(module.design_names, dlo, dhi))
    if module.pose_names:
        print("  pose box:   " + box(module.pose_names, qlo, qhi))
    width = max(len(n) for n in module.constraint_names)
    print(f"  {'constraint':{width}s}  {'g lower':>14s}  {'g upper':>14s}  status (g <= 0)")
    for j, name in enumerate(module.constraint_names):
        lo, hi, status = ev.lo[0, j], ev.hi[0, j], int(ev.status[0, j])
        note = ""
        if status == VIOLATED and np.isnan(lo):
            note = " (undefined on the whole box: cannot be assembled)"
        elif status == UNDECIDED and hi <= 0:
            note = " (undefined on part of the box)"
        print(f"  {name:{width}s}  {lo:14.6g}  {hi:14.6g}  {words[status]}{note}")
    print(f"  pair: {words[int(ev.pair[0])]}")
    return 0
