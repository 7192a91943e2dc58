"""``lightlab grade SUBMISSIONS_DIR --out OUT_DIR [--jobs N] [--force] [--allow-weak-isolation]``:
grade a class.

For every submission (a folder or a .zip, see :mod:`autograder.intake`): take it in to a clean
private folder, run every check through the sandbox (:mod:`autograder.checks`), and write
``OUT/<student>/`` (images, ``report.html``, then ``results.json``) and rebuild
``OUT/grades.csv``. Properties:

* **resumable**: a student with a complete ``results.json`` is skipped unless ``--force``;
  ``grades.csv`` is rebuilt from the results files, so an interrupted run loses at most the
  students in flight (see :mod:`autograder.results`).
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
from pathlib import Path

#: Entries of the submissions folder that were not graded, one ``name: reason`` line each.
REJECTED = "rejected.txt"


def configure(parser) -> None:
    parser.add_argument("submissions", metavar="SUBMISSIONS_DIR",
                        help="folder with one sub-folder or .zip per student")
    parser.add_argument("--out", required=True, metavar="OUT_DIR",
                        help="where grades.csv and one folder per student are written")
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="submissions graded at the same time (default 1)")
    parser.add_argument("--force", action="store_true",
                        help="grade again students that already have a complete results.json")
    add_isolation_argument(parser)


def _check_arguments(args):
    from .cli import CommandError

    subs = Path(args.submissions)
    if not subs.exists():
        raise CommandError(f"submissions folder {subs} does not exist")
    if not subs.is_dir():
        raise CommandError(f"submissions folder {subs} is not a folder")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CommandError(f"--out {out} exists and is not a folder")
    rs, ro = subs.resolve(), out.resolve()
    if ro == rs or rs in ro.parents:
        raise CommandError(f"--out {out} lies inside the submissions folder {subs}; choose a "
                           f"folder outside it")
    if args.jobs is None or args.jobs < 1:
        raise CommandError(f"--jobs: expected a whole number >= 1, got {args.jobs}")
    return subs, out


#: The refusal when bubblewrap is not usable (one line: what is wrong, how to fix it).
def add_isolation_argument(parser) -> None:
    """The ``--allow-weak-isolation`` flag shared by ``grade``, ``check`` and Gradescope."""
    parser.add_argument("--allow-weak-isolation", action="store_true",
                        help="grade even when bubblewrap is not usable (student code can then "
                             "read, and may write, this machine's files)")


def require_isolation(allow_weak: bool, warn) -> str:
    """The sandbox's isolation level here; refuse anything weaker than bubblewrap unless
    ``allow_weak`` (then ``warn`` one line). The policy itself lives in
    :func:`autograder.sandbox.require_strong_isolation`; this turns it into the command line's
    one-line error.

    Raises
    ------
    autograder.cli.CommandError
        Weak isolation without ``allow_weak``: one line saying how to install bubblewrap.
    """
    from .cli import CommandError
    from .sandbox import BUBBLEWRAP, WeakIsolationError, require_strong_isolation
    from .sandbox.policy import weakness

    try:
        level = require_strong_isolation(allow_weak)
    except WeakIsolationError as exc:
        raise CommandError(str(exc)) from None
    if level != BUBBLEWRAP:
        warn(f"grading with weak isolation {level!r} (no bubblewrap): {weakness(level)}; "
             "the level is recorded in every results.json and report")
    return level


def write_rejected(out: Path, rejected) -> Path | None:
    """``OUT/rejected.txt``: one ``name: reason`` line per rejected entry (removed when none)."""
    from .results import write_text_atomic

    path = Path(out) / REJECTED
    if not rejected:
        path.unlink(missing_ok=True)
        return None
    write_text_atomic(path, "".join(f"{name}: {reason}\n" for name, reason in rejected))
    return path


def zero_run(checks, message: str):
    """A SubmissionRun scoring every check zero with ``message`` (submission not taken in)."""
    from .checks import CheckResult, SubmissionRun

    results = tuple(CheckResult(c.id, c.section, c.name, c.title, c.public, c.points, 0.0,
                                message) for c in checks)
    return SubmissionRun(results, "none", {}, {}, 0.0)


def grade_one(student: str, path: Path, checks, out_dir: Path, *, limits=None,
              run_module=None) -> dict:
    """Take in, grade and write one student; return its results object (never raises for a
    student's sake)."""
    import tempfile

    from . import intake
    from .checks import run_checks
    from .results import write_student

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
                limits=None, progress: bool = True, warn=None) -> dict:
    """Grade every submission in ``subs`` into ``out``; returns counts for the summary line."""
    from concurrent.futures import ThreadPoolExecutor, as_completed

    from tqdm import tqdm

    from . import intake
    from .checks import all_checks, prepare
    from .results import is_complete, write_grades_csv

    warn = warn or (lambda msg: print(f"lightlab grade: warning: {msg}", file=sys.stderr))
    out.mkdir(parents=True, exist_ok=True)
    students, rejected = intake.discover(subs)
    for name, reason in rejected:
        warn(f"rejected {name!r}: {reason}")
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


def main(args) -> int:
    subs, out = _check_arguments(args)
    level = require_isolation(args.allow_weak_isolation, _warn)
    counts = grade_class(subs, out, jobs=args.jobs, force=args.force, warn=_warn)
    rejected = (f"{counts['rejected']} rejected (listed in {out / REJECTED}), "
                if counts["rejected"] else "")
    print(f"lightlab grade: {counts['graded']} graded, {counts['skipped']} already graded "
          f"(--force to redo), {counts['failed']} failed, {rejected}of {counts['students']} "
          f"accepted submissions; isolation {level}; grades in {out / 'grades.csv'}")
    return 0
