"""Grading results on disk: ``OUT/students/<student>/results.json`` (Gradescope's format) and
``OUT/grades.csv``.

Every file is written atomically (a temporary file in the same folder, then ``os.replace``), and
a student's ``results.json`` is written last, after its images and report: a student is graded
exactly when a valid ``results.json`` exists. ``grades.csv`` is never appended to; it is rebuilt
from the per-student ``results.json`` files, so a run killed at any moment (even ``kill -9``)
loses at most the students in flight and never duplicates a row.

``results.json`` follows the Gradescope autograder specification
(https://gradescope-autograders.readthedocs.io/en/latest/specs/): top-level ``score``,
``output``, ``visibility``, ``stdout_visibility``, ``extra_data`` and a ``tests`` list whose
entries carry ``name``, ``number``, ``score``, ``max_score``, ``status``, ``output``, ``tags`` and
``visibility``. lightlab's own data (section scores, images, isolation, captured output) lives
under ``extra_data["lightlab"]``.
"""

from __future__ import annotations

import csv
import io
import json
import os
import threading
from pathlib import Path

from autograder import SECTIONS
from autograder.fileio import write_text_atomic
from autograder.grading import rubric

#: Version of the extra_data layout, so that ``lightlab report`` can refuse a foreign file.
FORMAT = 1
RESULTS = "results.json"
GRADES = "grades.csv"
#: Students' folders live in ``OUT/students/<id>/``, apart from the grader's own files
#: (``grades.csv``, ``rejected.txt``): no student id can collide with a grader's name.
STUDENTS = "students"


def student_dir(out_dir: Path, student: str) -> Path:
    """``OUT/students/<student>``: where one student's results, report and images go."""
    return Path(out_dir) / STUDENTS / student
CSV_HEADER = ("student", *(name for _, name in SECTIONS), "total")
SECTION_NUMBER = dict((name, num) for num, name in SECTIONS)


def _truncate(text: str, limit: int = rubric.OUTPUT_CHARS) -> str:
    if len(text) <= limit:
        return text
    return text[:limit] + f"\n... ({len(text) - limit} more characters cut)"


def fmt_points(x: float) -> str:
    """Points as printed everywhere (grades.csv, outputs, reports): two decimals at most."""
    return format(round(float(x), 2), "g")



def check_numbers(check_ids) -> dict[str, str]:
    """check id -> its number (``7.1.3``): the section's number and the check's place among
    that section's checks in ``check_ids`` (the grader's order)."""
    out, count = {}, {}
    for cid in check_ids:
        section = cid.partition(".")[0]
        count[section] = count.get(section, 0) + 1
        out[cid] = f"{SECTION_NUMBER.get(section, '?')}.{count[section]}"
    return out


def registry_numbers() -> dict[str, str]:
    """The numbers the full grader gives every check (:func:`check_numbers` of all checks),
    for surfaces that run a subset (``lightlab check``) and still point at the same check."""
    from autograder.checks import all_checks

    return check_numbers(c.id for c in all_checks())


def function_name(qualified: str, section: str) -> str:
    """``srgb_to_linear`` for a function of the check's own module, ``lambert (diffuse.py)``
    for one of another module: the student's terms."""
    module, _, function = qualified.rpartition(".")
    return function if module == section else f"{function} ({module}.py)"


def _what(r) -> str:
    """What is wrong with a check's function, in a student's words: the named mistake, else
    the check's own first failure (what differs, where)."""
    named = getattr(r, "misconception", None)
    if named:
        return str(named.get("explanation") or named.get("title") or "").strip()
    relation = getattr(r, "relation", None) or {}
    if relation.get("words"):
        return str(relation["words"]).strip()
    text = str(getattr(r, "message", "") or "").strip()
    first = text.split(". ", 1)
    if len(first) == 2 and first[0].endswith("cases correct"):
        text = first[1].strip()
    return text.split("; ")[0][:300]


