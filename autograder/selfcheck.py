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
from pathlib import Path


def configure(parser) -> None:
    parser.add_argument("folder", nargs="?", default=".", metavar="FOLDER",
                        help="folder with your modules (default: the current folder)")
    parser.add_argument("--section", action="append", metavar="NAME",
                        help="only this section (color, normals, diffuse, specular, cel, "
                             "pipeline); may be repeated")
    from .grade import add_isolation_argument

    add_isolation_argument(parser)


def format_run(run, checks) -> str:
    """The terminal text for a run of the public checks."""
    from . import SECTIONS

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


def main(args) -> int:
    import tempfile

    from . import MODULES, intake
    from .checks import public_checks, run_checks
    from .cli import CommandError
    from .grade import require_isolation

    folder = Path(args.folder)
    if not folder.is_dir():
        raise CommandError(f"{folder}: no such folder")
    present = [m for m in MODULES if (folder / f"{m}.py").is_file()]
    if not present:
        raise CommandError(f"{folder}: none of {', '.join(m + '.py' for m in MODULES)} found")
    sections = args.section or present
    for s in sections:
        if s not in MODULES:
            raise CommandError(f"--section: expected one of {', '.join(MODULES)}, got {s!r}")
    require_isolation(args.allow_weak_isolation,
                      lambda msg: print(f"lightlab check: warning: {msg}", file=sys.stderr))
    checks = public_checks(sections)
    # Take the folder in exactly as `lightlab grade` does (only the six module files), so that
    # a self-check never passes code that the grader would not even import.
    with tempfile.TemporaryDirectory(prefix="lightlab-check-") as tmp:
        try:
            taken = intake.prepare_submission(folder, Path(tmp))
        except intake.IntakeError as exc:
            raise CommandError(str(exc)) from None
        run = run_checks(taken, checks)
    print(format_run(run, checks))
    return 0
