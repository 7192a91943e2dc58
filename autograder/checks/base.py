"""The check model: small declarative objects, and the helpers that judge returned arrays.

A :class:`Check` names its section (= the student's module), its points (from
:mod:`autograder.judging.scoring`), whether it is public (``lightlab check`` runs it) and a
*build* function. Building (once, lazily, in the grader process) generates the inputs from the
rubric's seed (:data:`autograder.judging.scoring.SEED`), computes the expected values with the
reference in ``solutions/`` and returns a :class:`Plan`: the :class:`~autograder.sandbox.Call`
objects to send to the student's worker and the ``evaluate`` function that turns the returned
:class:`~autograder.sandbox.CallResult` objects into an :class:`Outcome` ``(fraction,
message)``. Expected values never leave this process.

A chained check (the 7.6 end-to-end image feeds the student's matrices into the student's
``project``, its pixels into ``rasterize`` ...) returns :class:`More` from ``evaluate``: more
calls to send, and the function that evaluates their results.
"""

from __future__ import annotations

import contextvars
import threading
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from autograder.judging import scoring, signatures
from autograder.judging.values import (  # noqa: F401 - the value judges, re-exported
    Fail,
    difference_message,
    digits_to_tell,
    expect_array,
    expect_no_warning,
    fmt,
    input_at,
    tolerance,
    value,
    warning_count,
)

#: The grader's inputs, and the self-check pack's (:meth:`Check.plan`).
GRADE, SELFCHECK = "grade", "selfcheck"
DRAWS = (GRADE, SELFCHECK)
#: The extra seed word of the self-check's stream (the grader's stream has none).
SELFCHECK_STREAM = 0x5E1FC
_DRAW: contextvars.ContextVar[str] = contextvars.ContextVar("lightlab_draw", default=GRADE)


@dataclass(frozen=True)
class Outcome:
    """How a check went: the share of its points earned and why."""

    #: fraction of the check's points earned, in [0, 1]
    fraction: float
    #: plain-language explanation for the student (expected vs got)
    message: str
    #: images for the report: name -> srgb8 (H, W, 3) uint8 ("reference", "student", "difference")
    images: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class More:
    """A chained check's next step: send ``calls``, then ``evaluate`` their results."""

    calls: tuple
    evaluate: Callable[[Sequence], "Outcome | More"]


@dataclass(frozen=True)
class Plan:
    """The calls a check sends and how it judges their results."""

    calls: tuple
    evaluate: Callable[[Sequence], "Outcome | More"]
    #: the cases behind ``calls``, one per call, where the plan is made of cases (cases_plan);
    #: empty for render and chained plans
    cases: tuple = ()


