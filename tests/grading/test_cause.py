"""A mistake costs its points once, and the grader names the function to fix first.

The students here are the sample class's ``perfect`` submission, whose ``specular.py`` and
``cel.py`` import its own ``diffuse.lambert`` / ``normalize`` and whose functions call each
other within a module (``brighten`` calls ``decode_srgb8``, which calls ``srgb_to_linear``),
with one function replaced by a wrong version: a catalogued misconception (the grader's own
``autograder/checks/wrong.py``, as ``test_diagnose`` hands them in) or one of the tests'
mutants (``test_checks.MUTANTS``). Everything runs through the real sandbox.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autograder import EXAMPLES_DIR
from autograder.checks import all_checks
from autograder.grading import cause, rubric
from autograder.judging import callgraph
from helpers import run_checks
from autograder.grading.results import build_results, fix_first
from autograder.sandbox import run_module
from autograder.sandbox.standin import Answer, StandInCall, request_of

PERFECT = EXAMPLES_DIR / "class" / "perfect"


def _sibling(name: str):
    """Another test module of this folder (the suite imports by path, not by name)."""
    spec = importlib.util.spec_from_file_location(f"_cause_{name}",
                                                  Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


MUTANTS = _sibling("test_checks").MUTANTS
_shim = _sibling("test_diagnose")._shim
#: the modules of PERFECT that other modules of it import
IMPORTED = {"diffuse": ("diffuse", "specular", "cel")}


@pytest.fixture(scope="module")
def checks():
    return all_checks()


def _student(dest: Path, module: str, code: str) -> Path:
    shutil.copytree(PERFECT, dest)
    with open(dest / f"{module}.py", "a", encoding="utf-8") as f:
        f.write("\n\n" + code + "\n")
    return dest


def _graded(folder, checks, sections):
    run = run_checks(folder, [c for c in checks if c.section in sections])
    return run, {r.id: r for r in run.results}


LAMBERT_AXIS_0 = '''
def lambert(n, l):
    return np.maximum(np.sum(_float(n) * _float(l), axis=0), 0.0)
'''
NORMALIZE_GLOBAL = '''
def normalize(v):
    v = _float(v)
    return v / np.sqrt(np.sum(v * v))
'''
SRGB_POWER = '''
def srgb_to_linear(c):
    return _float(c) ** 2.2
'''


# ---- the stand-in protocol ----


def test_a_stand_in_answers_with_the_graders_outputs_and_refuses_other_names(tmp_path):
    folder = _student(tmp_path / "s", "diffuse", LAMBERT_AXIS_0)
    (folder / "probe.py").write_text("from diffuse import lambert\n\n"
                                     "def twice(n, l):\n    return 2 * lambert(n, l)\n")
    rng = np.random.default_rng(3)
    n, l = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    call = StandInCall("twice", (n, l), {}, None, ("diffuse.lambert",))
    first = run_module(folder, "probe", [call, StandInCall("twice", (n, l), {}, None, ())])
    asked = request_of(first.calls[0])
    assert asked is not None and asked.name == "diffuse.lambert"
    np.testing.assert_array_equal(asked.args[0], n)
    # no stand-in named: the student's own lambert (summing over the wrong axis) answers
    own = first.calls[1].values[0]
    assert own.shape == (3,)
    from solutions import diffuse as ref

    answer = Answer(asked.key, (ref.lambert(*asked.args),))
    again = run_module(folder, "probe", [call.with_answer(answer)])
    assert request_of(again.calls[0]) is None
    np.testing.assert_allclose(again.calls[0].values[0], 2 * ref.lambert(n, l))


def test_probes_of_several_checks_share_their_module_runs_and_find_what_each_finds_alone(
        checks, monkeypatch):
    # gamma_shortcuts' two failing render checks each probe their callees two and three
    # levels down; together, each level's calls of a module are one run, and every check
    # blames the same functions in the same words as it does probed alone
    from autograder.grading import engine
    from autograder.sandbox import Call, forkserver

    folder = EXAMPLES_DIR / "class" / "gamma_shortcuts"
    made = []
    real = cause.probe_all

    def recording(send, jobs, mentioned, over_budget, depth=0):
        made.append(([(list(asked), None) for asked, _ in jobs], mentioned))
        return real(send, jobs, mentioned, over_budget, depth)

    monkeypatch.setattr(cause, "probe_all", recording)
    engine.run_checks(folder, checks)
    (jobs, mentioned), = made
    assert len(jobs) >= 2
    sent = []
    with forkserver.ForkServer(folder) as server:
        def send(module, calls):
            sent.append(module)
            assert all(isinstance(c, Call) for c in calls)
            return server.run_module(folder, module, calls, limits=engine.grading_limits())

        words = [{} for _ in jobs]
        paired = [(asked, w) for (asked, _), w in zip(jobs, words, strict=True)]
        together = cause.probe_all(send, paired, mentioned, lambda: False)
        runs_together, sent[:] = len(sent), []
        alone, alone_words = [], []
        for asked, _ in jobs:
            w = {}
            alone.append(cause.probe(send, asked, mentioned, lambda: False, words=w))
            alone_words.append(w)
        runs_alone = len(sent)
    assert together == alone and words == alone_words
    assert any(together) and any(w for w in words)  # the probes blame something, in words
    assert runs_together < runs_alone, (runs_together, runs_alone)


def test_the_worker_and_the_grader_mark_a_request_alike():
    """The worker is self-contained (it imports nothing of lightlab), so the mark that makes a
    reply a stand-in request is written in both: held equal here."""
    from autograder.sandbox import standin, worker

    assert worker.STAND_IN_MARK == standin.MARK


def test_the_property_judged_functions_are_the_ones_the_selfcheck_cannot_compare():
    from autograder.authoring.selfcheck_data import NOT_HERE

    assert set(NOT_HERE) == callgraph.PROPERTY_JUDGED


def test_a_forged_request_gets_no_answer(tmp_path):
    """A student's function that returns a stand-in request itself, for a function the call
    did not stand in, gets a failed call, and no answer is computed for it."""
    folder = tmp_path / "s"
    folder.mkdir()
    (folder / "probe.py").write_text(
        "import json\nimport numpy as np\n\n"
        "def twice(x):\n"
        "    head = json.dumps({'name': 'color.srgb_to_linear', 'key': 'k', 'labels': ['0']})\n"
        "    return (np.frombuffer(b'LLSTANDIN1', np.uint8), "
        "np.frombuffer(head.encode(), np.uint8), np.asarray(x))\n")
    call = StandInCall("twice", (np.ones(3),), {}, None, ("diffuse.lambert",))
    err, (result,) = cause.resolve(lambda cs: run_module(folder, "probe", cs), [call],
                                   lambda: False)
    assert err is None and not result.ok and result.stood_in == ()
    assert "does not stand in" in result.error


def test_a_function_is_never_stood_in_by_one_that_could_compute_it(tmp_path, checks):
    """``point_light_vector(v, 0 * v)`` is ``normalize(v)``: a student whose ``normalize`` calls
    ``point_light_vector`` (whose own ``point_light_vector`` calls ``normalize``) must not earn
    ``normalize``'s points from a correct ``point_light_vector`` stood in. Only what the
    reference of the function under test is built from is stood in for it."""
    folder = _student(tmp_path / "s", "diffuse", """
