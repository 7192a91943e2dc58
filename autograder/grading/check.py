"""``lightlab check [FOLDER]``: run the public checks on your own code.

The same checks, the same sandbox and the same rubric as the instructor's grader, restricted to
the checks marked public (the hidden ones add more cases and scenes). FOLDER (default: the
current folder) holds your ``color.py`` ... ``pipeline.py``; missing modules are reported and
skipped.

Like ``lightlab grade``, it refuses to run your code without bubblewrap (the sandbox would
then only limit resources) unless you pass ``--allow-weak-isolation``, which is reasonable on
your own machine for your own code: the checks run the same, with weaker walls around them.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from autograder import MODULES, SECTIONS
from autograder.checks import public_checks, run_checks
from autograder.errors import LightlabError
from autograder.grading import intake
from autograder.grading.grade import require_isolation


def format_run(run, checks) -> str:
    """The terminal text for a run of the public checks."""

    number = dict((n, num) for num, n in SECTIONS)
    lines = []
    current = None
    for r in run.results:
        if r.section != current:
            current = r.section
            lines.append(f"\n{number.get(r.section, '')} {r.section}")
        mark = "PASS" if r.score >= r.max_points else ("PART" if r.score > 0 else "FAIL")
        lines.append(f"  {mark} {r.score:5.2f} / {r.max_points:4.1f}  {r.title}")
        if mark != "PASS":
            lines.append(f"       {r.message}")
    got = sum(r.score for r in run.results)
    mx = sum(r.max_points for r in run.results)
    lines.append(f"\npublic checks: {got:.2f} / {mx:.1f} points "
                 f"(the grader also runs hidden checks)")
    for _, msg in sorted(run.module_errors.items()):
        lines.append(f"note: {msg}")
    lines.append(f"your code ran in isolation: {run.isolation}")
    return "\n".join(lines).lstrip("\n")


def main(*, folder: Path = Path("."), section: list[str] | None = None,
         allow_weak_isolation: bool = False) -> int:
    """``lightlab check``: the public checks on the modules in ``folder``."""

    folder = Path(folder)
    if not folder.is_dir():
        raise LightlabError(f"{folder}: no such folder")
    present = [m for m in MODULES if (folder / f"{m}.py").is_file()]
    if not present:
        raise LightlabError(f"{folder}: none of {', '.join(m + '.py' for m in MODULES)} found")
    sections = section or present
    for s in sections:
        if s not in MODULES:
            raise LightlabError(f"--section: expected one of {', '.join(MODULES)}, got {s!r}")
    require_isolation(allow_weak_isolation,
                      lambda msg: print(f"lightlab check: warning: {msg}", file=sys.stderr))
    checks = public_checks(sections)
    # Take the folder in exactly as `lightlab grade` does (only the six module files), so that
    # a self-check never passes code that the grader would not even import.
    with tempfile.TemporaryDirectory(prefix="lightlab-check-") as tmp:
        try:
            taken = intake.prepare_submission(folder, Path(tmp))
        except intake.IntakeError as exc:
            raise LightlabError(str(exc)) from None
        run = run_checks(taken, checks)
    print(format_run(run, checks))
    return 0
