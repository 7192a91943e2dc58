"""Helpers shared by the tests: assertions for the section tests and submission builders.

``tests/support`` is on pytest's ``pythonpath`` (pyproject.toml), so test modules import these
as ``from helpers import strict, close, expect_error``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from autograder import MODULES, SOLUTIONS_DIR
from autograder.authoring.stubs import flat_solution

#: Default tolerance of :func:`close`: the reference formulas are a few float64 operations.
TOL = 1e-12


def strict(fn, *args, **kwargs):
    """Call ``fn`` with warnings and every NumPy floating-point flag turned into AssertionError."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(all="raise"):
            try:
                return fn(*args, **kwargs)
            except (FloatingPointError, Warning) as exc:
                raise AssertionError(f"{fn.__name__} warned: {type(exc).__name__}: {exc}") from exc


def expect_error(exc_types, match, fn, *args, **kwargs):
    """Assert that ``fn(*args, **kwargs)`` raises one of ``exc_types`` naming ``match``."""
    try:
        fn(*args, **kwargs)
    except exc_types as exc:
        assert match in str(exc), f"{fn.__name__}: message {str(exc)!r} does not name {match!r}"
    else:
        raise AssertionError(f"{fn.__name__}{args!r} raised nothing")


def close(got, want, tol=TOL, what=""):
    """Assert same shape, finite, and equal within ``tol`` (relative and absolute)."""
    got = np.asarray(got, dtype=np.float64)
    want = np.asarray(want, dtype=np.float64)
    assert got.shape == want.shape, f"{what}: shape {got.shape}, expected {want.shape}"
    assert np.all(np.isfinite(got)), f"{what}: non-finite result {got}"
    assert np.allclose(got, want, rtol=tol, atol=tol), f"{what}: got {got}, expected {want}"


def write_reference_submission(dest: Path) -> Path:
    """The reference modules laid out as a flat student submission (a "perfect student")."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in MODULES:
        src = SOLUTIONS_DIR / f"{name}.py"
        if src.exists():
            (dest / src.name).write_text(flat_solution(src.read_text(), src.name))
    return dest


def options(command: str, *argv) -> dict:
    """The keyword arguments ``lightlab COMMAND ARGV...`` passes to the command's function,
    parsed by the real command line (so tests call library functions as the CLI does)."""
    from autograder import cli

    parsed = vars(cli.build_parser().parse_args([command, *map(str, argv)]))
    parsed.pop("command")
    return parsed


def cgroup_counts_cpu() -> bool:
    """Whether a worker's cgroup (with cpu.stat) can be created here (probe, then removed)."""
    from autograder.sandbox import cgroup

    group = cgroup.create(1 << 30, 8)
    try:
        return group is not None and group.counts_cpu
    finally:
        if group is not None:
            group.remove()


def call_values(result):
    """The values a sandbox call returned (asserting it succeeded)."""
    assert result.ok, result.error
    return result.values


def processes_with(marker: str) -> list[int]:
    """Host pids whose command line contains ``marker`` (zombies excluded)."""
    import os

    pids = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
            state = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker.encode() in cmdline and state != "Z":
            pids.append(int(entry))
    return pids


class _Servers:
    """The fork servers of a test module (:class:`autograder.sandbox.forkserver.ServerPool`),
    as a class run keeps them: tests that grade many submissions in turn (the catalogue of
    mistakes, the cause finder's students) start one sandbox, not one each. Started on first
    use, closed at the module's end (``tests/conftest.py``); None where no fork server can
    run (each grading then starts what it starts alone)."""

    pool = None

    def __call__(self):
        from autograder.sandbox import forkserver

        if self.pool is None and forkserver.usable():
            self.pool = forkserver.ServerPool()
        return self.pool

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool = None


servers = _Servers()


def run_checks(folder, checks, **kwargs):
    """:func:`autograder.grading.engine.run_checks` with the test module's fork servers."""
    from autograder.grading.engine import run_checks as run

    return run(folder, checks, servers=servers(), **kwargs)
