"""``lightlab gradescope --out autograder.zip``: a Gradescope autograder that runs lightlab.

Gradescope's autograder specification
(https://gradescope-autograders.readthedocs.io/en/latest/specs/): the uploaded zip holds
``setup.sh`` and ``run_autograder`` at its top level and is unpacked to ``/autograder/source``.
``setup.sh`` runs once, as root, while Gradescope builds the image (Ubuntu, ``apt-get``
available, network on); for every submission Gradescope puts the student's files in
``/autograder/submission``, runs ``/autograder/run_autograder`` and reads
``/autograder/results/results.json``.

The bundle built here:

``setup.sh``
    installs python3 (3.11 or newer; ``python3.11`` from apt where the image's is older),
    ``bubblewrap``, and lightlab with its ``grader`` extra into ``/autograder/lightlab-venv``,
    from the source copy ``lightlab/`` in the bundle. The install is *editable* on purpose: the
    sandbox binds NumPy's site-packages into the student's sandbox and masks editable finders,
    so the reference ``solutions`` package stays in ``/autograder/source``, outside the sandbox;
    a regular install would put it into that site-packages. It ends by printing the isolation
    level the image offers.
``run_autograder``
    ``lightlab gradescope-run --root /autograder``: :func:`run_autograder` takes in
    the submission, grades it with every check through :func:`autograder.grading.grade.grade_one`
    (the per-student function of ``lightlab grade``) and writes ``results/results.json`` in exactly
    the format of ``lightlab grade``. Under weaker isolation than bubblewrap it refuses (one line on
    stdout, exit 2, no results file: Gradescope then reports a failed autograder), unless the bundle
    was built with ``--allow-weak-isolation``.
``lightlab/``
    ``pyproject.toml``, ``README.md``, ``autograder/`` and ``solutions/`` of this checkout
    (caches left out). Gradescope keeps the zip private to the course staff, so the solutions
    may travel in it.

The root ``/autograder`` can be moved with ``--root`` (or ``LIGHTLAB_AUTOGRADER_ROOT`` in the
scripts), which is how the tests run the bundle without touching ``/autograder``. The zip is
deterministic (see :func:`autograder.authoring.release.deterministic_zip`).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from autograder import ROOT
from autograder.checks import all_checks, prepare
from autograder.errors import LightlabError
from autograder.fileio import deterministic_zip, write_bytes_atomic, write_text_atomic
from autograder.grading.grade import grade_one, require_isolation
from autograder.sandbox import BUBBLEWRAP, isolation_available

#: Where the scripts live inside the zip, and where the lightlab source copy goes.
SOURCE_COPY = "lightlab"
VENV = "lightlab-venv"
#: Copied into the bundle: the package build file and the two packages graded with.
COPY_FILES = ("pyproject.toml", "README.md")
COPY_PACKAGES = ("autograder", "solutions")
#: Build and JIT caches (Python bytecode, numba's index and cache files) are not sources.
SKIP_SUFFIXES = (".pyc", ".pyo", ".nbi", ".nbc")
SKIP_DIRS = ("__pycache__",)
#: pyproject.toml names a readme; the copy needs one even where the checkout has none yet.
FALLBACK_README = "# lightlab\n\nLighting exercises and a sandboxed autograder.\n"

SETUP_SH = """\
#!/usr/bin/env bash
# lightlab's Gradescope setup: run once, as root, while Gradescope builds the image.
set -euo pipefail
ROOT="${{LIGHTLAB_AUTOGRADER_ROOT:-/autograder}}"
export DEBIAN_FRONTEND=noninteractive
apt-get update
apt-get install -y --no-install-recommends bubblewrap python3 python3-venv python3-pip
PY=python3
if ! python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
    # lightlab needs Python 3.11 or newer (older Ubuntu images ship 3.8-3.10)
    apt-get install -y --no-install-recommends python3.11 python3.11-venv
    PY=python3.11
