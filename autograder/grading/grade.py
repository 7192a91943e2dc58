"""``lightlab grade SUBMISSIONS_DIR --out OUT_DIR [--jobs N] [--force] [--allow-weak-isolation]``:
grade a class.

For every submission (a folder or a .zip, see :mod:`autograder.grading.intake`): take it in to a
clean private folder, run every check through the sandbox (:mod:`autograder.checks`), and write
``OUT/students/<student>/`` (images, ``report.html``, then ``results.json``) and rebuild
``OUT/grades.csv``.
Properties:

* **resumable**: a student with a complete ``results.json`` is skipped unless ``--force``;
  ``grades.csv`` is rebuilt from the results files, so an interrupted run loses at most the
  students in flight (see :mod:`autograder.grading.results`).
* **deterministic**: inputs come from the rubric's seed and nothing time-dependent is written,
  so grading the same class twice gives identical grades (and results.json files).
* **parallel**: ``--jobs N`` grades N submissions at once in threads; each check's student
  code runs in its own sandbox worker process, and the grader's comparisons release the GIL
  in NumPy for most of their time.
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

import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
import json
from pathlib import Path

from autograder.checks import CheckResult, SubmissionRun, all_checks, prepare, run_checks
from autograder.errors import LightlabError
from autograder.fileio import png_bytes, write_bytes_atomic, write_text_atomic
from autograder.grading import intake
from autograder.grading import nbgrader as nbgrader_course
from autograder.grading import results as results_mod
from autograder.grading.report import write_report
from autograder.grading.results import is_complete, write_grades_csv
from autograder.sandbox import (
    STRONG,
    WeakIsolationError,
    keep_private,
    require_strong_isolation,
)
from autograder.sandbox.policy import weakness

#: Entries of the submissions folder that were not graded, one ``name: reason`` line each.
REJECTED = "rejected.txt"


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
    if jobs is None or jobs < 1:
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
    if level not in STRONG:
        warn(f"grading with weak isolation {level!r} (no bubblewrap): {weakness(level)}; "
             "the level is recorded in every results.json and report")
    return level


def write_rejected(out: Path, rejected) -> Path | None:
    """``OUT/rejected.txt``: one ``name: reason`` line per rejected entry (removed when none)."""

    path = Path(out) / REJECTED
    if not rejected:
        path.unlink(missing_ok=True)
        return None
    write_text_atomic(path, "".join(f"{intake.shown(name)}: {intake.shown(reason)}\n"
                                    for name, reason in rejected))
    return path


def zero_run(checks, message: str):
    """A SubmissionRun scoring every check zero with ``message`` (submission not taken in)."""

    results = tuple(CheckResult(c.id, c.section, c.name, c.title, c.public, c.points, 0.0,
                                message) for c in checks)
    return SubmissionRun(results, "none", {}, {}, 0.0)


def write_student(out_dir: Path, student: str, run, *, error: str | None = None,
                  report: bool = True, fingerprint: str | None = None) -> dict:
    """Write a student's images, report and (last) ``results.json``, so that a run killed at
    any moment leaves either a complete student or one that the next run grades again."""
    sdir = results_mod.student_dir(out_dir, student)
    images: dict[str, dict[str, str]] = {}
    for r in run.results:
        for kind, img in sorted(r.images.items()):
            rel = f"images/{r.id}.{kind}.png"
            write_bytes_atomic(sdir / rel, png_bytes(img, compress_level=6))
            images.setdefault(r.id, {})[kind] = rel
    results = results_mod.build_results(student, run, images=images, error=error,
                                        fingerprint=fingerprint)
    if report:
        write_report(sdir, results)
    write_text_atomic(sdir / results_mod.RESULTS,
                      json.dumps(results, indent=1, sort_keys=False) + "\n")
    return results


def grade_one(student: str, path: Path, checks, out_dir: Path, *, limits=None,
              run_module=None) -> dict:
    """Take in, grade and write one student; return its results object (never raises for a
    student's sake)."""

    error = None
    digest = intake.fingerprint(path)
    with tempfile.TemporaryDirectory(prefix="lightlab-intake-") as tmp:
        try:
            folder = intake.prepare_submission(path, Path(tmp))
        except intake.IntakeError as exc:
            error = str(exc).splitlines()[0] if str(exc) else "could not be taken in"
            run = zero_run(checks, f"not graded: {error}")
        else:
            run = run_checks(folder, checks, limits=limits, run_module=run_module)
    return write_student(out_dir, student, run, error=error, fingerprint=digest)


def grade_class(subs: Path, out: Path, *, jobs: int = 1, force: bool = False, checks=None,
                limits=None, progress: bool = True, warn=None, students=None) -> dict:
    """Grade every submission in ``subs`` into ``out``; returns counts for the summary line.

    ``students``: ``(accepted, rejected)`` as :func:`autograder.grading.intake.discover` returns
    them, for a layout other than one entry per student (nbgrader's ``submitted/``)."""

    from tqdm import tqdm

    warn = warn or (lambda msg: print(f"lightlab grade: warning: {msg}", file=sys.stderr))
    out.mkdir(parents=True, exist_ok=True)
    keep_private(subs, out)  # the uid-drop level makes these unreadable to student code
    students, rejected = intake.discover(subs) if students is None else students
    for name, reason in rejected:
        warn(f"rejected {intake.shown(repr(name))}: {intake.shown(reason)}")
    write_rejected(out, rejected)
    ids = [sid for sid, _ in students]
    # a complete results.json of the same files is kept; changed files are graded again
    todo = [(sid, p) for sid, p in students
            if force or not is_complete(out, sid, intake.fingerprint(p))]
    checks = all_checks() if checks is None else checks
    prepare(checks)  # reference values and renders once, before the threads start
    failed = 0
    write_grades_csv(out, ids)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(grade_one, sid, p, checks, out, limits=limits): sid
                   for sid, p in todo}
        bar = tqdm(total=len(todo), unit="submission", disable=None if progress else True,
                   file=sys.stderr, desc="grading")
        for fut in as_completed(futures):
            sid = futures[fut]
            try:
                fut.result()
            except Exception as exc:  # noqa: BLE001 - a grader failure on one student
                failed += 1
                warn(f"{sid}: could not be graded ({type(exc).__name__}: {exc})")
            write_grades_csv(out, ids)
            bar.update(1)
        bar.close()
    write_grades_csv(out, ids)
    return {"students": len(ids), "graded": len(todo) - failed, "skipped": len(ids) - len(todo),
            "failed": failed, "rejected": len(rejected)}