def normalize(v):
    v = _float(v)
    return point_light_vector(v, 0 * v)
""")
    assert "diffuse.point_light_vector" not in callgraph.REFERENCE_CALLS["diffuse.normalize"]
    run, by_id = _graded(folder, checks, ("diffuse",))
    assert by_id["diffuse.normalize"].score == 0
    lights = by_id["diffuse.light_vectors"]  # point_light_vector is right with a correct normalize
    assert lights.score == lights.max_points


def test_the_reference_call_graph_is_read_from_the_reference():
    calls = callgraph.REFERENCE_CALLS
    assert calls["color.brighten"] >= {"color.decode_srgb8", "color.srgb_to_linear"}
    assert calls["specular.shade"] >= {"diffuse.lambert", "specular.blinn_phong",
                                       "specular.phong"}  # through a module-level table
    assert calls["cel.cel_shade"] == {"cel.outline_mask", "cel.tone_index", "diffuse.lambert"}
    assert calls["diffuse.lambert"] == calls["specular.reflect"] == frozenset()
    assert all(name not in called for name, called in calls.items())


def test_a_request_that_broadcasts_past_the_bound_is_not_computed():
    from autograder.sandbox.standin import Request

    side = 1 << 12  # 4096 x 4096 vectors from two small arguments
    small = Request("diffuse.normalize", "k", (np.ones((side, 1, 3)),), {})
    assert cause.answer(small).error is None
    wide = Request("pipeline.edge_function", "k",
                   (np.zeros((side, 1, 2)), np.ones((side, 1, 2)), np.ones((1, side, 2))), {})
    got = cause.answer(wide)
    assert got.error and "broadcast" in got.error and not got.values


# ---- the figures ----


def test_lambert_over_axis_0_costs_points_in_7_3_only(tmp_path, checks):
    folder = _student(tmp_path / "s", "diffuse", LAMBERT_AXIS_0)
    run, by_id = _graded(folder, checks, IMPORTED["diffuse"])
    scores = run.section_scores()
    assert scores["diffuse"] < rubric.SECTION_MAX["diffuse"]
    assert scores["specular"] == rubric.SECTION_MAX["specular"]  # was 15 of 20
    assert scores["cel"] == rubric.SECTION_MAX["cel"]  # was 5 of 15
    for cid in ("specular.shade", "cel.cel_shade", "cel.render_cel"):
        assert by_id[cid].cause["function"] == "diffuse.lambert", cid
        assert by_id[cid].cause_check == "diffuse.lambert"
    assert by_id["diffuse.lambert"].cause["function"] == "diffuse.lambert"


def test_normalize_without_axis_costs_points_in_its_own_checks_only(tmp_path, checks):
    folder = _student(tmp_path / "s", "diffuse", NORMALIZE_GLOBAL)
    run, by_id = _graded(folder, checks, IMPORTED["diffuse"])
    assert run.section_scores()["specular"] == rubric.SECTION_MAX["specular"]  # was 8 of 20
    lost = {r.id for r in run.results if r.score < r.max_points}
    assert lost == {"diffuse.normalize"}
    assert by_id["specular.blinn_phong"].cause["function"] == "diffuse.normalize"  # via half


def test_brighten_keeps_its_points_and_names_srgb_to_linear(tmp_path, checks):
    folder = _student(tmp_path / "s", "color", SRGB_POWER)
    run, by_id = _graded(folder, checks, ("color",))
    brighten = by_id["color.brighten"]
    assert brighten.score == brighten.max_points  # was 0 of 3
    assert brighten.cause == {"function": "color.srgb_to_linear", "relation": None,
                              "where": None}
    data = json.loads(json.dumps(build_results("s", run)))
    tests = {t["name"].split(" ", 1)[1].split(":")[0]: t for t in data["tests"]}
    lead = tests["brighten"]["output"].splitlines()[0]
    number = tests["srgb_to_linear"]["number"]
    assert lead.startswith(f"brighten is wrong because srgb_to_linear is (see {number}): ")
    for t in data["tests"]:
        if t["status"] == "failed":
            cause = t["extra_data"]["cause"]
            assert set(cause) == {"function", "relation", "where"}
            assert cause["function"].split(".")[0] == "color"
    assert "fix first, in this order: srgb_to_linear (color.py)" in data["output"]


# ---- every single-function mistake costs points only in its own checks ----


def _mistaken_by_mutant(code: str) -> set[str]:
    return {n.name for n in ast.parse(code).body if isinstance(n, ast.FunctionDef)}


def _judges(check, section: str, functions: set[str]) -> bool:
    """Whether ``check`` may lose points for a mistake in ``functions`` of ``section``: a unit
    check that calls one of them, or a render / chained check of that section (which judges
    its section's functions together)."""
    if check.section != section:
        return False
    if not check.plan().cases:
        return True
    return any(call.function in functions for call in check.calls)


def _catalogue_students():
    from autograder.checks.misconceptions import all_misconceptions

    per_section: dict[str, list] = {}
    for m in all_misconceptions():
        per_section.setdefault(m.section, []).append(m)
    # an imported module's mistakes alone; the others one per section at once
    batches = [[m] for s in IMPORTED for m in per_section.pop(s, [])]
    longest = max(len(v) for v in per_section.values())
    for k in range(longest):
        batches.append([v[k] for v in per_section.values() if k < len(v)])
    return batches


def _catalogue_code(ms, module):
    functions = {}
    for m in ms:
        if m.section == module:
            functions.setdefault(m.function, set()).add(m.flag)
    code = _shim(_reference_dir())
    for function, flags in functions.items():
        code += (f"\n\ndef {function}(*args, **kwargs):\n"
                 f"    return w_{function}(_R, frozenset({sorted(flags)!r}), *args, **kwargs)\n")
    return code


def _reference_dir():
    from autograder import SOLUTIONS_DIR

    return SOLUTIONS_DIR


def _assert_charged_once(run, checks, mistaken: dict[str, set[str]], what: str):
    by_id = {c.id: c for c in checks}
    assert any(r.score < r.max_points for r in run.results), f"{what}: not caught"
    for r in run.results:
        if r.score >= r.max_points:
            continue
        c = by_id[r.id]
        assert any(_judges(c, s, fs) for s, fs in mistaken.items()), (
            f"{what}: {r.id} lost {r.max_points - r.score:g} points for a mistake in "
            f"{mistaken}: {r.message[:300]}")


@pytest.fixture(scope="module")
def pack():
    from autograder.authoring.selfcheck_data import pack_files

    return pack_files()


#: Run in a student's folder: selfcheck.py's report over every module, and what the
#: notebooks' SelfCheck prints for each section, as JSON.
_REPORT = """
import contextlib, io, json, sys
import nbhelpers, selfcheck
r = selfcheck.evaluate(selfcheck.SECTIONS)
notebook = {}
for section in sys.argv[1:]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        nbhelpers.SelfCheck(section).run(section)
    notebook[section] = out.getvalue()
lines = {s: selfcheck.case_lines(r, s) for s in selfcheck.SECTIONS}
keep = ("verdict", "causes", "cause_of", "misconceptions", "roots")
uses = selfcheck.student_calls(selfcheck.SECTIONS, set(r["spec"]["order"]))
print(json.dumps({**{k: r[k] for k in keep}, "lines": lines, "notebook": notebook,
                  "uses": uses}))
"""


def _selfcheck_report(folder: Path, pack, sections=()) -> dict:
    """selfcheck.py's report on the student's folder (run as a student runs it, in a Python
    of its own) and the notebooks' SelfCheck output for each of ``sections``."""
    from autograder import CHAPTERS_DIR

    for name, data in pack:
        (folder / name).write_bytes(data)
    shutil.copy(CHAPTERS_DIR / "nbhelpers.py", folder / "nbhelpers.py")
    proc = subprocess.run([sys.executable, "-c", _REPORT, *sorted(sections)], cwd=folder,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def perfect_roots(pack, tmp_path_factory):
    """What selfcheck.py says to fix first in the perfect student as it is (functions it does
    not write, such as viewport, which the grader does not grade)."""
    folder = tmp_path_factory.mktemp("perfect") / "s"
    shutil.copytree(PERFECT, folder)
    return set(_selfcheck_report(folder, pack)["roots"])


@pytest.fixture(scope="module")
def pack_names():
    """misconception id -> what the grader's diagnosis names on the self-check's own draws
    when that wrong version is handed in, and, where it names nothing, why not."""
    from autograder.authoring.selfcheck_data import build_pack
    from autograder.checks.misconceptions import all_misconceptions

    objects: dict = {}
    spec, arrays = build_pack(objects=objects)
    return {m.id: _on_pack_draws(spec, arrays, objects, m) for m in all_misconceptions()}


def _on_pack_draws(spec, arrays, objects, m) -> tuple[str | None, str]:
    """(the id the grader's diagnosis names for wrong version ``m`` on the pack's cases of
    its function, the reason where that is not ``m``)."""
    from types import SimpleNamespace

    from autograder.grading.diagnose import (SEVERAL, match_tolerance, named_mistakes,
                                             wrong_version_outputs)
    from autograder.judging import relations

    mine = [c for c in spec["cases"] if c["function"] == m.function]
    if not mine:
        return None, "the self-check cannot compare this function (selfcheck_data.NOT_HERE)"
    by_check: dict[str, list] = {}
    differs = shown = False
    others = [o for o in spec["misconceptions"][m.function] if o["flag"] != m.flag]
    for c in mine:
        check_id, case = objects[c["id"]]
        call = case.call
        got = wrong_version_outputs(m.function, {m.flag}, call.args, call.kwargs)
        by_check.setdefault(check_id, []).append(
            (call, SimpleNamespace(ok=True, values=got), case))
        tol = match_tolerance(case)
        ref, out = arrays[c["expected"]], got[c["index"]]
        if not np.allclose(np.asarray(out, float), np.asarray(ref, float), rtol=tol[0],
                           atol=tol[1], equal_nan=True) or np.shape(out) != np.shape(ref):
            differs = True
            alike = sum(1 for o in others if c["wrong"][o["flag"]] is not None and np.array_equal(
                arrays[c["wrong"][o["flag"]]], np.asarray(out), equal_nan=True))
            shown = shown or (not relations.is_constant(out, tol) and alike < SEVERAL)
    name = named_mistakes(by_check).get(m.function)
    if name == m.id:
        return name, ""
    if not differs:
        return name, "on the self-check's inputs this wrong version gives the right values"
    if not shown:
        return name, ("wherever it differs on the self-check's inputs, its output is constant "
                      "or equal to that of several other wrong versions")
    return name, f"on the self-check's inputs another wrong version fits as well ({name})"


#: Students graded at once while the batches are prepared: their sandboxes wait on each other
#: (worker start-up, pipes) more than they compute.
AT_ONCE = 3


def _selected(request, test: str) -> list[int]:
    """The batches of ``test`` this session runs (a ``-k`` run prepares only those)."""
    return sorted({item.callspec.params["batch"] for item in request.session.items
                   if getattr(item, "originalname", "") == test
                   and hasattr(item, "callspec")})


def _prepare(request, tmp_path_factory, test: str, write, job) -> dict:
    """batch -> ``job(folder, batch)`` for the selected batches of ``test``, each student
    written by ``write(folder, batch)`` into a copy of PERFECT; graded AT_ONCE at a time."""
    from concurrent.futures import ThreadPoolExecutor

    folders = {}
    for batch in _selected(request, test):
        folders[batch] = tmp_path_factory.mktemp(f"batch{batch}") / "s"
        shutil.copytree(PERFECT, folders[batch])
        write(folders[batch], batch)
    with ThreadPoolExecutor(max_workers=AT_ONCE) as pool:
        futures = {b: pool.submit(job, f, b) for b, f in folders.items()}
        return {b: f.result() for b, f in futures.items()}


def _write_catalogue(folder: Path, batch: int) -> None:
    ms = _catalogue_students()[batch]
    for module in {m.section for m in ms}:
        with open(folder / f"{module}.py", "a", encoding="utf-8") as f:
            f.write(_catalogue_code(ms, module))


@pytest.fixture(scope="module")
def catalogue_runs(request, tmp_path_factory, checks, pack):
    """batch -> (the grader's run, ``lightlab check``'s run, selfcheck.py's report) of the
    catalogue's students, graded together."""

    def job(folder, batch):
        ms = _catalogue_students()[batch]
        sections = {s for m in ms for s in IMPORTED.get(m.section, (m.section,))}
        run = run_checks(folder, [c for c in checks if c.section in sections])
        public = run_checks(folder, [c for c in checks if c.section in sections and c.public])
        return sections, run, public, _selfcheck_report(folder, pack, sections)

    return _prepare(request, tmp_path_factory,
                    "test_catalogued_mistakes_cost_points_only_in_their_functions_checks",
                    _write_catalogue, job)


@pytest.mark.slow
@pytest.mark.parametrize("batch", range(len(_catalogue_students())))
def test_catalogued_mistakes_cost_points_only_in_their_functions_checks(batch, checks,
                                                                      catalogue_runs,
                                                                      perfect_roots,
                                                                      pack_names):
    """... and the grader, ``lightlab check`` (the public checks alone), ``selfcheck.py`` and
    the notebooks' SelfCheck tell one story: the same verdict, cause and misconception on
    every public check, and every function any of them says to fix first is one the student
    got wrong."""
    ms = _catalogue_students()[batch]
    sections, run, public, report = catalogue_runs[batch]
    by_id = {r.id: r for r in run.results}
    mistaken: dict[str, set[str]] = {}
    for m in ms:
        mistaken.setdefault(m.section, set()).add(m.function)
    what = ", ".join(m.id for m in ms)
    _assert_charged_once(run, checks, mistaken, what)
    wrong = {f"{s}.{f}" for s, fs in mistaken.items() for f in fs}
    assert set(fix_first(run.results)) <= wrong, (what, fix_first(run.results))
    for r in public.results:
        full = by_id[r.id]
        assert (r.score, bool(r.cause)) == (full.score, bool(full.cause)), (what, r.id)
        if r.cause:
            assert r.cause["function"] == full.cause["function"], (what, r.id, r.cause,
                                                                   full.cause)
            assert (r.misconception or {}).get("id") == (full.misconception or {}).get("id"), \
                (what, r.id, r.misconception, full.misconception)
    # the notebooks show selfcheck.py's verdicts, causes and names, in its words
    for section in sections:
        shown = report["notebook"][section]
        assert all(line in shown.splitlines() for line in report["lines"][section]), section
        for f, sentence in report["causes"].items():
            if any(line.endswith(f" {f}") or f"{f}(" in line or f" {f} " in line
                   for line in report["lines"][section]) and f in shown:
                assert sentence in shown, (what, section, sentence, shown[:1500])
    # selfcheck.py has no stand-ins: where a function fails its cases and every function it
    # relies on passes theirs, it names that function; one that uses a mistaken function
    bad = {w.partition(".")[2] for w in wrong}
    uses = report["uses"]
    for f in set(report["roots"]) - perfect_roots:
        assert f in bad or bad & set(uses.get(f, ())), (what, f, report["roots"])
    # the public unit checks' verdict and cause are selfcheck.py's for the same function
    for r in public.results:
        c = {x.id: x for x in checks}[r.id]
        fn = (r.failing or "").partition(".")[2]
        if not c.plan().cases or not r.cause or fn not in report["verdict"]:
            continue
        assert report["verdict"][fn] == "wrong", (what, r.id, fn, report["verdict"][fn])
        root = r.cause["function"].partition(".")[2]
        if report["verdict"].get(root) == "passed":
            # the grader's cause passes the self-check's cases: its mistake does not show on
            # the self-check's own draws, so it names the function whose cases fail
            assert report["cause_of"].get(fn, fn) == fn, (what, r.id, report["cause_of"])
            UNNAMED_HERE[f"{r.id} cause"] = f"{root}'s mistake does not show on its cases here"
            continue
        assert report["cause_of"].get(fn, fn) == root, (
            what, r.id, report["cause_of"].get(fn, fn), r.cause)
    # the misconception: named by selfcheck.py exactly where the grader names it on the
    # self-check's own draws, and where that is not where the grader names it on its own
    # draws, for a reason said per case
    for m in ms:
        graded = {(r.misconception or {}).get("id") for r in run.results
                  if r.failing == f"{m.section}.{m.function}" and not r.rescued}
        on_pack, why = pack_names[m.id]
        said = report["misconceptions"].get(m.function)
        assert said == (on_pack if on_pack and "+" not in on_pack else None), (
            what, m.id, said, on_pack)
        if m.id in graded and said != m.id:
            assert why, (what, m.id, said)
            UNNAMED_HERE[m.id] = why
        if said is not None:
            assert said in graded, (what, m.id, said, graded)


#: misconception id (or check id and "cause") -> why selfcheck.py does not name it where the
#: grader does (filled as the catalogue's students run; the test above requires a reason for
#: each)
UNNAMED_HERE: dict[str, str] = {}


def _mutant_batches():
    """Lists of mutant names graded together, as the catalogue's are."""
    per_section: dict[str, list] = {}
    for name in sorted(MUTANTS):
        per_section.setdefault(MUTANTS[name][0], []).append(name)
    batches = [[n] for s in IMPORTED for n in per_section.pop(s, [])]
    longest = max(len(v) for v in per_section.values())
    for k in range(longest):
        batches.append([v[k] for v in per_section.values() if k < len(v)])
    return batches


def _write_mutants(folder: Path, batch: int) -> None:
    for name in _mutant_batches()[batch]:
        module, code = MUTANTS[name]
        with open(folder / f"{module}.py", "a", encoding="utf-8") as f:
            f.write("\n\n" + code + "\n")


def _mistaken_by_mutants(names) -> dict[str, set[str]]:
    mistaken: dict[str, set[str]] = {}
    for name in names:
        module, code = MUTANTS[name]
        mistaken.setdefault(module, set()).update(_mistaken_by_mutant(code))
    return mistaken


@pytest.fixture(scope="module")
def mutant_runs(request, tmp_path_factory, checks):
    """batch -> the grader's run of the mutant students, graded together."""

    def job(folder, batch):
        mistaken = _mistaken_by_mutants(_mutant_batches()[batch])
        sections = {s for m in mistaken for s in IMPORTED.get(m, (m,))}
        return run_checks(folder, [c for c in checks if c.section in sections])

    return _prepare(request, tmp_path_factory,
                    "test_mutants_cost_points_only_in_their_functions_checks",
                    _write_mutants, job)


@pytest.mark.slow
@pytest.mark.parametrize("batch", range(len(_mutant_batches())))
def test_mutants_cost_points_only_in_their_functions_checks(batch, checks, mutant_runs):
    names = _mutant_batches()[batch]
    _assert_charged_once(mutant_runs[batch], checks, _mistaken_by_mutants(names),
                         "; ".join(names))
