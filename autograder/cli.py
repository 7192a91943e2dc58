"""The ``lightlab`` command line: a thin, lazily importing layer over the commands.

Each command lives in its own module exposing ``configure(parser)`` (add arguments) and
``main(args) -> int``. Nothing heavy is imported until a command runs, so ``lightlab --help``
is instant and a broken optional dependency only affects the command that needs it.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: command name -> (module path, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("autograder.demo", "run the main job on the bundled defaults"),
    "stubs": ("autograder.stubs", "generate the student stubs in chapters/ from solutions/"),
    "notebooks": ("autograder.notebooks", "build the chapter notebooks from their sources"),
    "figures": ("autograder.figures", "draw the chapter's figures for sections 7.1-7.5"),
    "render": ("autograder.reference_renders", "render the chapter's reference images"),
    "grade": ("autograder.grade", "grade a folder of submissions"),
    "check": ("autograder.selfcheck", "run the public checks on your own code"),
    "report": ("autograder.report", "rebuild the HTML feedback reports of a graded folder"),
    "release": ("autograder.release", "build the student bundle (zip), checked free of solutions"),
    "gradescope": ("autograder.gradescope", "build a Gradescope autograder zip"),
}


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (argparse prints the usage block first)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="lightlab",
        description="lightlab: lighting exercises, reference renders and a sandboxed autograder.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(_module=module)
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            p.set_defaults(_missing=True)
            continue
        mod.configure(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    if getattr(args, "_missing", False):
        print(f"lightlab {args.command}: not available in this build", file=sys.stderr)
        return 2
    mod = importlib.import_module(args._module)
    try:
        return int(mod.main(args) or 0)
    except CommandError as exc:
        print(f"lightlab {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"lightlab {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
