"""The cause of a failing check: which function the student must fix first.

A check of function F judges F. Where F calls another graded function G (of its own module,
or of another section's module the student imports), a mistake in G can make F's results
wrong although F itself is right. So a failing check is run a second time with *stand-ins*
(:mod:`autograder.sandbox.standin`): every graded function F's reference is built from
(:data:`autograder.judging.callgraph.REFERENCE_CALLS`, read from ``solutions/``), other than
F (for a unit check) or the section's own functions (for a render or chained check, which
judges its section's functions together), answers with the reference's outputs for the
arguments the student's code passes.
Never a function that could compute F itself. The better of the two scores
counts: a mistake costs its points in the checks of the function that makes it, once.

The cause recorded for a failing check (``results.json``: ``extra_data.cause``) is then:

* G, when F passes with correct stand-ins (F is right; G's mistake made it fail), followed
  down the chain (G's own cause, when G is right once *its* callees are);
* otherwise the first function of the check whose results are wrong (F itself).

Only functions the student's sources mention are stood in (a module that calls none is not
run again), and only outputs for arguments the student's code produced enter a sandbox.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from autograder import MODULES
from autograder.checks.base import Fail, fmt
from autograder.judging import tolerances, values
from autograder.judging.callgraph import (
    CONTRACT,
    ORDER,
    PROPERTY_JUDGED,
    REFERENCE_CALLS,
    first,
    reference,
)
from autograder.sandbox.limits import Call, CallResult
from autograder.sandbox.standin import Answer, Request, StandInCall, numeric, request_of

#: Most stand-in answers one call may ask for (each costs one more try of the call).
MAX_ANSWERS = 8
#: Largest arguments (bytes, all together) the grader answers a stand-in request for.
MAX_REQUEST_BYTES = 8 << 20
#: Most elements the arguments of a stand-in request may broadcast to: the reference runs in
#: the grader's own process, so a request's cost is bounded before it runs (a (N, 1, 3) and a
#: (1, M, 3) argument are small but broadcast to N * M vectors).
MAX_REQUEST_ELEMENTS = 1 << 22


def _unit(check) -> bool:
    return bool(check.plan().cases)


def stand_in_names(check, function: str | None, mentioned) -> tuple[str, ...]:
    """The functions stood in for ``check``'s call of ``function`` (None: any of its calls)."""
    if function is None:
        return tuple(sorted({n for call in check.calls
                             for n in stand_in_names(check, call.function, mentioned)}))
    return _names_for(check.section, function, _unit(check), mentioned)


def _names_for(section: str, function: str, unit: bool, mentioned) -> tuple[str, ...]:
    used, reach = mentioned.get(section, (frozenset(), frozenset()))
    built_from = REFERENCE_CALLS.get(f"{section}.{function}", frozenset())
    out = []
    for m in MODULES:
        if m not in reach:
            continue
        for g in CONTRACT[m]:
            if g not in used or f"{m}.{g}" not in built_from:
                continue
            if m == section and (not unit or g == function):
                continue
            out.append(f"{m}.{g}")
    return tuple(out)


def stand_in_call(check, call, mentioned):
    names = stand_in_names(check, call.function, mentioned)
    if not names:
        return call
    return StandInCall(call.function, call.args, dict(call.kwargs), call.max_reply_bytes, names)


@dataclass(frozen=True)
class StoodIn(CallResult):
    """A call's result, and the stand-ins that answered during it."""

    stood_in: tuple = ()
    #: the (Request, Answer) pairs the stand-ins asked and got, in order
    asked: tuple = ()


