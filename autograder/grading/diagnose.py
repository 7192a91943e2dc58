"""Name the mistake: when a check fails, compare the student's results with the catalogue.

For every function the failing check called whose results differ from the reference, the
grader evaluates that function's catalogued misconceptions (:mod:`autograder.checks.
misconceptions`, trusted code, in this process) on the very inputs the student's code was
given. A misconception *matches* when its outputs agree with the student's on every call (to
:func:`match_tolerance`) and differ from the reference's somewhere; where no single one
matches, pairs of two mistakes in the same function are tried.

A match is named only on evidence, never from a coincidence: some call must show it where
the student's output varies, the wrong version's output varies and differs from the
reference's, and, for every other catalogued mistake of the function, some such call where
the two wrong versions differ. An answer that does not vary (zeros, ones) or that hands an
input back is never named: on the spot-light scene several wrong versions give a constant 0 or
1, and a constant answer "matched" them. The checks of one run are diagnosed together
(:func:`diagnose_all`): a name must fit the student's results in every failing check that
calls the function, so the unit check and the render check of one function name the same
mistake or neither does.

Where nothing is named, the diagnosis says how the results differ in the vocabulary of
:mod:`autograder.judging.relations` (negated, unclamped where n·l < 0, ...) or, where nothing
simple fits, what differs, with the parameters named as the function names them. A function
whose results match the reference is never diagnosed, so correct code never is.
"""

from __future__ import annotations

import hashlib
import itertools
import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from autograder.checks.base import tolerance
from autograder.checks.misconceptions import CATALOGUE, Misconception
from autograder.checks.wrong import VARIANTS
from autograder.grading import rubric
from autograder.judging import relations, signatures, values
from autograder.judging.relations import Comparison, Relation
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
    #: the function the diagnosis is about (the first one whose results differ), e.g. "lambert"
    function: str | None = None
    #: how the student's results differ from the expected ones, in the relation vocabulary
    #: (:mod:`autograder.judging.relations`); its name is None where nothing simple fits
    relation: Relation | None = None
    #: the same kind of record for the named misconception (kind "misconception", name its
    #: id, where the wrong version differs from the reference, words its explanation), or None
    named: Relation | None = None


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
    return values.agree(a, b, tol, rubric.DIAGNOSIS_MATCH_FRACTION)


def _same(student: tuple, other: tuple, tol) -> bool:
    return values.same_values(student, other, tol, rubric.DIAGNOSIS_MATCH_FRACTION)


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


def wrong_version_outputs(function: str, flags, args, kwargs) -> tuple:
    """What ``function`` with the catalogued mistakes ``flags`` returns on these inputs."""
    with np.errstate(all="ignore"):
        return _as_tuple(VARIANTS[function](R, frozenset(flags), *args, **dict(kwargs)))


class _Outputs:
    """The reference's and the wrong versions' outputs by their inputs, kept for the class:
    they depend on a call's inputs alone, which the hidden checks draw once for every
    student, so the students who fail one check are compared with one computation of each
    wrong version (the rasterizer's are the costly ones). Least recently used entries go
    past :attr:`MAX_BYTES`; the arrays kept are read-only."""

    MAX_BYTES = 128 << 20

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.clear()

    def clear(self) -> None:
        """Forget every output (a fresh ``lightlab grade`` process starts so)."""
        with self._lock:
            self._kept: OrderedDict = OrderedDict()
            self._bytes = 0
            self.hits = self.misses = 0

    def get(self, key, compute) -> tuple:
        if key is None:
            return compute()
        with self._lock:
            found = self._kept.get(key)
            if found is not None:
                self._kept.move_to_end(key)
                self.hits += 1
                return found[0]
        out = tuple(a.view() for a in compute())  # flags of its own (an input may be one)
        for a in out:
            a.flags.writeable = False
        size = sum(a.nbytes for a in out)
        with self._lock:
            self.misses += 1
            if key not in self._kept and size <= self.MAX_BYTES // 8:
                self._kept[key] = (out, size)
                self._bytes += size
                while self._bytes > self.MAX_BYTES:
                    _, (_, gone) = self._kept.popitem(last=False)
                    self._bytes -= gone
        return out


def _inputs_key(x):
    """A hashable digest of a call's inputs (arrays by dtype, shape and bytes); None for
    anything else (such a call is computed each time)."""
    if isinstance(x, np.ndarray):
        if x.dtype.hasobject:
            return None
        return ("a", x.dtype.str, x.shape,
                hashlib.blake2b(np.ascontiguousarray(x).tobytes(), digest_size=16).digest())
    if x is None or isinstance(x, (bool, int, float, complex, str, bytes, np.generic)):
        return ("s", type(x).__name__, repr(x))
    if isinstance(x, (tuple, list)):
        parts = tuple(_inputs_key(v) for v in x)
        return None if None in parts else (type(x).__name__, parts)
    if isinstance(x, Mapping):
        parts = tuple((str(k), _inputs_key(v)) for k, v in sorted(x.items(), key=str))
        return None if any(p is None for _, p in parts) else ("m", parts)
    return None


