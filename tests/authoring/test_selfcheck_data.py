"""The students' stand-alone selfcheck.py: built into the release, run in the bundle folder."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
import types
import zipfile

import numpy as np
import pytest
from helpers import write_reference_submission

from autograder import CHAPTERS_DIR, MODULES, SOLUTIONS_DIR, fileio
from autograder.authoring import release
from autograder.authoring import selfcheck_data as selfcheck_pack
from autograder.authoring import selfcheck_script as student
from autograder.grading import rubric

#: a run of the script over the whole bundle takes well under a second; this only stops a hang
RUN_TIMEOUT_S = 120


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    out = tmp_path_factory.mktemp("selfcheck") / "lightlab-ch7"
    release.build_release(out, out.with_name("lightlab-ch7.zip"),
                          solutions_dir=SOLUTIONS_DIR, chapters_dir=CHAPTERS_DIR)
    return out


@pytest.fixture(scope="module")
def cases(bundle):
    return json.loads((bundle / selfcheck_pack.CASES_NAME).read_text())


def copy_bundle(bundle, dest):
    shutil.copytree(bundle, dest)
    return dest


def run_selfcheck(folder, *args):
    proc = subprocess.run([sys.executable, "selfcheck.py", *args], cwd=folder,
                          capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    return proc.returncode, proc.stdout, proc.stderr


# --------------------------------------------------------------------------- the data


def test_data_is_plain_arrays_and_json(bundle, cases):
    with np.load(bundle / selfcheck_pack.DATA_NAME, allow_pickle=False) as npz:
        names = set(npz.files)
        assert all(npz[n].dtype.kind in "biuf" for n in names)
    keys = {c["expected"] for c in cases["cases"]}
    keys |= {a["array"] for c in cases["cases"]
             for a in [*c["args"], *c["kwargs"].values()] if "array" in a}
    keys |= {k for c in cases["cases"] for k in c["wrong"].values() if k is not None}
    assert keys == names  # every array is used, none is missing
    assert {c["section"] for c in cases["cases"]} == set(MODULES)
    allowed = {"id", "section", "check", "title", "label", "function", "args", "kwargs",
               "expected", "index", "kind", "dtype64", "rtol64", "atol64", "rtol32", "atol32",
               "no_warning", "call", "wrong"}
    assert all(set(c) == allowed for c in cases["cases"])
    # the catalogue travels as words only (what results.json says), no code
    for function, ms in cases["misconceptions"].items():
        assert all(set(m) == {"flag", "id", "title", "explanation", "hint"} for m in ms)
        assert all(set(c["wrong"]) == {m["flag"] for m in ms} for c in cases["cases"]
                   if c["function"] == function)


def test_stored_values_match_independent_numbers(bundle, cases):
    """The chapter's own numbers and analytic values, not the reference."""
    with np.load(bundle / selfcheck_pack.DATA_NAME, allow_pickle=False) as npz:
        by_label = {c["label"]: npz[c["expected"]] for c in cases["cases"]}
    np.testing.assert_array_equal(by_label["scale_rgb((124, 12, 64), 2)"], [248, 24, 128])
    # lambert: n . l of (0, 0, 1) and (0, 0.6, 0.8)
    np.testing.assert_allclose(by_label["lambert((0,0,1), (0,0.6,0.8))"], 0.8, rtol=1e-12)
    # highlight angle: cos(a) ** s = 1/2 -> a = acos(0.5 ** (1 / s)), in degrees
    np.testing.assert_allclose(by_label["highlight_angle(10, threshold=0.5)"],
                               np.degrees(np.arccos(0.5 ** (1 / 10))), rtol=1e-9)


def test_tolerances_are_the_graders(cases):
    by_label = {c["label"]: c for c in cases["cases"]}
    plain = by_label["normalize((3, 4, 0))"]
    assert (plain["rtol64"], plain["atol64"]) == (rubric.RTOL64, rubric.ATOL64)
    assert (plain["rtol32"], plain["atol32"]) == (rubric.RTOL32, rubric.ATOL32)
    assert by_label["normalize of float32 input"]["dtype64"] is False
    assert by_label["project: depth"]["atol64"] == rubric.PIXEL_ATOL


