"""Fixtures shared by the whole suite."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from autograder import CHAPTERS_DIR, MODULES, SOLUTIONS_DIR
from autograder.stubs import flat_solution


def write_reference_submission(dest: Path) -> Path:
    """The reference modules laid out as a flat student submission (a "perfect student")."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in MODULES:
        src = SOLUTIONS_DIR / f"{name}.py"
        if src.exists():
            (dest / src.name).write_text(flat_solution(src.read_text(), src.name))
    return dest


@pytest.fixture(scope="session")
def reference_submission(tmp_path_factory) -> Path:
    return write_reference_submission(tmp_path_factory.mktemp("reference") / "reference")


@pytest.fixture(scope="session")
def stub_submission(tmp_path_factory) -> Path:
    """The generated stubs, untouched, as a student would hand them in on day one."""
    dest = tmp_path_factory.mktemp("stubs") / "stubs"
    dest.mkdir()
    for name in MODULES:
        src = CHAPTERS_DIR / f"{name}.py"
        if src.exists():
            shutil.copy(src, dest / src.name)
    return dest