class Check:
    """One graded check (see the module docstring)."""

    def __init__(self, section: str, name: str, title: str, build: Callable[[], Plan], *,
                 public: bool = False, worker: str = "main", call_timeout_s: float | None = None):
        self.section = section
        self.name = name
        self.title = title
        self.public = public
        #: checks of one section with the same ``worker`` (and call budget) share one sandbox
        #: worker per round; a check whose inputs are another check's expected values gets its
        #: own, so a submission cannot remember one call's input to answer another's
        self.worker = worker
        #: the per-call wall-clock budget (seconds) of this check's calls; None: the run's limit
        self.call_timeout_s = call_timeout_s
        self.points = scoring.points(section, name)
        self._build = build
        self._plans: dict[str, Plan] = {}
        self._lock = threading.Lock()

    @property
    def id(self) -> str:
        return f"{self.section}.{self.name}"

    def plan(self, draw: str = GRADE) -> Plan:
        """Build once per draw (thread-safe); the plan is deterministic (scoring.SEED).

        ``draw``: :data:`GRADE` (what the grader sends) or :data:`SELFCHECK` (the inputs the
        release's self-check pack ships): the random inputs of the two are independent
        draws, so answers replayed from the pack do not match what the grader asks."""
        if draw not in DRAWS:
            raise ValueError(f"draw: expected one of {DRAWS}, got {draw!r}")
        with self._lock:
            if draw not in self._plans:
                token = _DRAW.set(draw)
                try:
                    plan = self._build()
                finally:
                    _DRAW.reset(token)
                if isinstance(plan, tuple):
                    plan = Plan(tuple(plan[0]), plan[1])
                self._plans[draw] = plan
            return self._plans[draw]

    @property
    def calls(self) -> tuple:
        return self.plan().calls

    def evaluate(self, results: Sequence) -> Outcome | More:
        return self.plan().evaluate(results)

    def __repr__(self) -> str:
        return f"Check({self.id!r}, points={self.points}, public={self.public})"

    def __getstate__(self) -> dict:  # a prepared check travels (Dask scatters it once)
        state = dict(self.__dict__)
        del state["_lock"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()


#: section -> checks, filled by the ``@check`` decorator as the section modules are imported
REGISTRY: dict[str, list[Check]] = {}


def check(section: str, name: str, title: str, *, public: bool = False, worker: str = "main",
          call_timeout_s: float | None = None):
    """Decorator: register ``build() -> Plan | (calls, evaluate)`` as a check."""

    def deco(build):
        c = Check(section, name, title, build, public=public, worker=worker,
                  call_timeout_s=call_timeout_s)
        REGISTRY.setdefault(section, []).append(c)
        return c

    return deco


def rng_for(check_id: str) -> np.random.Generator:
    """A generator seeded by the rubric's seed, the check's id (stable across runs) and the
    draw being built (:meth:`Check.plan`): the self-check pack's inputs are a separate stream
    from the grader's."""
    key = [scoring.SEED, zlib.crc32(check_id.encode())]
    if _DRAW.get() == SELFCHECK:
        key.append(SELFCHECK_STREAM)
    return np.random.default_rng(key)


@dataclass(frozen=True)
class Case:
    """One call and how to judge its result, as data.

    ``call`` holds the inputs (function, args, kwargs). A *comparing* case (``judge`` None)
    passes when returned value ``index`` matches ``expected`` under :func:`expect_array` with the
    options ``kind``, ``rtol``, ``atol``, ``dtype64``, and, with ``no_warning`` (degenerate
    input where the contract says "no warning"), the call raised no warning. A *property* case
    has a ``judge(result)`` that raises :class:`Fail`; its ``expected`` is informative only.
    The self-check pack reads these fields (it ships comparing cases only).
    """

    label: str
    call: object
    expected: object = None
    index: int = 0
    kind: str = "f"
    rtol: float | None = None
    atol: float | None = None
    dtype64: bool = True
    #: condition number of the checked quantity: the default tolerances are
    #: ``tolerances.budget(condition)`` (float32 arithmetic allowed)
    condition: float = 1.0
    #: the contract says this (degenerate) input gives no warning; the case enforces it
    no_warning: bool = False
    judge: Callable[[object], None] | None = None
    #: the principal case of its function in the check: an ordinary, non-degenerate input.
    #: The other cases of the same function (zeros, l = -v, grazing light, the extremes) earn
    #: their share only when every principal case of that function passes (rubric, "Scoring")
    principal: bool = False
    #: named conditions on this case's inputs, each a bool mask over the elements of the
    #: returned value ``index`` (or, with ``elements``, over what that judges), its name the
    #: words a student reads (``"at equal depths"``, ``"where w < 0"``): where the result is
    #: wrong exactly under one of them, the diagnosis names it (relation ``region``)
    conditions: Mapping[str, np.ndarray] | None = None
    #: for a property case: ``elements(result)`` marks which elements the judge finds wrong
    #: (a bool mask over the conditions' elements, e.g. one per source triangle), or None
    #: where the result cannot be read so
    elements: Callable[[object], np.ndarray | None] | None = None

    @property
    def compares(self) -> bool:
        """True when the case is the plain comparison with ``expected`` (no property judge)."""
        return self.judge is None

    def run(self, result) -> None:
        """Raise :class:`Fail` unless ``result`` (a CallResult) passes this case."""
        if self.judge is not None:
            self.judge(result)
            return
        expect_array(value(result, self.index, self.label), self.expected, kind=self.kind,
                     rtol=self.rtol, atol=self.atol, what=self.label, dtype64=self.dtype64,
                     condition=self.condition,
                     inputs=signatures.named(case_function(self), getattr(self.call, "args", ()),
                                             getattr(self.call, "kwargs", {})))
        if self.no_warning:
            expect_no_warning(result, self.label)


def close_case(label: str, call, expected, *, index: int = 0, no_warning: bool = False,
               kind: str = "f", rtol: float | None = None, atol: float | None = None,
               dtype64: bool = True, principal: bool = False, condition: float = 1.0) -> Case:
    """A comparing :class:`Case`: returned value ``index`` must match ``expected`` (see
    expect_array) and, with ``no_warning``, the call must raise no warning."""
    return Case(label, call, expected, index=index, kind=kind, rtol=rtol, atol=atol,
                dtype64=dtype64, no_warning=no_warning, principal=principal,
                condition=condition)


def case_function(case: Case) -> str:
    """The student function a case calls (cases of one function share its principal case)."""
    return getattr(case.call, "function", "") or ""


def credited(cases: Sequence[Case], passed: Sequence[bool]) -> list[bool]:
    """Which passing cases earn their share: a case of function f counts only when every
    principal case of f passes, so an answer that is right only on the degenerate inputs
    (zeros, ones, its input handed back) earns nothing."""
    ok_fn: dict[str, bool] = {}
    for case, p in zip(cases, passed, strict=True):
        if case.principal:
            f = case_function(case)
            ok_fn[f] = ok_fn.get(f, True) and bool(p)
    return [bool(p) and ok_fn.get(case_function(c), True)
            for c, p in zip(cases, passed, strict=True)]


def cases_plan(cases: Sequence[Case]) -> Plan:
    """A plan sending one call per case; the fraction is the share of passing cases."""
    cases = tuple(cases)

    def evaluate(results):
        failures, passed = [], []
        for case, res in zip(cases, results, strict=True):
            try:
                case.run(res)
                passed.append(True)
            except Fail as exc:
                failures.append(str(exc))
                passed.append(False)
        if not failures:
            return Outcome(1.0, f"all {len(cases)} cases correct")
        earned = credited(cases, passed)
        gated = sum(passed) - sum(earned)
        shown = "; ".join(failures[:3])
        more = f" (and {len(failures) - 3} more)" if len(failures) > 3 else ""
        note = (f" The main case fails, so the {gated} edge case(s) that pass earn nothing."
                if gated else "")
        return Outcome(sum(earned) / len(cases), f"{sum(passed)} of {len(cases)} cases "
                                                 f"correct.{note} {shown}{more}")

    return Plan(tuple(c.call for c in cases), evaluate, cases)