def test_pack_is_deterministic():
    first = dict(selfcheck_pack.pack_files())
    second = dict(selfcheck_pack.pack_files())
    assert first == second
    with zipfile.ZipFile(io.BytesIO(first[selfcheck_pack.DATA_NAME])) as z:
        assert {i.date_time for i in z.infolist()} == {fileio.ZIP_DATE}


def test_release_scan_finds_no_solution_text_in_the_selfcheck(bundle):
    fingerprints = release.solution_fingerprints(SOLUTIONS_DIR, CHAPTERS_DIR)
    assert release.find_solution_text(release.folder_files(bundle), fingerprints) == []
    script = (bundle / "selfcheck.py").read_text()
    assert "lightlab" not in script.replace("lightlab-ch7", "") and "solutions" not in script


# --------------------------------------------------------------------------- running it


def test_shipped_stubs_are_reported_as_stubs(bundle):
    rc, out, err = run_selfcheck(bundle)
    assert rc == 1, out + err  # not done yet: the same exit rule as `lightlab check`
    assert "Traceback" not in out + err
    assert "lambert is still a stub" in out
    assert "0 passed, 0 wrong" in out


def test_reference_passes_every_case(bundle, cases, tmp_path):
    folder = write_reference_submission(copy_bundle(bundle, tmp_path / "ref"))
    rc, out, err = run_selfcheck(folder)
    assert rc == 0, out + err
    n = len(cases["cases"])
    assert n >= 30
    assert f"{n} passed, 0 wrong, 0 stub, 0 error" in out
    assert not list(folder.glob("__pycache__"))  # nothing left in the student's folder


def test_section_option_runs_one_section(bundle, tmp_path):
    folder = write_reference_submission(copy_bundle(bundle, tmp_path / "ref"))
    rc, out, _ = run_selfcheck(folder, "--section", "cel")
    n = sum(c["section"] == "cel" for c in json.loads((folder / "selfcheck_cases.json")
                                                        .read_text())["cases"])
    assert rc == 0 and f"{n} passed" in out and "color.py" not in out
    rc, _, err = run_selfcheck(folder, "--section", "shading")
    assert rc == 2 and "invalid choice" in err


def test_import_error_is_one_line(bundle, tmp_path):
    folder = copy_bundle(bundle, tmp_path / "broken")
    (folder / "cel.py").write_text("import numpy as np\n\ndef oops(:\n")
    rc, out, err = run_selfcheck(folder)
    assert rc == 1 and "cel.py could not be imported: SyntaxError" in out
    assert "selfcheck.py" not in out.split("could not be imported")[1].splitlines()[0]
    assert "Traceback" not in out + err


#: name -> (module, code appended to the reference module, a label that must be WRONG)
SUBMISSION_MUTANTS = {
    "gamma 2.2 instead of the sRGB curve": (
        "color", "def linear_to_srgb(x):\n    return np.clip(x, 0, 1) ** (1 / 2.2)\n",
        "brighten((124, 12, 64), 2)"),
    "lambert not clamped": (
        "diffuse", "def lambert(n, l):\n    return np.sum(np.asarray(n, dtype=float)"
                   " * np.asarray(l, dtype=float), axis=-1)\n",
        "lambert with the light behind the surface is 0, not negative"),
    "reflect without the factor 2": (
        "specular", "_good = reflect\n\ndef reflect(l, n):\n"
                    "    return (_good(l, n) + np.asarray(l, dtype=float)) / 2\n",
        "reflect on (4, 5, 3)"),
    "float32 result for float64 input": (
        "diffuse", "_good = normalize\n\ndef normalize(v):\n"
                   "    return _good(v).astype(np.float32)\n",
        "normalize on (2, 3, 4, 3)"),
    "returns text": (
        "cel", "def outline_mask(n, v, width=0.2):\n    return 'yes'\n",
        "outline_mask on (4, 6, 3), width 0.3: value 0 (str, dtype <U3) is not a numeric"),
    "raises a TypeError": (
        "cel", "def tone_index(x, n_tones):\n    raise TypeError('oops')\n",
        "tone_index(1.0, 2) is 1 (capped)"),
}