fi
"$PY" -m venv "$ROOT/{venv}"
"$ROOT/{venv}/bin/python" -m pip install --upgrade pip
# editable: the reference solutions stay in $ROOT/source, outside the student's sandbox
"$ROOT/{venv}/bin/python" -m pip install -e "$ROOT/source/{copy}[grader]"
"$ROOT/{venv}/bin/python" -m autograder.cli gradescope-probe
"""

RUN_AUTOGRADER = """\
#!/usr/bin/env bash
# lightlab's Gradescope entry point: grades /autograder/submission into
# /autograder/results/results.json (the format of `lightlab grade`).
set -euo pipefail
ROOT="${{LIGHTLAB_AUTOGRADER_ROOT:-/autograder}}"
exec "$ROOT/{venv}/bin/python" -m autograder.cli gradescope-run --root "$ROOT"{flags}
"""


def setup_sh() -> str:
    return SETUP_SH.format(venv=VENV, copy=SOURCE_COPY)


def run_autograder_sh(*, allow_weak_isolation: bool = False) -> str:
    flags = " --allow-weak-isolation" if allow_weak_isolation else ""
    return RUN_AUTOGRADER.format(venv=VENV, flags=flags)


def source_files(root: Path) -> list[tuple[str, bytes]]:
    """The lightlab source copy: (name under ``lightlab/``, bytes), sorted."""
    root = Path(root)
    files = []
    for name in COPY_FILES:
        path = root / name
        if path.is_file():
            files.append((name, path.read_bytes()))
        elif name == "README.md":
            files.append((name, FALLBACK_README.encode("utf-8")))
        else:
            raise FileNotFoundError(f"{path} is missing; the bundle cannot be built without it")
    for package in COPY_PACKAGES:
        base = root / package
        if not (base / "__init__.py").is_file():
            raise FileNotFoundError(f"{base} is not a package")
        for path in sorted(base.rglob("*")):
            rel = path.relative_to(root)
            if (not path.is_file() or path.suffix in SKIP_SUFFIXES
                    or any(part in SKIP_DIRS for part in rel.parts)):
                continue
            files.append((rel.as_posix(), path.read_bytes()))
    return sorted(files)


def bundle_bytes(root: Path, *, allow_weak_isolation: bool = False) -> bytes:
    """The autograder zip: setup.sh and run_autograder (mode 0755) plus the source copy."""

    files = [("setup.sh", setup_sh().encode("utf-8")),
             ("run_autograder",
              run_autograder_sh(allow_weak_isolation=allow_weak_isolation).encode("utf-8"))]
    files += [(f"{SOURCE_COPY}/{name}", data) for name, data in source_files(root)]
    return deterministic_zip(files, executables={"setup.sh", "run_autograder"})


# --------------------------------------------------------------------------- inside Gradescope


def _warn(msg: str) -> None:
    # Gradescope shows run_autograder's stdout to the course staff; stderr goes there too.
    print(f"lightlab gradescope: warning: {msg}", file=sys.stderr)


def run_autograder(root: Path, *, allow_weak_isolation: bool = False, checks=None,
                   warn=_warn) -> dict:
    """Grade ``root/submission`` into ``root/results/results.json``; return the results.

    Raises
    ------
    autograder.cli.LightlabError
        Isolation weaker than bubblewrap without ``allow_weak_isolation``, or no submission
        folder (nothing is written then).
    """

    root = Path(root)
    submission = root / "submission"
    if not submission.is_dir():
        raise LightlabError(f"{submission}: no submission folder")
    require_isolation(allow_weak_isolation, warn)
    checks = all_checks() if checks is None else checks
    prepare(checks)
    with tempfile.TemporaryDirectory(prefix="lightlab-gradescope-") as tmp:
        data = grade_one(submission.name, submission, checks, Path(tmp))
    write_text_atomic(root / "results" / "results.json",
                      json.dumps(data, indent=1, sort_keys=False) + "\n")
    return data


def probe_main() -> int:
    """``lightlab gradescope-probe``: print the isolation level this image offers."""

    level = isolation_available()
    note = "" if level == BUBBLEWRAP else (
        " (weaker than bubblewrap: run_autograder will refuse unless the bundle was built "
        "with --allow-weak-isolation)")
    print(f"lightlab: isolation available here: {level}{note}")
    return 0


def run_main(*, root: Path = Path("/autograder"), allow_weak_isolation: bool = False) -> int:
    """``lightlab gradescope-run --root ROOT``: grade ROOT/submission (the bundle's entry)."""
    try:
        data = run_autograder(root, allow_weak_isolation=allow_weak_isolation)
    except LightlabError as exc:
        print(f"lightlab gradescope: error: {exc}")
        return 2
    print(data["output"])
    return 0


# --------------------------------------------------------------------------- lightlab gradescope


def main(*, out: Path, allow_weak_isolation: bool = False) -> int:

    out = Path(out)
    if out.exists() and not out.is_file():
        raise LightlabError(f"--out {out} exists and is not a file")
    if out.suffix.lower() != ".zip":
        raise LightlabError(f"--out: expected a .zip file name, got {out.name!r}")
    try:
        data = bundle_bytes(ROOT, allow_weak_isolation=allow_weak_isolation)
    except FileNotFoundError as exc:
        raise LightlabError(str(exc)) from None
    write_bytes_atomic(out, data)
    weak = " (grades under weak isolation too)" if allow_weak_isolation else ""
    print(f"lightlab gradescope: wrote {out} ({len(data) // 1024} KiB){weak}; upload it as the "
          f"assignment's autograder")
    return 0

