"""lightlab gradescope: the autograder zip, and its run_autograder on a mock /autograder."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import zipfile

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


def mock_autograder(tmp_path, archive, submission):
    """/autograder as Gradescope lays it out, with a stand-in for setup.sh's venv: a python
    that imports lightlab from the bundle's source copy (not from this checkout)."""
    root = tmp_path / "autograder"
    (root / "source").mkdir(parents=True)
    (root / "results").mkdir()
    with zipfile.ZipFile(archive) as z:
        z.extractall(root / "source")
    shutil.copytree(submission, root / "submission")
    venv_bin = root / gradescope.VENV / "bin"
    venv_bin.mkdir(parents=True)
    python = venv_bin / "python"
    python.write_text(f"#!/bin/sh\nPYTHONPATH='{root / 'source' / gradescope.SOURCE_COPY}' "
                      f"exec '{sys.executable}' \"$@\"\n")
    python.chmod(0o755)
    return root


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
    assert "apt-get install" in setup and "bubblewrap" in setup and "python3" in setup
    assert f'pip install -e "$ROOT/source/{gradescope.SOURCE_COPY}[grader]"' in setup
    assert "-m autograder.cli gradescope-run --root" in run and "--allow-weak-isolation" in run
    assert "--allow-weak-isolation" not in gradescope.run_autograder_sh()
    for text in (setup, run):
        assert text.startswith("#!/usr/bin/env bash\n")
        assert subprocess.run(["bash", "-n"], input=text, text=True).returncode == 0


def test_bundle_is_deterministic(bundle, tmp_path):
    assert build(tmp_path / "again.zip", "--allow-weak-isolation") == 0
    assert (tmp_path / "again.zip").read_bytes() == bundle.read_bytes()


def test_bad_out_is_one_line(tmp_path):
    with pytest.raises(LightlabError, match="expected a .zip"):
        build(tmp_path / "autograder.tar")


def validate_gradescope_results(data):
    """The parts of Gradescope's results.json specification lightlab relies on."""
    assert isinstance(data["tests"], list) and data["tests"]
    for t in data["tests"]:
        assert isinstance(t["name"], str) and t["name"]
        assert isinstance(t["output"], str)
        assert 0 <= t["score"] <= t["max_score"], t
        assert t.get("visibility", "visible") in GRADESCOPE_VISIBILITY
    assert data["score"] == pytest.approx(sum(t["score"] for t in data["tests"]), abs=1e-3)
    assert data["visibility"] in GRADESCOPE_VISIBILITY
    assert data["stdout_visibility"] in GRADESCOPE_VISIBILITY
    assert sum(t["max_score"] for t in data["tests"]) == pytest.approx(
        sum(rubric.SECTION_MAX.values()))


@pytest.mark.slow
def test_run_autograder_grades_the_submission_like_lightlab_grade(bundle, tmp_path):
    submission = EXAMPLES_DIR / "class" / "partial"  # color.py and diffuse.py only
    root = mock_autograder(tmp_path, bundle, submission)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run([root / gradescope.VENV / "bin" / "python", "-c",
                            "import autograder, solutions; print(autograder.__file__); "
                            "print(solutions.__file__)"],
                           cwd=tmp_path, env=env, capture_output=True, text=True, check=True)
    for line in where.stdout.splitlines():  # the bundle's copy is what runs, not this checkout
        assert line.startswith(str(root / "source" / gradescope.SOURCE_COPY)), line
    env["LIGHTLAB_AUTOGRADER_ROOT"] = str(root)
    p = subprocess.run(["bash", str(root / "source" / "run_autograder")], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    data = json.loads((root / "results" / "results.json").read_text())
    validate_gradescope_results(data)
    by_section = {}
    for t in data["tests"]:
        by_section.setdefault(t["tags"][0], []).append(t["score"])
    for missing in ("normals", "specular", "cel", "pipeline"):
        assert sum(by_section[missing]) == 0
    assert sum(by_section["color"]) == rubric.SECTION_MAX["color"]
    # the same grading as `lightlab grade` (grade.grade_one) on the same folder
    from autograder.checks import all_checks
    from autograder.grading.grade import grade_one

    local = grade_one("submission", root / "submission", all_checks(), tmp_path / "local")
    assert data == local
    assert data["extra_data"]["lightlab"]["isolation"] in p.stdout


def test_run_autograder_refuses_weak_isolation(tmp_path, monkeypatch):
    from autograder.sandbox import UNSHARE, isolation

    monkeypatch.setattr(isolation, "isolation_available", lambda: UNSHARE)
    root = tmp_path / "autograder"
    shutil.copytree(EXAMPLES_DIR / "class" / "partial", root / "submission")
    with pytest.raises(LightlabError, match="apt-get install bubblewrap"):
        gradescope.run_autograder(root)
    assert not (root / "results").exists()
    assert gradescope.run_main(root=root) == 2
    assert not (root / "results").exists()


def test_run_autograder_with_weak_isolation_allowed_records_it(tmp_path, monkeypatch, capsys):
    from autograder.checks import public_checks
    from autograder.sandbox import RLIMITS, isolation

    monkeypatch.setattr(isolation, "isolation_available", lambda: RLIMITS)
    root = tmp_path / "autograder"
    shutil.copytree(EXAMPLES_DIR / "class" / "perfect", root / "submission")
    data = gradescope.run_autograder(root, allow_weak_isolation=True,
                                     checks=public_checks(["color"]))
    assert "weak isolation" in capsys.readouterr().err
    on_disk = json.loads((root / "results" / "results.json").read_text())
    assert on_disk == data
    assert data["extra_data"]["lightlab"]["isolation"] == RLIMITS
    assert data["score"] == sum(t["max_score"] for t in data["tests"]) > 0


def test_probe_prints_the_level(capsys):
    from autograder.sandbox import isolation_available

    assert gradescope.probe_main() == 0
    assert isolation_available() in capsys.readouterr().out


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