def _warn(msg: str) -> None:
    print(f"lightlab grade: warning: {msg}", file=sys.stderr)


def main(*, submissions: Path, out: Path | None = None, jobs: int = 1, force: bool = False,
         allow_weak_isolation: bool = False, nbgrader: Path | None = None,
         assignment: str | None = None) -> int:
    """``lightlab grade``: grade every submission in ``submissions`` into ``out``; with
    ``nbgrader`` (a course folder) ``submissions`` is its ``submitted/<student>/<assignment>/``
    layout and the scores and feedback also go to the course (:mod:`autograder.grading.nbgrader`).
    """
    course = None
    if nbgrader is None:
        if out is None:
            raise LightlabError("--out OUT_DIR is required (it may be left out only with "
                                "--nbgrader)")
        if assignment is not None:
            raise LightlabError("--assignment goes with --nbgrader COURSE_DIR")
    else:
        _check_submissions(submissions)  # a course root is named before the course is opened
        course = nbgrader_course.open_course(Path(nbgrader), Path(submissions), assignment)
        out = course.default_out() if out is None else out
    subs, out = _check_arguments(submissions, out, jobs)
    level = require_isolation(allow_weak_isolation, _warn)
    students = None if course is None else (course.students, course.rejected)
    counts = grade_class(subs, out, jobs=jobs, force=force, warn=_warn, students=students)
    done = None if course is None else nbgrader_course.export(course, out)
    rejected = (f"{counts['rejected']} rejected (listed in {out / REJECTED}), "
                if counts["rejected"] else "")
    print(f"lightlab grade: {counts['graded']} graded, {counts['skipped']} already graded "
          f"(--force to redo), {counts['failed']} failed, {rejected}of {counts['students']} "
          f"accepted submissions; isolation {level}; grades in {out / 'grades.csv'}")
    if done is not None:
        for student in done["missing"]:
            _warn(f"{student}: not written to the gradebook (no complete results.json)")
        print(f"lightlab grade: {len(done['students'])} students of {course.assignment!r} written "
              f"to {course.root}'s gradebook, {done['feedback']} feedback files to its feedback/")
    return 0
