"""Judging one returned value: shape, dtype kind, tolerances, and the message that says what
differs (expected against got, with enough digits to see it, and the inputs there named as the
function names them).

The checks (:mod:`autograder.checks.base` re-exports these) and the self-check pack build on
this module; it runs in the grader's process on plain arrays only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from autograder.judging import relations
from autograder.judging import tolerances as tol_




class Fail(Exception):
    """A case did not pass; the message says what was expected and what came."""


def fmt(x, limit: int = 6) -> str:
    """A short, readable rendering of a value for messages."""
    a = np.asarray(x)
    if a.ndim == 0:
        v = a.item()
        return f"{v:.6g}" if isinstance(v, float) else repr(v)
    if a.size <= limit:
        return _nested(a)
    return f"array of shape {a.shape}"


def _scalar(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)
    return "0" if x == 0 else f"{x:.6g}"


def _nested(a: np.ndarray) -> str:
    """``[[1, 2], [3, 4]]``-style text, independent of NumPy's global print options (which
    other threads may change while grading in parallel)."""
    if a.ndim == 0:
        return _scalar(a.item())
    return "[" + ", ".join(_nested(x) for x in a) + "]"


def value(result, index: int = 0, what: str = "the result") -> np.ndarray:
    """The ``index``-th returned array of a CallResult, or :class:`Fail` explaining why not."""
    if result is None:
        raise Fail(f"{what}: not run")
    if getattr(result, "timed_out", False):
        err = (result.error or "").strip().splitlines()
        raise Fail(f"{what}: the call ran out of time ({err[-1] if err else 'time limit'})")
    if not result.ok:
        err = (result.error or "failed").strip().splitlines()
        raise Fail(f"{what}: {err[-1] if err else 'failed'}")
    vals = result.values
    if len(vals) <= index:
        raise Fail(f"{what}: expected at least {index + 1} returned value(s), got {len(vals)}")
    return np.asarray(vals[index])


def tolerance(rtol: float | None, atol: float | None, *, single: bool,
              condition: float = 1.0) -> tuple[float, float]:
    """The (rtol, atol) a float comparison uses: the case's own, or (None) the rubric's error
    budget for a quantity of this ``condition`` number (:func:`tol_.budget`); never tighter
    than float32 allows where the result is single precision (``single``: the input was
    float32 or the result came back float32). The one home of this rule: the checks and the
    students' self-check pack both call it."""
    rt = tol_.budget(condition) if rtol is None else float(rtol)
    at = tol_.budget(condition) if atol is None else float(atol)
    if single:
        rt, at = max(rt, tol_.RTOL32), max(at, tol_.ATOL32)
    return rt, at


def expect_array(got, expected, *, kind: str = "f", rtol: float | None = None,
                 atol: float | None = None, what: str = "result", dtype64: bool = True,
                 condition: float = 1.0, inputs: Sequence | Mapping = ()) -> None:
    """Raise :class:`Fail` unless ``got`` matches ``expected`` in shape, dtype kind and value.

    kind: "f" floating (compared with tolerances), "iu" integers or "b" booleans (exact).
    For float kinds with ``dtype64`` the result must be float64 (the contract for float64 input).
    ``dtype64=False`` marks a case whose input was float32: the contract lets the result stay
    float32 or be computed in float64, so either dtype is accepted and the float32 tolerances
    apply whatever dtype comes back (``expected`` should then be the float64 reference computed
    from the same float32 inputs, which both kinds of correct answer are close to).
    """
    got = np.asarray(got)
    exp = np.asarray(expected)
    if got.shape != exp.shape:
        raise Fail(f"{what}: expected shape {exp.shape}, got shape {got.shape}")
    if got.dtype.kind not in kind:
        names = {"f": "floating point", "iu": "integer", "ui": "integer", "b": "boolean"}
        raise Fail(f"{what}: expected {names.get(kind, kind)} values, got dtype {got.dtype}")
    if kind == "f":
        if dtype64 and got.dtype != np.float64:
            raise Fail(f"{what}: expected float64 for float64 input, got {got.dtype}")
        rt, at = tolerance(rtol, atol, single=not dtype64 or got.dtype.itemsize < 8,
                           condition=condition)
        g = got.astype(np.float64)
        e = exp.astype(np.float64)
        bad_finite = ~np.isfinite(g) & np.isfinite(e)
        if bad_finite.any():
            idx = tuple(int(i) for i in np.argwhere(bad_finite)[0])
            raise Fail(f"{what}: NaN or inf at index {idx} (expected {fmt(e[idx])}); "
                       f"{int(bad_finite.sum())} non-finite values in all")
        with np.errstate(invalid="ignore"):
            bad = ~np.isclose(g, e, rtol=rt, atol=at, equal_nan=True)
    else:
        bad = got != exp
    if np.any(bad):
        raise Fail(difference_message(what, got, exp, bad, inputs,
                                      tol=(rt, at) if kind == "f" else None))


def digits_to_tell(a: float, b: float) -> int:
    """The fewest significant digits (6 to 17) at which ``a`` and ``b`` print differently."""
    for d in range(6, 18):
        if f"{a:.{d}g}" != f"{b:.{d}g}":
            return d
    return 17


def _fmt_digits(x, d: int) -> str:
    a = np.asarray(x)
    if a.ndim == 0:
        v = a.item()
        if isinstance(v, float):
            return "0" if v == 0 else f"{v:.{d}g}"
        return _scalar(v)
    return "[" + ", ".join(_fmt_digits(e, d) for e in a) + "]"


