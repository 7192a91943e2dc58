"""The command line: usage errors are one line and exit 2, never a usage block or traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from autograder import ROOT
from autograder.cli import COMMANDS

LIGHTLAB = [sys.executable, "-c", "import sys; from autograder.cli import main; sys.exit(main())"]


def _run(*args):
    return subprocess.run([*LIGHTLAB, *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=120, check=False)


@pytest.mark.parametrize(
    "args",
    [("grade", "/tmp"), ("grade", "--jobs", "x", "/tmp", "--out", "/tmp/o"), ("nosuch",),
     ("render", "--bogus"), ("stubs", "--nope")],
)
def test_usage_errors_are_one_line(args):
    p = _run(*args)
    assert p.returncode == 2
    assert p.stdout == ""
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0] and "Traceback" not in p.stderr, p.stderr


def test_every_command_has_help():
    for name in COMMANDS:
        p = _run(name, "--help")
        assert p.returncode == 0 and f"usage: lightlab {name}" in p.stdout, (name, p.stderr)


def test_version_is_the_installed_packages():
    import importlib.metadata

    p = _run("--version")
    assert p.returncode == 0
    assert p.stdout.strip() == f"lightlab {importlib.metadata.version('lightlab')}"


def test_release_refuses_a_zip_name_that_is_not_zip(tmp_path):
    p = _run("release", "--out", str(tmp_path / "rel"), "--zip", str(tmp_path / "x.tar"))
    assert p.returncode == 2 and "x.tar" in p.stderr and ".zip" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "rel").exists()