OUTPUTS = _Outputs()


#: per thread, while :func:`diagnose_all` runs: id(call) -> (call, its inputs' key), so that a
#: call's inputs are digested once, not once for the reference and once per wrong version
_DIGESTS = threading.local()


def _call_key(function, flags, call):
    memo = getattr(_DIGESTS, "memo", None)
    found = memo.get(id(call)) if memo is not None else None
    if found is not None and found[0] is call:
        inputs = found[1]
    else:
        inputs = _inputs_key((tuple(call.args), dict(call.kwargs)))
        if memo is not None:
            memo[id(call)] = (call, inputs)  # the call kept: its id stays its own
    return None if inputs is None else (function, flags, inputs)


def _variant(function, flags, call):
    return OUTPUTS.get(_call_key(function, frozenset(flags), call),
                       lambda: wrong_version_outputs(function, flags, call.args, call.kwargs))


def _reference_outputs(function, call):
    return OUTPUTS.get(_call_key(function, None, call), lambda: _run(getattr(R, function), call))


def _group(pairs) -> tuple[list[_Calls], dict[str, str]]:
    """The calls per function that ran, and {function: error line} for functions with a call
    that crashed or timed out (nothing to compare: their calls are left out)."""
    groups: dict[str, _Calls] = {}
    broken: dict[str, str] = {}
    for call, result, case in pairs:
        f = getattr(call, "function", None)
        if f is None or not callable(getattr(R, f, None)):
            continue
        if result is None or not getattr(result, "ok", False):
            # a crash or a time-out: nothing to compare
            broken.setdefault(f, str(getattr(result, "error", None) or "not run"))
            continue
        try:
            ref = _reference_outputs(f, call)
        except Exception:  # noqa: BLE001 - inputs the reference refuses: not diagnosable
            broken.setdefault(f, "")
            continue
        g = groups.setdefault(f, _Calls(f, [], [], [], []))
        g.calls.append(call)
        g.students.append(tuple(np.asarray(v) for v in result.values))
        g.cases.append(case)
        g.refs.append(ref)
    return [g for f, g in groups.items() if f not in broken], broken


def _outputs(g: _Calls, flags) -> list[tuple] | None:
    """The wrong version's outputs on every call of ``g``; None where it cannot run on them."""
    out = []
    for call in g.calls:
        try:
            out.append(_variant(g.function, flags, call))
        except Exception:  # noqa: BLE001 - a wrong version that fails here cannot match
            return None
    return out


def _reproduces(g: _Calls, outs: list[tuple] | None) -> bool:
    """Do ``outs`` equal the student's results on every call and differ from the
    reference's on some call?"""
    if outs is None:
        return False
    differs = False
    for student, case, ref, out in zip(g.students, g.cases, g.refs, outs, strict=True):
        tol = match_tolerance(case)
        if not _same(student, out, tol):
            return False
        differs = differs or not _same(out, ref, tol)
    return differs


def _matches(g: _Calls, flags) -> bool | None:
    """Does the wrong version with ``flags`` reproduce the student on every call (and differ
    from the reference somewhere)? None where it cannot run on these inputs."""
    outs = _outputs(g, flags)
    return None if outs is None else _reproduces(g, outs)


def _varies(outs: tuple, tol) -> bool:
    """Does some returned array change with the input (not one value, or one vector,
    everywhere)?"""
    return any(not relations.is_constant(v, tol) for v in outs)


def _hands_back(g: _Calls) -> bool:
    """Does every call return (only) inputs of that call, unchanged (or broadcast to the
    result's shape)?"""
    return all(relations.is_input(v, getattr(call, "args", ()),
                                  dict(getattr(call, "kwargs", {})).values())
               for call, student in zip(g.calls, g.students, strict=True) for v in student)


#: A call on which the matched wrong version gives what this many others give too cannot
#: tell them apart: it is no evidence for any of them.
SEVERAL = 2


def _evidence(g: _Calls, outs: list[tuple], others: Sequence[list[tuple] | None]) -> bool:
    """Is a match shown by the calls, not by a coincidence? Some call must have a student
    output that varies, and a wrong-version output there that varies, differs from the
    reference's and from the outputs of all but at most SEVERAL - 1 other wrong versions."""
    for k, (st, case, ref, out) in enumerate(zip(g.students, g.cases, g.refs, outs,
                                                 strict=True)):
        tol = match_tolerance(case)
        if not (_varies(st, tol) and _varies(out, tol)) or _same(out, ref, tol):
            continue
        alike = sum(1 for other in others if other is not None and _same(out, other[k], tol))
        if alike < SEVERAL:
            return True
    return False


