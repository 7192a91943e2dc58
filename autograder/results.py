"""Grading results on disk: ``OUT/<student>/results.json`` (Gradescope's format) and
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
import tempfile
from pathlib import Path

import numpy as np

from . import SECTIONS, rubric

#: Version of the extra_data layout, so that ``lightlab report`` can refuse a foreign file.
FORMAT = 1
RESULTS = "results.json"
GRADES = "grades.csv"
CSV_HEADER = ("student", *(name for _, name in SECTIONS), "total")
SECTION_NUMBER = dict((name, num) for num, name in SECTIONS)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: permissions of written files: what a plain ``open()`` would give (mkstemp makes them 0600)
FILE_MODE = 0o666 & ~_umask()


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_text_atomic(path: Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def png_bytes(image: np.ndarray) -> bytes:
    """PNG of an srgb8 (H, W, 3) uint8 image."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8), "RGB").save(buf, "PNG")
    return buf.getvalue()


def _truncate(text: str, limit: int = rubric.OUTPUT_CHARS) -> str:
    if len(text) <= limit:
        return text
    return text[:limit] + f"\n... ({len(text) - limit} more characters cut)"


def _fmt(x: float) -> str:
    return format(round(float(x), 2), "g")


def build_results(student: str, run, *, images: dict | None = None,
                  error: str | None = None, fingerprint: str | None = None) -> dict:
    """The results.json object for one student (``run``: a SubmissionRun).

    ``images``: check id -> {kind: relative PNG path}; ``error``: a one-line reason when the
    submission could not be taken in at all (then every check scored zero).
    """
    sections = run.section_scores()
    total = round(sum(sections.values()), 4)
    tests = []
    per_section_index: dict[str, int] = {}
    for r in run.results:
        per_section_index[r.section] = per_section_index.get(r.section, 0) + 1
        number = f"{SECTION_NUMBER.get(r.section, '?')}.{per_section_index[r.section]}"
        tests.append({
            "name": f"{number} {r.title}",
            "number": number,
            "score": r.score,
            "max_score": r.max_points,
            "status": "passed" if r.score >= r.max_points else "failed",
            "output": r.message,
            "tags": [r.section],
            "visibility": rubric.PUBLIC_VISIBILITY if r.public else rubric.HIDDEN_VISIBILITY,
        })
    lines = [f"lightlab: {_fmt(total)} / {_fmt(sum(rubric.SECTION_MAX.values()))} points"]
    lines += [f"  {SECTION_NUMBER[s]} {s}: {_fmt(sections[s])} / {_fmt(rubric.SECTION_MAX[s])}"
              for s in rubric.SECTION_MAX]
    if error:
        lines.append(f"submission not graded: {error}")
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
            "module_errors": dict(sorted(run.module_errors.items())),
            "captured_output": captured,
            "checks": [{"id": r.id, "section": r.section, "title": r.title,
                        "public": r.public, "images": (images or {}).get(r.id, {})}
                       for r in run.results],
        }},
    }


def write_student(out_dir: Path, student: str, run, *, error: str | None = None,
                  report: bool = True, fingerprint: str | None = None) -> dict:
    """Write a student's images, report and (last) results.json; return the results object."""
    sdir = Path(out_dir) / student
    images: dict[str, dict[str, str]] = {}
    for r in run.results:
        for kind, img in sorted(r.images.items()):
            rel = f"images/{r.id}.{kind}.png"
            write_bytes_atomic(sdir / rel, png_bytes(img))
            images.setdefault(r.id, {})[kind] = rel
    results = build_results(student, run, images=images, error=error, fingerprint=fingerprint)
    if report:
        from .report import write_report

        write_report(sdir, results)
    write_text_atomic(sdir / RESULTS, json.dumps(results, indent=1, sort_keys=False) + "\n")
    return results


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
    data = load_results(Path(out_dir) / student / RESULTS)
    if data is None:
        return False
    return fingerprint is None or data["extra_data"]["lightlab"].get("submission_sha256") == (
        fingerprint)


def grades_rows(out_dir: Path, students) -> list[list[str]]:
    rows = []
    for student in sorted(set(students)):
        data = load_results(Path(out_dir) / student / RESULTS)
        if data is None:
            continue
        sec = data["extra_data"]["lightlab"]["sections"]
        vals = [float(sec[s]) for _, s in SECTIONS]
        rows.append([student, *(_fmt(v) for v in vals), _fmt(sum(vals))])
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
