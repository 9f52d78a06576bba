"""Generation work spread over the cores: forked processes that inherit the sympy expressions; and how
many CPUs this process may use (no sympy, no cffi, multiprocessing imported only to fork: the kernel
and the command line ask it too).

sympy work (derivatives, rewrites, common subexpressions) is most of the time of generating a module;
independent pieces of it run in forked processes, one per usable CPU. Each piece is a function of its
task and of what the parent set up before forking, so the results do not depend on how they are shared
out.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

CGROUP_ROOT = Path("/sys/fs/cgroup")
PROC_CGROUP = Path("/proc/self/cgroup")


def usable_cpus(cgroup_root: str | os.PathLike = CGROUP_ROOT, proc_cgroup: str | os.PathLike = PROC_CGROUP) -> int:
    """The CPUs this process may run on: those of its affinity (taskset, cpusets; os.cpu_count() where the
    system does not tell), no more than its cgroup's CPU quota allows (cgroup_cpus), at least 1."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # (not on macOS nor Windows)
        cpus = os.cpu_count() or 1
    quota = cgroup_cpus(cgroup_root, proc_cgroup)
    return max(1, min(cpus, quota) if quota is not None else cpus)


def cgroup_cpus(cgroup_root: str | os.PathLike = CGROUP_ROOT, proc_cgroup: str | os.PathLike = PROC_CGROUP) -> int | None:
    """ceil(quota / period) of the tightest CPU quota on this process's cgroup and the cgroups above it
    (cgroup v2 cpu.max; v1 cpu.cfs_quota_us over cpu.cfs_period_us: docker --cpus, systemd CPUQuota=);
    None without a quota, or where there are no cgroups."""
    root = Path(cgroup_root)
    folders: list[Path] = []
    try:
        lines = Path(proc_cgroup).read_text().splitlines()
    except OSError:
        lines = []
    for line in lines:  # "0::/path" (v2), "4:cpu,cpuacct:/path" (v1)
        hierarchy, _, rest = line.partition(":")
        controllers, _, path = rest.partition(":")
        relative = Path(path.lstrip("/"))
        if hierarchy == "0" and not controllers:
            base = root
        elif "cpu" in controllers.split(","):
            base = root / controllers if (root / controllers).is_dir() else root / "cpu"
        else:
            continue
        folders += [base / relative, *(base / p for p in relative.parents)]
    folders += [root, root / "cpu"]  # (in a container, its own cgroup is the root)
    limits = [n for n in map(_quota, folders) if n is not None]
    return min(limits) if limits else None


def _quota(folder: Path) -> int | None:
    """The CPUs a cgroup folder's quota allows, None without one."""
    try:
        quota, period = (folder / "cpu.max").read_text().split()[:2]  # v2: "max 100000" or "150000 100000"
    except (OSError, ValueError):
        try:  # v1: a quota of -1 means none
            quota = (folder / "cpu.cfs_quota_us").read_text().strip()
            period = (folder / "cpu.cfs_period_us").read_text().strip()
        except OSError:
            return None
    try:
        q, p = int(quota), int(period)
    except ValueError:  # "max"
        return None
    return max(1, math.ceil(q / p)) if q > 0 and p > 0 else None


def fork_map(fn, tasks: list) -> list:
    """[fn(t) for t in tasks], by forked processes when this process may use several CPUs (the results come
    back pickled); in this process when it has one, or where fork is not available."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    jobs = min(len(tasks), usable_cpus())
    if jobs < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(fn, tasks))
