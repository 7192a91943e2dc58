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
    installs the image's python3 when it is 3.11 or newer (Ubuntu 24.04), else ``python3.11``
    from apt (Ubuntu 22.04's universe), plus ``bubblewrap`` and ``libseccomp2``; creates the
    venv ``/autograder/lightlab-venv`` and installs lightlab with its ``grader`` extra from the
    source copy ``lightlab/`` (a regular install: bubblewrap shows student code nothing of that
    site-packages but NumPy, and uid-drop closes lightlab's packages in it). Any unmet
    requirement (no Python 3.11 in apt on Ubuntu 20.04/18.04, apt or pip failing, no isolation
    strong enough) stops the image build with one ``FAILED:`` line; deadsnakes and other
    third-party sources are not used.
``run_autograder``
    ``python -m autograder.cli gradescope-run --root /autograder`` under ``timeout``
    (:data:`RUN_TIMEOUT_S`, below Gradescope's default 10 minutes): :func:`run_autograder` grades
    the submission with every check through :func:`autograder.grading.grade.grade_one` (the
    per-student function of ``lightlab grade``, same scores) and :func:`for_gradescope` adapts
    its results: hidden checks ``after_published``, and until then a summary of only what the
    student may see (the visible checks' points, or with ``--before-publication note`` a
    sentence alone); render checks' reference / render / ΔE images inline (HTML, after the
    plain text) with the heatmap's legend; the isolation level and what it guarantees in the
    staff's log; a submission with nothing to grade as one test. ``results.json`` is ALWAYS
    written: without strong isolation (and without ``--allow-weak-isolation``), for a missing
    submission or an internal error, :func:`run_main` writes score 0 and one visible failed
    test saying why; when lightlab is not installed, crashes or runs out of time, the script
    writes the same shape itself.
``lightlab/``
    ``pyproject.toml``, ``README.md``, ``autograder/`` and ``solutions/`` of this checkout
    (caches left out), or of this installed wheel (its ``autograder/_data`` keeps a copy of
    the checkout's ``pyproject.toml`` and ``README.md``; the course materials there are left
    out, grading does not need them). Gradescope keeps the zip private to the course staff, so
    the solutions may travel in it.

The root ``/autograder`` can be moved with ``--root`` (or ``LIGHTLAB_AUTOGRADER_ROOT`` in the
scripts), which is how the tests run the bundle without touching ``/autograder``. The zip is
deterministic (see :func:`autograder.authoring.release.deterministic_zip`).
"""

from __future__ import annotations

import base64
import html
import json
import sys
import tempfile
import traceback
from pathlib import Path

import numpy as np

from autograder import DATA_PACKAGE_DIR, ROOT, SOLUTIONS_DIR
from autograder.checks import all_checks, prepare
from autograder.errors import LightlabError
from autograder.fileio import deterministic_zip, png_bytes, write_bytes_atomic, write_text_atomic
from autograder.grading import rubric
from autograder.grading.grade import grade_one, require_isolation
from autograder.grading.report import IMAGE_ORDER
from autograder.grading.results import (SECTION_NUMBER, fix_first_line, fmt_points,
                                         student_dir)
from autograder.sandbox import is_strong, keep_private
from autograder.sandbox import isolation as iso
from autograder.sandbox.policy import INSTALL_HINT, weakness
from autograder.sandbox.seccomp import unavailable_reason as seccomp_unavailable

#: Where the scripts live inside the zip, and where the lightlab source copy goes.
SOURCE_COPY = "lightlab"
VENV = "lightlab-venv"
#: Copied into the bundle: the package build file and the two packages graded with.
COPY_FILES = ("pyproject.toml", "README.md")
COPY_PACKAGES = ("autograder", "solutions")
#: Build and JIT caches (Python bytecode, numba's index and cache files) are not sources.
SKIP_SUFFIXES = (".pyc", ".pyo", ".nbi", ".nbc")
#: An installed wheel's package data (chapters, examples) is not needed to grade.
SKIP_DIRS = ("__pycache__", DATA_PACKAGE_DIR)
#: pyproject.toml names a readme; the copy needs one even where the checkout has none yet.
FALLBACK_README = "# lightlab\n\nLighting exercises and a sandboxed autograder.\n"

#: Whole-run time limit of run_autograder (seconds): below Gradescope's default limit of 10
#: minutes, so that a run out of time still writes its results.json (override in the image with
#: LIGHTLAB_RUN_TIMEOUT, e.g. after raising the assignment's limit).
RUN_TIMEOUT_S = 540
#: Visibility of the hidden checks on Gradescope: until the course staff publishes the grades.
HIDDEN_ON_GRADESCOPE = "after_published"
#: Side of the images inlined into a test's output (pixels): larger renders are scaled down
#: (nearest neighbour), smaller ones shown at this size, pixelated.
INLINE_IMAGE_PX = 256
#: What a student's summary shows before the staff publishes the grades (the instructor's
#: choice, ``lightlab gradescope --before-publication``): the visible checks' points, or a
#: plain sentence that the total includes hidden checks.
BEFORE_PUBLICATION = ("visible-points", "note")
#: Ubuntu images Gradescope offers, and what setup.sh does on each (the README repeats it).
IMAGES = {
    "Ubuntu 24.04": "python3 is 3.12: used as is",
    "Ubuntu 22.04": "python3 is 3.10: python3.11 and python3.11-venv come from apt (universe)",
    "Ubuntu 20.04 / 18.04": "no Python 3.11 in apt: setup.sh stops with a message naming "
                            "the images that work",
}

SETUP_SH = """\
#!/usr/bin/env bash
# lightlab's Gradescope setup: run once, as root, while Gradescope builds the image.
# It installs the image's python3 (3.11 or newer; python3.11 from apt on Ubuntu 22.04),
# bubblewrap and libseccomp2 (the sandbox), and lightlab into a venv; it ends by checking that
# student code can be isolated here. Any unmet requirement stops the build with one message.
# Knobs (for testing the bundle outside Gradescope): LIGHTLAB_AUTOGRADER_ROOT, LIGHTLAB_APT=0,
# LIGHTLAB_PYTHON, LIGHTLAB_PIP_OPTIONS.
set -euo pipefail
ROOT="${{LIGHTLAB_AUTOGRADER_ROOT:-/autograder}}"
VENV="$ROOT/{venv}"
fail() {{ echo "lightlab setup.sh: FAILED: $*" >&2; exit 1; }}
new_enough() {{ "$1" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; }}
if [ "${{LIGHTLAB_APT:-1}}" != 0 ]; then
    command -v apt-get >/dev/null 2>&1 \\
        || fail "no apt-get: choose one of Gradescope's Ubuntu images"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q || fail "apt-get update failed (is the network on while the image builds?)"
    apt-get install -y -q --no-install-recommends python3 python3-venv python3-pip \\
        bubblewrap libseccomp2 ca-certificates \\
        || fail "apt-get install of python3, bubblewrap and libseccomp2 failed"
fi
PY="${{LIGHTLAB_PYTHON:-python3}}"
if ! new_enough "$PY" && [ -z "${{LIGHTLAB_PYTHON:-}}" ]; then
    # Ubuntu 22.04 ships 3.10; its universe component has 3.11
    if [ "${{LIGHTLAB_APT:-1}}" != 0 ] && apt-get install -y -q --no-install-recommends \\
            python3.11 python3.11-venv; then
        PY=python3.11
    fi
fi
new_enough "$PY" || fail "lightlab needs Python 3.11 or newer and this image offers \\
$("$PY" -V 2>&1 || echo no python3) with no python3.11 in apt: choose the Ubuntu 24.04 \\
(or 22.04) base image in the assignment's autograder settings"
"$PY" -m venv "$VENV" || fail "could not create a venv with $PY (python3-venv missing?)"
# a regular install: the uid-drop level closes its packages to student code; bubblewrap never
# shows this venv's site-packages to it beyond NumPy
# shellcheck disable=SC2086
"$VENV/bin/python" -m pip install -q ${{LIGHTLAB_PIP_OPTIONS:-}} "$ROOT/source/{copy}[grader]" \\
    || fail "pip could not install lightlab and its dependencies (network? disk space?)"
"$VENV/bin/python" -m autograder.cli gradescope-probe{probe_flags} \\
    || fail "student code cannot be isolated in this image (see the line above)"
"""

RUN_AUTOGRADER = """\
#!/usr/bin/env bash
# lightlab's Gradescope entry point: grades $ROOT/submission into $ROOT/results/results.json.
# It always leaves a results.json: lightlab writes one for every failure it can see (no
# isolation, an internal error), and this script writes one when lightlab itself did not
# (not installed, crashed, or still running after LIGHTLAB_RUN_TIMEOUT seconds).
set -uo pipefail
ROOT="${{LIGHTLAB_AUTOGRADER_ROOT:-/autograder}}"
RESULTS="$ROOT/results/results.json"
LIMIT="${{LIGHTLAB_RUN_TIMEOUT:-{timeout}}}"
mkdir -p "$ROOT/results"
rm -f "$RESULTS"
status=0
if [ -x "$ROOT/{venv}/bin/python" ]; then
    timeout --kill-after=10 "$LIMIT" "$ROOT/{venv}/bin/python" -m autograder.cli \\
        gradescope-run --root "$ROOT"{flags} || status=$?
else
    status=127
fi
if [ ! -s "$RESULTS" ]; then
    case "$status" in
        124) why="the autograder ran out of time ($LIMIT s) before writing its results" ;;
        137) if [ "$SECONDS" -ge "$LIMIT" ]; then
                why="the autograder ran out of time ($LIMIT s) before writing its results"
            else
                why="the autograder was killed (out of memory?) before writing its results"
            fi ;;
        127) why="lightlab is not installed in this autograder image (setup.sh did not finish)" ;;
        *) why="the autograder stopped unexpectedly (exit status $status)" ;;
    esac
    fallback='{fallback}'
    printf '%s\\n' "${{fallback//@WHY@/$why}}" > "$RESULTS"
    echo "lightlab run_autograder: $why; wrote a score-0 results.json" >&2