def answer(request) -> Answer:
    """The reference's outputs for a stand-in request (or the error it raises)."""
    fn = reference(request.name)
    if fn is None:
        return Answer(request.key, error=f"{request.name} is not a graded function")
    size = sum(np.asarray(a).nbytes for a in (*request.args, *request.kwargs.values()))
    if size > MAX_REQUEST_BYTES:
        return Answer(request.key, error=f"{request.name} was given {size} bytes of arguments; "
                                         f"a stand-in answers at most {MAX_REQUEST_BYTES}")
    arrays = [np.asarray(a) for a in (*request.args, *request.kwargs.values())]
    try:
        spread = int(np.prod(np.broadcast_shapes(*(a.shape for a in arrays)), dtype=np.int64))
    except ValueError:  # shapes that do not broadcast: the largest one bounds the work
        spread = max((a.size for a in arrays), default=0)
    if spread > MAX_REQUEST_ELEMENTS or any(a.ndim > 8 for a in arrays):
        return Answer(request.key, error=f"{request.name}'s arguments broadcast to {spread} "
                                         f"elements; a stand-in answers at most "
                                         f"{MAX_REQUEST_ELEMENTS}")
    try:
        with np.errstate(all="ignore"):
            out = fn(*request.args, **request.kwargs)
        got = tuple(numeric(v) for v in (out if isinstance(out, tuple) else (out,)))
    except Exception as exc:  # noqa: BLE001 - what the correct function says to this input
        text = " ".join(str(exc).split())[:300]
        return Answer(request.key, error=f"{type(exc).__name__}: {text}")
    return Answer(request.key, got, isinstance(out, tuple))


def resolve(send: Callable, calls: Sequence, over_budget: Callable[[], bool]):
    """Run ``calls`` (``send(calls) -> RunResult``), answering their stand-ins' questions as
    they are asked, in the same worker (:mod:`autograder.sandbox.standin`): at most
    :data:`MAX_ANSWERS` per call, none once ``over_budget()``, none for a function the call
    does not stand in. Returns ``(import_error, results)``, each result a :class:`StoodIn`."""
    calls = list(calls)
    used: list[set] = [set() for _ in calls]
    asked: list[list] = [[] for _ in calls]
    refused: list[str | None] = [None] * len(calls)

    def answerer(i: int) -> Callable:
        def ask(q: Request) -> Answer | None:
            if q.name not in calls[i].names:  # forged: nothing is answered for it
                refused[i] = (f"asked for a stand-in of {q.name[:80]}, which this call does "
                              f"not stand in")
                return None
            if len(asked[i]) >= MAX_ANSWERS or over_budget():
                refused[i] = (f"{q.name} was called with more different arguments than a "
                              f"stand-in answers")
                return None
            a = answer(q)
            used[i].add(q.name)
            asked[i].append((q, a))
            return a
        return ask

    sent = [replace(c, answerer=answerer(i)) if isinstance(c, StandInCall) else c
            for i, c in enumerate(calls)]
    rr = send(sent)
    if rr.import_error:
        return rr.import_error, []
    out = []
    got = list(rr.calls)
    for i in range(len(calls)):
        r = got[i] if i < len(got) else None
        if r is None:
            r = CallResult(False, (), "not run: the module's time budget ran out", False, 0.0)
        elif isinstance(calls[i], StandInCall) and request_of(r) is not None:
            r = CallResult(False, (), refused[i] or "a stand-in's question was not answered",
                           False, r.seconds)
        out.append(StoodIn(r.ok, tuple(r.values), r.error, r.timed_out, r.seconds,
                           getattr(r, "warnings", 0), getattr(r, "cpu_seconds", 0.0),
                           tuple(sorted(used[i])), tuple(asked[i])))
    return None, out


#: Most arguments per callee a probe tries, and how deep it follows callees' callees.
PROBE_CALLS, PROBE_DEPTH = 3, 4


#: "the same value" for finding a cause: the diagnosis' tolerance, on every element
_TOL = (tolerances.DIAGNOSIS_TOL, tolerances.DIAGNOSIS_TOL)


def _agrees(result, a: Answer) -> bool:
    """Did a call give what the stand-in's answer says (both failed, or the same values)?"""
    if result is None or not getattr(result, "ok", False) or a.error is not None:
        return result is not None and not getattr(result, "ok", False) and a.error is not None
    return len(result.values) >= len(a.values) and values.same_values(
        result.values, a.values, _TOL)


