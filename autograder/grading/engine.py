"""Run checks against one submission folder through the sandbox, and collect the outcomes.

Per module and *worker group* (``Check.worker`` with its per-call budget
``Check.call_timeout_s``), every pending check's calls are sent in ONE ``run_module`` (one fresh
worker), the results are split back per check and evaluated here, in the grader's process;
chained checks (:class:`~autograder.checks.base.More`) get further rounds, each in a fresh
worker. Most checks of a module share the ``"main"`` group; a check gets its own group where one
check's input would be another's expected answer (a worker that remembers its inputs must not
be able to replay them), or where its calls need a larger time budget; public (visible) and
hidden checks are always in different workers. A missing module, an
import error, a crash or a time-out costs the checks that needed it and nothing else.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from autograder import MODULES
from autograder.checks.base import Check, More, Outcome
from autograder.checks.imports import foreign_imports, import_message
from autograder.grading import cause, rubric
from autograder.grading.diagnose import diagnose_all
from autograder.judging import callgraph
from autograder.judging.sources import parse as parse_source
from autograder.sandbox import Limits, SandboxError, forkserver, process
from autograder.sandbox import run_module as plain_run_module


@dataclass(frozen=True)
class CheckResult:
    """One check's grade for one submission."""

    id: str
    section: str
    name: str
    title: str
    public: bool
    max_points: float
    #: points earned (rounded to 1e-4 so that equal grades print equally)
    score: float
    message: str
    #: name -> srgb8 uint8 images (reference, student, difference) for render checks
    images: Mapping[str, np.ndarray] = field(default_factory=dict)
    #: the named misconception (id, title, explanation, hint), when the diagnosis found one
    misconception: Mapping | None = None
    #: what the diagnosis says (the named mistake, or what differs); "" for a full score
    diagnosis: str = ""
    #: the graded functions stood in when the score with correct stand-ins counted
    #: (:mod:`autograder.grading.cause`); () where the student's own run counted
    stood_in: tuple = ()
    #: ``module.function`` whose results were wrong in this check's own run; None if none was
    failing: str | None = None
    #: ``{"function", "relation", "where"}``: what to fix first; None where nothing failed
    cause: Mapping | None = None
    #: the check (id) where the cause function loses its points, when it is another function
    cause_check: str | None = None
    #: the stood-in callees found wrong by calling them on the arguments this check's function
    #: passed them (:func:`autograder.grading.cause.probe`), where no check of theirs failed
    culprits: tuple = ()
    #: what the first culprit gave on those arguments, and what is right
    culprit_words: str = ""
    #: the stand-ins of a second run that still failed: correct there, so not the cause
    tried: tuple = ()
    #: how the check's results differ from the expected ones (the diagnosis's relation,
    #: :meth:`autograder.judging.relations.Relation.to_json`), or None
    relation: Mapping | None = None

    @property
    def rescued(self) -> bool:
        """Full points only with correct stand-ins: right itself, wrong through a callee."""
        return bool(self.stood_in) and self.score >= self.max_points


@dataclass(frozen=True)
class SubmissionRun:
    """Everything grading one submission produced."""

    results: tuple[CheckResult, ...]
    #: the isolation the sandbox used (e.g. "bubblewrap"); "none" if nothing ran
    isolation: str
    #: module -> the student's captured stdout/stderr (capped)
    outputs: Mapping[str, str]
    #: module -> import error line, for modules that failed to import or are missing
    module_errors: Mapping[str, str]
    seconds: float

    def section_scores(self) -> dict[str, float]:
        scores = {s: 0.0 for s in rubric.SECTION_MAX}
        for r in self.results:
            scores[r.section] = scores.get(r.section, 0.0) + r.score
        return {s: round(v, 4) for s, v in scores.items()}


class _FailedCall:
    """Stand-in CallResult for a call that never ran (the module's time budget ran out)."""

    ok = False
    values = ()
    timed_out = False
    seconds = 0.0

    def __init__(self, error: str):
        self.error = error


def not_imported(module: str) -> str:
    """A check's message when its module did not import: the error itself is in
    ``SubmissionRun.module_errors``, shown once above the checks (report, Gradescope summary,
    ``lightlab check``), not on every check of the section."""
    return f"not run: {module}.py could not be imported (the error is shown once, above)"


def grading_limits():
    """The sandbox limits used while grading (rubric.CALL_CPU_S, CALL_TIMEOUT_S,
    IMPORT_CPU_S, MODULE_TIMEOUT_S)."""

    return Limits(call_cpu_s=rubric.CALL_CPU_S, call_timeout_s=rubric.CALL_TIMEOUT_S,
                  import_cpu_s=rubric.IMPORT_CPU_S, total_timeout_s=rubric.MODULE_TIMEOUT_S)


