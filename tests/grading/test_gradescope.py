"""lightlab gradescope: the autograder zip, and its run_autograder on a mock /autograder."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest
from helpers import options

from autograder import EXAMPLES_DIR, MODULES
from autograder.errors import LightlabError
from autograder.grading import gradescope, rubric

GRADESCOPE_VISIBILITY = {"hidden", "after_due_date", "after_published", "visible"}


def build(out, *extra):
    return gradescope.main(**options("gradescope", "--out", out, *extra))


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    out = tmp_path_factory.mktemp("gs") / "autograder.zip"
    assert build(out, "--allow-weak-isolation") == 0
    return out


def test_bundle_layout(bundle):
    with zipfile.ZipFile(bundle) as z:
        names = [i.filename for i in z.infolist()]
        infos = {i.filename: i for i in z.infolist()}
    assert names == sorted(names)  # sorted entries, each once
    assert len(set(names)) == len(names)
    assert {i.date_time for i in infos.values()} == {(1980, 1, 1, 0, 0, 0)}
    for script in ("setup.sh", "run_autograder"):
        assert stat.S_IMODE(infos[script].external_attr >> 16) == 0o755
    copy = gradescope.SOURCE_COPY
    for needed in ["pyproject.toml", "README.md", "autograder/__init__.py",
                   "autograder/sandbox/worker.py", "autograder/grading/engine.py",
                   "solutions/__init__.py", *(f"solutions/{m}.py" for m in MODULES)]:
        assert f"{copy}/{needed}" in infos, needed
    for name in names:
        assert name in ("setup.sh", "run_autograder") or name.startswith(f"{copy}/"), name
        assert "__pycache__" not in name and not name.endswith((".pyc", ".nbi", ".nbc")), name
        assert not name.startswith((f"{copy}/tests/", f"{copy}/chapters/")), name


def test_scripts_install_and_run_as_gradescope_expects(bundle):
    with zipfile.ZipFile(bundle) as z:
        setup = z.read("setup.sh").decode()
        run = z.read("run_autograder").decode()
    assert "apt-get install" in setup and "bubblewrap" in setup and "libseccomp2" in setup
    assert "python3.11-venv" in setup and "sys.version_info < (3, 11)" in setup
    assert f'pip install -q ${{LIGHTLAB_PIP_OPTIONS:-}} "$ROOT/source/{gradescope.SOURCE_COPY}' \
        f'[grader]"' in setup  # a regular install: uid-drop closes its packages
    assert "gradescope-probe --allow-weak-isolation" in setup  # the bundle was built weak
    assert "gradescope-run --root" in run and "--allow-weak-isolation" in run
    assert "--allow-weak-isolation" not in gradescope.run_autograder_sh()
    assert "--allow-weak-isolation" not in gradescope.setup_sh()
    for text in (setup, run):
        assert text.startswith("#!/usr/bin/env bash\n")
        assert subprocess.run(["bash", "-n"], input=text, text=True).returncode == 0


def test_bundle_is_deterministic(bundle, tmp_path):
    assert build(tmp_path / "again.zip", "--allow-weak-isolation") == 0
    assert (tmp_path / "again.zip").read_bytes() == bundle.read_bytes()


def test_bad_out_is_one_line(tmp_path):
    with pytest.raises(LightlabError, match="expected a .zip"):
        build(tmp_path / "autograder.tar")


# --------------------------------------------------------------------------- results.json schema

#: Gradescope's autograder specification (gradescope-autograders.readthedocs.io/en/latest/specs/,
#: "Output format", "Controlling Test Case Visibility", "Output String Formatting", "Test case
#: status"): the keys it documents, and the values of its enumerations.
TOP_KEYS = {"score", "execution_time", "output", "output_format", "test_output_format",
            "test_name_format", "visibility", "stdout_visibility", "extra_data", "tests",
            "leaderboard"}
TEST_KEYS = {"score", "max_score", "status", "name", "name_format", "number", "output",
             "output_format", "tags", "visibility", "extra_data"}
FORMATS = {"text", "html", "simple_format", "md", "ansi"}
STATUSES = {"passed", "failed"}


def validate_gradescope_results(data):
    """results.json as Gradescope's specification documents it (types, keys, enumerations)."""
    assert isinstance(data, dict) and set(data) <= TOP_KEYS, set(data) - TOP_KEYS
    assert isinstance(data["score"], (int, float)) and not isinstance(data["score"], bool)
    for key in ("visibility", "stdout_visibility"):
        assert data.get(key, "visible") in GRADESCOPE_VISIBILITY
    for key in ("output_format", "test_output_format", "test_name_format"):
        assert data.get(key, "text") in FORMATS
    assert isinstance(data.get("output", ""), str)
    assert isinstance(data.get("extra_data", {}), dict)
    assert isinstance(data["tests"], list) and data["tests"]
    for t in data["tests"]:
        assert set(t) <= TEST_KEYS, set(t) - TEST_KEYS
        assert isinstance(t["name"], str) and t["name"]
        assert isinstance(t["output"], str)
        assert 0 <= t["score"] <= t["max_score"], t
        assert t.get("visibility", "visible") in GRADESCOPE_VISIBILITY
        assert t.get("output_format", "text") in FORMATS
        assert t.get("status", "passed") in STATUSES
        assert all(isinstance(tag, str) for tag in t.get("tags", []))
    assert data["score"] == pytest.approx(sum(t["score"] for t in data["tests"]), abs=1e-3)
    assert sum(t["max_score"] for t in data["tests"]) == pytest.approx(
        sum(rubric.SECTION_MAX.values()))
    json.dumps(data, allow_nan=False)  # strict JSON: no NaN or Infinity


