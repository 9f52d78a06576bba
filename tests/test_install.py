"""A non-editable `pip install .` works: templates and bundled architectures ship as package data, and
the installed `ivdesign gen` runs from any folder."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from conftest import REPO

SHIPPED = ["pyproject.toml", "README.md", "architectures", "generator", "kernel", "templates", "ivdesign"]


def test_pip_install_then_gen(tmp_path):
    source = tmp_path / "src"
    source.mkdir()
    for name in SHIPPED:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, source / name)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    # The dependencies come from this test environment (no download); ivdesign itself is built and
    # installed from the copied sources, not linked to them.
    purelib = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                  capture_output=True, text=True, check=True).stdout.strip())
    (purelib / "test-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    install = subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--quiet", str(source)],
                             capture_output=True, text=True)
    assert install.returncode == 0, install.stderr[-3000:]
    shutil.rmtree(source)  # the installed package must not need the sources
    work = tmp_path / "work"
    work.mkdir()
    env = dict(os.environ, IVDESIGN_CACHE_DIR=str(tmp_path / "cache"), PYTHONNOUSERSITE="1")
    env.pop("PYTHONPATH", None)
    where = subprocess.run([str(python), "-c", "import generator, templates; print(generator.__file__)"],
                           cwd=work, capture_output=True, text=True, env=env, check=True).stdout
    assert where.startswith(str(purelib)), where
    # (a small bundled mechanism: the package data is what is checked, not the wrist's build time)
    gen = subprocess.run([str(venv / "bin" / "ivdesign"), "gen", "planar_3rpr"], cwd=work,
                         capture_output=True, text=True, env=env)
    assert gen.returncode == 0, gen.stderr
    assert (work / "build" / "planar_3rpr" / "planar_3rpr.c").is_file()
    assert "constraints    8" in gen.stdout