@pytest.mark.parametrize("name", sorted(SUBMISSION_MUTANTS))
def test_mutant_submission_fails_naming_the_case(bundle, tmp_path, name):
    module, extra, label = SUBMISSION_MUTANTS[name]
    folder = write_reference_submission(copy_bundle(bundle, tmp_path / "mut"))
    path = folder / f"{module}.py"
    path.write_text(path.read_text() + "\n\n" + extra)
    rc, out, err = run_selfcheck(folder, "--section", module)
    assert rc == 1, out + err
    wrong = [line for line in out.splitlines() if line.strip().startswith("wrong")]
    assert any(label in line for line in wrong), out
    assert "Traceback" not in out + err
    if name == "gamma 2.2 instead of the sRGB curve":
        assert "expected [170, 21, 90], got" in out  # the chapter's numbers, shown to the student


# --------------------------------------------------------------------------- compare()


#: a case's two pairs of tolerances as the pack may write them (distinct on purpose: the script
#: must pick the single-precision pair where the input or the result was float32)
T64, T32 = 1e-6, 2e-4


def _case(**kw):
    base = {"label": "f(x)", "kind": "f", "dtype64": True, "rtol64": T64,
            "atol64": 1e-9, "rtol32": T32, "atol32": 1e-5}
    return {**base, **kw}


def _passes(compare, got, expected, case):
    try:
        compare(got, expected, case)
    except student.Wrong:
        return False
    return True


def check_compare(compare):
    """The grader's rules, with the rubric's tolerances as the oracle."""
    exp = np.array([1.0, 2.0, 3.0])
    off = 1 + 20 * T64  # inside the float32 tolerance, outside the float64 one
    assert off - 1 < T32
    assert _passes(compare, exp.copy(), exp, _case())
    # float32 input: a float32 or a float64 answer, both judged with the float32 tolerances
    assert _passes(compare, (exp * off).astype(np.float32), exp, _case(dtype64=False))
    assert _passes(compare, exp * off, exp, _case(dtype64=False))
    ints = np.array([1, 2, 3])
    for got, want, case in [(exp * off, exp, _case()),  # float64 input: tight
                            (exp.astype(np.float32), exp, _case()),  # needs float64 out
                            (exp[:2], exp, _case()),  # shape
                            (ints, exp, _case()),  # integers where floats are expected
                            (np.array([1.0, np.nan, 3.0]), exp, _case()),
                            (np.array([1, 2, 4]), ints, _case(kind="iu"))]:
        assert not _passes(compare, got, want, case), (got, case)


def _compare_always_tight(got, expected, case):
    return student.compare(got, expected, {**case, "rtol32": case["rtol64"],
                                           "atol32": case["atol64"]})


def _compare_ignoring_dtype(got, expected, case):
    return student.compare(np.asarray(got, dtype=np.float64)
                           if np.asarray(got).dtype.kind == "f" else got,
                           expected, {**case, "dtype64": False})


COMPARE_MUTANTS = {"float32 tolerances never used": _compare_always_tight,
                   "dtype not checked, loose everywhere": _compare_ignoring_dtype}


def test_compare_follows_the_grader():
    check_compare(student.compare)


@pytest.mark.parametrize("name", sorted(COMPARE_MUTANTS))
def test_compare_mutants_are_rejected(name):
    with pytest.raises(AssertionError):
        check_compare(COMPARE_MUTANTS[name])


# --------------------------------------------------------------------------- build_pack()


def check_pack(build):
    """Every plain case of the public checks is packed, with the grader's own expected values
    (the chapter's numbers for scale_rgb), and a case judged otherwise is listed as left out."""
    from autograder.checks import public_checks

    spec, arrays = build(public_checks(["color", "pipeline"]))
    labels = {c["label"]: c for c in spec["cases"]}
    chapter = labels["scale_rgb((124, 12, 64), 2)"]
    np.testing.assert_array_equal(arrays[chapter["expected"]], [248, 24, 128])
    assert chapter["kind"] == "iu"
    assert [a.get("array") for a in chapter["args"]][0] is not None
    assert chapter["args"][1] == {"value": 2}
    assert "project: depth" in labels and labels["project: depth"]["index"] == 1
    skipped = {s["check"] for s in spec["skipped"]}
    assert skipped == {"project", "render_pipeline"}


def _pack_forgets_left_out(checks):
    """Drops what it cannot pack without saying so."""
    spec, arrays = selfcheck_pack.build_pack(checks)
    return {**spec, "skipped": []}, arrays


def _pack_index_zero(checks):
    spec, arrays = selfcheck_pack.build_pack(checks)
    for c in spec["cases"]:
        c["index"] = 0
    return spec, arrays


PACK_MUTANTS = {"left-out checks not reported": _pack_forgets_left_out, "returned value index lost":
                _pack_index_zero}


