"""Building and caching compiled modules: cache hits, concurrent builds, corrupt modules, and the
errors a user sees when there is no compiler or the compiler fails."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from generator import Architecture, generate
from generator.build.compile import build
from generator.errors import CompilerError, CompilerNotFoundError

TINY = textwrap.dedent("""\
    import sympy as sp
    from generator import Architecture
    a, q = sp.symbols("a q")
    architecture = Architecture(name="tiny", design={a: (1, 2)}, epsilon={a: 0.1}, pose={q: (-1, 1)},
                                constraints={"c": a * q <= 1})
    """)

BUILD_SCRIPT = textwrap.dedent("""\
    import sys
    import numpy as np
    from generator import load_architecture, compile_architecture
    m = compile_architecture(load_architecture(sys.argv[1]), cache_dir=sys.argv[2])
    ev = m.evaluate(np.array([1.0]), np.array([2.0]), np.array([-1.0]), np.array([0.25]))
    print(m.cache_hit, ev.hi[0, 0])
    """)


def tiny_arch(name: str = "tiny", offset: int = 1) -> Architecture:
    a, q = sp.symbols("a q")
    return Architecture(name=name, design={a: (1, 2)}, epsilon={a: 0.1}, pose={q: (-1, 1)},
                        constraints={"c": a * q <= offset})


def run_build(arch_path: Path, cache: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BUILD_SCRIPT, str(arch_path), str(cache)],
                          capture_output=True, text=True, timeout=300)


def test_second_build_is_a_cache_hit(tmp_path):
    gen = generate(tiny_arch(offset=3))
    first = build(gen, cache_dir=tmp_path)
    second = build(generate(tiny_arch(offset=3)), cache_dir=tmp_path)
    assert first.cache_hit is False and second.cache_hit is True
    assert first.path == second.path and first.path.exists()
    other = build(generate(tiny_arch(offset=4)), cache_dir=tmp_path)
    assert other.path != first.path, "a different constraint is a different module"
    assert [p.name for p in tmp_path.iterdir() if p.is_dir()].count(first.path.parent.name) == 1


def test_two_processes_building_the_same_module_both_succeed(tmp_path):
    arch = tmp_path / "tiny.py"
    arch.write_text(TINY)
    cache = tmp_path / "cache"
    procs = [subprocess.Popen([sys.executable, "-c", BUILD_SCRIPT, str(arch), str(cache)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    hits = sorted(out.split()[0] for out, _ in outs)
    assert hits == ["False", "True"], "one built it, the other waited and reused it"
    # g = a q - 1 over [1, 2] x [-1, 1/4]: its maximum is 2 * 1/4 - 1 = -1/2
    assert all(-0.5 <= float(out.split()[1]) < -0.49 for out, _ in outs)
    entries = [p for p in cache.iterdir() if p.is_dir() and p.name.startswith("tiny-")]
    assert len(entries) == 1 and not [p for p in cache.iterdir() if p.name.startswith(".build-")]


def test_a_corrupt_cached_module_is_rebuilt(tmp_path):
    arch = tmp_path / "tiny.py"
    arch.write_text(TINY)
    cache = tmp_path / "cache"
    assert run_build(arch, cache).returncode == 0
    (so,) = cache.glob("tiny-*/_iv_*.so")
    so.write_bytes(b"not a shared object")
    again = run_build(arch, cache)
    assert again.returncode == 0, again.stderr
    assert again.stdout.split()[0] == "False", "rebuilt, not loaded"
    assert so.stat().st_size > 1000


def test_no_compiler_gives_a_clear_error(tmp_path, monkeypatch):
    gen = generate(tiny_arch(offset=5))
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.raises(CompilerNotFoundError, match=r"\$CC .*/nonexistent/cc.*not found"):
        build(gen, cache_dir=tmp_path)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(CompilerNotFoundError, match="no C compiler found"):
        build(gen, cache_dir=tmp_path)


def test_compiler_error_shows_command_stderr_and_kept_source(tmp_path, monkeypatch):
    monkeypatch.setenv("IVDESIGN_CFLAGS", "-march=nonexistent")   # accepted here, refused by the compiler
    with pytest.raises(CompilerError) as info:
        build(generate(tiny_arch(offset=6)), cache_dir=tmp_path)
    err = info.value
    assert "-march=nonexistent" in err.command and "nonexistent" in err.stderr
    assert Path(err.source).is_file() and Path(err.source).name == "tiny.c"
    assert err.source in str(err) and "nonexistent" in err.stderr
    leftovers = [p for p in tmp_path.glob("tiny-*") if p.suffix != ".lock"]
    assert not leftovers, "nothing half-built is left in the cache (lock files stay, unlocked)"


def _objects(cache: Path) -> dict[str, bytes]:
    return {str(p.relative_to(cache)): p.read_bytes() for p in sorted((cache / "objects").rglob("*.o"))}


def test_the_fixed_c_compiled_in_the_background_is_what_the_build_compiles(tmp_path, monkeypatch):
    """The objects FixedInBackground stores (while the generator works) are byte for byte those the build
    itself compiles, under the same keys: same compiler, same flags (the interval flags above all), so
    a module linked from either is the same; nothing is left in the cache but the objects, and nothing
    starts (not even a scratch folder) when the cache has them all."""
    from generator.build.compile import FixedInBackground, compile_fixed, fixed_units

    monkeypatch.delenv("IVDESIGN_CFLAGS", raising=False)  # (-g would write each scratch folder's name)
    background = FixedInBackground(tmp_path / "a")
    assert background.lanes, "started: the cache is empty"
    background.wait(patience=120.0)  # (a slow machine: here the objects are what is compared)
    compile_fixed(tmp_path / "b")
    ours, theirs = _objects(tmp_path / "a"), _objects(tmp_path / "b")
    assert len(ours) == len(fixed_units()) and ours == theirs
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["objects"]
    idle = FixedInBackground(tmp_path / "a")
    assert not idle.lanes and idle.scratch is None
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["objects"]


def _live_members(group: int) -> list[int]:
    """The processes of a process group that are not zombies (Linux's /proc; a zombie waits for init)."""
    assert Path("/proc/self/stat").is_file(), "needs Linux's /proc"
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def test_the_background_compilers_are_stopped_and_what_they_miss_the_build_compiles(tmp_path, monkeypatch):
    """`close` stops each lane's shell and compiler at once (no process of its group is left) and leaves
    no scratch folder; a lane whose units all fail stores nothing, and the build then compiles them
    itself; a failure of the build's own is reported by the build (its CompilerError names the unit)."""
    from generator.build.compile import FixedInBackground
    from generator.pipeline import obtain_module

    started = FixedInBackground(tmp_path / "stop")
    groups = [lane.pid for lane in started.lanes]
    assert len(groups) == 2
    for _ in range(500):  # until a compiler runs under the shell of the lane of the long units (contract.c)
        if len(_live_members(groups[1])) >= 2:
            break
        time.sleep(0.01)
    assert len(_live_members(groups[1])) >= 2
    started.close()
    assert not list((tmp_path / "stop").glob(".build-*"))
    time.sleep(0.2)
    assert not [m for g in groups for m in _live_members(g)], "a lane's compiler outlived close"
    impatient = FixedInBackground(tmp_path / "now")  # (no time to wait: what runs is stopped, not waited for)
    groups = [lane.pid for lane in impatient.lanes]
    impatient.wait(patience=0.0)
    time.sleep(0.2)
    assert groups and not [m for g in groups for m in _live_members(g)]
    assert not list((tmp_path / "now").glob(".build-*"))
    failing = FixedInBackground(tmp_path / "cache", extra_cflags=("-march=nonexistent",))  # refused by the compiler
    assert failing.lanes
    failing.wait(patience=120.0)
    assert not list((tmp_path / "cache").rglob("*.o")) and not list((tmp_path / "cache").glob(".build-*"))
    (tmp_path / "tiny.py").write_text(TINY)
    module = obtain_module(tmp_path / "tiny.py", cache_dir=tmp_path / "cache").module
    assert module.evaluate(np.array([1.0]), np.array([2.0]), np.array([-1.0]), np.array([0.25])).hi[0, 0] < 0
    monkeypatch.setenv("IVDESIGN_CFLAGS", "-march=nonexistent")
    with pytest.raises(CompilerError) as info:
        obtain_module(tmp_path / "tiny.py", cache_dir=tmp_path / "other")
    assert "-march=nonexistent" in info.value.command and "nonexistent" in info.value.stderr
    assert not list((tmp_path / "other").glob(".build-*")) and not list((tmp_path / "other").rglob("*.o"))


def test_strict_warnings_build_of_the_active_wrist(wrist):
    """The generated module compiles with -Wall -Wextra -Werror (the session fixture)."""
    assert wrist.n_constraints == 18 and wrist.path.exists()


def test_mask_skips_constraints_and_reports_them(wrist):
    design = np.array([525.0, 155.0, 0.3, 0.3, 850.0, 1800.0])
    pose = np.zeros(6)
    mask = np.zeros((1, 18), dtype=bool)
    mask[0, [0, 5]] = True
    ev = wrist.evaluate(design, design, pose, pose, mask=mask)
    assert set(np.flatnonzero(ev.status[0] != 2)) == {0, 5}
    assert np.isnan(ev.lo[0, 1]) and not np.isnan(ev.lo[0, 0])
    full = wrist.evaluate(design, design, pose, pose)
    assert ev.lo[0, 0] == full.lo[0, 0] and ev.hi[0, 5] == full.hi[0, 5]


def test_many_pairs_by_index_without_copies(wrist):
    """The kernel's entry: 3 design boxes x 4 pose boxes as 12 pairs by index, one C call."""
    rng = np.random.default_rng(0)
    meta = wrist.meta
    dl = np.array([p["lo"] for p in meta["design"]])
    dh = np.array([p["hi"] for p in meta["design"]])
    ql = np.array([p["lo"] for p in meta["pose"]])
    qh = np.array([p["hi"] for p in meta["pose"]])
    d = dl + rng.uniform(size=(3, 6)) * (dh - dl)
    q = ql + rng.uniform(size=(4, 6)) * (qh - ql)
    di, qi = np.repeat(np.arange(3), 4), np.tile(np.arange(4), 3)
    ev = wrist.evaluate_soa(np.ascontiguousarray(d.T), np.ascontiguousarray(d.T), np.ascontiguousarray(q.T),
                            np.ascontiguousarray(q.T), n=12, design_index=di, pose_index=qi)
    direct = wrist.evaluate(d[di], d[di], q[qi], q[qi])
    assert np.array_equal(ev.lo, direct.lo) and np.array_equal(ev.pair, direct.pair)
    assert np.array_equal(ev.undecided[:, 0], direct.undecided[:, 0])
    bits = ev.undecided[:, 0]
    status_undecided = (direct.status == 0)
    for j in range(18):
        assert np.array_equal((bits >> np.uint64(j)) & np.uint64(1), status_undecided[:, j].astype(np.uint64))


def test_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("IVDESIGN_CACHE_DIR", str(tmp_path / "envcache"))
    module = build(generate(tiny_arch(offset=7)))
    assert Path(module.path).is_relative_to(tmp_path / "envcache")
    assert os.path.isfile(module.path)


# Flags that change floating-point semantics (-fsingle-precision-constant: both bounds of pi become the
# float 0x1.921fb6p+1, above pi; -mfpmath=387: extended precision, rounded twice), flags passed through
# to other tools or that bring in other code, macros the fixed C does not read, macros set to code.
REFUSED = ["-ffast-math", "-Ofast", "-ffinite-math-only", "-fno-rounding-math", "-fsingle-precision-constant",
           "-mfpmath=387", "-fexcess-precision=fast", "-ffp-contract=fast", "-mdaz-ftz", "-funsafe-math-optimizations",
           "-fno-signed-zeros", "-Wl,-z,now", "-Wp,-DCG_MONO_ROUNDS=0", "-include", "-std=c11", "-DNDEBUG",
           "-DIVCOLD_DEFINE", "-DCG_MONO_ROUNDS=0;", "-UCG_MONO_ROUNDS", "-m32"]
# Every flag the README, the tests and the benchmarks use, and the usual tuning and debugging ones.
ACCEPTED = ["-O0", "-O1", "-O2", "-O3", "-Os", "-Og", "-g", "-g3", "-ggdb", "-Wall", "-Wextra", "-Werror",
            "-Werror=format", "-Wno-unused-function", "-Wlogical-op", "-w", "-pedantic", "-march=native",
            "-mtune=generic", "-march=x86-64-v3", "-mcpu=apple-m1", "-pipe", "-fno-omit-frame-pointer",
            "-fstack-protector-strong", "-fcf-protection", "-funroll-loops", "-DCG_MONO_ROUNDS=0",
            "-DCG_MONO_ROUNDS=4", "-DCT_FULL_BACKWARD", "-DACC_SPLIT_DEPTH=6", "-DACC_SPLIT_DELTA=2.5",
            "-DFACE_ROUNDS=1", "-DGUARD_FACE_ROUNDS=2"]


@pytest.mark.parametrize("flag", REFUSED)
def test_flags_that_may_break_ieee_semantics_are_refused(tmp_path, monkeypatch, flag):
    from generator.errors import BuildError

    monkeypatch.setenv("IVDESIGN_CFLAGS", f"-O3 {flag}")
    with pytest.raises(BuildError, match=f"^IVDESIGN_CFLAGS: {re.escape(flag)} is refused: only compiler flags "
                                         "known to keep IEEE double precision") as info:
        build(generate(tiny_arch(offset=8)), cache_dir=tmp_path)
    assert "\n" not in str(info.value) and "-march=" in str(info.value) and "CG_MONO_ROUNDS" in str(info.value)
    monkeypatch.delenv("IVDESIGN_CFLAGS")
    with pytest.raises(BuildError, match=f"^extra compiler flags: {re.escape(flag)} is refused"):
        build(generate(tiny_arch(offset=8)), cache_dir=tmp_path, extra_cflags=[flag])


def test_flags_that_keep_ieee_semantics_are_accepted():
    from generator.build.toolchain import check_flags

    check_flags(ACCEPTED, "IVDESIGN_CFLAGS")


FTZ_C = """
#include <stdint.h>
#if defined(__x86_64__)
#include <xmmintrin.h>
static unsigned saved;
void ftz_on(void) { saved = _mm_getcsr(); _mm_setcsr(saved | 0x8040u); }
void ftz_off(void) { _mm_setcsr(saved); }
#elif defined(__aarch64__)
static uint64_t saved;
void ftz_on(void) { uint64_t f; __asm__ volatile("mrs %0, fpcr" : "=r"(f)); saved = f;
                    f |= (uint64_t)1 << 24; __asm__ volatile("msr fpcr, %0" : : "r"(f)); }
void ftz_off(void) { __asm__ volatile("msr fpcr, %0" : : "r"(saved)); }
#endif
"""


def test_flush_to_zero_set_by_another_library_does_not_break_bounds(tmp_path, compile_strict):
    """Some libraries built with -ffast-math switch on flush-to-zero when loaded; the evaluator must
    still see 1e-160 * 1e-160 > 0 (a subnormal), not 0."""
    import ctypes

    a, b = sp.symbols("a b")
    module = compile_strict(Architecture(name="ftz", design={a: (0, 1), b: (0, 1)},
                                         epsilon={a: 0.1, b: 0.1}, pose={}, constraints={"tiny": a * b <= 0}))
    (tmp_path / "ftz.c").write_text(FTZ_C)
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(tmp_path / "ftz.so"), str(tmp_path / "ftz.c")], check=True)
    lib = ctypes.CDLL(str(tmp_path / "ftz.so"))
    box = np.array([1e-160, 1e-160])
    lib.ftz_on()
    try:
        ev = module.evaluate(box, box, np.empty(0), np.empty(0))
    finally:
        lib.ftz_off()
    assert ev.lo[0, 0] > 0 and ev.status[0, 0] == -1


def test_the_accepted_macros_are_those_the_fixed_c_reads():
    """-D is accepted for the tuning macros of templates/runtime (#ifdef / #ifndef NAME) and no other: not
    the header guards, nor IVCOLD_DEFINE (prims.c's own switch)."""
    from generator.build.toolchain import MACROS
    from generator.emit import runtime

    read = set()
    for path in runtime.folder().iterdir():
        read |= set(re.findall(r"^\s*#\s*ifn?def\s+(\w+)", path.read_text(), flags=re.M))
    assert {m for m in read if not m.endswith("_H") and m != "IVCOLD_DEFINE"} == set(MACROS)