def cause_line(r, by_id: dict, numbers: dict) -> str:
    """The sentence every surface leads with for check result ``r`` ('' when it has no cause):
    which function to fix first and what is wrong with it.

    ``by_id``: check id -> result of the same run (to say what is wrong with a cause that is
    charged in another check); ``numbers``: check id -> ``7.1.3``."""
    found = getattr(r, "cause", None)
    if not found:
        return ""
    fn = str(found.get("function") or "")
    own = getattr(r, "failing", None) or fn
    name = function_name(own, r.section)
    if fn and fn != own:
        cause_name = function_name(fn, r.section)
        other = by_id.get(getattr(r, "cause_check", None) or "")
        see = f" (see {numbers[other.id]})" if other is not None and other.id in numbers else ""
        if other is not None and getattr(r, "public", False) and not other.public:
            # a visible check's text never carries a hidden check's values: its named mistake
            # (no inputs in it) or nothing
            named = other.misconception or {}
            rel = other.relation or {}
            what = str(named.get("explanation") or "").strip() or (
                str(rel.get("words") or "") if rel.get("name") else "")
        else:
            what = _what(other) if other is not None else ""
        if not what and fn in getattr(r, "culprits", ()):
            what = getattr(r, "culprit_words", "")
        line = f"{name} is wrong because {cause_name} is{see}"
        line += f": {what}" if what else "."
        line += "" if line.endswith((".", "!", "?")) else "."
        if getattr(r, "rescued", False):
            line += (f" With a correct {cause_name}, {name} is right: this check keeps its "
                     f"points, the mistake costs them where {cause_name} is checked.")
        return line
    what = _what(r)
    return f"{name} is wrong: {what}" if what else f"{name} is wrong."


#: How the line naming the functions to fix first begins, on every surface.
FIX_FIRST = "fix first, in this order: "


def fix_first_line(functions) -> str:
    """``fix first, in this order: srgb_to_linear (color.py), lambert (diffuse.py)`` for
    ``module.function`` names, each once, in the root-cause order; '' for none."""
    from autograder.judging import callgraph

    names = callgraph.ordered(set(functions))
    if not names:
        return ""
    return FIX_FIRST + ", ".join(f"{f.partition('.')[2]} ({f.partition('.')[0]}.py)"
                                 for f in names)


def fix_first(results) -> list[str]:
    """The causes of a run's failing checks, each once, in the root-cause order (the
    chapter's order of the graded functions: a function before those that call it)."""
    from autograder.judging import callgraph

    return callgraph.ordered({str(r.cause["function"]) for r in results
                              if getattr(r, "cause", None)})


def build_results(student: str, run, *, images: dict | None = None,
                  error: str | None = None, fingerprint: str | None = None,
                  ignored=()) -> dict:
    """The results.json object for one student (``run``: a SubmissionRun).

    ``images``: check id -> {kind: relative PNG path}; ``error``: a one-line reason when the
    submission could not be taken in at all (then every check scored zero); ``ignored``: what
    the submission held besides its modules, not taken in
    (:attr:`autograder.grading.intake.TakenIn.ignored`).
    """
    sections = run.section_scores()
    total = round(sum(sections.values()), 4)
    numbers = check_numbers(r.id for r in run.results)
    by_id = {r.id: r for r in run.results}
    tests = []
    per_section_index: dict[str, int] = {}
    for r in run.results:
        per_section_index[r.section] = per_section_index.get(r.section, 0) + 1
        number = f"{SECTION_NUMBER.get(r.section, '?')}.{per_section_index[r.section]}"
        entry = {
            "name": f"{number} {r.title}",
            "number": number,
            "score": r.score,
            "max_score": r.max_points,
            "status": "passed" if r.score >= r.max_points else "failed",
            "output": r.message,
            "tags": [r.section],
            "visibility": rubric.PUBLIC_VISIBILITY if r.public else rubric.HIDDEN_VISIBILITY,
        }
        diagnosis = getattr(r, "diagnosis", "")
        if diagnosis:
            entry["output"] = f"{r.message}\n{diagnosis}"
        # a module that could not be imported is said so (its message); no function to blame
        lead = cause_line(r, by_id, numbers) if r.section not in run.module_errors else ""
        if lead:  # every surface that shows a test's output leads with what to fix first
            entry["output"] = f"{lead}\n{entry['output']}"
        extra = {}
        misconception = getattr(r, "misconception", None)
        if misconception:
            # Gradescope keeps a test's extra_data; a report or an LMS export counts these
            extra["misconception"] = dict(misconception)
        found = getattr(r, "cause", None)
        if found:
            extra["cause"] = {k: found.get(k) for k in ("function", "relation", "where")}
        if extra:
            entry["extra_data"] = extra
        tests.append(entry)
    pts = fmt_points
    lines = [f"lightlab: {pts(total)} / {pts(sum(rubric.SECTION_MAX.values()))} points"]
    lines += [f"  {SECTION_NUMBER[s]} {s}: {pts(sections[s])} / {pts(rubric.SECTION_MAX[s])}"
              for s in rubric.SECTION_MAX]
    roots = [f for f in fix_first(run.results)
             if f.partition(".")[0] not in run.module_errors]  # those say what to fix
    if roots and not error:
        lines.append(fix_first_line(roots))
    if error:
        lines.append(f"submission not graded: {error}")
    if ignored:
        lines.append(f"not taken in (ignored): {', '.join(ignored)}")
    for module, msg in sorted(run.module_errors.items()):
        lines.append(f"{module}.py: {msg}")
    lines.append(f"student code ran in isolation: {run.isolation}")
    captured = {m: _truncate(t) for m, t in sorted(run.outputs.items())}
    return {
        "score": total,
        "output": "\n".join(lines),
        "visibility": rubric.RESULTS_VISIBILITY,
        "stdout_visibility": rubric.STDOUT_VISIBILITY,
        "tests": tests,
        "extra_data": {"lightlab": {
            "format": FORMAT,
            "student": student,
            "sections": sections,
            "section_max": dict(rubric.SECTION_MAX),
            "isolation": run.isolation,
            "submission_sha256": fingerprint,
            "error": error,
            "ignored": list(ignored),
            "module_errors": dict(sorted(run.module_errors.items())),
            "captured_output": captured,
            "checks": [{"id": r.id, "section": r.section, "title": r.title,
                        "public": r.public, "images": (images or {}).get(r.id, {})}
                       for r in run.results],
        }},
    }


