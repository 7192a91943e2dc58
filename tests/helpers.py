"""Small assertion helpers shared by the section tests (test side only).

pytest puts ``tests/`` on ``sys.path`` (rootdir-relative, no package), so test modules import
these as ``from helpers import strict, close, expect_error``.
"""

from __future__ import annotations

import warnings

import numpy as np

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
