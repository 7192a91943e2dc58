"""What student code may import (rubric.ALLOWED_PACKAGES): one rule, said up front, the same
in the grader (grade and check go through the engine) and in the students' selfcheck.py."""

from __future__ import annotations

import ast
import inspect
import subprocess
import sys

from autograder import MODULES
from autograder.authoring import selfcheck_data, selfcheck_script
from autograder.checks import all_checks
from autograder.checks import imports as rule
from autograder.grading import rubric
from autograder.grading.engine import run_checks

MESSAGE = ("color.py imports colour, which the grader does not provide: only the standard "
           "library and numpy are available")


def _dump(fn):
    return ast.dump(ast.parse(inspect.getsource(fn)))


def test_the_students_copy_of_the_rule_is_the_graders():
    for name in ("foreign_imports", "import_message"):
        assert _dump(getattr(rule, name)) == _dump(getattr(selfcheck_script, name)), name


def test_foreign_imports_sees_every_form_and_allows_stdlib_numpy_and_siblings():
    src = ("import math, numpy as np\nimport os.path\nfrom diffuse import lambert\n"
           "import scipy.linalg\nfrom colour import delta_E\nimport importlib\n"
           "m = importlib.import_module('numba')\nt = __import__('torch')\n"
           "from . import x\nimport scipy\n")
    assert rule.foreign_imports(src, rubric.ALLOWED_PACKAGES, MODULES) == \
        ["scipy", "colour", "numba", "torch"]
    assert rule.foreign_imports("import numpy\nimport json\n", ("numpy",), MODULES) == []
    assert rule.foreign_imports("def broken(:\n", ("numpy",)) == []
    assert rule.foreign_imports("import scipy\n", ("numpy", "scipy")) == []
    assert rule.import_message("color", ["colour"], ("numpy",)) == MESSAGE


def _with_colour(reference, dest):
    dest.mkdir()
    for m in MODULES:
        text = (reference / f"{m}.py").read_text()
        if m == "color":
            text = "import colour  # a package the course does not allow\n" + text
        (dest / f"{m}.py").write_text(text)
    return dest


def test_the_grader_says_up_front_what_is_not_available(reference_submission, tmp_path):
    folder = _with_colour(reference_submission, tmp_path / "sub")
    checks = [c for c in all_checks() if c.section in ("color", "diffuse")]
    run = run_checks(folder, checks)
    color = [r for r in run.results if r.section == "color"]
    assert color and all(r.score == 0 and r.message == MESSAGE for r in color)
    assert run.module_errors["color"] == MESSAGE
    assert all(r.score == r.max_points for r in run.results if r.section == "diffuse")


def test_the_grader_parses_each_module_once(reference_submission, tmp_path, monkeypatch):
    # the import rule and the call graph read one syntax tree per module, and the rule says
    # the same with that tree as with the source alone
    folder = _with_colour(reference_submission, tmp_path / "sub")
    sources = {(folder / f"{m}.py").read_text() for m in ("color", "diffuse")}
    parsed = []
    real = ast.parse

    def counting(source, *args, **kwargs):
        if source in sources:
            parsed.append(source)
        return real(source, *args, **kwargs)

    monkeypatch.setattr(ast, "parse", counting)
    run = run_checks(folder, [c for c in all_checks() if c.section in ("color", "diffuse")])
    assert run.module_errors["color"] == MESSAGE
    assert sorted(parsed) == sorted(sources), len(parsed)
    for source in sources:
        assert rule.foreign_imports(source, rubric.ALLOWED_PACKAGES, MODULES,
                                    tree=real(source)) == \
            rule.foreign_imports(source, rubric.ALLOWED_PACKAGES, MODULES)


def test_selfcheck_says_the_same(reference_submission, tmp_path):
    folder = _with_colour(reference_submission, tmp_path / "bundle")
    for name, data in selfcheck_data.pack_files():
        (folder / name).write_bytes(data)
    proc = subprocess.run([sys.executable, "selfcheck.py", "--section", "color"], cwd=folder,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert f"error  {MESSAGE}" in proc.stdout, proc.stdout
