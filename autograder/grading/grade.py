"""``lightlab grade SUBMISSIONS_DIR --out OUT_DIR [--jobs N] [--force] [--allow-weak-isolation]``:
grade a class.

For every submission (a folder or a .zip, see :mod:`autograder.grading.intake`): take it in to a
clean private folder, run every check through the sandbox (:mod:`autograder.checks`), and write
``OUT/students/<student>/`` (images, ``report.html``, then ``results.json``) and rebuild
``OUT/grades.csv``; at the end ``OUT/class.html`` (:func:`autograder.grading.report
.write_class_report`), which links to every student's report.
Properties:

* **resumable**: a student with a complete ``results.json`` is skipped unless ``--force``;
  ``grades.csv`` is rebuilt from the results files, so an interrupted run loses at most the
  students in flight (see :mod:`autograder.grading.results`).
* **deterministic**: inputs come from the rubric's seed and nothing time-dependent is written,
  so grading the same class twice gives identical grades (and results.json files).
* **parallel**: ``--jobs N`` grades N submissions at once in threads; each check's student
  code runs in its own sandbox worker process (forked from one sandbox per submission where
  :mod:`autograder.sandbox.forkserver` works), and the grader's comparisons release the GIL
  in NumPy for most of their time. ``--dask SCHEDULER_ADDRESS`` (or ``LIGHTLAB_DASK``) grades
  on a Dask cluster instead, writing the same files here (:mod:`autograder.grading.distributed`).
* **robust**: a submission that cannot be taken in, crashes, hangs or returns garbage scores
  zero where it fails and never stops the class. An entry of the submissions folder that
  cannot be accepted at all (unsafe name, symlink pointing outside, two entries for one id) is
  listed in ``OUT/rejected.txt`` and on stderr, one line each, and the others are graded. Bad
  arguments give one line and exit 2.
* **isolated**: student code runs only under bubblewrap. Where bubblewrap is not usable the
  sandbox falls back to resource limits (plus ``unshare``), in which student code can read the
  host's files, ``solutions/`` included; ``grade`` (and ``check``) then refuse with one line
  unless ``--allow-weak-isolation`` is given, which warns once. The level actually used is in
  every ``results.json`` (``extra_data.lightlab.isolation`` and the output text) and report.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from autograder.checks import all_checks, prepare
from autograder.errors import LightlabError
from autograder.fileio import remove_stale_temporaries, write_bytes_atomic, write_text_atomic
from autograder.grading import cause, distributed, intake
from autograder.grading import nbgrader as nbgrader_course
from autograder.grading import report as report_mod
from autograder.grading import results as results_mod
from autograder.grading.engine import CheckResult, SubmissionRun, run_checks
from autograder.grading.report import write_report
from autograder.grading.results import is_complete, write_grades_csv
from autograder.sandbox import (
    WeakIsolationError,
    is_strong,
    keep_private,
    require_strong_isolation,
)
from autograder.sandbox import forkserver
from autograder.sandbox import process as sandbox_process
from autograder.sandbox.limits import Limits
from autograder.sandbox.policy import weakness

#: Environment variable naming a Dask scheduler (the default of ``--dask``).
DASK_VAR = "LIGHTLAB_DASK"
#: Entries of the submissions folder that were not graded, one ``name: reason`` line each.
REJECTED = "rejected.txt"
#: Plain files beside the submissions that are ignored without a warning (notes, class lists).
DOCUMENT_SUFFIXES = (".md", ".txt", ".rst", ".csv", ".pdf", ".html")


def _check_submissions(submissions) -> Path:
    subs = Path(submissions)
    if not subs.exists():
        raise LightlabError(f"submissions folder {subs} does not exist")
    if not subs.is_dir():
        raise LightlabError(f"submissions folder {subs} is not a folder")
    if nbgrader_course.is_course_root(subs):
        raise LightlabError(f"{subs} is an nbgrader course root; grade its submitted/ folder: "
                            f"lightlab grade {subs / 'submitted'} --nbgrader {subs}")
    return subs


def _check_arguments(submissions, out, jobs):
    subs = _check_submissions(submissions)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise LightlabError(f"--out {out} exists and is not a folder")
    rs, ro = subs.resolve(), out.resolve()
    if ro == rs or rs in ro.parents:
        raise LightlabError(f"--out {out} lies inside the submissions folder {subs}; choose a "
                           f"folder outside it")
    if jobs is not None and jobs < 1:
        raise LightlabError(f"--jobs: expected a whole number >= 1, got {jobs}")
    return subs, out


#: The refusal when bubblewrap is not usable (one line: what is wrong, how to fix it).
def require_isolation(allow_weak: bool, warn) -> str:
    """The sandbox's isolation level here; refuse anything weaker than bubblewrap unless
    ``allow_weak`` (then ``warn`` one line). The policy itself lives in
    :func:`autograder.sandbox.require_strong_isolation`; this turns it into the command line's
    one-line error.

    Raises
    ------
    autograder.cli.LightlabError
        Weak isolation without ``allow_weak``: one line saying how to install bubblewrap.
    """

    try:
        level = require_strong_isolation(allow_weak)
    except WeakIsolationError as exc:
        raise LightlabError(str(exc)) from None
    if not is_strong(level):
        warn(f"grading with weak isolation {level!r} (no bubblewrap): {weakness(level)}; "
             "the level is recorded in every results.json and report")
    return level


def write_rejected(out: Path, rejected) -> Path | None:
    """``OUT/rejected.txt``: one ``name: reason`` line per rejected entry, for people, and
    ``OUT/rejected.json`` (``[[name, reason], ...]``), which the class report reads: a name may
    itself hold ``": "``, so the text lines cannot be split back (both removed when none)."""

    path = Path(out) / REJECTED
    data = Path(out) / report_mod.REJECTED_JSON
    if not rejected:
        path.unlink(missing_ok=True)
        data.unlink(missing_ok=True)
        return None
    pairs = [[intake.shown(name), intake.shown(reason)] for name, reason in rejected]
    write_text_atomic(data, json.dumps(pairs, indent=1) + "\n")
    write_text_atomic(path, "".join(f"{name}: {reason}\n" for name, reason in pairs))
    return path


def zero_run(checks, message: str):
    """A SubmissionRun scoring every check zero with ``message`` (submission not taken in)."""

    results = cause.with_causes(tuple(
        CheckResult(c.id, c.section, c.name, c.title, c.public, c.points, 0.0, message,
                    failing=cause.primary_function(c)) for c in checks))
    return SubmissionRun(results, "none", {}, {}, 0.0)


def write_student(out_dir: Path, student: str, run, *, error: str | None = None,
                  report: bool = True, fingerprint: str | None = None,
                  ignored=()) -> dict:
    """Write a student's images, report and (last) ``results.json``, so that a run killed at
    any moment leaves either a complete student or one that the next run grades again."""
    sdir = results_mod.student_dir(out_dir, student)
    images: dict[str, dict[str, str]] = {}
    for r in run.results:
        for kind, data in report_mod.encode_images(r.images).items():  # bytes kept as they are
            rel = f"images/{r.id}.{kind}.png"
            write_bytes_atomic(sdir / rel, data)
            images.setdefault(r.id, {})[kind] = rel
    results = results_mod.build_results(student, run, images=images, error=error,
                                        fingerprint=fingerprint, ignored=ignored)
    if report:
        write_report(sdir, results)
    write_text_atomic(sdir / results_mod.RESULTS,
                      json.dumps(results, indent=1, sort_keys=False) + "\n")
    return results


class Interrupted(Exception):
    """Grading was interrupted (Ctrl-C or SIGTERM); nothing partial was written."""


def grade_one(student: str, path: Path, checks, out_dir: Path, *, limits=None,
              run_module=None, assignment: str | None = None, servers=None) -> dict:
    """Take in, grade and write one student; return its results object (never raises for a
    student's sake; raises :class:`Interrupted` without writing when grading was stopped).
    ``servers``: the class run's :class:`~autograder.sandbox.forkserver.ServerPool`."""

    error, ignored = None, ()
    with tempfile.TemporaryDirectory(prefix="lightlab-intake-") as tmp:
        try:
            taken = intake.take_in(path, assignment=assignment)  # the one read of it
        except intake.IntakeError as exc:
            error = str(exc).splitlines()[0] if str(exc) else "could not be taken in"
            digest = intake.refusal_fingerprint(exc)
            run = zero_run(checks, f"not graded: {error}")
        else:
            digest, ignored = taken.fingerprint(), taken.ignored
            folder = intake.write_modules(taken, Path(tmp) / "submission")
            run = run_checks(folder, checks, limits=limits, run_module=run_module,
                             servers=servers)
    if sandbox_process.interrupted():
        # the workers were killed under this run: its zeros are not the student's
        raise Interrupted(student)
    return write_student(out_dir, student, run, error=error, fingerprint=digest,
                         ignored=ignored)


#: Memory a grading job may need at most: its worker's address-space cap plus the grader's own
#: share (reference images, ΔE maps); ``--jobs`` defaults to no more than fit in free memory.
JOB_MEMORY_BYTES = Limits().memory_bytes + (512 << 20)


def default_jobs(cpus: int | None = None, available_bytes: int | None = None) -> int:
    """Submissions graded at once by default: the CPUs this process may use, capped by the
    memory available for :data:`JOB_MEMORY_BYTES` each (never below 1). The arguments
    default to this machine's (CPU affinity, ``MemAvailable``)."""
    if cpus is None:
        cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
            os.cpu_count() or 1)
    if available_bytes is None:
        try:
            info = dict(line.split(":", 1) for line in Path("/proc/meminfo").read_text()
                        .splitlines() if ":" in line)
            available_bytes = int(info["MemAvailable"].split()[0]) * 1024
        except (OSError, KeyError, ValueError):
            return max(1, cpus)
    return max(1, min(cpus, available_bytes // JOB_MEMORY_BYTES))


@dataclass
class ClassRun:
    """What one ``grade`` run did, for its summary line and exit status."""

    #: accepted student ids, sorted
    students: list[str]
    #: entries of the submissions folder that looked like submissions
    entries: int = 0
    graded: int = 0
    #: complete results of the same files were kept (resume)
    skipped: int = 0
    #: (entry or student, one-line reason): entries refused at intake, submissions taken in
    #: with nothing to grade, and grader failures; none of them is in grades.csv
    not_graded: list[tuple[str, str]] = field(default_factory=list)
    #: plain files of the submissions folder that are not submissions
    ignored: list[str] = field(default_factory=list)
    #: student folders in OUT from another class, left as they were and not in grades.csv
    stale: list[str] = field(default_factory=list)
    interrupted: bool = False


def _folder_problem(subs: Path, accepted, rejected) -> str | None:
    """Why ``subs`` is not a folder of submissions (None when it is)."""
    if accepted or rejected:
        return None
    loose = sorted(p.name for p in subs.iterdir() if not p.name.startswith("."))
    modules = [n for n in loose if n in intake.MODULE_FILES]
    expected = "expected one sub-folder or .zip per student"
    if modules:
        return (f"{subs} holds module files ({', '.join(modules)}) but no student folders: it "
                f"looks like one student's submission; {expected}, so pass the folder that "
                f"holds it")
    found = f"found {len(loose)} other file(s)" if loose else "it is empty"
    return f"{subs} holds no submissions ({expected}); {found}"


def _stale_students(out: Path, ids) -> list[str]:
    root = out / results_mod.STUDENTS
    if not root.is_dir():
        return []
    keep = set(ids)
    return sorted(p.name for p in root.iterdir() if p.is_dir() and p.name not in keep
                  and (p / results_mod.RESULTS).exists())


def grade_class(subs: Path, out: Path, *, jobs: int | None = None, force: bool = False,
                checks=None, limits=None, progress: bool = True, warn=None,
                students=None, assignment: str | None = None, dask: str | None = None,
                allow_weak_isolation: bool = False) -> ClassRun:
    """Grade every submission in ``subs`` into ``out``.

    ``dask``: a scheduler address; the checks then run on that Dask cluster
    (:mod:`autograder.grading.distributed`) instead of in ``jobs`` local threads, and
    ``allow_weak_isolation`` goes to its workers.

    ``students``: ``(accepted, rejected)`` as :func:`autograder.grading.intake.discover` returns
    them, for a layout other than one entry per student (nbgrader's ``submitted/``).

    Raises :class:`LightlabError` before writing anything when ``subs`` holds no submission
    at all. On Ctrl-C (KeyboardInterrupt) the workers are killed, ``grades.csv`` is rebuilt
    from the complete results on disk, and the returned run says ``interrupted``.
    """
    import colour  # noqa: F401 - the comparisons need it in the pool's threads: named here, once
    from tqdm import tqdm

    warn = warn or (lambda msg: print(f"lightlab grade: warning: {msg}", file=sys.stderr))
    jobs = default_jobs() if jobs is None else jobs
    students, rejected = intake.discover(subs) if students is None else students
    problem = _folder_problem(subs, students, rejected)
    if problem:
        raise LightlabError(problem)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)  # left by a run that was killed mid-write
    keep_private(subs, out)  # the uid-drop level makes these unreadable to student code
    ids = [sid for sid, _ in students]
    run = ClassRun(students=ids, entries=len(ids) + len(rejected), not_graded=list(rejected))
    run.ignored = sorted(p.name for p in subs.iterdir() if not p.name.startswith(".")
                         and p.is_file() and p.suffix.lower() != ".zip")
    # a README or a class list beside the submissions is the instructor's own: not worth a
    # warning; anything else (a loose module, a .tar) may be a submission in the wrong form
    unexpected = [n for n in run.ignored if Path(n).suffix.lower() not in DOCUMENT_SUFFIXES]
    if unexpected:
        warn(f"ignored (not a folder or .zip): {intake.shown(', '.join(unexpected))}")
    run.stale = _stale_students(out, ids)
    if run.stale:
        warn(f"{len(run.stale)} student folder(s) in {out / results_mod.STUDENTS} are not in "
             f"this class; left as they are and not in grades.csv: "
             f"{intake.shown(', '.join(run.stale))}")
    for name, reason in rejected:
        warn(f"rejected {intake.shown(repr(name))}: {intake.shown(reason)}")
    if progress:  # the preparation takes seconds before the first submission starts
        print(f"lightlab grade: {len(ids)} submission(s) found; preparing the checks "
              f"(reference values and renders) ...", file=sys.stderr, flush=True)
    # a complete results.json of the same files is kept; changed files are graded again
    todo = [(sid, p) for sid, p in students
            if force or not is_complete(out, sid, intake.fingerprint(p, assignment))]
    skipped = {sid for sid, _ in students} - {sid for sid, _ in todo}
    checks = all_checks() if checks is None else checks
    prepare(checks)  # reference values and renders once, before the threads start
    _write_csv(out, ids, warn)
    failed: list[tuple[str, str]] = []
    sandbox_process.reset_interrupt()
    # pool threads start workers: they never take SIGINT/SIGTERM (the main thread does, and
    # a signal between fork and exec would print a traceback from the child)
    pool = ThreadPoolExecutor(max_workers=jobs, initializer=_block_signals)
    # one fork server per pool thread for the whole class, loaded with each submission in turn
    servers = forkserver.ServerPool()
    bar = tqdm(total=len(todo), unit="submission", disable=None if progress else True,
               file=sys.stderr, desc="grading")
    try:
        if dask is None:
            futures = {pool.submit(grade_one, sid, p, checks, out, limits=limits,
                                   assignment=assignment, servers=servers): sid
                       for sid, p in todo}
            done = ((futures[fut], fut.result) for fut in as_completed(futures))
        else:  # the same loop over a Dask cluster's results (written here, by the client)
            done = distributed.dispatch(dask, todo, checks, out, limits=limits,
                                        allow_weak_isolation=allow_weak_isolation,
                                        write_student=write_student, zero_run=zero_run,
                                        assignment=assignment)
        for sid, result in done:
            try:
                if not result()["extra_data"]["lightlab"]["error"]:
                    run.graded += 1
            except Interrupted:
                continue
            except Exception as exc:  # noqa: BLE001 - a grader failure on one student
                failed.append((sid, f"the grader failed ({type(exc).__name__}: {exc})"))
                warn(f"{sid}: could not be graded ({type(exc).__name__}: {exc})")
            _write_csv(out, ids, warn)  # a full disk now is not the end of the class
            bar.update(1)
    except KeyboardInterrupt:
        run.interrupted = True
        sandbox_process.interrupt()  # kill every live worker; new ones are refused
        pool.shutdown(wait=True, cancel_futures=True)
    finally:
        pool.shutdown(wait=True)
        servers.close()
        bar.close()
    if not _write_csv(out, ids, warn):
        raise LightlabError(f"{out / results_mod.GRADES} could not be written (the disk is "
                            "full or read-only); free space and run again: the complete "
                            "results are kept and not graded again")
    taken_in = results_mod.not_graded(out, ids)
    run.skipped = len(skipped - {sid for sid, _ in taken_in})
    run.not_graded = sorted(set(run.not_graded) | set(taken_in) | set(failed))
    write_rejected(out, run.not_graded)
    report_mod.write_class_report(out)
    return run


def _block_signals() -> None:
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def _write_csv(out: Path, ids, warn) -> bool:
    """Rebuild grades.csv; on a full or read-only disk say so in one line and go on (the
    results files stay, the next rebuild writes it); whether it was written."""
    try:
        write_grades_csv(out, ids)
    except OSError as exc:
        warn(f"grades.csv not written yet ({exc.strerror or exc}); grading goes on")
        return False
    return True


def _warn(msg: str) -> None:
    print(f"lightlab grade: warning: {msg}", file=sys.stderr)


def main(*, submissions: Path, out: Path | None = None, jobs: int | None = None,
         force: bool = False, allow_weak_isolation: bool = False, nbgrader: Path | None = None,
         assignment: str | None = None, dask: str | None = None, layout: str = "auto",
         id_pattern: str | None = None, roster: Path | None = None, rename_ids: bool = False,
         export=None, lms_column: str | None = None) -> int:
    """``lightlab grade``: grade every submission in ``submissions`` into ``out``; with
    ``nbgrader`` (a course folder) ``submissions`` is its ``submitted/<student>/<assignment>/``
    layout and the scores and feedback also go to the course (:mod:`autograder.grading.nbgrader`);
    an LMS's bulk download (a folder or its zip; ``layout``, ``id_pattern``, ``roster``,
    ``rename_ids``, ``export``, ``lms_column``) is taken apart by
    :mod:`autograder.grading.lms`, which also writes the LMS's grade file.

    Exit status: 0 when every submission was graded; 1 when some entries were not graded
    (listed in ``OUT/rejected.txt`` with the reason) or grading was interrupted (130 then);
    2, with one line, on bad arguments."""
    course = None
    if nbgrader is None:
        if out is None:
            raise LightlabError("--out OUT_DIR is required (it may be left out only with "
                                "--nbgrader)")
    else:
        _check_submissions(submissions)  # a course root is named before the course is opened
        course = nbgrader_course.open_course(Path(nbgrader), Path(submissions), assignment)
        out = course.default_out() if out is None else out
    from autograder.grading import lms

    options = dict(layout=layout, id_pattern=id_pattern, roster=roster, rename_ids=rename_ids)
    if course is not None or not lms.wanted(submissions, exports=export or (), **options):
        return _grade_main(submissions, out, jobs, force, allow_weak_isolation, course,
                           assignment, dask)
    if not Path(submissions).exists():
        raise LightlabError(f"submissions {submissions} does not exist")
    if Path(submissions).is_dir():
        _check_arguments(submissions, out, jobs)
    with tempfile.TemporaryDirectory(prefix="lightlab-lms-") as staging:
        collected = lms.collect(Path(submissions), Path(staging) / "students", **options)
        print(f"lightlab grade: {collected.said}", file=sys.stderr)
        return _grade_main(collected.folder, out, jobs, force, allow_weak_isolation, None,
                           assignment, dask, collected=collected, exports=export or (),
                           column=lms_column or lms.DEFAULT_COLUMN)


def _grade_main(submissions, out, jobs, force, allow_weak_isolation, course, assignment, dask,
                *, collected=None, exports=(), column=None) -> int:
    subs, out = _check_arguments(submissions, out, jobs)
    level = require_isolation(allow_weak_isolation, _warn)
    students = None if course is None else (course.students, course.rejected)
    if collected is not None:
        students = (collected.accepted, collected.rejected)
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        run = grade_class(subs, out, jobs=jobs, force=force, warn=_warn, students=students,
                          assignment=assignment if course is None else None,
                          dask=dask or os.environ.get(DASK_VAR) or None,
                          allow_weak_isolation=allow_weak_isolation)
    finally:
        signal.signal(signal.SIGTERM, previous)
    csv_path = out / results_mod.GRADES
    if collected is not None and not run.interrupted:
        from autograder.grading import lms

        written = lms.finish(out, collected, exports=exports, column=column, warn=_warn)
    if run.interrupted:
        print(f"lightlab grade: interrupted: {run.graded} graded in this run, {run.skipped} "
              f"earlier, of {len(run.students)}; {csv_path} holds the complete ones; run the "
              f"same command again to grade the rest", file=sys.stderr)
        return 130
    not_graded = (f"{len(run.not_graded)} not graded (listed with the reason in "
                  f"{out / REJECTED}), " if run.not_graded else "")
    print(f"lightlab grade: {run.graded} graded, {run.skipped} already graded (--force to "
          f"redo), {not_graded}of {run.entries} "
          f"submissions; isolation {level}; grades in {csv_path}")
    if collected is not None:
        print(f"lightlab grade: for the LMS: {', '.join(p.name for p in written)} beside "
              f"{csv_path.name}")
    if course is not None:
        done = nbgrader_course.export(course, out)
        for student in done["missing"]:
            _warn(f"{student}: not written to the gradebook (no complete results.json)")
        for student, problem in done["problems"].items():
            _warn(f"{student}: not written to the gradebook: {problem}")
        print(f"lightlab grade: {len(done['students'])} students of {course.assignment!r} "
              f"written to the gradebook of the course in {course.root.resolve()}, "
              f"{done['feedback']} feedback files to its feedback/")
    print(f"lightlab grade: class report {out / report_mod.CLASS_REPORT} (each name links to "
          f"the student's report)")
    return 1 if run.not_graded else 0

