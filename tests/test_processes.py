"""How many CPUs ivdesign uses (generator/cores.py): those the process may run on, within its cgroup's
CPU quota, not os.cpu_count() (which ignores taskset and container limits)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from generator.cores import cgroup_cpus, usable_cpus


def cgroups(tmp_path, files: dict[str, str], own: str) -> tuple:
    """A fake cgroup tree (file path -> text) and /proc/self/cgroup (`own`)."""
    root = tmp_path / "cgroup"
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    root.mkdir(exist_ok=True)
    (tmp_path / "self-cgroup").write_text(own)
    return root, tmp_path / "self-cgroup"


def test_cgroup_v2_quota(tmp_path):
    """cpu.max of the process's cgroup and of those above it: the tightest, ceil(quota / period)."""
    root, own = cgroups(tmp_path, {"cpu.max": "max 100000\n", "user.slice/cpu.max": "250000 100000\n",
                                   "user.slice/app/cpu.max": "max 100000\n"}, "0::/user.slice/app\n")
    assert cgroup_cpus(root, own) == 3
    root, own = cgroups(tmp_path / "b", {"cpu.max": "50000 100000\n"}, "0::/\n")  # a container's own root
    assert cgroup_cpus(root, own) == 1
    root, own = cgroups(tmp_path / "c", {"cpu.max": "max 100000\n"}, "0::/\n")
    assert cgroup_cpus(root, own) is None


def test_cgroup_v1_quota(tmp_path):
    root, own = cgroups(tmp_path, {"cpu,cpuacct/docker/x/cpu.cfs_quota_us": "150000\n",
                                   "cpu,cpuacct/docker/x/cpu.cfs_period_us": "100000\n"},
                        "4:memory:/docker/x\n3:cpu,cpuacct:/docker/x\n0::/\n")
    assert cgroup_cpus(root, own) == 2
    root, own = cgroups(tmp_path / "b", {"cpu/cpu.cfs_quota_us": "-1\n", "cpu/cpu.cfs_period_us": "100000\n"},
                        "1:cpu:/\n")
    assert cgroup_cpus(root, own) is None
    assert cgroup_cpus(tmp_path / "none", tmp_path / "none") is None   # no cgroups at all (macOS)


def test_usable_cpus_takes_the_affinity_within_the_quota(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3, 4, 5}, raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    root, own = cgroups(tmp_path, {"cpu.max": "200000 100000\n"}, "0::/\n")
    assert usable_cpus(root, own) == 2
    assert usable_cpus(tmp_path / "none", tmp_path / "none") == 6      # no quota: the affinity
    monkeypatch.delattr(os, "sched_getaffinity")                        # (macOS): os.cpu_count()
    assert usable_cpus(tmp_path / "none", tmp_path / "none") == 64


@pytest.mark.skipif(shutil.which("taskset") is None, reason="needs taskset")
def test_taskset_limits_the_cpus():
    out = subprocess.run(["taskset", "-c", "0", sys.executable, "-c",
                          "from generator.cores import usable_cpus; print(usable_cpus())"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "1"
