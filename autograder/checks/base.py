"""The check model: small declarative objects, and the helpers that judge returned arrays.

A :class:`Check` names its section (= the student's module), its points (from
:mod:`autograder.grading.rubric`), whether it is public (``lightlab check`` runs it) and a *build*
function. Building (once, lazily, in the grader process) generates the inputs from the rubric's
seed, computes the expected values with the reference in ``solutions/`` and returns a
:class:`Plan`: the :class:`~autograder.sandbox.Call` objects to send to the student's worker and
the ``evaluate`` function that turns the returned :class:`~autograder.sandbox.CallResult` objects
into an :class:`Outcome` ``(fraction, message)``. Expected values never leave this process.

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

from autograder.grading import rubric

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
        self.points = rubric.points(section, name)
        self._build = build
        self._plans: dict[str, Plan] = {}
        self._lock = threading.Lock()

    @property
    def id(self) -> str:
        return f"{self.section}.{self.name}"

    def plan(self, draw: str = GRADE) -> Plan:
        """Build once per draw (thread-safe); the plan is deterministic (rubric.SEED).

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
    key = [rubric.SEED, zlib.crc32(check_id.encode())]
    if _DRAW.get() == SELFCHECK:
        key.append(SELFCHECK_STREAM)
    return np.random.default_rng(key)


# --------
# Judging returned values
# --------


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
    budget for a quantity of this ``condition`` number (:func:`rubric.budget`); never tighter
    than float32 allows where the result is single precision (``single``: the input was
    float32 or the result came back float32). The one home of this rule: the checks and the
    students' self-check pack both call it."""
    rt = rubric.budget(condition) if rtol is None else float(rtol)
    at = rubric.budget(condition) if atol is None else float(atol)
    if single:
        rt, at = max(rt, rubric.RTOL32), max(at, rubric.ATOL32)
    return rt, at


def expect_array(got, expected, *, kind: str = "f", rtol: float | None = None,
                 atol: float | None = None, what: str = "result", dtype64: bool = True,
                 condition: float = 1.0, inputs: Sequence = ()) -> None:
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


def input_at(inputs: Sequence, idx: tuple, shape: tuple) -> str:
    """The inputs of element ``idx`` of a result of ``shape``: every argument whose leading
    axes are ``shape`` (a buffer of vectors), named by position; '' when none is."""
    parts = []
    for k, arg in enumerate(inputs):
        if isinstance(arg, (str, bool)) or arg is None:
            continue
        try:
            a = np.asarray(arg)
        except Exception:  # noqa: BLE001 - any odd input just is not shown
            continue
        if a.dtype.kind not in "biuf" or a.ndim < len(shape) or not shape:
            continue
        if a.shape[:len(shape)] == tuple(shape) and a.ndim <= len(shape) + 1:
            parts.append(f"argument {k + 1} = {fmt(a[idx], limit=4)}")
    return ", ".join(parts)


def difference_message(what: str, got, exp, bad, inputs: Sequence = (), *, tol=None) -> str:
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
    #: ``rubric.budget(condition)`` (float32 arithmetic allowed)
    condition: float = 1.0
    #: the contract says this (degenerate) input gives no warning; the case enforces it
    no_warning: bool = False
    judge: Callable[[object], None] | None = None
    #: the principal case of its function in the check: an ordinary, non-degenerate input.
    #: The other cases of the same function (zeros, l = -v, grazing light, the extremes) earn
    #: their share only when every principal case of that function passes (rubric, "Scoring")
    principal: bool = False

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
                     condition=self.condition, inputs=getattr(self.call, "args", ()))
        if self.no_warning:
            expect_no_warning(result, self.label)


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