def probe_own(send: Callable, name: str, triples, mentioned, over_budget, words=None):
    """:func:`probe` for a check's own function ``name`` on the inputs the check sent it
    (the correct outputs computed here): the functions to blame for its results."""
    asked = own_requests(name, triples)
    return probe(send, asked, mentioned, over_budget, words=words) if asked else ()


def own_requests(name: str, triples) -> list:
    """What :func:`probe_own` probes: ``(Request, Answer)`` of the check's first calls of its
    own function ``name`` (the correct outputs computed here)."""
    function = name.rpartition(".")[2]
    asked = []
    for call, _result, _case in triples:
        if call.function != function or len(asked) >= PROBE_CALLS:
            continue
        q = Request(name, "", tuple(call.args), dict(call.kwargs))
        asked.append((q, answer(q)))
    return asked


def _difference(function: str, results, pairs) -> str:
    """``srgb_to_linear(0.0471) gave 0.00119; the correct value is 0.00364``: the first
    argument on which the student's function and the correct one differ."""
    for r, (q, a) in zip(results, pairs, strict=False):
        if _agrees(r, a):
            continue
        shown = ", ".join(fmt(x, limit=3) for x in q.args)
        if not getattr(r, "ok", False):
            err = (getattr(r, "error", "") or "failed").strip().splitlines()
            return f"{function}({shown}) failed: {err[-1][:200] if err else 'failed'}"
        got = fmt(r.values[0], limit=3) if r.values else "nothing"
        return f"{function}({shown}) gave {got}; the correct value is {fmt(a.values[0], limit=3)}"
    return ""


def probe(send: Callable, asked: Sequence, mentioned, over_budget: Callable[[], bool],
          depth: int = 0, words: dict | None = None) -> tuple[str, ...]:
    """The functions to blame among stood-in callees: each callee (``asked``: the requests
    its stand-in answered, with the answers) is called in the student's module on the very
    arguments the student's code passed it. One that agrees with the answer is right there;
    one that differs is tried again with its own callees stood in: if it then agrees, the
    blame goes down to those (recursively), else it is the callee's own. Both tries of a
    callee are one module run, the plain calls first, where it has callees to stand in.
    ``send(module, calls) -> RunResult``. :func:`probe_all` probes for several checks at
    once."""
    return probe_all(send, [(asked, words)], mentioned, over_budget, depth)[0]


def probe_all(send: Callable, jobs: Sequence, mentioned, over_budget: Callable[[], bool],
              depth: int = 0) -> list[tuple[str, ...]]:
    """:func:`probe` for each ``(asked, words)`` of ``jobs`` (``words``: a dict it fills, or
    None), its answers in order. The probes go on level by level, all of them together, and
    each level's calls of one module are one module run, whichever callee or job they are
    for: a run costs more than its calls (gamma_shortcuts' two render checks: 4 runs
    together, 6 probed one after the other). Every job reads its results in the order a
    probe of its own would take them, so it finds what it would alone."""
    steps = [_probe_steps(asked, mentioned, over_budget, depth, {} if w is None else w)
             for asked, w in jobs]
    roots: list = [()] * len(steps)
    wanted: dict[int, list] = {}
    for k, step in enumerate(steps):
        try:
            wanted[k] = next(step)
        except StopIteration as done:
            roots[k] = done.value
    while wanted:
        got = _send_merged(send, wanted, over_budget)
        for k in list(wanted):
            try:
                wanted[k] = steps[k].send(got[k])
            except StopIteration as done:
                roots[k] = done.value
                del wanted[k]
    return roots