def _safe(evaluate, results) -> Outcome | More:
    """Evaluate; a student value that trips the evaluator scores zero instead of crashing."""
    try:
        out = evaluate(results)
    except Exception as exc:  # noqa: BLE001 - hostile values must never stop the class
        return Outcome(0.0, f"the returned values could not be evaluated ({type(exc).__name__}: "
                            f"{str(exc)[:200]})")
    if not isinstance(out, (Outcome, More)):
        return Outcome(0.0, "internal: the check returned no outcome")
    return out


def _diagnoses(by_check):
    """The diagnoses of the failing checks, together (a name must fit every check of its
    function); they only explain, so values they cannot digest (a student's NaN, odd shapes)
    give no diagnosis rather than stopping the grade."""
    try:
        return diagnose_all(by_check)
    except Exception:  # noqa: BLE001 - hostile values must never stop the class
        return {}


#: Bytes of returned values a submission's diagnosis may hold, all its module runs together: a
#: run's replies are capped (``Limits.max_total_reply_bytes``) but a submission has many runs,
#: and values kept past this are dropped (the diagnosis then explains less, the score is the
#: same), so the grader's memory per submission is bounded whatever it returns.
DIAGNOSIS_BYTES = 64 << 20


def _for_diagnosis(part, kept: int):
    """``(kept, part)`` with each result's values kept while the budget lasts, else dropped."""
    out = []
    for result in part:
        values = getattr(result, "values", ())
        size = sum(getattr(v, "nbytes", 0) for v in values)
        if values and kept + size > DIAGNOSIS_BYTES:
            result = dataclasses.replace(result, values=())
        else:
            kept += size
        out.append(result)
    return kept, out


