"""Fixtures shared by the whole suite."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from helpers import write_reference_submission

from autograder import CHAPTERS_DIR, MODULES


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


@pytest.fixture(scope="module", autouse=True)
def _shared_servers():
    """The fork servers a test module's gradings share (helpers.servers), closed at its end:
    the tests that count what a sandbox leaves (processes, cgroups) see none of another
    module's."""
    import helpers

    yield
    helpers.servers.close()