def _send_merged(send: Callable, wanted: dict, over_budget) -> dict:
    """Answer every job's requests of this level, ``{job: [(module, calls, stand_ins)]}``:
    one module run per module and kind (plain calls, or calls with stand-ins answered as
    they ask, :func:`resolve`), split back into ``{job: [(import_error, results)]}``."""
    groups: dict[tuple, list] = {}
    for k, requests in wanted.items():
        for i, (module, calls, stand_ins) in enumerate(requests):
            groups.setdefault((module, stand_ins), []).append((k, i, calls))
    got = {k: [None] * len(requests) for k, requests in wanted.items()}
    for (module, stand_ins), items in groups.items():
        merged = [c for _, _, calls in items for c in calls]
        if stand_ins:
            err, out = resolve(lambda cs, module=module: send(module, cs), merged, over_budget)
        else:
            rr = send(module, merged)
            err, out = rr.import_error, list(rr.calls)
        at = 0
        for k, i, calls in items:
            got[k][i] = (err, out[at:at + len(calls)])
            at += len(calls)
    return got


def _probe_steps(asked: Sequence, mentioned, over_budget: Callable[[], bool], depth: int,
                 words: dict):
    """:func:`probe` as a generator: it yields one level's requests, ``[(module, calls,
    stand_ins)]``, is sent their ``[(import_error, results)]``, and returns the roots. A
    callee's deeper level is asked for where a probe of its own would recurse, so the roots
    and ``words`` come out in the same order."""
    by_name: dict[str, list] = {}
    for q, a in asked:
        by_name.setdefault(q.name, [])
        if len(by_name[q.name]) < PROBE_CALLS and a.error is None:
            by_name[q.name].append((q, a))
    todo, requests = [], []
    for name in sorted(by_name, key=lambda n: ORDER.get(n, len(ORDER))):
        pairs = by_name[name]
        module, _, function = name.rpartition(".")
        if not pairs or over_budget() or module not in mentioned or \
                function in PROPERTY_JUDGED:
            continue
        plain = [Call(function, q.args, q.kwargs) for q, _ in pairs]
        names = _names_for(module, function, True, mentioned)
        deeper_too = bool(names) and depth < PROBE_DEPTH
        # where the callee could be tried again with its own callees stood in, both tries go
        # in one module run (the plain calls first): a probe is asked where something is
        # wrong, so the second try is the usual case, and a module run costs more than calls
        if deeper_too:
            calls = [*plain, *(StandInCall(c.function, c.args, c.kwargs, None, names)
                               for c in plain)]
        else:
            calls = plain
        todo.append((name, pairs, function, deeper_too))
        requests.append((module, tuple(calls), deeper_too))
    answers = (yield requests) if requests else []
    roots = []
    for (name, pairs, function, deeper_too), (err, out) in zip(todo, answers, strict=True):
        got, again = (out[:len(pairs)], out[len(pairs):]) if deeper_too else (out, [])
        if err:
            roots.append(name)
            continue
        if all(_agrees(r, a) for r, (_, a) in zip(got, pairs, strict=False)) and \
                len(got) == len(pairs):
            continue
        words.setdefault(name, _difference(function, got, pairs))
        if not deeper_too:
            roots.append(name)
            continue
        if not all(_agrees(r, a) for r, (_, a) in zip(again, pairs, strict=True)):
            roots.append(name)
            continue
        deeper = yield from _probe_steps([p for r in again for p in r.asked], mentioned,
                                         over_budget, depth + 1, words)
        roots.extend(deeper or (name,))
    return tuple(dict.fromkeys(roots))


def _differs(section: str, call, result) -> bool:
    """Whether a case-less call (render, chained) gave other values than the reference on the
    same inputs (at the diagnosis tolerance); a failed call differs."""
    if result is None or not getattr(result, "ok", False):
        return True
    if call.function in PROPERTY_JUDGED:
        return False
    fn = reference(f"{section}.{call.function}")
    if fn is None:
        return False
    try:
        with np.errstate(all="ignore"):
            ref = fn(*call.args, **dict(call.kwargs))
    except Exception:  # noqa: BLE001 - inputs the reference refuses: not this function's fault
        return False
    refs = ref if isinstance(ref, tuple) else (ref,)
    return not values.same_values(result.values, refs, _TOL, skip_other=True)