def test_pack_checks_pass():
    check_pack(selfcheck_pack.build_pack)


@pytest.mark.parametrize("name", sorted(PACK_MUTANTS))
def test_pack_mutants_are_rejected(name):
    with pytest.raises(AssertionError):
        check_pack(PACK_MUTANTS[name])


def test_unknown_data_format_is_refused(bundle, tmp_path):
    folder = copy_bundle(bundle, tmp_path / "old")
    spec = json.loads((folder / "selfcheck_cases.json").read_text())
    (folder / "selfcheck_cases.json").write_text(json.dumps({**spec, "format": 99}))
    rc, _, err = run_selfcheck(folder)
    assert rc == 2 and "format 99" in err



# --------------------------------------------------------------------------- coverage and order


def test_every_exercise_function_is_checked_or_listed_with_the_reason(cases):
    """Every function a student writes has cases in the self-check, or is named at the end
    with why it cannot be checked here (never skipped in silence)."""
    exercises = selfcheck_pack.exercise_functions()
    assert len(exercises) >= 30 and {"brighten", "clip_near", "perspective_divide"} <= set(
        exercises)
    checked = {c["function"] for c in cases["cases"]}
    listed = {s["check"]: s["reason"] for s in cases["skipped"]}
    for function in exercises:
        assert function in checked or listed.get(function), function
    assert set(exercises) - checked == set(selfcheck_pack.NOT_HERE)


def test_dependencies_are_read_from_the_reference():
    deps = selfcheck_pack.dependencies()
    assert {"linear_to_srgb", "srgb_to_linear"} <= set(deps["brighten"])
    assert "lambert" in deps["cel_shade"] and "normalize" in deps["half_vector"]
    assert deps["scale_rgb"] == [] and deps["normalize"] == []


def test_the_own_cases_send_no_grader_input():
    """A lookup of the shipped data must earn nothing: no own input is an input the grader
    sends in any check."""
    from autograder.checks import all_checks
    from autograder.checks.base import GRADE

    sent = [c.call for check in all_checks() for c in check.plan(GRADE).cases
            if c.call is not None]
    for _section, function, label, args, kwargs, *_ in selfcheck_pack.own_cases():
        mine = types.SimpleNamespace(function=function, args=args, kwargs=kwargs)
        assert not any(selfcheck_pack.same_inputs(mine, call) for call in sent), label


#: name -> (module, code appended to the reference module, the line that must be printed)
ROOT_CAUSES = {
    "gamma 2.2 curves": (
        "color", "def linear_to_srgb(x):\n    return np.clip(x, 0, 1) ** (1 / 2.2)\n\n"
                 "def srgb_to_linear(x):\n    return np.clip(x, 0, 1) ** 2.2\n",
        "brighten is wrong because srgb_to_linear is (see 7.1.3): "),
    "no y flip": (
        "pipeline", "_good_viewport = viewport\n\ndef viewport(ndc, width, height):\n"
                    "    xy, depth = _good_viewport(ndc, width, height)\n"
                    "    return np.column_stack([xy[:, 0], height - xy[:, 1]]), depth\n",
        "project is wrong because viewport is: "),
}


@pytest.mark.parametrize("name", sorted(ROOT_CAUSES))
def test_the_function_actually_wrong_is_named(bundle, tmp_path, name):
    module, extra, line = ROOT_CAUSES[name]
    folder = write_reference_submission(copy_bundle(bundle, tmp_path / "mut"))
    path = folder / f"{module}.py"
    path.write_text(path.read_text() + "\n\n" + extra)
    rc, out, err = run_selfcheck(folder, "--section", module)
    assert rc == 1, out + err
    assert line in out, out
    # the helper is reported before the function that relies on it
    first_wrong = next(x for x in out.splitlines() if x.strip().startswith("wrong"))
    helpers = [line.split(" because ")[1].split(" ")[0]]
    assert any(h in first_wrong for h in helpers), out


# --------------------------------------------------------------------------- naming mistakes


@pytest.fixture(scope="module")
def pack_objects():
    objects: dict = {}
    spec, arrays = selfcheck_pack.build_pack(objects=objects)
    return spec, arrays, objects