def run_checks(submission_dir: Path, checks: Sequence[Check], *, limits=None,
               run_module: Callable | None = None,
               servers: forkserver.ServerPool | None = None) -> SubmissionRun:
    """Grade ``submission_dir`` (a clean flat folder) with ``checks``; never raises for the
    student's sake (a grader bug still raises).

    Without ``run_module``, every module run of the submission is forked from one sandbox
    (:class:`~autograder.sandbox.forkserver.ForkServer`) where that is possible (bubblewrap,
    as root), else each starts a sandbox of its own (:func:`autograder.sandbox.run_module`).
    ``servers``: a class run's pool, whose server for this thread is reused (loaded with this
    submission) instead of starting one.

    A check that fails is run once more with correct stand-ins for the other graded functions
    its module calls (:mod:`autograder.grading.cause`); the better score counts, and every
    failing check's ``cause`` names the function to fix first.
    """
    if run_module is None and forkserver.usable():
        with contextlib.ExitStack() as stack:
            try:
                server = stack.enter_context(
                    servers.serving(submission_dir) if servers is not None
                    else forkserver.ForkServer(submission_dir))
            except ValueError:  # not copyable: the plain runner reports why, call by call
                server = None
            except SandboxError:  # no zygote here: a sandbox per run, which says what fails
                if process.interrupted():
                    raise
                server = None
            if server is not None:
                return run_checks(submission_dir, checks, limits=limits,
                                  run_module=server.run_module)
    if run_module is None:
        run_module = plain_run_module
    if limits is None:
        limits = grading_limits()
    start = time.perf_counter()
    cpu_start = time.thread_time()  # the grader's own work on this submission (this thread)
    submission_dir = Path(submission_dir)
    outcomes: dict[str, Outcome] = {}
    #: check id -> every (call, result, case) it sent, all rounds, for the diagnosis
    seen: dict[str, list] = {}
    outputs: dict[str, str] = {}
    errors: dict[str, str] = {}
    isolation = ["none"]
    sources: dict[str, str] = {}
    trees: dict = {}  # module -> its syntax tree (None where it does not parse)
    kept = [0]  # bytes of returned values held in `seen` for the diagnosis
    by_module: dict[str, dict[tuple, list[Check]]] = {}
    for c in checks:
        groups = by_module.setdefault(c.section, {})
        # visible and hidden checks never share a worker: a visible check's message may echo
        # anything its worker saw, and must not carry a hidden check's inputs
        groups.setdefault((c.public, c.worker, c.call_timeout_s), []).append(c)
    order = [m for m in MODULES if m in by_module] + [m for m in by_module if m not in MODULES]
    work = []
    for module in order:
        if not (submission_dir / f"{module}.py").is_file():
            errors[module] = f"{module}.py not found in the submission"
            for group in by_module[module].values():
                for c in group:
                    outcomes[c.id] = Outcome(0.0, f"{module}.py is missing, so this check "
                                                  f"could not run")
            continue
        try:
            source = (submission_dir / f"{module}.py").read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            source = ""  # unreadable: the import in the sandbox reports it
        sources[module] = source
        # parsed once, for the import rule and the call graph (judging.sources: one thread
        # at a time); source that does not parse imports nothing the rule could name
        trees[module] = tree = parse_source(source)
        foreign = [] if tree is None else \
            foreign_imports(source, rubric.ALLOWED_PACKAGES, MODULES, tree=tree)
        if foreign:
            errors[module] = import_message(module, foreign, rubric.ALLOWED_PACKAGES)
            for group in by_module[module].values():
                for c in group:
                    outcomes[c.id] = Outcome(0.0, errors[module])
            continue
        for (_, _, budget), group in by_module[module].items():
            glimits = limits
            if budget is not None and budget > limits.call_timeout_s:
                glimits = limits.with_call_timeout(budget)  # CPU limit scales too
            work.append((module, group, glimits))

    def over_budget() -> bool:
        return time.thread_time() - cpu_start > rubric.GRADER_CPU_S

    def send(module, calls, glimits):
        rr = run_module(submission_dir, module, calls, limits=glimits)
        isolation[0] = rr.isolation or isolation[0]
        return rr

    for module, mchecks, glimits in work:
        if module in errors:  # an import error seen by an earlier group of the same module
            for c in mchecks:
                outcomes[c.id] = Outcome(0.0, not_imported(module))
            continue

        def plain(calls, module=module, glimits=glimits):
            rr = send(module, calls, glimits)
            if rr.output:
                outputs[module] = (outputs.get(module, "") + rr.output)[-rubric.OUTPUT_CHARS * 2:]
            return rr.import_error, list(rr.calls)

        failed = _grade_group(mchecks, plain, outcomes, seen, over_budget, kept)
        if failed is not None:
            line = failed.strip().splitlines()
            errors[module] = line[-1] if line else "import failed"
            for c in mchecks:
                if c.id not in outcomes:
                    outcomes[c.id] = Outcome(0.0, not_imported(module))
    # the second try: failing checks again, with correct stand-ins for what they call; it
    # only explains and credits, so it gets one module run's wall-clock budget in all (a
    # submission that asks and then hangs, try after try, costs that much and no more)
    second_until = time.monotonic() + limits.total_timeout_s

    def second_over() -> bool:
        return over_budget() or time.monotonic() > second_until

    standin: dict[str, tuple[Outcome, list, frozenset]] = {}
    mentioned = callgraph.mentioned_names(sources, trees)
    for module, mchecks, glimits in work:
        if module in errors:
            continue
        # a check whose own run timed out is not run again (a hang would cost its time again)
        again = [c for c in mchecks if _fraction(outcomes.get(c.id)) < 1.0
                 and cause.stand_in_names(c, None, mentioned)
                 and not any(getattr(res, "timed_out", False) for _, res, _ in seen.get(c.id, ()))]
        if not again or second_over():
            continue
        used: dict[str, set] = {c.id: set() for c in again}
        got: dict[str, Outcome] = {}
        tried: dict[str, list] = {c.id: [] for c in again}

        def with_stand_ins(calls, module=module, glimits=glimits):
            return cause.resolve(lambda cs: send(module, cs, glimits), calls, second_over)

        _grade_group(again, with_stand_ins, got, tried, second_over, kept,
                     wrap=lambda c, call: cause.stand_in_call(c, call, mentioned),
                     used=used)
        for c in again:
            if c.id in got and used[c.id]:
                standin[c.id] = (got[c.id], tried[c.id], frozenset(used[c.id]))
    # the functions whose own unit checks fail: a render check's failure goes to them first
    known_wrong = frozenset(
        cause.failing_function(c, seen.get(c.id) or [])
        for c in checks if c.plan().cases and _fraction(outcomes.get(c.id)) < 1.0
        and not (c.id in standin and _fraction(standin[c.id][0]) >= 1.0) and seen.get(c.id))
    chosen = {}
    for c in checks:
        out = outcomes.get(c.id, Outcome(0.0, "not run"))
        triples = seen.get(c.id) or []
        failing = None
        if _fraction(out) < 1.0 and not over_budget():
            failing = cause.failing_function(c, triples, known_wrong) if triples else \
                cause.primary_function(c)
        stood_in = ()
        if c.id in standin and _fraction(standin[c.id][0]) > _fraction(out):
            out, triples, stood_in = standin[c.id]
            if _fraction(out) < 1.0:  # wrong itself, with correct callees too
                failing = cause.failing_function(c, triples, known_wrong)
        tried = standin[c.id][2] if c.id in standin and _fraction(out) < 1.0 else ()
        chosen[c.id] = (out, triples, stood_in, failing, tried)
    # the diagnosis only explains; it is skipped where the grader's CPU budget is spent
    to_diagnose = {cid: t for cid, (o, t, *_) in chosen.items() if _fraction(o) < 1.0 and t}
    diagnoses = _diagnoses(to_diagnose) if to_diagnose and not over_budget() else {}
    results = []
    for c in checks:
        out, triples, stood_in, failing, tried = chosen[c.id]
        frac = _fraction(out)
        found = diagnoses.get(c.id)
        relation = getattr(found, "relation", None) if found else None
        results.append(CheckResult(c.id, c.section, c.name, c.title, c.public, c.points,
                                   round(c.points * frac, 4), out.message, dict(out.images),
                                   found.misconception if found else None,
                                   found.text if found else "",
                                   stood_in=tuple(sorted(stood_in)), failing=failing,
                                   tried=tuple(sorted(tried)),
                                   relation=relation.to_json() if relation is not None
                                   else None))
    failing_fns = {r.failing for r in results if r.failing}
    unit = frozenset(c.id for c in checks if c.plan().cases)
    # the probes of every check, level by level together (cause.probe_all): a rescued check's
    # stood-in callees, where no check of theirs failed, are called on what this check passed
    # them; a render check that blames a function no unit check here finds wrong calls it on
    # the buffers it sent, with its own callees stood in, before blaming it
    probes = []  # (index, own: the render check's own function, asked, words)
    for k, r in enumerate(results):
        if r.rescued and not failing_fns.intersection(r.stood_in) and not second_over():
            asked = [p for _, res, _ in standin[r.id][1] for p in getattr(res, "asked", ())]
            probes.append((k, False, asked, {}))
        elif r.failing and r.id not in unit and not r.rescued and \
                r.failing not in known_wrong and not second_over():
            asked = cause.own_requests(r.failing, chosen[r.id][1])
            if asked:
                probes.append((k, True, asked, {}))
    found_all = cause.probe_all(lambda m, cs: send(m, cs, limits),
                                [(asked, words) for _, _, asked, words in probes],
                                mentioned, second_over) if probes else []
    for (k, own, _, words), found in zip(probes, found_all, strict=True):
        r = results[k]
        if not own:
            results[k] = replace(r, culprits=found,
                                 culprit_words=words.get(found[0], "") if found else "")
        elif found and found != (r.failing,):
            results[k] = replace(r, culprits=found, culprit_words=words.get(found[0], ""))
    results = cause.with_causes(tuple(results), unit)
    return SubmissionRun(results, isolation[0], outputs, errors, time.perf_counter() - start)