def failing_function(check, triples, known_wrong=frozenset()) -> str:
    """``module.function`` of the first call of ``check`` whose result is wrong. For a check
    without cases (a render or chained check, whose calls are judged together) a differing
    function that fails its own unit check (``known_wrong``) comes first: a function judged by
    properties (``rasterize``) may differ from the reference and still be right."""
    differing = []
    for call, result, case in triples:
        name = f"{check.section}.{call.function}"
        if case is not None:
            try:
                case.run(result)
            except Fail:
                return name
            except Exception:  # noqa: BLE001 - a value the judge cannot digest is wrong
                return name
        elif name not in differing and _differs(check.section, call, result):
            differing.append(name)
    known = [n for n in differing if n in known_wrong]
    if known or differing:
        return (known or differing)[0]
    # nothing compared differs (a render of a property-judged function): a function of the
    # section that fails its own unit check, in the root-cause order
    section = [n for n in known_wrong if n.partition(".")[0] == check.section]
    if section:
        return first(section)
    # else the first function it called that could not be compared (the others agree)
    unjudged = [f"{check.section}.{call.function}" for call, _, case in triples
                if case is None and call.function in PROPERTY_JUDGED]
    return unjudged[0] if unjudged else primary_function(check)


def primary_function(check) -> str:
    """The function a check is about when no call says otherwise: its first call's."""
    try:
        calls = check.calls
    except Exception:  # noqa: BLE001 - a check that cannot be built names its own name
        calls = ()
    function = calls[0].function if calls else check.name
    return f"{check.section}.{function}"


def with_causes(results: tuple, unit_checks=frozenset()) -> tuple:
    """``results`` with a ``cause`` for every check whose own run failed (see the module
    docstring); a check that earns its points only with stand-ins has one too.

    ``unit_checks``: the ids of the unit checks (cases on chosen inputs). A function G is
    *right through its callees* when some check of G passes only with stand-ins and no unit
    check of G fails with them; a check whose cause is G then names G's cause instead."""
    holders: dict[str, list] = {}
    for r in results:
        if r.failing:
            holders.setdefault(r.failing, []).append(r)
    direct: dict[str, list[str]] = {}  # check id -> the functions it blames, in order
    for r in results:
        if not r.failing:
            continue
        if r.rescued or r.culprits:
            wrong = list(r.culprits) or [n for n in r.stood_in if n in holders]
            direct[r.id] = sorted(wrong or r.stood_in, key=lambda n: ORDER.get(n, len(ORDER)))
        else:
            direct[r.id] = [r.failing]

    def roots(fn, exclude, seen):
        """The functions to blame for ``fn``: itself, or, where it is right through its
        callees (some check of it passes only with stand-ins and no unit check of it fails
        with them), the roots of the callees those checks blame; never a function in
        ``exclude`` (correct stand-ins where the check still failed)."""
        hs = holders.get(fn, [])
        nxt = [n for o in hs if o.rescued for n in direct[o.id]
               if n != fn and n not in exclude and n not in seen]
        if not nxt or any(not o.rescued and o.id in unit_checks for o in hs):
            return {fn}
        out = set()
        for n in nxt:
            out |= roots(n, exclude, seen | {fn})
        return out

    out = []
    for r in results:
        if r.id not in direct:
            out.append(r)
            continue
        exclude = set() if r.rescued else set(r.stood_in) | set(getattr(r, "tried", ()))
        found = set()
        for n in direct[r.id]:
            found |= roots(n, exclude, frozenset())
        fn = first(found)
        charged = [o for o in holders.get(fn, []) if not o.rescued]
        # the relation of the check where the cause is charged (this one, for its own fault)
        source = r if fn == r.failing else (charged[0] if charged else None)
        rel = (getattr(source, "relation", None) or {}) if source is not None else {}
        out.append(replace(r, cause={"function": fn, "relation": rel.get("name"),
                                     "where": rel.get("where")},
                           cause_check=charged[0].id if charged and fn != r.failing else None))
    return tuple(out)