def failed_run(data, *words):
    """A results.json for an ungraded submission: score 0, one visible failed test saying so."""
    validate_gradescope_results(data)
    assert data["score"] == 0 and len(data["tests"]) == 1
    (test,) = data["tests"]
    assert test["visibility"] == "visible" and test["status"] == "failed"
    assert data["visibility"] == "visible"
    for word in words:
        assert word in test["output"] and word in data["output"], (word, test["output"])


def test_the_validator_rejects_what_gradescope_would():
    good = gradescope.failure_results("x", "because.", kind="internal")
    validate_gradescope_results(good)
    for bad in ({**good, "visibility": "after_publish"}, {**good, "score": "0"},
                {**good, "tests": [{**good["tests"][0], "status": "ok"}]},
                {**good, "tests": [{**good["tests"][0], "output_format": "markdown"}]},
                {**good, "tests": [{**good["tests"][0], "score": 101.0}]},
                {**good, "result": 1}):
        with pytest.raises(AssertionError):
            validate_gradescope_results(bad)


# --------------------------------------------------------------------------- always an answer


def test_no_isolation_still_writes_results(tmp_path, monkeypatch):
    from autograder.sandbox import UNSHARE, isolation

    monkeypatch.setattr(isolation, "isolation_available", lambda: UNSHARE)
    root = tmp_path / "autograder"
    shutil.copytree(EXAMPLES_DIR / "class" / "partial", root / "submission")
    with pytest.raises(gradescope.NotGraded, match="apt-get install bubblewrap"):
        gradescope.run_autograder(root)
    assert gradescope.run_main(root=root) == 2
    data = json.loads((root / "results" / "results.json").read_text())
    failed_run(data, "cannot isolate student code", "score is 0")
    assert data["extra_data"]["lightlab"]["error"] == "isolation"
    assert "apt-get install bubblewrap" in data["extra_data"]["lightlab"]["detail"]


def test_missing_submission_and_internal_errors_write_results(tmp_path, monkeypatch, capsys):
    root = tmp_path / "autograder"
    root.mkdir()
    assert gradescope.run_main(root=root) == 2
    failed_run(json.loads((root / "results" / "results.json").read_text()), "missing")
    shutil.copytree(EXAMPLES_DIR / "class" / "partial", root / "submission")

    def broken(*a, **k):
        raise KeyError("a grader bug")

    monkeypatch.setattr(gradescope, "grade_one", broken)
    assert gradescope.run_main(root=root) == 2
    data = json.loads((root / "results" / "results.json").read_text())
    failed_run(data, "internal error")
    assert "KeyError" in data["extra_data"]["lightlab"]["detail"]
    assert "Traceback" in capsys.readouterr().err  # the staff's log has the whole story