@dataclass
class _Candidates:
    """What the catalogue says about one function's results in one check."""

    #: flags -> the misconceptions, for every single (or, where no single fits, pair) whose
    #: outputs reproduce the student's on every call
    matching: dict
    #: the keys of ``matching`` shown by the calls (see _evidence)
    evidenced: set
    #: the ids matched, for Diagnosis.matched
    ids: tuple


def _candidates(g: _Calls) -> _Candidates:
    known = CATALOGUE.get(g.function, ())
    if _hands_back(g):
        return _Candidates({}, set(), ())
    single_outs = {m.flag: _outputs(g, {m.flag}) for m in known}
    matching = {frozenset({m.flag}): (m,) for m in known if _reproduces(g, single_outs[m.flag])}
    outs = {k: single_outs[next(iter(k))] for k in matching}
    if not matching:
        for a, b in itertools.combinations(known, 2):
            o = _outputs(g, {a.flag, b.flag})
            if _reproduces(g, o):
                matching[frozenset({a.flag, b.flag})] = (a, b)
                outs[frozenset({a.flag, b.flag})] = o
    evidenced = set()
    for key in matching:
        others = [single_outs[m.flag] for m in known if frozenset({m.flag}) != key]
        if _evidence(g, outs[key], others):
            evidenced.add(key)
    ids = tuple("+".join(m.id for m in ms) for ms in matching.values())
    return _Candidates(matching, evidenced, ids)


def _record(ms: Sequence[Misconception]) -> dict:
    if len(ms) == 1:
        return ms[0].record()
    return {"id": "+".join(m.id for m in ms), "title": " and ".join(m.title for m in ms),
            "explanation": " ".join(m.explanation for m in ms),
            "hint": " ".join(m.hint for m in ms), "parts": [m.record() for m in ms]}


def parameters(function: str, call) -> dict:
    """The inputs of ``call`` by the parameter names of ``function`` (``{"c8": ..., "k":
    2.0}``, defaults included), in the function's order."""
    return signatures.named(function, getattr(call, "args", ()), getattr(call, "kwargs", {}))


def _comparisons(g: _Calls, index: int, outs: list[tuple] | None = None) -> list[Comparison]:
    """Returned value ``index`` of every call: the student's (or ``outs``') against the
    reference's, with the inputs by name and the reference to recompute swaps."""
    fn = getattr(R, g.function)
    cs = []
    for k, (call, student, case, ref) in enumerate(zip(g.calls, g.students, g.cases, g.refs,
                                                       strict=True)):
        got = (outs[k] if outs is not None else student)
        if index >= len(got) or index >= len(ref):
            continue
        cs.append(Comparison(got[index], ref[index], parameters(g.function, call),
                             match_tolerance(case),
                             lambda fn=fn, **kw: fn(**kw),
                             getattr(case, "conditions", None)))
    return cs


def _which(g: _Calls) -> int:
    """The first returned value on which the student differs from the reference somewhere."""
    n = min(min(len(s) for s in g.students), min(len(r) for r in g.refs))
    for k in range(max(n, 1)):
        for s, r, case in zip(g.students, g.refs, g.cases, strict=True):
            if k < len(s) and k < len(r) and not _agree(s[k], r[k], match_tolerance(case)):
                return k
    return 0


def _region(g: _Calls) -> Relation | None:
    """``region`` for a function judged by properties (its cases mark the wrong elements,
    :attr:`~autograder.checks.base.Case.elements`), over the check's named conditions."""
    if not g.cases or not all(getattr(c, "elements", None) and getattr(c, "conditions", None)
                              for c in g.cases):
        return None
    wrong = []
    for case, student in zip(g.cases, g.students, strict=True):
        try:
            mask = case.elements(SimpleNamespace(ok=True, values=student))
        except Exception:  # noqa: BLE001 - a result the judge cannot read: no region
            return None
        if mask is None:
            return None
        wrong.append(np.asarray(mask, dtype=bool))
    return relations.region_of(wrong, [c.conditions for c in g.cases], what=g.function)


def relation_of(g: _Calls) -> Relation:
    """How the student's results of ``g`` differ from the reference's (see relations)."""
    region = _region(g)
    if region is not None:
        return region
    k = _which(g)
    n = len(g.refs[0]) if g.refs else 1
    what = g.function if n == 1 else f"value {k + 1} of the {n} that {g.function} returns"
    cs = _comparisons(g, k)
    if not cs:
        return Relation(None, None, f"{g.function} differs from the reference")
    return relations.describe_all(cs, what=what)