def _fraction(out) -> float:
    if out is None:
        return 0.0
    return float(np.clip(out.fraction, 0.0, 1.0)) if np.isfinite(out.fraction) else 0.0


def _grade_group(mchecks, send, outcomes, seen, over_budget, kept, *, wrap=None, used=None):
    """Run the checks of one worker group round by round (chained checks get more rounds):
    ``send(calls) -> (import_error, results)``; ``kept``: ``[bytes]`` of values held in
    ``seen`` so far (:data:`DIAGNOSIS_BYTES`). Returns the import error, if any."""
    wrap = wrap or (lambda c, call: call)
    pending = [(c, c.calls, c.plan().evaluate) for c in mchecks]
    for c in mchecks:
        seen.setdefault(c.id, [])
    while pending:
        sent = [wrap(c, call) for c, cs, _ in pending for call in cs]
        import_error, got = send(sent)
        if import_error:
            return import_error
        if len(got) < len(sent):
            missing = _FailedCall("not run: the module's time budget ran out")
            got += [missing] * (len(sent) - len(got))
        nxt = []
        pos = 0
        for c, cs, evaluate in pending:
            part = got[pos:pos + len(cs)]
            these = sent[pos:pos + len(cs)]
            pos += len(cs)
            if over_budget():
                outcomes[c.id] = Outcome(0.0, f"not graded: checking this submission's "
                                              f"values took the grader more than "
                                              f"{rubric.GRADER_CPU_S:g} s of CPU time")
                continue
            if used is not None:
                for r in part:
                    used[c.id].update(getattr(r, "stood_in", ()))
            first = cs is c.calls
            cases = c.plan().cases if first and len(c.plan().cases) == len(cs) else ()
            kept[0], part_seen = _for_diagnosis(part, kept[0])
            seen[c.id].extend(zip(these, part_seen, cases or (None,) * len(cs), strict=True))
            out = _safe(evaluate, part)
            if isinstance(out, More):
                nxt.append((c, tuple(out.calls), out.evaluate))
            else:
                outcomes[c.id] = out
        pending = nxt
    return None
