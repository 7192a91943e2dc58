"""The catalogue of misconceptions, handed in as students: each is caught and named.

A "student" here is the reference submission with one function replaced by a catalogued wrong
version (the grader's own ``autograder/checks/wrong.py`` pasted into the module, the reference
it builds on executed from the flat reference sources), graded through the real sandbox. Every
misconception must cost points (caught) and be named by some check that calls its function
(named); no check may name a misconception the student does not have. The rates and the
confusion pairs are printed (``pytest -s``). Two mistakes at once in one function are named as
the pair, or as one of the two where the other changes nothing on the grader's inputs, and
never as a mistake the student does not have.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest

from autograder import MODULES
from autograder.checks import all_checks
from autograder.checks.misconceptions import BY_ID, CATALOGUE, all_misconceptions
from helpers import run_checks
from autograder.grading.results import build_results

WRONG_SOURCE = (Path(__file__).resolve().parents[2] / "autograder" / "checks"
                / "wrong.py").read_text()
#: sections whose module other sections import (a wrong diffuse.lambert changes cel_shade):
#: their misconceptions are handed in one at a time, the others one per section at once
SHARED = ("diffuse",)


def _shim(reference: Path) -> str:
    sources = {m: (reference / f"{m}.py").read_text() for m in MODULES}
    return f'''

# ---- test: the reference, executed privately (a package of its own, for its relative
# imports), for the wrong versions to build on
import sys as _sys
import types as _types

_R = _types.SimpleNamespace()
if "_reference" not in _sys.modules:
    _sys.modules["_reference"] = _types.ModuleType("_reference")
    _sys.modules["_reference"].__path__ = []
for _name, _src in {sources!r}.items():
    _full = "_reference." + _name
    if _full not in _sys.modules:
        _mod = _types.ModuleType(_full)
        _mod.__package__ = "_reference"
        _sys.modules[_full] = _mod
        exec(compile(_src, "<reference " + _name + ">", "exec"), _mod.__dict__)
    for _k, _v in vars(_sys.modules[_full]).items():
        if not _k.startswith("_") and callable(_v):
            setattr(_R, _k, _v)

{WRONG_SOURCE}
'''


def submission(reference: Path, dest: Path, wrong: dict[str, dict[str, frozenset]]) -> Path:
    """The reference with ``wrong[module][function] = flags`` replaced by wrong versions."""
    dest.mkdir(parents=True)
    shim = _shim(reference)
    for m in MODULES:
        text = (reference / f"{m}.py").read_text()
        if wrong.get(m):
            text += shim
            for function, flags in wrong[m].items():
                text += (f"\n\ndef {function}(*args, **kwargs):\n"
                         f"    return w_{function}(_R, frozenset({sorted(flags)!r}), *args, "
                         f"**kwargs)\n")
        (dest / f"{m}.py").write_text(text)
    return dest


@pytest.fixture(scope="module")
def checks():
    return all_checks()


def _calls_function(check, function):
    return any(c.function == function for c in check.calls)


def _batches():
    """Lists of misconceptions graded together: one per section, shared sections alone."""
    per_section: dict[str, list] = {}
    for m in all_misconceptions():
        per_section.setdefault(m.section, []).append(m)
    batches = [[m] for s in SHARED for m in per_section.pop(s, [])]
    longest = max(len(v) for v in per_section.values())
    for k in range(longest):
        batches.append([v[k] for v in per_section.values() if k < len(v)])
    return batches


def _grade(reference, tmp_path, name, ms, checks):
    wrong: dict[str, dict[str, frozenset]] = {}
    for m in ms:
        wrong.setdefault(m.section, {})[m.function] = frozenset({m.flag}) | \
            wrong.get(m.section, {}).get(m.function, frozenset())
    folder = submission(reference, tmp_path / name, wrong)
    sections = {m.section for m in ms}
    return run_checks(folder, [c for c in checks if c.section in sections])


def test_the_catalogue_is_large_and_complete():
    ms = all_misconceptions()
    assert len(ms) >= 40
    assert {m.section for m in ms} == set(MODULES)
    assert len(BY_ID) == len(ms)
    for m in ms:
        assert m.title and m.explanation.endswith(".") and m.hint.endswith(".")
        assert len(m.explanation.split(". ")) <= 2, m.id  # one sentence (two at most)


@pytest.mark.slow
def test_every_misconception_is_caught_and_named(reference_submission, tmp_path, checks):
    caught, named, confusions, missed = 0, 0, [], []
    for k, batch in enumerate(_batches()):
        run = _grade(reference_submission, tmp_path, f"batch{k}", batch, checks)
        for m in batch:
            mine = [r for r in run.results if _calls_function(_check(checks, r.id), m.function)]
            lost = [r for r in mine if r.score < r.max_points]
            # only names on this function count: a wrong srgb_to_linear also makes the
            # student's decode_srgb8 (which calls it) decode with a power 2.2, and the checks
            # of decode_srgb8 rightly say so about decode_srgb8
            names = {r.misconception["id"] for r in mine if r.misconception
                     and r.misconception["id"].split("+")[0].startswith(
                         f"{m.section}.{m.function}.")}
            caught += bool(lost)
            # a wrong version that hands an input back is an answer that does not depend on
            # the rest: it is called constant, never named (test_coincidences.py)
            constant = m.id in HANDS_BACK and lost and all(
                r.misconception is None and "back unchanged" in r.diagnosis for r in lost)
            named += m.id in names or bool(constant)
            if m.id not in names and not constant:
                missed.append((m.id, [r.diagnosis[:160] for r in lost][:2]))
            confusions += [(m.id, n) for n in names if n != m.id]
    total = len(all_misconceptions())
    print(f"\nmisconceptions: {total}, caught {caught} ({100 * caught / total:.1f} %), named "
          f"{named} ({100 * named / total:.1f} %)")
    for a, b in sorted(set(confusions)):
        print(f"confused: {a} named as {b}")
    for m, why in missed:
        print(f"not named: {m}: {why}")
    assert caught == total
    assert named >= 0.95 * total
    assert not confusions


#: catalogued wrong versions that return one of their inputs unchanged
HANDS_BACK = ("pipeline.perspective_correct.affine",)


def _sibling(name):
    """Another test module of this folder (pytest imports test files by path, not by name)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"_{name}", Path(__file__).with_name(
        f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _check(checks, cid):
    return next(c for c in checks if c.id == cid)


#: pairs of two mistakes in one function handed in at once (a sample over the sections)
PAIRS = [
    ("specular.phong.no_nl_test", "specular.phong.no_clamp"),
    ("specular.blinn_phong.unnormalised_half", "specular.blinn_phong.no_nl_test"),
    ("diffuse.spot_light_factor.linear", "diffuse.spot_light_factor.axis_unnormalised"),
    ("color.linear_to_srgb.wrong_knee", "color.linear_to_srgb.no_clip"),
    ("cel.tone_index.round", "cel.tone_index.no_cap"),
    ("pipeline.project.no_yflip", "pipeline.project.corners"),
    ("pipeline.perspective.radians", "pipeline.perspective.directx"),
    ("normals.vertex_normals.unweighted", "normals.vertex_normals.not_renormalised"),
]


@pytest.mark.slow
@pytest.mark.parametrize("pair", PAIRS, ids=["+".join(p) for p in PAIRS])
def test_two_mistakes_are_named_as_the_pair(pair, reference_submission, tmp_path, checks):
    a, b = BY_ID[pair[0]], BY_ID[pair[1]]
    assert a.function == b.function
    run = _grade(reference_submission, tmp_path, "pair", [a, b], checks)
    names = {frozenset(r.misconception["id"].split("+")) for r in run.results
             if r.misconception}
    pair = frozenset({a.id, b.id})
    assert pair in names, [r.diagnosis for r in run.results if r.diagnosis]
    assert names <= {pair, frozenset({a.id}), frozenset({b.id})}, names


def test_every_pair_is_named_as_the_pair_or_a_part_of_it():
    """In the grader's process (the wrong versions on the checks' own inputs): no pair of two
    mistakes in one function is ever named as a mistake it does not contain."""
    from autograder.grading import diagnose as dg

    class Result:
        ok, error, timed_out, warnings = True, None, False, 0

        def __init__(self, values):
            self.values = values

    by_function: dict[str, list] = {}
    for c in all_checks():
        plan = c.plan()
        cases = plan.cases if len(plan.cases) == len(plan.calls) else (None,) * len(plan.calls)
        for call, case in zip(plan.calls, cases, strict=True):
            by_function.setdefault(call.function, []).append((c.id, call, case))
    as_pair = total = 0
    for function, ms in CATALOGUE.items():
        for a, b in itertools.combinations(ms, 2):
            total += 1
            names = set()
            per_check: dict[str, list] = {}
            for cid, call, case in by_function.get(function, ()):
                out = dg._variant(function, {a.flag, b.flag}, call)
                per_check.setdefault(cid, []).append((call, Result(out), case))
            for triples in per_check.values():
                found = dg.diagnose(triples)
                if found and found.misconception:
                    names.add(found.misconception["id"])
            assert names <= {f"{a.id}+{b.id}", a.id, b.id}, (a.id, b.id, names)
            as_pair += f"{a.id}+{b.id}" in names
    print(f"\npairs of mistakes in one function: {total}, named as the pair: {as_pair} (the "
          f"rest as one of the two, where the other changes nothing on the grader's inputs)")
    assert as_pair >= total // 2


def test_correct_code_in_other_styles_is_never_diagnosed(reference_submission, tmp_path,
                                                         checks):
    styles, f32_module = _sibling("test_checks"), _sibling("test_tolerances")
    VARIANTS, _with_override = styles.VARIANTS, styles._with_override
    float32_submission = f32_module.float32_submission
    dest = tmp_path / "variants"
    base = reference_submission
    for module, code in VARIANTS.items():
        _with_override(base, dest, module, code)
        base = dest
    f32 = float32_submission(reference_submission, tmp_path / "f32")
    for folder in (dest, f32):
        run = run_checks(folder, checks)
        assert not [(r.id, r.diagnosis) for r in run.results if r.misconception or r.diagnosis
                    and r.score >= r.max_points]


def test_results_json_records_the_misconception(reference_submission, tmp_path, checks):
    m = BY_ID["specular.phong.no_nl_test"]
    run = _grade(reference_submission, tmp_path, "one", [m], checks)
    data = json.loads(json.dumps(build_results("s", run)))
    tests = {t["name"].split(" ", 1)[1]: t for t in data["tests"]}
    phong = next(t for name, t in tests.items() if name.startswith("phong:"))
    assert phong["extra_data"]["misconception"] == m.record()
    assert m.explanation in phong["output"]
    assert "unlit side" in m.explanation
    perfect = [t for t in data["tests"] if t["score"] >= t["max_score"]]
    assert perfect and all("misconception" not in t.get("extra_data", {}) for t in perfect)


def test_the_report_shows_the_named_mistake_above_the_check_images(tmp_path):
    from autograder.grading.report import render_html

    m = BY_ID["specular.blinn_phong.unnormalised_half"]
    results = {
        "score": 1.0,
        "tests": [{"name": "7.4.8 render: Blinn", "number": "7.4.8", "score": 1.0,
                   "max_score": 3.0, "output": "Blinn-Phong highlights: 80 % of pixels",
                   "tags": ["specular"], "extra_data": {"misconception": m.record()}}],
        "extra_data": {"lightlab": {
            "student": "s", "sections": {"specular": 1.0}, "section_max": {"specular": 20.0},
            "checks": [{"id": "specular.render_blinn", "public": True,
                        "images": {"difference": "d.png"}}]}},
    }
    import numpy as np

    from autograder.fileio import png_bytes

    (tmp_path / "d.png").write_bytes(png_bytes(np.zeros((4, 4, 3), np.uint8)))
    page = render_html(results, tmp_path)
    named = page.index("Likely mistake: unnormalised half vector")
    assert named < page.index("<figure>") < page.index("class='colourbar'")
    assert "the cyan line is the threshold 1" in page


def test_outputs_on_the_same_inputs_are_computed_once_and_kept_read_only():
    # the reference's and the wrong versions' outputs depend on a call's inputs alone: a
    # second student failing on the same inputs reuses them; other inputs are computed
    import numpy as np

    from autograder.grading import diagnose
    from autograder.sandbox import Call

    kept = diagnose._Outputs()
    calls = []

    def compute(x):
        calls.append(x)
        return (np.asarray(x) * 2.0,)

    a = np.array([0.1, 0.2, 0.3])
    first = kept.get(diagnose._call_key("f", frozenset({"m"}), Call("f", (a,))),
                     lambda: compute(a))
    again = kept.get(diagnose._call_key("f", frozenset({"m"}), Call("f", (a.copy(),))),
                     lambda: compute(a))
    assert again is first and len(calls) == 1 and not first[0].flags.writeable
    assert a.flags.writeable  # an input handed back stays the caller's to write
    b = a.copy()
    b[2] = np.nextafter(b[2], 1.0)
    for key in (("f", frozenset({"m"}), Call("f", (b,))), ("f", frozenset(), Call("f", (a,))),
                ("f", frozenset({"m"}), Call("f", (a.astype(np.float32),))),
                ("f", frozenset({"m"}), Call("f", (a,), {"k": 1}))):
        kept.get(diagnose._call_key(*key), lambda: compute(a))
    assert len(calls) == 5 and (kept.hits, kept.misses) == (1, 5)
    odd = Call("f", (object(),))  # not digestible: computed every time, never kept
    assert diagnose._call_key("f", None, odd) is None


def test_a_calls_inputs_are_digested_once_per_diagnosis(monkeypatch):
    # the reference and every wrong version look their outputs up by the call's inputs: one
    # digest of a call serves them all while diagnose_all runs, and none is kept after it
    from answers import by_function, diagnoses

    from autograder.grading import diagnose
    from solutions import color

    digested = []
    plain = diagnose._inputs_key

    def counting(x):
        if isinstance(x, tuple) and len(x) == 2 and isinstance(x[1], dict):  # a call's
            digested.append(x)
        return plain(x)

    monkeypatch.setattr(diagnose, "_inputs_key", counting)
    checks = [c for c in all_checks() if c.section == "color"]
    twice = by_function({"srgb_to_linear": lambda c: color.srgb_to_linear(
        color.srgb_to_linear(c))})
    found = diagnoses(checks, twice, "srgb_to_linear")
    assert found  # the mistake is diagnosed: the lookups happened
    # each digest is of another call (its arguments are other objects)
    inputs = [(tuple(map(id, args)), tuple(map(id, kwargs.values()))) for args, kwargs in digested]
    assert len(digested) > 1 and len(set(inputs)) == len(inputs)
    assert diagnose._DIGESTS.memo is None