def _named_relation(g: _Calls, flags, ms) -> Relation:
    """The named misconception as a Relation record: where its wrong version differs."""
    outs = _outputs(g, flags)
    k = _which(g)
    cs = _comparisons(g, k, outs) if outs is not None else []
    where = relations.where_all(cs) if cs else None
    rec = _record(ms)
    return Relation(rec["id"], where, rec["explanation"], kind="misconception")


def _text(g: _Calls, name, cand: _Candidates, rel: Relation) -> str:
    if name is not None:
        ms = cand.matching[name] if name in cand.matching else None
        if ms and len(ms) == 1:
            return f"{ms[0].explanation} Hint: {ms[0].hint}"
        if ms:
            a, b = ms
            return (f"Two mistakes at once in {g.function}: {a.explanation} {b.explanation} "
                    f"Hints: {a.hint} {b.hint}")
    return rel.words


def _names(by_function: Mapping[str, list[_Candidates]]) -> dict[str, frozenset | None]:
    """function -> the flags named for it: the one candidate that fits every check where the
    function differs, where some check shows it; None where there is no such one."""
    names: dict[str, frozenset | None] = {}
    for f, cands in by_function.items():
        consistent = set(cands[0].matching)
        for c in cands[1:]:
            consistent &= set(c.matching)
        shown = set().union(*(c.evidenced for c in cands))
        names[f] = next(iter(consistent)) if len(consistent) == 1 and consistent <= shown \
            else None
    return names


def named_mistakes(by_check: Mapping[str, Sequence[tuple]]) -> dict[str, str | None]:
    """function -> the id of the misconception :func:`diagnose_all` names for it in these
    checks (``a+b`` for two at once), None where it names none; only functions whose results
    differ somewhere."""
    by_function: dict[str, list[_Candidates]] = {}
    for pairs in by_check.values():
        for g in _group(pairs)[0]:
            if not all(_same(st, r, match_tolerance(c))
                       for st, r, c in zip(g.students, g.refs, g.cases, strict=True)):
                by_function.setdefault(g.function, []).append(_candidates(g))
    out = {}
    for f, flags in _names(by_function).items():
        ms = [m for m in CATALOGUE.get(f, ()) if flags and m.flag in flags]
        out[f] = "+".join(m.id for m in ms) if flags else None
    return out


def diagnose_all(by_check: Mapping[str, Sequence[tuple]]) -> dict[str, Diagnosis | None]:
    """The diagnoses of a run's failing checks, from each check's ``(call, result, case or
    None)`` triples (every round of a chained check). A misconception is named in a check only
    where it fits the student's results in *every* check that calls the function and some
    check shows it (see the module docstring)."""
    _DIGESTS.memo = {}
    try:
        return _diagnose_all(by_check)
    finally:
        _DIGESTS.memo = None


def _diagnose_all(by_check):
    per_check: dict[str, tuple[list, dict]] = {}
    by_function: dict[str, list[_Candidates]] = {}
    for cid, pairs in by_check.items():
        groups, broken = _group(pairs)
        differing = []
        for g in groups:
            if all(_same(st, r, match_tolerance(c))
                   for st, r, c in zip(g.students, g.refs, g.cases, strict=True)):
                continue  # this function is right: never diagnosed
            cand = _candidates(g)
            by_function.setdefault(g.function, []).append(cand)
            differing.append((g, cand))
        per_check[cid] = (differing, broken)
    names = _names(by_function)
    out: dict[str, Diagnosis | None] = {}
    for cid, (differing, _broken) in per_check.items():
        if not differing:
            # only crashes or time-outs: the check's own message says what happened (the
            # relation is relations.crash)
            out[cid] = None
            continue
        texts, matched, first = [], [], None
        for g, cand in differing:
            name = names.get(g.function)
            rel = relation_of(g)
            texts.append(_text(g, name, cand, rel))
            matched.extend(cand.ids)
            if first is None or (first[1] is None and name is not None):
                first = (g, name, cand, rel)
        g, name, cand, rel = first
        if name is not None:
            ms = cand.matching[name]
            out[cid] = Diagnosis(_record(ms), " ".join(texts), tuple(matched), g.function, rel,
                                 _named_relation(g, name, ms))
        else:
            out[cid] = Diagnosis(None, " ".join(texts), tuple(matched), g.function, rel, None)
    return out


def diagnose(pairs: Sequence[tuple]) -> Diagnosis | None:
    """The diagnosis of one failing check from its ``(call, result, case or None)`` triples
    (every round of a chained check), on its own (see :func:`diagnose_all` for a run's
    checks together); None where no catalogued function differs or crashed."""
    return diagnose_all({"check": pairs})["check"]