def _answers(function):
    """(what, answer) pairs handed in as ``function``: each catalogued wrong version, two at
    once, and the answers that must never be named (zeros, ones, an input handed back), and
    the reference."""
    import importlib

    from autograder.checks.misconceptions import CATALOGUE
    from autograder.grading.diagnose import wrong_version_outputs

    ms = CATALOGUE[function]
    section = ms[0].section
    ref = getattr(importlib.import_module(f"solutions.{section}"), function)

    def wrong(*flags):
        return lambda *a, **k: wrong_version_outputs(function, set(flags), a, k)

    def each(make):
        def answer(*a, **k):
            out = ref(*a, **k)
            return tuple(make(np.asarray(v)) for v in out) if isinstance(out, tuple) \
                else make(np.asarray(out))
        return answer

    out = [(m.id, wrong(m.flag)) for m in ms]
    if len(ms) > 1:
        out.append((f"{ms[0].id}+{ms[1].flag}", wrong(ms[0].flag, ms[1].flag)))
    out += [("zeros", each(np.zeros_like)), ("ones", each(np.ones_like)),
            ("its first input", lambda *a, **k: np.asarray(a[0] if a else 0.0)),
            ("the reference", ref)]
    return out


def _names_both_ways(spec, arrays, objects, function, answer):
    """(what the grader's diagnosis names, what selfcheck.py names) for ``answer`` on the
    pack's cases of ``function``."""
    from types import SimpleNamespace

    from autograder.grading.diagnose import named_mistakes

    returned, inputs, by_check = {}, {}, {}
    for c in spec["cases"]:
        if c["function"] != function:
            continue
        check_id, case = objects[c["id"]]
        args = [student.argument(a, arrays) for a in c["args"]]
        kwargs = {k: student.argument(a, arrays) for k, a in c["kwargs"].items()}
        inputs[c["id"]] = args + list(kwargs.values())
        try:
            with np.errstate(all="ignore"):
                values = student.returned_values(answer(*args, **kwargs), c["label"])
            result = SimpleNamespace(ok=True, values=tuple(values))
        except Exception:  # noqa: BLE001 - an answer that fails on this input
            values, result = None, SimpleNamespace(ok=False, values=(), error="failed")
        returned[c["id"]] = values
        by_check.setdefault(check_id, []).append((case.call, result, case))
    grader = named_mistakes(by_check).get(function)
    mine = student.name_mistakes(spec, arrays, returned, inputs).get(function)
    return grader, (mine["id"] if mine else None)


def test_selfcheck_names_a_mistake_exactly_where_the_grader_would_on_its_draws(pack_objects):
    """The student script's copy of the naming rule against the grader's own diagnosis, on
    the pack's inputs: every catalogued wrong version, two at once (which only the grader
    names), and answers never to be named."""
    spec, arrays, objects = pack_objects
    named = 0
    for function in spec["misconceptions"]:
        for what, answer in _answers(function):
            grader, mine = _names_both_ways(spec, arrays, objects, function, answer)
            if grader is not None and "+" in grader:
                assert mine is None, (function, what, mine)
                continue
            assert mine == grader, (function, what, grader, mine)
            if what in ("zeros", "ones", "its first input", "the reference"):
                assert mine is None, (function, what, mine)
            named += mine is not None
    assert named > 40  # most catalogued mistakes show on the pack's own draws


def test_the_copied_rules_are_the_graders():
    """is_constant / is_input / agree of the student script against judging's and the
    diagnosis' on values where they are nearly true."""
    from autograder.grading import diagnose
    from autograder.judging import relations

    rng = np.random.default_rng(7)
    for _ in range(300):
        shape = tuple(rng.integers(1, 4, size=rng.integers(0, 3)))
        a = rng.normal(size=shape)
        if rng.random() < 0.5:
            a = np.full(shape, a.reshape(-1)[0])
        b = a + rng.choice([0.0, 1e-9, 1e-3]) * rng.normal(size=shape)
        if rng.random() < 0.2:
            b = b.astype(np.float32)
        if rng.random() < 0.1 and b.size:
            b.reshape(-1)[0] = np.nan
        tol = (float(rng.choice([0.0, 1e-6, 1e-2])),) * 2
        assert student.is_constant(b, tol) == relations.is_constant(b, tol)
        assert student.is_input(b, [a, 1.0]) == relations.is_input(b, [a, 1.0])
        assert student.agree(a, b, tol, rubric.DIAGNOSIS_MATCH_FRACTION) == \
            diagnose._agree(a, b, tol)