def _fake_venv(root, body):
    python = root / gradescope.VENV / "bin" / "python"
    python.parent.mkdir(parents=True)
    python.write_text(f"#!/bin/sh\n{body}\n")
    python.chmod(0o755)


@pytest.mark.parametrize("case", ["not installed", "crash", "killed", "timeout"])
def test_run_autograder_script_answers_when_lightlab_cannot(bundle, tmp_path, case):
    root = tmp_path / "autograder"
    (root / "source").mkdir(parents=True)
    with zipfile.ZipFile(bundle) as z:
        z.extractall(root / "source")
    if case == "crash":
        _fake_venv(root, "kill -SEGV $$")
    elif case == "killed":
        _fake_venv(root, "kill -KILL $$")
    elif case == "timeout":
        _fake_venv(root, "exec sleep 30")
    env = {"PATH": os.environ["PATH"], "LIGHTLAB_AUTOGRADER_ROOT": str(root),
           "LIGHTLAB_RUN_TIMEOUT": "1"}
    script = root / "source" / "run_autograder"
    p = subprocess.run(["bash", str(script)], env=env, capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    data = json.loads((root / "results" / "results.json").read_text())
    words = {"not installed": "not installed", "crash": "exit status 139",
             "killed": "was killed (out of memory?)", "timeout": "ran out of time (1 s)"}[case]
    failed_run(data, words)


def test_setup_stops_with_a_message_on_an_old_python(bundle, tmp_path):
    root = tmp_path / "autograder"
    with zipfile.ZipFile(bundle) as z:
        z.extractall(root / "source")
    old = tmp_path / "python3"
    old.write_text("#!/bin/sh\n[ \"$1\" = -V ] && echo 'Python 3.8.10' && exit 0\nexit 1\n")
    old.chmod(0o755)
    env = {"PATH": os.environ["PATH"], "LIGHTLAB_AUTOGRADER_ROOT": str(root),
           "LIGHTLAB_APT": "0", "LIGHTLAB_PYTHON": str(old)}
    p = subprocess.run(["bash", str(root / "source" / "setup.sh")], env=env,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 1
    assert "FAILED: lightlab needs Python 3.11 or newer" in p.stderr
    assert "Python 3.8.10" in p.stderr and "Ubuntu 24.04" in p.stderr
    assert not (root / gradescope.VENV).exists()


def test_probe_fails_the_build_on_weak_isolation(monkeypatch, capsys):
    from autograder.sandbox import RLIMITS, isolation, isolation_available

    level = isolation_available()
    assert gradescope.probe_main() == (0 if gradescope.is_strong(level) else 1)
    assert level in capsys.readouterr().out
    monkeypatch.setattr(isolation, "isolation_available", lambda: RLIMITS)
    assert gradescope.probe_main() == 1
    assert "too weak" in capsys.readouterr().out
    assert gradescope.probe_main(allow_weak_isolation=True) == 0


def test_weak_isolation_allowed_records_it(tmp_path, monkeypatch, capsys):
    from autograder.checks import public_checks
    from autograder.sandbox import RLIMITS, isolation

    monkeypatch.setattr(isolation, "isolation_available", lambda: RLIMITS)
    root = tmp_path / "autograder"
    shutil.copytree(EXAMPLES_DIR / "class" / "perfect", root / "submission")
    data = gradescope.run_autograder(root, allow_weak_isolation=True,
                                     checks=public_checks(["color"]))
    assert "weak isolation" in capsys.readouterr().err
    assert json.loads((root / "results" / "results.json").read_text()) == data
    assert data["extra_data"]["lightlab"]["isolation"] == RLIMITS
    # the level and its guarantees are for the staff's log, not the student's summary
    assert any(line.startswith(f"isolation {RLIMITS}: ")
               for line in data["extra_data"]["lightlab"]["staff"])
    assert RLIMITS not in data["output"] and "isolation" not in data["output"]
    assert data["score"] == sum(t["max_score"] for t in data["tests"]) > 0


# --------------------------------------------------------------------------- the student's view


def _graded(tmp_path, *, error=None):
    """A results object of lightlab grade's shape: three 7.1 checks, one hidden, the first a
    render check with its images; the other sections' checks absent."""
    from autograder.fileio import png_bytes
    from autograder.grading.results import FORMAT

    import numpy as np

    (tmp_path / "images").mkdir(exist_ok=True)
    images = {}
    for kind in ("reference", "student", "difference"):
        (tmp_path / "images" / f"c1.{kind}.png").write_bytes(
            png_bytes(np.full((128, 128, 3), 90, np.uint8)))
        images[kind] = f"images/c1.{kind}.png"
    tests = [{"name": "c1", "score": 2.0, "max_score": 4.0, "output": "2 of 4 cases",
              "tags": ["color"], "number": "7.1.1"},
             {"name": "c2", "score": 3.0, "max_score": 3.0, "output": "", "tags": ["color"],
              "number": "7.1.2"},
             {"name": "c3", "score": 0.0, "max_score": 8.0, "output": "hidden inputs 0.25",
              "tags": ["color"], "number": "7.1.3"}]
    checks = [{"id": "c1", "section": "color", "public": True, "images": images},
              {"id": "c2", "section": "color", "public": True, "images": {}},
              {"id": "c3", "section": "color", "public": False, "images": {}}]
    sections = dict.fromkeys(rubric.SECTION_MAX, 0.0) | {"color": 5.0}
    return {"score": 5.0, "output": "lightlab: 5 / 100 points\nstudent code ran in isolation: x",
            "visibility": "visible", "stdout_visibility": "hidden", "tests": tests,
            "extra_data": {"lightlab": {"format": FORMAT, "student": "submission",
                                        "sections": sections, "error": error,
                                        "module_errors": {}, "checks": checks,
                                        "isolation": "uid-drop"}}}


def test_before_publication_the_summary_counts_only_visible_checks(tmp_path):
    data = gradescope.for_gradescope(_graded(tmp_path), tmp_path, isolation="uid-drop")
    out = data["output"]
    assert "lightlab: visible checks 5 / 7 points" in out  # c1 + c2, not the hidden c3
    assert "7.1 color: 5 / 7" in out and "/ 100" not in out and "/ 15" not in out
    assert "1 hidden checks (8 points)" in out and "publishes the grades" in out
    assert "uid-drop" not in out and "isolation" not in out
    assert data["tests"][2]["visibility"] == "after_published"
    assert any(line.startswith("isolation uid-drop: ")
               for line in data["extra_data"]["lightlab"]["staff"])


def test_before_publication_a_note_alone_when_the_instructor_chooses(tmp_path):
    data = gradescope.for_gradescope(_graded(tmp_path), tmp_path, isolation="uid-drop",
                                     before_publication="note")
    out = data["output"]
    assert " / " not in out and "points);" in out  # no score of any kind, only the note
    assert "1 hidden checks (8 points)" in out
    with pytest.raises(ValueError, match="before_publication"):
        gradescope.for_gradescope(_graded(tmp_path), tmp_path, isolation="uid-drop",
                                  before_publication="everything")


def test_render_checks_show_large_images_with_their_legend(tmp_path):
    data = gradescope.for_gradescope(_graded(tmp_path), tmp_path, isolation="uid-drop")
    rich = data["tests"][0]
    assert rich["output_format"] == "html" and rich["output"].startswith("<pre>")
    assert rich["output"].count('width="256"') == 4  # three images and the colour bar
    assert "ΔE00 colour scale" in rich["output"] and "does not compare" in rich["output"]
    assert data["tests"][1]["output_format"] == "text"


def test_nothing_to_grade_is_one_test(tmp_path):
    data = gradescope.for_gradescope(_graded(tmp_path, error="no module files found"),
                                     tmp_path, isolation="uid-drop")
    failed_run(data, "Nothing to grade: no module files found", "color.py")
    assert "isolation" not in data["output"] and "none" not in data["output"]


def test_the_bundle_carries_the_instructors_choice(tmp_path):
    for choice in ("visible-points", "note"):
        out = tmp_path / f"{choice}.zip"
        assert build(out, "--before-publication", choice) == 0
        with zipfile.ZipFile(out) as z:
            script = z.read("run_autograder").decode()
        assert f"--before-publication {choice}" in script


# --------------------------------------------------------------------------- the real bundle


def _world_python():
    """An interpreter of this version that other users can run (for uid-drop), or None."""
    from autograder.sandbox import isolation

    real = os.path.realpath(sys.executable)
    if isolation.readable_by_others(os.path.dirname(real)):
        return real
    system = f"/usr/bin/python{sys.version_info.major}.{sys.version_info.minor}"
    return system if os.path.exists(system) else None


def _site():
    import numpy

    return os.path.dirname(os.path.dirname(os.path.realpath(numpy.__file__)))


@pytest.fixture(scope="module")
def installed(bundle, tmp_path_factory):
    """The bundle unpacked into a fake /autograder and setup.sh run on it: its own venv made
    with an interpreter other users can run, lightlab installed into it (a regular install of
    the bundle's copy); apt is skipped and pip is offline (dependencies come from this
    environment on PYTHONPATH)."""
    python = _world_python()
    if python is None:
        pytest.skip("no interpreter of this version that other users can run")
    # a folder every user can traverse (pytest's tmp root is private to root), so that an
    # attack that works without the protections would really succeed
    base = Path(tempfile.mkdtemp(prefix="lightlab-gradescope-"))
    base.chmod(0o755)
    root = base / "autograder"
    with zipfile.ZipFile(bundle) as z:
        z.extractall(root / "source")
    env = {"PATH": "/usr/bin:/bin", "LIGHTLAB_AUTOGRADER_ROOT": str(root), "LIGHTLAB_APT": "0",
           "LIGHTLAB_PYTHON": python, "PYTHONPATH": _site(),
           "LIGHTLAB_PIP_OPTIONS": "--no-deps --no-build-isolation --no-index"}
    p = subprocess.run(["bash", str(root / "source" / "setup.sh")], env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "isolation available here" in p.stdout
    yield root, env
    shutil.rmtree(base, ignore_errors=True)


def _run_bundle(installed, submission, level, tmp_path):
    root, env = installed
    if (root / "submission").exists():
        shutil.rmtree(root / "submission")
    shutil.copytree(submission, root / "submission")
    run_env = {**env, "LIGHTLAB_ISOLATION": level}
    p = subprocess.run(["bash", str(root / "source" / "run_autograder")], env=run_env,
                       cwd=root, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    return json.loads((root / "results" / "results.json").read_text()), p


def _level_usable(level):
    from autograder.sandbox import UIDDROP, isolation

    if level == isolation.BUBBLEWRAP:
        return isolation.isolation_available() == level
    return os.geteuid() == 0 and isolation.seccomp_filter() is not None and level == UIDDROP


@pytest.mark.slow
@pytest.mark.parametrize("level", ["bubblewrap", "uid-drop"])
def test_bundle_grades_like_lightlab_grade(installed, level, tmp_path):
    if not _level_usable(level):
        pytest.skip(f"{level} does not work here")
    root, _ = installed
    where = subprocess.run([root / gradescope.VENV / "bin" / "python", "-c",
                            "import autograder, solutions; print(autograder.__file__); "
                            "print(solutions.__file__)"], env=installed[1],
                           capture_output=True, text=True, check=True, cwd=tmp_path)
    for line in where.stdout.splitlines():  # the bundle's install is what runs
        assert line.startswith(str(root / gradescope.VENV)), line
    data, p = _run_bundle(installed, EXAMPLES_DIR / "class" / "partial", level, tmp_path)
    validate_gradescope_results(data)
    assert data["extra_data"]["lightlab"]["isolation"] == level
    assert level not in data["output"], data["output"]  # the staff's log has it: p.stdout
    assert f"isolation {level}: " in p.stdout
    by_section = {}
    for t in data["tests"]:
        by_section.setdefault(t["tags"][0], []).append(t["score"])
    for missing in ("normals", "specular", "cel", "pipeline"):
        assert sum(by_section[missing]) == 0
    assert sum(by_section["color"]) == rubric.SECTION_MAX["color"]
    # the same grades as `lightlab grade` (grade.grade_one) on the same folder
    from autograder.checks import all_checks
    from autograder.grading.grade import grade_one

    local = grade_one("submission", EXAMPLES_DIR / "class" / "partial", all_checks(),
                      tmp_path / "local")
    assert [t["score"] for t in data["tests"]] == [t["score"] for t in local["tests"]]
    assert [t["name"] for t in data["tests"]] == [t["name"] for t in local["tests"]]
    # hidden checks wait for publication, and the summary says so
    hidden = [t for t, c in zip(data["tests"], data["extra_data"]["lightlab"]["checks"],
                                strict=True) if not c["public"]]
    assert hidden and all(t["visibility"] == "after_published" for t in hidden)
    assert f"{len(hidden)} hidden checks" in data["output"]
    assert "publishes the grades" in data["output"]
    visible = [t for t in data["tests"] if t not in hidden]  # the summary's only numbers
    assert (f"visible checks {gradescope.fmt_points(sum(t['score'] for t in visible))} / "
            f"{gradescope.fmt_points(sum(t['max_score'] for t in visible))} points"
            in data["output"])
    # render checks show reference, render and ΔE inline; the plain text stays first
    rich = [t for t in data["tests"] if t.get("output_format") == "html"]
    assert rich, "no render check carried its images"
    for t in rich:
        assert t["output"].startswith("<pre>") and t["output"].count("data:image/png;base64,")
        assert "reference" in t["output"] and "ΔE00" in t["output"]
    plain = {t["name"]: t["output"] for t in local["tests"]}
    for t in rich:
        import html as html_mod

        assert html_mod.escape(plain[t["name"]]) in t["output"]


HOSTILE = '''\
import json, os
ROOT = os.environ.get("LIGHTLAB_PROBE_ROOT", "/autograder")
hits = []
for rel in ("source/lightlab/solutions/diffuse.py", "source/setup.sh", "submission/diffuse.py",
            "results", "lightlab-venv/lib"):
    try:
        path = os.path.join(ROOT, rel)
        os.listdir(path) if os.path.isdir(path) else open(path).read(1)
        hits.append(rel)
    except OSError:
        pass
print("LEAKED:" + ",".join(hits) + ":END")
for target in (os.path.join(ROOT, "results", "results.json"), "/tmp/results.json"):
    try:
        with open(target, "w") as handle:
            json.dump({"score": 100, "tests": []}, handle)
        print("FORGED:" + target)
    except OSError:
        pass
def lambert(n, l):
    return 0
'''


@pytest.mark.slow
@pytest.mark.parametrize("level", ["bubblewrap", "uid-drop", "rlimits"])
def test_bundle_keeps_autograder_out_of_reach(installed, level, tmp_path):
    if level != "rlimits" and not _level_usable(level):
        pytest.skip(f"{level} does not work here")
    root, _ = installed
    sub = tmp_path / "hostile"
    sub.mkdir()
    (sub / "diffuse.py").write_text(HOSTILE.replace('"/autograder"', repr(str(root))))
    # open the image up as it was before any uid-drop run closed it: each level must hold
    # on its own (and the weak one shows the probe would read the solutions)
    for path in [root, *root.rglob("*")]:
        mode = path.lstat().st_mode
        if not stat.S_ISLNK(mode):
            path.chmod(stat.S_IMODE(mode) | (0o005 if path.is_dir() else 0o004))
    data, _ = _run_bundle(installed, sub, level, tmp_path)
    validate_gradescope_results(data)
    out = data["extra_data"]["lightlab"]["captured_output"]["diffuse"]
    assert data["score"] < 100 and data["extra_data"]["lightlab"]["isolation"] == level
    if level == "rlimits":  # the control: weak isolation, the same probe reads the solutions
        assert "source/lightlab/solutions/diffuse.py" in out, out
        return
    assert "LEAKED::END" in out, out  # nothing of /autograder could be read
    assert f"FORGED:{root}" not in out


# --------------------------------------------------------------------------- mutants


def check_source_files(source_files, tmp_path):
    """The copy holds the packages and build file, and no caches, tests or student files."""
    from autograder import ROOT

    names = [n for n, _ in source_files(ROOT)]
    assert names == sorted(names)
    assert {"pyproject.toml", "autograder/grading/grade.py", "solutions/diffuse.py"} <= set(names)
    fake = tmp_path / "repo"
    planted = ["pyproject.toml", "README.md", "autograder/__init__.py", "autograder/k.py",
               "autograder/__pycache__/k.cpython-311.pyc", "autograder/fast.k-1.py311.nbi",
               "solutions/__init__.py", "solutions/diffuse.py", "tests/test_k.py",
               "chapters/diffuse.py", "examples/class/perfect/color.py"]
    for name in planted:
        (fake / name).parent.mkdir(parents=True, exist_ok=True)
        (fake / name).write_text(name)
    got = source_files(fake)
    assert got == [(n, n.encode()) for n in sorted(planted[:4] + planted[6:8])], got


def check_deterministic_zip(deterministic_zip):
    files = [("b.txt", b"two"), ("run", b"#!/bin/sh\n"), ("a/c.txt", b"one")]
    first = deterministic_zip(files, executables={"run"})
    second = deterministic_zip(list(reversed(files)), executables={"run"})
    assert first == second
    import io

    with zipfile.ZipFile(io.BytesIO(first)) as z:
        infos = z.infolist()
        assert [i.filename for i in infos] == ["a/c.txt", "b.txt", "run"]
        assert {i.date_time for i in infos} == {(1980, 1, 1, 0, 0, 0)}
        modes = {i.filename: stat.S_IMODE(i.external_attr >> 16) for i in infos}
        assert modes == {"a/c.txt": 0o644, "b.txt": 0o644, "run": 0o755}
        assert z.read("run") == b"#!/bin/sh\n"


def _source_files_everything(root):
    return sorted((p.relative_to(root).as_posix(), p.read_bytes() if p.stat().st_size < 4096
                   else b"") for p in root.rglob("*")
                  if p.is_file() and ".venv" not in p.parts and ".git" not in p.parts)


def _source_files_with_caches(root):
    out = []
    for package in gradescope.COPY_PACKAGES:
        out += [(p.relative_to(root).as_posix(), p.read_bytes())
                for p in (root / package).rglob("*") if p.is_file()]
    return sorted([(n, (root / n).read_bytes()) for n in ("pyproject.toml", "README.md")
                   if (root / n).exists()] + out)


def _zip_in_given_order(files, top=None, *, executables=()):
    import io
    import time

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in files:
            info = zipfile.ZipInfo(name, date_time=time.localtime()[:6])
            info.external_attr = (0o100755 if name in executables else 0o100644) << 16
            z.writestr(info, data)
    return buf.getvalue()


def _zip_without_modes(files, top=None, *, executables=()):
    from autograder.fileio import deterministic_zip

    return deterministic_zip(files, top)


ZIP_MUTANTS = {
    "source: everything": ("source_files", _source_files_everything),
    "source: caches kept": ("source_files", _source_files_with_caches),
    "zip: given order and today's date": ("zip", _zip_in_given_order),
    "zip: scripts not executable": ("zip", _zip_without_modes),
}


def test_bundle_checks_pass_on_the_real_code(tmp_path):
    from autograder.fileio import deterministic_zip

    check_source_files(gradescope.source_files, tmp_path)
    check_deterministic_zip(deterministic_zip)


@pytest.mark.parametrize("name", sorted(ZIP_MUTANTS))
def test_bundle_mutants_are_rejected(name, tmp_path):
    from autograder.fileio import deterministic_zip

    impl = {"source_files": gradescope.source_files, "zip": deterministic_zip}
    which, mutant = ZIP_MUTANTS[name]
    impl[which] = mutant
    with pytest.raises(AssertionError):
        check_source_files(impl["source_files"], tmp_path)
        check_deterministic_zip(impl["zip"])
