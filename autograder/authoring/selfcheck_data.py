"""The data of the students' stand-alone ``selfcheck.py``: the public unit checks as plain data.

``lightlab check`` runs the public checks, but it builds them with the reference in
``solutions/``, so it cannot be handed out. At release time this module evaluates the public
checks once, here, and writes what a case needs into two files of the bundle:

* ``selfcheck_cases.json``: per case its check, label, function, how its arguments are made
  (array keys or plain JSON values), which returned value is compared, the dtype kind, the
  tolerances (already resolved to numbers for float64 and for float32 results, exactly as
  :func:`autograder.checks.base.expect_array` picks them) and whether the call must raise no
  warning; plus the public checks that are left out and why;
* ``selfcheck_data.npz``: the input and expected arrays, ``.npy`` members of a deterministic zip
  (fixed timestamps, so a release is reproducible byte for byte), loadable with
  ``np.load(..., allow_pickle=False)``.

Only reference *outputs* for the public inputs are shipped, never reference code, and the
random inputs are the pack's own draw (:data:`~autograder.checks.base.SELFCHECK`), not the
grader's: a submission that looks its answers up in the pack earns nothing, since every main
(principal) case the grader sends is absent from it. A case is
taken over when it is a comparing :class:`~autograder.checks.base.Case` (no property judge):
its call, expected value and options are read from the case's fields, and its tolerances from
:func:`~autograder.checks.base.tolerance`, so they are the grader's own; checks judged by other
means (render-and-compare, chained image checks, property judges such as the outward
orientation) are listed as left out, and the student script says so.

The student script itself is :mod:`autograder.authoring.selfcheck_script` (standard library and
NumPy only); :func:`pack_files` returns it under the name ``selfcheck.py``. """

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from autograder.checks.base import GRADE, SELFCHECK, tolerance
from autograder.fileio import deterministic_zip

#: Bumped when the JSON layout changes; the student script refuses a format it does not know.
FORMAT = 1
CASES_NAME = "selfcheck_cases.json"
DATA_NAME = "selfcheck_data.npz"
SCRIPT_NAME = "selfcheck.py"
SCRIPT_SOURCE = Path(__file__).with_name("selfcheck_script.py")


class PackError(ValueError):
    """A public check could not be turned into data (a grader change the pack must follow)."""


def _tolerances(case) -> dict:
    """The four tolerances the grader's comparison uses (float64 result, float32 result)."""

    rtol64, atol64 = tolerance(case.rtol, case.atol, single=False, condition=case.condition)
    rtol32, atol32 = tolerance(case.rtol, case.atol, single=True, condition=case.condition)
    return {"rtol64": rtol64, "atol64": atol64, "rtol32": rtol32, "atol32": atol32}


def _encode_argument(value, key: str, arrays: dict) -> dict:
    """An argument as JSON, its array (if any) stored under ``key`` (the sandbox's own rules:
    tuples and lists of numbers travel as arrays, floats keep every bit as hex)."""
    if isinstance(value, np.generic):
        value = np.asarray(value)
    if isinstance(value, (tuple, list)):
        value = np.asarray(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise PackError(f"{key}: expected a numeric array argument, got dtype {value.dtype}")
        arrays[key] = value
        return {"array": key}
    if value is None or isinstance(value, (bool, int, str)):
        return {"value": value}
    if isinstance(value, float):
        return {"float": value.hex()}
    raise PackError(f"{key}: cannot store an argument of type {type(value).__name__}")


def _case_entry(check, number: int, case, arrays: dict) -> dict | None:
    """The JSON of one case (its arrays added to ``arrays``), or None where it is not a plain
    comparison."""
    if not case.compares or case.expected is None:
        return None
    call = case.call
    prefix = f"{check.section}.{check.name}.{number}"
    expected = np.asarray(case.expected)
    if expected.dtype.kind not in "biuf":
        raise PackError(f"{prefix}: expected value of dtype {expected.dtype}")
    arrays[f"{prefix}.expected"] = expected
    return {
        "id": prefix,
        "section": check.section,
        "check": check.name,
        "title": check.title,
        "label": case.label,
        "function": call.function,
        "args": [_encode_argument(v, f"{prefix}.arg{i}", arrays)
                 for i, v in enumerate(call.args)],
        "kwargs": {str(k): _encode_argument(v, f"{prefix}.kw.{k}", arrays)
                   for k, v in call.kwargs.items()},
        "expected": f"{prefix}.expected",
        "index": int(case.index),
        "kind": case.kind,
        "dtype64": bool(case.dtype64),
        **_tolerances(case),
        "no_warning": bool(case.no_warning),
    }


def _same_value(a, b) -> bool:
    if isinstance(a, (np.ndarray, np.generic, tuple, list)) or isinstance(
            b, (np.ndarray, np.generic, tuple, list)):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and bool(np.array_equal(a, b))
    return type(a) is type(b) and a == b


def same_inputs(one, other) -> bool:
    """Whether two calls send the same function the same arguments (bit for bit)."""
    return (one.function == other.function and len(one.args) == len(other.args)
            and all(_same_value(a, b) for a, b in zip(one.args, other.args, strict=True))
            and one.kwargs.keys() == other.kwargs.keys()
            and all(_same_value(one.kwargs[k], other.kwargs[k]) for k in one.kwargs))


def build_pack(checks=None) -> tuple[dict, dict[str, np.ndarray]]:
    """(cases JSON, arrays) of ``checks`` (default: every public check)."""
    if checks is None:
        from autograder.checks import public_checks

        checks = public_checks()
    arrays: dict[str, np.ndarray] = {}
    cases, skipped = [], []
    for check in checks:
        plan_cases = check.plan(SELFCHECK).cases
        if not plan_cases:
            skipped.append({"section": check.section, "check": check.name, "title": check.title,
                            "reason": "compares whole renders, which only the grader "
                                      "makes"})
            continue
        left_out = 0
        graded = check.plan(GRADE).cases
        for number, case in enumerate(plan_cases):
            if case.principal and same_inputs(case.call, graded[number].call):
                # a fixed input the grader sends too (the chapter's example): replaying the
                # pack must not pass a main case, on which a function's other cases depend
                left_out += 1
                continue
            entry = _case_entry(check, number, case, arrays)
            if entry is None:
                left_out += 1
            else:
                cases.append(entry)
        if left_out:
            skipped.append({"section": check.section, "check": check.name,
                            "title": check.title,
                            "reason": f"{left_out} of {len(plan_cases)} cases are judged by "
                                      f"properties only the grader tests, or are main "
                                      f"cases on inputs the grader sends"})
    return {"format": FORMAT, "cases": cases, "skipped": skipped}, arrays


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """A deterministic ``.npz``: one ``NAME.npy`` member per array, written without pickles."""

    members = []
    for name, array in sorted(arrays.items()):
        buf = io.BytesIO()
        np.lib.format.write_array(buf, np.array(array, order="C"), allow_pickle=False)
        members.append((f"{name}.npy", buf.getvalue()))
    return deterministic_zip(members)


def pack_files(checks=None) -> list[tuple[str, bytes]]:
    """The self-check's bundle files: (name, bytes) of the script, the cases and the data."""
    spec, arrays = build_pack(checks)
    text = json.dumps(spec, indent=1, sort_keys=True, allow_nan=False) + "\n"
    return [(SCRIPT_NAME, SCRIPT_SOURCE.read_bytes()),
            (CASES_NAME, text.encode("utf-8")),
            (DATA_NAME, npz_bytes(arrays))]
