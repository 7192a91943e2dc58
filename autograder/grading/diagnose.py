"""Name the mistake: when a check fails, compare the student's results with the catalogue.

For every function the failing check called whose results differ from the reference, the
grader evaluates that function's catalogued misconceptions (:mod:`autograder.checks.
misconceptions`, trusted code, in this process) on the very inputs the student's code was
given. A misconception *matches* when its outputs agree with the student's on every call (to
:func:`match_tolerance`) and differ from the reference's somewhere. Exactly one match is named;
where no single one matches, pairs of two mistakes in the same function are tried and a pair
named the same way. Several matches, or none, name nothing: the diagnosis then says what
differs (which input, where, by how much) without guessing. A function whose results match
the reference is never diagnosed, so correct code never is.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from autograder.checks.base import difference_message, tolerance
from autograder.checks.misconceptions import CATALOGUE, Misconception
from autograder.checks.wrong import VARIANTS
from autograder.grading import rubric
from solutions import cel, color, diffuse, normals, pipeline, specular


def _reference_namespace() -> SimpleNamespace:
    ns = {}
    for module in (color, normals, diffuse, specular, cel, pipeline):
        for name in dir(module):
            obj = getattr(module, name)
            if not name.startswith("_") and callable(obj) and \
                    getattr(obj, "__module__", "") == module.__name__:
                ns[name] = obj
    return SimpleNamespace(**ns)


#: the reference functions the wrong versions build on
R = _reference_namespace()


@dataclass(frozen=True)
class Diagnosis:
    """What the grader can say about a failing check."""

    #: the results.json ``misconception`` object (id, title, explanation, hint; a pair also
    #: has ``parts``), or None where nothing matched clearly
    misconception: dict | None
    #: one paragraph for the student
    text: str
    #: every misconception id the evaluation matched (for tests and the class report)
    matched: tuple = field(default_factory=tuple)


def match_tolerance(case) -> tuple[float, float]:
    """(rtol, atol) for "the student's output equals this wrong version's": the case's
    grading tolerance, at least :data:`rubric.DIAGNOSIS_TOL`."""
    if case is None or not getattr(case, "compares", False):
        return rubric.DIAGNOSIS_TOL, rubric.DIAGNOSIS_TOL
    rt, at = tolerance(case.rtol, case.atol, single=True, condition=case.condition)
    return max(rt, rubric.DIAGNOSIS_TOL), max(at, rubric.DIAGNOSIS_TOL)


def _as_tuple(out) -> tuple:
    if isinstance(out, tuple):
        return tuple(np.asarray(x) for x in out)
    return (np.asarray(out),)


def _agree(a: np.ndarray, b: np.ndarray, tol) -> bool:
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
    return float(np.mean(same)) >= rubric.DIAGNOSIS_MATCH_FRACTION


def _same(student: tuple, other: tuple, tol) -> bool:
    n = min(len(student), len(other))
    return n > 0 and all(_agree(student[i], other[i], tol) for i in range(n))


@dataclass
class _Calls:
    function: str
    calls: list
    students: list
    cases: list
    refs: list


def _run(fn, call):
    with np.errstate(all="ignore"):
        return _as_tuple(fn(*call.args, **dict(call.kwargs)))


def _variant(function, flags, call):
    impl = VARIANTS[function]
    with np.errstate(all="ignore"):
        return _as_tuple(impl(R, frozenset(flags), *call.args, **dict(call.kwargs)))


def _group(pairs) -> list[_Calls]:
    groups: dict[str, _Calls] = {}
    broken = set()
    for call, result, case in pairs:
        f = getattr(call, "function", None)
        if f is None or f not in CATALOGUE:
            continue
        if result is None or not getattr(result, "ok", False):
            broken.add(f)  # a crash or a time-out: nothing to compare
            continue
        try:
            ref = _run(getattr(R, f), call)
        except Exception:  # noqa: BLE001 - inputs the reference refuses: not diagnosable
            broken.add(f)
            continue
        g = groups.setdefault(f, _Calls(f, [], [], [], []))
        g.calls.append(call)
        g.students.append(tuple(np.asarray(v) for v in result.values))
        g.cases.append(case)
        g.refs.append(ref)
    return [g for f, g in groups.items() if f not in broken]


def _matches(g: _Calls, flags) -> bool | None:
    """Does the wrong version with ``flags`` reproduce the student on every call (and differ
    from the reference somewhere)? None where it cannot run on these inputs."""
    differs = False
    for call, student, case, ref in zip(g.calls, g.students, g.cases, g.refs, strict=True):
        tol = match_tolerance(case)
        try:
            out = _variant(g.function, flags, call)
        except Exception:  # noqa: BLE001 - a wrong version that fails here cannot match
            return None
        if not _same(student, out, tol):
            return False
        differs = differs or not _same(out, ref, tol)
    return differs


def _record(ms: Sequence[Misconception]) -> dict:
    if len(ms) == 1:
        return ms[0].record()
    return {"id": "+".join(m.id for m in ms), "title": " and ".join(m.title for m in ms),
            "explanation": " ".join(m.explanation for m in ms),
            "hint": " ".join(m.hint for m in ms), "parts": [m.record() for m in ms]}


def _describe(g: _Calls) -> str:
    """What differs from the reference, without guessing why."""
    for call, student, case, ref in zip(g.calls, g.students, g.cases, g.refs, strict=True):
        tol = match_tolerance(case)
        for k in range(min(len(student), len(ref))):
            s, r = student[k], ref[k]
            if _agree(s, r, tol):
                continue
            label = case.label if case is not None else f"{g.function} on a buffer"
            if s.shape != r.shape:
                return f"{label}: expected shape {r.shape}, got {s.shape}"
            if s.dtype.kind not in "biuf":
                return f"{label}: the result is not numeric"
            with np.errstate(invalid="ignore"):
                bad = ~np.isclose(s.astype(np.float64), r.astype(np.float64), rtol=tol[0],
                                  atol=tol[1], equal_nan=True)
            what = label if len(ref) == 1 else f"{label} (returned value {k + 1})"
            return difference_message(what, s, r, bad, getattr(call, "args", ()))
    return f"{g.function} differs from the reference"


def diagnose_function(g: _Calls) -> tuple[dict | None, str, tuple]:
    known = CATALOGUE[g.function]
    singles = [m for m in known if _matches(g, {m.flag})]
    if len(singles) == 1:
        m = singles[0]
        return m.record(), f"{m.explanation} Hint: {m.hint}", (m.id,)
    if not singles:
        pairs = [(a, b) for a, b in itertools.combinations(known, 2)
                 if _matches(g, {a.flag, b.flag})]
        if len(pairs) == 1:
            a, b = pairs[0]
            rec = _record([a, b])
            return rec, (f"Two mistakes at once in {g.function}: {a.explanation} "
                         f"{b.explanation} Hints: {a.hint} {b.hint}"), (a.id, b.id)
        matched = tuple(f"{a.id}+{b.id}" for a, b in pairs)
    else:
        matched = tuple(m.id for m in singles)
    why = ("several known mistakes fit equally" if matched else
           f"none of the {len(known)} known mistakes in {g.function} matches")
    return None, f"{g.function} ({why}): {_describe(g)}", matched


def diagnose(pairs: Sequence[tuple]) -> Diagnosis | None:
    """The diagnosis of a failing check from its ``(call, result, case or None)`` triples
    (every round of a chained check); None where no catalogued function differs."""
    named, texts, matched = [], [], []
    for g in _group(pairs):
        if all(_same(s, r, match_tolerance(c))
               for s, r, c in zip(g.students, g.refs, g.cases, strict=True)):
            continue  # this function is right: never diagnosed
        record, text, ids = diagnose_function(g)
        texts.append(text)
        matched.extend(ids)
        if record is not None:
            named.append(record)
    if not texts:
        return None
    return Diagnosis(named[0] if named else None, " ".join(texts), tuple(matched))