fi
exit 0
"""


def _total_points() -> float:
    return float(sum(rubric.SECTION_MAX.values()))


def failure_results(title: str, student_text: str, *, kind: str, staff_text: str = "") -> dict:
    """A results.json for a submission that could not be graded: score 0 and one visible test
    saying why (``kind``: "isolation", "internal", "timeout", "submission", "setup")."""
    output = (f"lightlab could not grade this submission: {student_text} Nothing of it was "
              "graded, so the score is 0; submit again once the course staff has fixed it.")
    return {
        "score": 0.0,
        "output": output,
        "output_format": "text",
        "visibility": "visible",
        "stdout_visibility": "hidden",
        "tests": [{"name": f"lightlab: {title}", "score": 0.0, "max_score": _total_points(),
                   "status": "failed", "output": output, "output_format": "text",
                   "visibility": "visible"}],
        "extra_data": {"lightlab": {"error": kind, "detail": staff_text or student_text}},
    }


def setup_sh(*, allow_weak_isolation: bool = False) -> str:
    flags = " --allow-weak-isolation" if allow_weak_isolation else ""
    return SETUP_SH.format(venv=VENV, copy=SOURCE_COPY, probe_flags=flags)


def run_autograder_sh(*, allow_weak_isolation: bool = False,
                      before_publication: str = BEFORE_PUBLICATION[0]) -> str:
    if before_publication not in BEFORE_PUBLICATION:
        raise ValueError(f"before_publication: expected one of {BEFORE_PUBLICATION}")
    flags = " --allow-weak-isolation" if allow_weak_isolation else ""
    flags += f" --before-publication {before_publication}"
    fallback = failure_results("the autograder did not finish", "@WHY@.", kind="setup")
    text = json.dumps(fallback, ensure_ascii=True)
    assert "'" not in text and "\\" not in text  # safe inside single quotes and ${//}
    return RUN_AUTOGRADER.format(venv=VENV, flags=flags, timeout=RUN_TIMEOUT_S,
                                 fallback=text)


def package_dirs() -> dict[str, Path]:
    """Where this lightlab's two packages are: the checkout's folders, or site-packages."""
    return {"autograder": Path(__file__).resolve().parent.parent, "solutions": SOLUTIONS_DIR}


def source_files(root: Path, packages: dict[str, Path] | None = None) -> list[tuple[str, bytes]]:
    """The lightlab source copy: (name under ``lightlab/``, bytes), sorted.

    ``root`` holds ``pyproject.toml`` and ``README.md`` (a checkout, or an installed wheel's
    ``autograder/_data``); ``packages`` maps each of :data:`COPY_PACKAGES` to its folder
    (default: ``root/<name>``)."""
    root = Path(root)
    packages = packages or {name: root / name for name in COPY_PACKAGES}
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
        base = Path(packages[package])
        if not (base / "__init__.py").is_file():
            raise FileNotFoundError(f"{base} is not a package")
        for path in sorted(base.rglob("*")):
            rel = Path(package) / path.relative_to(base)
            if (not path.is_file() or path.suffix in SKIP_SUFFIXES
                    or any(part in SKIP_DIRS for part in rel.parts)):
                continue
            files.append((rel.as_posix(), path.read_bytes()))
    return sorted(files)


def bundle_bytes(root: Path, *, allow_weak_isolation: bool = False,
                 packages: dict[str, Path] | None = None,
                 before_publication: str = BEFORE_PUBLICATION[0]) -> bytes:
    """The autograder zip: setup.sh and run_autograder (mode 0755) plus the source copy."""

    files = [("setup.sh", setup_sh(allow_weak_isolation=allow_weak_isolation).encode("utf-8")),
             ("run_autograder",
              run_autograder_sh(allow_weak_isolation=allow_weak_isolation,
                                before_publication=before_publication).encode("utf-8"))]
    files += [(f"{SOURCE_COPY}/{name}", data) for name, data in source_files(root, packages)]
    return deterministic_zip(files, executables={"setup.sh", "run_autograder"})


# --------------------------------------------------------------------------- inside Gradescope


def _warn(msg: str) -> None:
    # Gradescope shows run_autograder's stdout to the course staff; stderr goes there too.
    print(f"lightlab gradescope: warning: {msg}", file=sys.stderr)


class NotGraded(LightlabError):
    """The submission cannot be graded here (isolation, no submission): one line, and a
    results.json that says so."""

    def __init__(self, title: str, student_text: str, staff_text: str, kind: str):
        super().__init__(staff_text)
        self.title, self.student_text, self.kind = title, student_text, kind


def _results_path(root: Path) -> Path:
    return Path(root) / "results" / "results.json"


def write_results(root: Path, data: dict) -> Path:
    path = _results_path(root)
    write_text_atomic(path, json.dumps(data, indent=1, sort_keys=False) + "\n")
    return path


def _small_png(path: Path) -> bytes | None:
    """The PNG at ``path``, scaled down (nearest neighbour) to at most INLINE_IMAGE_PX a side."""
    from PIL import Image

    try:
        with Image.open(path) as img:
            pixels = np.asarray(img.convert("RGB"))
    except (OSError, ValueError):
        return None
    step = max(1, -(-max(pixels.shape[:2]) // INLINE_IMAGE_PX))
    return png_bytes(pixels[::step, ::step])


def _legend_html() -> str:
    """The ΔE00 heatmap's colour bar and its key (the report's, smaller)."""
    from autograder.grading.report import colour_bar, outside_swatch

    uri = "data:image/png;base64," + base64.b64encode(png_bytes(colour_bar())).decode("ascii")
    jnd, top = fmt_points(rubric.DELTA_E_JND), fmt_points(rubric.HEATMAP_MAX_DELTA_E)
    return (f'<div><img src="{uri}" alt="ΔE00 colour scale" width="{INLINE_IMAGE_PX}" '
            f'height="16"><br><small>ΔE00 heatmap: black 0 to white {top} and more; the cyan '
            f'line is the threshold {jnd} (a pixel below it matches); '
            f'<span style="background:{outside_swatch()};color:{outside_swatch()}">__</span> '
            f"pixels the check does not compare</small></div>")


def _html_output(text: str, images: dict[str, str], sdir: Path) -> str | None:
    """A test's output as Gradescope HTML: the plain text first, then the images inline (data
    URIs) at INLINE_IMAGE_PX, the heatmap's legend under them; None when no image could be
    read."""
    figures = []
    for kind, caption in IMAGE_ORDER:
        rel = images.get(kind)
        data = _small_png(sdir / rel) if rel else None
        if data is None:
            continue
        uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        figures.append(f'<figure style="display:inline-block;margin:0 1em 0 0">'
                       f'<img src="{uri}" alt="{html.escape(caption)}" width="{INLINE_IMAGE_PX}"'
                       f' style="image-rendering:pixelated">'
                       f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    if not figures:
        return None
    legend = _legend_html() if "difference" in images else ""
    return f"<pre>{html.escape(text)}</pre>\n<div>{''.join(figures)}</div>{legend}"


def _student_summary(data: dict, hidden: list[dict], before_publication: str) -> str:
    """The summary a student sees before publication: never a number that counts hidden
    checks, so no total or section points minus the visible tests reveal how they went."""
    lab = data["extra_data"]["lightlab"]
    pts = fmt_points
    if not hidden:
        lines = [f"lightlab: {pts(data['score'])} / {pts(_total_points())} points"]
        lines += [f"  {SECTION_NUMBER[s]} {s}: {pts(lab['sections'][s])} / "
                  f"{pts(rubric.SECTION_MAX[s])}" for s in rubric.SECTION_MAX]
    else:
        hidden_points = sum(t["max_score"] for t in hidden)
        lines = []
        if before_publication == "visible-points":
            shut = {id(t) for t in hidden}
            visible = [t for t in data["tests"] if id(t) not in shut]
            got = sum(t["score"] for t in visible)
            mx = sum(t["max_score"] for t in visible)
            lines.append(f"lightlab: visible checks {pts(got)} / {pts(mx)} points")
            for s in rubric.SECTION_MAX:
                mine = [t for t in visible if t.get("tags") == [s]]
                lines.append(f"  {SECTION_NUMBER[s]} {s}: {pts(sum(t['score'] for t in mine))}"
                             f" / {pts(sum(t['max_score'] for t in mine))}")
        lines.append(f"Your score also counts {len(hidden)} hidden checks "
                     f"({pts(hidden_points)} points); they, and your total, are shown once the "
                     f"course staff publishes the grades.")
    # what to fix first, from the checks the student sees now (a hidden check's verdict, and
    # so its cause, waits with the check)
    shut = {id(t) for t in hidden}
    causes = [str(found["function"]) for t in data["tests"] if id(t) not in shut
              for found in [(t.get("extra_data") or {}).get("cause")]
              if isinstance(found, dict) and found.get("function")]
    ordered = fix_first_line(causes)
    if ordered:
        lines.append(ordered)
    for module, msg in sorted(lab.get("module_errors", {}).items()):
        lines.append(f"{module}.py: {msg}")
    lines.append("Your code ran in a sandbox; only the values your functions returned were "
                 "graded.")
    return "\n".join(lines)


def _nothing_to_grade(data: dict, error: str) -> dict:
    """The submission held nothing to grade: one visible test saying why (not one line per
    check), score 0."""
    wanted = ", ".join(f"{m}.py" for m in rubric.SECTION_MAX)
    output = (f"Nothing to grade: {error}. Submit your modules ({wanted}) as files, or as "
              f"one zip of them.")
    return {"score": 0.0, "output": output, "output_format": "text", "visibility": "visible",
            "stdout_visibility": data.get("stdout_visibility", "hidden"),
            "tests": [{"name": "lightlab: nothing to grade", "score": 0.0,
                       "max_score": _total_points(), "status": "failed", "output": output,
                       "output_format": "text", "visibility": "visible"}],
            "extra_data": data["extra_data"]}


def for_gradescope(data: dict, sdir: Path, *, isolation: str,
                   before_publication: str = BEFORE_PUBLICATION[0]) -> dict:
    """``lightlab grade``'s results object as Gradescope shows it: hidden checks wait for the
    staff to publish (``after_published``), the summary shows only what the student may see
    before then (``before_publication``), render checks carry their reference / render / ΔE
    images inline in HTML with the heatmap's legend, and what is for the staff (the isolation
    and its guarantees) goes to ``extra_data.lightlab.staff``, which :func:`run_main` prints
    to the log students do not see."""
    if before_publication not in BEFORE_PUBLICATION:
        raise ValueError(f"before_publication: expected one of {BEFORE_PUBLICATION}, got "
                         f"{before_publication!r}")
    data = json.loads(json.dumps(data))  # a deep copy of plain JSON
    lab = data["extra_data"]["lightlab"]
    lab["seccomp"] = iso.seccomp_filter() is not None
    lab["staff"] = [f"isolation {isolation}: {weakness(isolation)}",
                    f"seccomp filter: {'on' if lab['seccomp'] else 'off'}"]
    if lab.get("error"):
        return _nothing_to_grade(data, lab["error"])
    hidden = []
    for test, check in zip(data["tests"], lab["checks"], strict=True):
        if not check["public"]:
            test["visibility"] = HIDDEN_ON_GRADESCOPE
            hidden.append(test)
        test["output_format"] = "text"
        rich = _html_output(test["output"], check.get("images") or {}, sdir)
        if rich is not None:
            test["output_format"] = "html"
            test["output"] = rich
    data["output"] = _student_summary(data, hidden, before_publication)
    data["output_format"] = "text"
    return data


def run_autograder(root: Path, *, allow_weak_isolation: bool = False, checks=None,
                   warn=_warn, before_publication: str = BEFORE_PUBLICATION[0]) -> dict:
    """Grade ``root/submission`` into ``root/results/results.json``; return the results.

    Raises
    ------
    NotGraded
        No strong isolation here (without ``allow_weak_isolation``) or no submission folder;
        :func:`run_main` turns it into a results.json that says so.
    """
    root = Path(root)
    submission = root / "submission"
    if not submission.is_dir():
        raise NotGraded("no submission", "the submission folder was missing.",
                        f"{submission}: no submission folder", "submission")
    try:
        level = require_isolation(allow_weak_isolation, warn)
    except LightlabError as exc:
        raise NotGraded("no safe isolation for your code",
                        "this autograder image cannot isolate student code safely, so your "
                        "code was not run.", str(exc), "isolation") from None
    keep_private(root)  # uid-drop: /autograder (source, submission, results) closed to it
    checks = all_checks() if checks is None else checks
    prepare(checks)
    with tempfile.TemporaryDirectory(prefix="lightlab-gradescope-") as tmp:
        data = grade_one(submission.name, submission, checks, Path(tmp))
        data = for_gradescope(data, student_dir(Path(tmp), submission.name), isolation=level,
                              before_publication=before_publication)
    write_results(root, data)
    return data


def probe_main(*, allow_weak_isolation: bool = False) -> int:
    """``lightlab gradescope-probe``: print the isolation level this image offers; exit 1 when
    it is too weak to grade with (setup.sh then stops the image build)."""
    level = iso.isolation_available()
    filt = "on" if iso.seccomp_filter() is not None else f"off ({seccomp_unavailable()})"
    abi = iso.landlock_abi()
    closure = f"Landlock ABI {abi}" if abi else "no Landlock in this kernel"
    print(f"lightlab: isolation available here: {level} (seccomp filter {filt}, {closure}): "
          f"{weakness(level)}")
    if is_strong(level) or allow_weak_isolation:
        return 0
    print(f"lightlab: {level!r} is too weak to grade with: {INSTALL_HINT}; or rebuild the "
          "bundle with `lightlab gradescope --allow-weak-isolation` to grade anyway")
    return 1


def run_main(*, root: Path = Path("/autograder"), allow_weak_isolation: bool = False,
             before_publication: str = BEFORE_PUBLICATION[0]) -> int:
    """``lightlab gradescope-run --root ROOT``: grade ROOT/submission (the bundle's entry).

    Always writes ``ROOT/results/results.json``: the grades, or score 0 with a visible test
    saying why nothing was graded. Exit 0 when graded, 2 when not (the log says why)."""
    root = Path(root)
    try:
        data = run_autograder(root, allow_weak_isolation=allow_weak_isolation,
                              before_publication=before_publication)
    except NotGraded as exc:
        print(f"lightlab gradescope: not graded: {exc}")
        write_results(root, failure_results(exc.title, exc.student_text, kind=exc.kind,
                                            staff_text=str(exc)))
        return 2
    except Exception as exc:  # noqa: BLE001 - a grader bug still owes the student an answer
        traceback.print_exc()
        line = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
        write_results(root, failure_results(
            "internal error", "the autograder itself failed (an internal error, not your "
            "code's fault).", kind="internal", staff_text=line))
        print(f"lightlab gradescope: internal error: {line}")
        return 2
    print(data["output"])
    for line in data["extra_data"]["lightlab"].get("staff", []):  # the staff's log only
        print(f"lightlab gradescope: {line}")
    return 0


# --------------------------------------------------------------------------- lightlab gradescope


def main(*, out: Path, allow_weak_isolation: bool = False,
         before_publication: str = BEFORE_PUBLICATION[0]) -> int:

    out = Path(out)
    if out.exists() and not out.is_file():
        raise LightlabError(f"--out {out} exists and is not a file")
    if out.suffix.lower() != ".zip":
        raise LightlabError(f"--out: expected a .zip file name, got {out.name!r}")
    try:
        data = bundle_bytes(ROOT, allow_weak_isolation=allow_weak_isolation,
                            packages=package_dirs(), before_publication=before_publication)
    except FileNotFoundError as exc:
        raise LightlabError(str(exc)) from None
    write_bytes_atomic(out, data)
    weak = " (grades under weak isolation too)" if allow_weak_isolation else ""
    print(f"lightlab gradescope: wrote {out} ({len(data) // 1024} KiB){weak}; upload it as the "
          f"assignment's autograder, on the Ubuntu 24.04 (or 22.04) base image")
    return 0

