"""An installed package needs no checkout: build the wheel, install it into a fresh venv in a
folder that is not the checkout, and run the instructor's commands there.

Slow (a wheel build, a venv with the grader's dependencies from PyPI or pip's cache, the
demo): CI runs it. The fast test checks the lookup that makes it work.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import tomllib
import venv
import zipfile
from pathlib import Path

import pytest

import autograder
from autograder import MODULES, ROOT
from autograder.grading import gradescope

#: The limit of one step; the whole test takes about three minutes on a warm pip cache.
PIP_TIMEOUT_S = 300


def test_a_checkout_reads_its_own_folders():
    assert autograder.FROM_CHECKOUT
    assert autograder.CHAPTERS_DIR == ROOT / "chapters" and (ROOT / "pyproject.toml").is_file()
    assert autograder.EXAMPLES_DIR == ROOT / "examples"
    assert autograder.SOLUTIONS_DIR == ROOT / "solutions"


def _tracked_copy(dest: Path) -> Path:
    """The checkout's files that git knows (tracked, or new and not ignored): no build/,
    no caches, no egg-info, so the wheel is built from the sources alone."""
    listed = subprocess.run(["git", "ls-files", "-z", "-co", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        src = ROOT / name
        if src.is_file() and not src.is_symlink():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def _run(cmd, *, cwd, env, timeout=PIP_TIMEOUT_S):
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=timeout)
    assert p.returncode == 0, f"{cmd}:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


@pytest.mark.slow
def test_the_wheel_runs_the_commands_outside_the_checkout(tmp_path):
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout to build the wheel from")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    src = _tracked_copy(tmp_path / "src")
    wheels = tmp_path / "wheels"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", wheels, src],
         cwd=tmp_path, env=env)
    (wheel,) = wheels.glob("lightlab-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
    for needed in ["autograder/_data/chapters/7.3_diffuse.ipynb", "autograder/_data/chapters/"
                   "nbhelpers.py", "autograder/_data/examples/class/perfect/color.py",
                   "autograder/_data/examples/scenes/standard.toml",
                   "autograder/authoring/notebook_src/7.3_diffuse.py", "solutions/diffuse.py",
                   *(f"autograder/_data/chapters/{m}.py" for m in MODULES)]:
        assert needed in names, needed

    home = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(home)
    py = home / "bin" / "python"
    # the grader's extra only: nbgrader's Jupyter stack would add a minute; `nbgrader init`
    # reads the same packaged materials as `release`
    _run([py, "-m", "pip", "install", "-q", f"{wheel}[grader]"], cwd=tmp_path, env=env)
    work = tmp_path / "elsewhere"  # neither the checkout nor the venv
    work.mkdir()
    lightlab = home / "bin" / "lightlab"
    where = _run([py, "-c", "import autograder as a; print(a.FROM_CHECKOUT, a.__file__)"],
                 cwd=work, env=env).stdout.split()
    assert where[0] == "False" and where[1].startswith(str(home)), where

    demo = _run([lightlab, "demo", "--out", "demo", "--jobs", "2"], cwd=work, env=env,
                timeout=600)
    with open(work / "demo" / "grades" / "grades.csv", newline="") as fh:
        rows = {r["student"]: r for r in csv.DictReader(fh)}
    expected = sorted(p.name for p in (ROOT / "examples" / "class").iterdir() if p.is_dir())
    assert sorted(rows) == expected, demo.stdout
    assert rows["perfect"]["total"] == "100"
    assert len(list((work / "demo" / "figures").glob("*.png"))) >= 5
    assert (work / "demo" / "renders" / "contact_sheet.png").is_file()

    _run([lightlab, "render", "--out", "r", "--only", "quad", "--no-progress"], cwd=work,
         env=env)
    assert (work / "r" / "quad.png").is_file()
    _run([lightlab, "figures", "--out", "f", "--only", "7.4_cosine_power"], cwd=work, env=env)
    assert (work / "f" / "7.4_cosine_power.png").is_file()
    _run([lightlab, "release", "--out", "bundle"], cwd=work, env=env)
    for m in MODULES:
        assert (work / "bundle" / f"{m}.py").read_bytes() == (ROOT / "chapters" / f"{m}.py"
                                                              ).read_bytes()
    _run([lightlab, "gradescope", "--out", "ag.zip"], cwd=work, env=env)
    with zipfile.ZipFile(work / "ag.zip") as z:
        installed = sorted(z.namelist())
        pyproject = tomllib.loads(z.read(f"{gradescope.SOURCE_COPY}/pyproject.toml").decode())
    assert pyproject["project"]["name"] == "lightlab"
    checkout_zip = tmp_path / "checkout-ag.zip"
    checkout_zip.write_bytes(gradescope.bundle_bytes(ROOT, packages=gradescope.package_dirs()))
    with zipfile.ZipFile(checkout_zip) as z:
        from_checkout = sorted(z.namelist())
    assert installed == from_checkout