def load_results(path: Path) -> dict | None:
    """The results object at ``path``, or None when it is missing, partial or foreign."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    try:
        lab = data["extra_data"]["lightlab"]
        if lab["format"] != FORMAT or not isinstance(data["tests"], list):
            return None
        {s: float(lab["sections"][s]) for s in rubric.SECTION_MAX}
    except (KeyError, TypeError, ValueError):
        return None
    return data


def is_complete(out_dir: Path, student: str, fingerprint: str | None = None) -> bool:
    """A valid results.json exists, and (given ``fingerprint``) it graded these same files."""
    data = load_results(student_dir(out_dir, student) / RESULTS)
    if data is None:
        return False
    return fingerprint is None or data["extra_data"]["lightlab"].get("submission_sha256") == (
        fingerprint)


def not_graded(out_dir: Path, students) -> list[tuple[str, str]]:
    """``(student, reason)`` for each of ``students`` whose results.json says the submission
    could not be graded at all (it was taken in with nothing to grade)."""
    out = []
    for student in sorted(set(students)):
        data = load_results(student_dir(out_dir, student) / RESULTS)
        if data is not None and data["extra_data"]["lightlab"].get("error"):
            out.append((student, f"not graded: {data['extra_data']['lightlab']['error']}"))
    return out


#: results.json path -> (its stat: inode, size, mtime, ctime; its grades.csv row or None):
#: a class run rebuilds grades.csv after every submission, and reading every results file
#: each time made a class's bookkeeping grow with the square of its size (0.3 ms a file:
#: 12 s of a 200-student run, 5 minutes of a 1,000-student one)
_ROWS: dict[str, tuple[tuple, list[str] | None]] = {}
_ROWS_LOCK = threading.Lock()


def _row(path: Path, student: str) -> list[str] | None:
    try:
        info = os.stat(path)
    except OSError:
        return None
    key = (info.st_ino, info.st_size, info.st_mtime_ns, info.st_ctime_ns)
    with _ROWS_LOCK:
        kept = _ROWS.get(str(path))
    if kept is not None and kept[0] == key:
        return kept[1]
    data = load_results(path)
    row = None
    if data is not None and not data["extra_data"]["lightlab"].get("error"):
        sec = data["extra_data"]["lightlab"]["sections"]
        vals = [float(sec[s]) for _, s in SECTIONS]
        row = [student, *(fmt_points(v) for v in vals), fmt_points(sum(vals))]
    with _ROWS_LOCK:
        _ROWS[str(path)] = (key, row)
    return row


def grades_rows(out_dir: Path, students) -> list[list[str]]:
    """One row per graded student (those not graded at all are listed in rejected.txt).
    A results file unchanged since it was last read here (the same inode, size and times:
    every write replaces the file) gives the row it gave then."""
    rows = []
    for student in sorted(set(students)):
        row = _row(student_dir(out_dir, student) / RESULTS, student)
        if row is not None:
            rows.append(list(row))
    return rows


def write_grades_csv(out_dir: Path, students) -> Path:
    """Rebuild ``OUT/grades.csv`` from the results.json of ``students`` (atomically)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    w.writerows(grades_rows(out_dir, students))
    path = Path(out_dir) / GRADES
    write_text_atomic(path, buf.getvalue())
    return path