def input_at(inputs: Sequence | Mapping, idx: tuple, shape: tuple) -> str:
    """The inputs of element ``idx`` of a result of ``shape``: every input whose leading axes
    are ``shape`` (a buffer of vectors), each indexed like the result and named as the function
    names it (``c8[1] = [12, 40, 200]``) where ``inputs`` maps parameter names to values (see
    :func:`autograder.judging.signatures.named`); a plain sequence is named by position
    (``argument 1 = ...``). '' when no input lines up with the result."""
    if isinstance(inputs, Mapping):
        # a colour or vector result is shown a row at a time, with the scalar parameters
        rowwise = len(shape) >= 2 and shape[-1] in (2, 3, 4) and len(idx) == len(shape)
        key, shp = (tuple(idx[:-1]), tuple(shape[:-1])) if rowwise else (tuple(idx), shape)
        return relations.inputs_at(inputs, key, shp)
    parts = []
    for name, arg in ((f"argument {k + 1}", a) for k, a in enumerate(inputs)):
        if isinstance(arg, (str, bool)) or arg is None:
            continue
        try:
            a = np.asarray(arg)
        except Exception:  # noqa: BLE001 - any odd input just is not shown
            continue
        if a.dtype.kind not in "biuf" or a.ndim < len(shape) or not shape:
            continue
        if a.shape[:len(shape)] == tuple(shape) and a.ndim <= len(shape) + 1:
            parts.append(f"{name} = {fmt(a[idx], limit=4)}")
    return ", ".join(parts)


def difference_message(what: str, got, exp, bad, inputs: Sequence | Mapping = (), *,
                       tol=None) -> str:
    """Expected against got with enough digits to see the difference, the difference itself
    against the tolerance, and the input it happened on."""
    got, exp = np.asarray(got), np.asarray(exp)
    nbad = int(np.sum(bad))
    if exp.dtype.kind == "f" or got.dtype.kind == "f":
        g = got.astype(np.float64)
        e = exp.astype(np.float64)
        with np.errstate(invalid="ignore", over="ignore"):
            diff = np.where(bad, np.nan_to_num(np.abs(g - e), nan=np.inf), -1.0)
        idx = tuple(int(i) for i in np.unravel_index(int(np.argmax(diff)), diff.shape)) \
            if diff.ndim else ()
        ge, gg = float(e[idx]), float(g[idx])
        d = digits_to_tell(ge, gg)
        delta = f"; they differ by {abs(gg - ge):.2g}" if np.isfinite(gg - ge) else ""
        if tol is not None and delta:
            delta += f" (tolerance {tol[1]:.2g} + {tol[0]:.2g} * |expected|)"
    else:
        idx = tuple(int(i) for i in np.argwhere(bad)[0]) if np.ndim(bad) else ()
        d = 6
        delta = ""
    where = input_at(inputs, idx, exp.shape) if idx else ""
    where = f"; the input there: {where}" if where else ""
    if exp.ndim == 0 or exp.size <= 6:
        at = f" at index {idx}" if idx and delta else ""
        return (f"{what}: expected {_fmt_digits(exp, d)}, got {_fmt_digits(got, d)}"
                f"{delta.replace('; they', f';{at} they', 1)}{where}")
    return (f"{what}: {nbad} of {bad.size} values differ; the largest at index {idx}: expected "
            f"{_fmt_digits(exp[idx], d)}, got {_fmt_digits(got[idx], d)}{delta}{where}")


def warning_count(result) -> int:
    """How many Python warnings (NumPy RuntimeWarnings included) the call raised; 0 where the
    sandbox does not count them."""
    try:
        return max(int(getattr(result, "warnings", 0) or 0), 0)
    except (TypeError, ValueError):
        return 0


def expect_no_warning(result, what: str) -> None:
    """Raise :class:`Fail` when the call raised warnings (the contract: degenerate input never
    gives NaN, inf or a NumPy warning)."""
    n = warning_count(result)
    if n:
        raise Fail(f"{what}: the values are right but the call raised {n} warning(s) (e.g. a "
                   f"NumPy RuntimeWarning); degenerate input must give no warning (guard the "
                   f"division with np.divide(..., where=...) or np.errstate)")


def agree(a, b, tol: tuple[float, float], fraction: float = 1.0) -> bool:
    """Are ``a`` and ``b`` the same value: the same shape, numbers, and at least ``fraction``
    of the elements equal (integers exactly, floats to ``tol`` = (rtol, atol), NaN equal to
    NaN)? The diagnosis (``fraction`` below 1: a match may miss a few pixels) and the cause
    finder (every element) both ask this."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if a.size == 0:
        return True
    if a.dtype.kind not in "biuf" or b.dtype.kind not in "biuf":
        return False
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        with np.errstate(invalid="ignore", over="ignore"):
            same = np.isclose(a.astype(np.float64), b.astype(np.float64), rtol=tol[0],
                              atol=tol[1], equal_nan=True)
    else:
        same = a.astype(np.int64) == b.astype(np.int64)
    return float(np.mean(same)) >= fraction


def same_values(got: Sequence, want: Sequence, tol: tuple[float, float], fraction: float = 1.0,
                *, skip_other: bool = False) -> bool:
    """Do the returned values ``got`` agree (:func:`agree`) with ``want``, position by
    position, over the shorter of the two (which must not be empty)? ``skip_other``: a pair of
    the same shape where one is not numeric counts as agreeing (nothing to compare)."""
    n = min(len(got), len(want))
    if n == 0:
        return False
    for g, w in zip(got[:n], want[:n], strict=True):
        g, w = np.asarray(g), np.asarray(w)
        if skip_other and g.shape == w.shape and (
                g.dtype.kind not in "biuf" or w.dtype.kind not in "biuf"):
            continue
        if not agree(g, w, tol, fraction):
            return False
    return True
