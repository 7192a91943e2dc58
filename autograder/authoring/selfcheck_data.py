"""The data of the students' stand-alone ``selfcheck.py``: the public unit checks as plain data.

``lightlab check`` runs the public checks, but it builds them with the reference in
``solutions/``, so it cannot be handed out. At release time this module evaluates the public
checks once, here, and writes what a case needs into two files of the bundle:

* ``selfcheck_cases.json``: per case its check, label, function, how its arguments are made
  (array keys or plain JSON values), which returned value is compared, the dtype kind, the
  tolerances (already resolved to numbers for float64 and for float32 results, exactly as
  :func:`autograder.checks.base.expect_array` picks them) and whether the call must raise no
  warning; plus the public checks that are left out and why;
* ``selfcheck_data.npz``: the input and expected arrays, ``.npy`` members of a deterministic zip
  (fixed timestamps, so a release is reproducible byte for byte), loadable with
  ``np.load(..., allow_pickle=False)``.

Only reference *outputs* for the public inputs are shipped, never reference code, and the
random inputs are the pack's own draw (:data:`~autograder.checks.base.SELFCHECK`), not the
grader's: a submission that looks its answers up in the pack earns nothing, since every main
(principal) case the grader sends is absent from it. A case is
taken over when it is a comparing :class:`~autograder.checks.base.Case` (no property judge):
its call, expected value and options are read from the case's fields, and its tolerances from
:func:`~autograder.checks.base.tolerance`, so they are the grader's own; checks judged by other
means (render-and-compare, chained image checks, property judges such as the outward
orientation) are listed as left out, and the student script says so.

The student script itself is :mod:`autograder.authoring.selfcheck_script` (standard library and
NumPy only); :func:`pack_files` returns it under the name ``selfcheck.py``. """

from __future__ import annotations

import ast
import io
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from autograder import CHAPTERS_DIR, MODULES
from autograder.checks.base import GRADE, SELFCHECK, Case, tolerance
from autograder.fileio import deterministic_zip
from autograder.grading import rubric
from autograder.sandbox import Call

#: Bumped when the JSON layout changes; the student script refuses a format it does not know.
FORMAT = 1
CASES_NAME = "selfcheck_cases.json"
DATA_NAME = "selfcheck_data.npz"
SCRIPT_NAME = "selfcheck.py"
SCRIPT_SOURCE = Path(__file__).with_name("selfcheck_script.py")


class PackError(ValueError):
    """A public check could not be turned into data (a grader change the pack must follow)."""


def _tolerances(case) -> dict:
    """The four tolerances the grader's comparison uses (float64 result, float32 result)."""

    rtol64, atol64 = tolerance(case.rtol, case.atol, single=False, condition=case.condition)
    rtol32, atol32 = tolerance(case.rtol, case.atol, single=True, condition=case.condition)
    return {"rtol64": rtol64, "atol64": atol64, "rtol32": rtol32, "atol32": atol32}


def _encode_argument(value, key: str, arrays: dict) -> dict:
    """An argument as JSON, its array (if any) stored under ``key`` (the sandbox's own rules:
    tuples and lists of numbers travel as arrays, floats keep every bit as hex)."""
    if isinstance(value, np.generic):
        value = np.asarray(value)
    if isinstance(value, (tuple, list)):
        value = np.asarray(value)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise PackError(f"{key}: expected a numeric array argument, got dtype {value.dtype}")
        arrays[key] = value
        return {"array": key}
    if value is None or isinstance(value, (bool, int, str)):
        return {"value": value}
    if isinstance(value, float):
        return {"float": value.hex()}
    raise PackError(f"{key}: cannot store an argument of type {type(value).__name__}")


def _case_entry(check, number: int, case, arrays: dict) -> dict | None:
    """The JSON of one case (its arrays added to ``arrays``), or None where it is not a plain
    comparison."""
    if not case.compares or case.expected is None:
        return None
    call = case.call
    prefix = f"{check.section}.{check.name}.{number}"
    expected = np.asarray(case.expected)
    if expected.dtype.kind not in "biuf":
        raise PackError(f"{prefix}: expected value of dtype {expected.dtype}")
    arrays[f"{prefix}.expected"] = expected
    return {
        "id": prefix,
        "section": check.section,
        "check": check.name,
        "title": check.title,
        "label": case.label,
        "function": call.function,
        "args": [_encode_argument(v, f"{prefix}.arg{i}", arrays)
                 for i, v in enumerate(call.args)],
        "kwargs": {str(k): _encode_argument(v, f"{prefix}.kw.{k}", arrays)
                   for k, v in call.kwargs.items()},
        "expected": f"{prefix}.expected",
        "index": int(case.index),
        "kind": case.kind,
        "dtype64": bool(case.dtype64),
        **_tolerances(case),
        "no_warning": bool(case.no_warning),
    }


def _same_value(a, b) -> bool:
    if isinstance(a, (np.ndarray, np.generic, tuple, list)) or isinstance(
            b, (np.ndarray, np.generic, tuple, list)):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and bool(np.array_equal(a, b))
    return type(a) is type(b) and a == b


def same_inputs(one, other) -> bool:
    """Whether two calls send the same function the same arguments (bit for bit)."""
    return (one.function == other.function and len(one.args) == len(other.args)
            and all(_same_value(a, b) for a, b in zip(one.args, other.args, strict=True))
            and one.kwargs.keys() == other.kwargs.keys()
            and all(_same_value(one.kwargs[k], other.kwargs[k]) for k in one.kwargs))


def build_pack(checks=None, objects: dict | None = None) -> tuple[dict, dict[str, np.ndarray]]:
    """(cases JSON, arrays) of ``checks`` (default: every public check, plus the pack's own
    cases for every exercise function; what it cannot compare is listed with the reason).
    ``objects``, where given, receives case id -> (check id, the grader's Case)."""
    own = checks is None
    if checks is None:
        from autograder.checks import public_checks

        checks = public_checks()
    arrays: dict[str, np.ndarray] = {}
    cases, skipped = [], []
    for check in checks:
        plan_cases = check.plan(SELFCHECK).cases
        if not plan_cases:
            skipped.append({"section": check.section, "check": check.name, "title": check.title,
                            "reason": "compares whole renders, which only the grader "
                                      "makes"})
            continue
        left_out = 0
        graded = check.plan(GRADE).cases
        for number, case in enumerate(plan_cases):
            if case.principal and same_inputs(case.call, graded[number].call):
                # a fixed input the grader sends too (the chapter's example): replaying the
                # pack must not pass a main case, on which a function's other cases depend
                left_out += 1
                continue
            entry = _case_entry(check, number, case, arrays)
            if entry is None:
                left_out += 1
            else:
                cases.append(entry)
                if objects is not None:
                    objects[entry["id"]] = (check.id, case)
        if left_out:
            skipped.append({"section": check.section, "check": check.name,
                            "title": check.title,
                            "reason": f"{left_out} of {len(plan_cases)} cases are judged by "
                                      f"properties only the grader tests, or are main "
                                      f"cases on inputs the grader sends"})
    if own:
        cases += _own_entries(arrays, objects)
        covered = {c["function"] for c in cases}
        for function, section in exercise_functions().items():
            if function not in covered:
                reason = NOT_HERE.get(function)
                if reason is None:
                    raise PackError(f"{function}: no self-check case and no reason why")
                skipped.append({"section": section, "check": function, "title": function,
                                "reason": reason})
    _add_wrong_outputs(cases, arrays)
    return {"format": FORMAT, "cases": cases, "skipped": skipped,
            "depends": dependencies() if own else {},
            **(cause_order() if own else {"order": [], "numbers": {}}),
            "allowed_imports": list(rubric.ALLOWED_PACKAGES),
            **naming({c["function"] for c in cases})}, arrays


# --------------------------------------------------------------------------- naming mistakes


def naming(functions) -> dict:
    """What the student script needs to name a catalogued mistake under the grader's rules
    (:mod:`autograder.grading.diagnose`): per function its misconceptions' words, as the
    grader's results.json gives them (``misconceptions``), and the rule's numbers
    (``naming``), for the pack's ``functions``. Words and numbers only; the wrong versions'
    code stays in the grader."""
    from autograder.checks.misconceptions import CATALOGUE
    from autograder.grading.diagnose import SEVERAL

    return {"misconceptions": {f: [{"flag": m.flag, **m.record()} for m in ms]
                               for f, ms in CATALOGUE.items() if f in functions},
            "naming": {"tol": rubric.DIAGNOSIS_TOL,
                       "fraction": rubric.DIAGNOSIS_MATCH_FRACTION, "several": SEVERAL}}


def wrong_outputs(function: str, args, kwargs, index: int) -> dict[str, np.ndarray | None]:
    """flag -> the returned value ``index`` of ``function``'s catalogued wrong version on these
    inputs (None where it fails on them or returns no number): the outputs the grader's
    diagnosis compares a student's with, computed here, at pack-build time."""
    import copy

    from autograder.checks.misconceptions import CATALOGUE
    from autograder.grading.diagnose import wrong_version_outputs

    out = {}
    for m in CATALOGUE.get(function, ()):
        try:
            values = wrong_version_outputs(function, {m.flag}, copy.deepcopy(args),
                                           copy.deepcopy(kwargs))
            value = np.asarray(values[index])
        except Exception:  # noqa: BLE001 - a wrong version that fails here cannot match
            value = None
        out[m.flag] = value if value is not None and value.dtype.kind in "biuf" else None
    return out


def _argument_value(spec: dict, arrays: dict):
    if "array" in spec:
        return arrays[spec["array"]]
    if "float" in spec:
        return float.fromhex(spec["float"])
    return spec["value"]


def _add_wrong_outputs(cases: list[dict], arrays: dict) -> None:
    """Give every case the outputs of its function's catalogued wrong versions on its inputs
    (``wrong``: flag -> array key, or None) and the id of the first case of the same check
    with the very same call (``call``: cases that compare several returned values of one
    call are one call to the diagnosis, as in the grader)."""
    first: dict[tuple, list] = {}
    for entry in cases:
        args = [_argument_value(a, arrays) for a in entry["args"]]
        kwargs = {k: _argument_value(a, arrays) for k, a in entry["kwargs"].items()}
        call = Call(entry["function"], tuple(args), kwargs)
        same = next((e for e, c in first.get((entry["check"], entry["function"]), ())
                     if same_inputs(c, call)), None)
        entry["call"] = entry["id"] if same is None else same["call"]
        first.setdefault((entry["check"], entry["function"]), []).append((entry, call))
        entry["wrong"] = {}
        stored = [entry["expected"]]  # an output stored once: a wrong version's equal to
        for flag, value in wrong_outputs(entry["function"], args, kwargs,  # another's is
                                         entry["index"]).items():          # that key
            if value is None:
                entry["wrong"][flag] = None
                continue
            key = next((k for k in stored if _same_value(arrays[k], value)), None)
            if key is None:
                key = f"{entry['id']}.wrong.{flag}"
                arrays[key] = value
                stored.append(key)
            entry["wrong"][flag] = key


def cause_order() -> dict:
    """The grader's root-cause order of the graded functions (:data:`autograder.judging.
    callgraph.ORDER`) and, per function, the number of the grader's first check that calls it
    (``7.1.3``): the self-check names the same cause, in the same words, as the grader."""
    from autograder.checks import all_checks
    from autograder.judging.callgraph import ORDER
    from autograder.grading.results import check_numbers

    checks = all_checks()
    numbers = check_numbers(c.id for c in checks)
    first: dict[str, str] = {}
    for c in checks:
        if c.plan().cases:
            for call in c.calls:
                first.setdefault(call.function, numbers[c.id])
    order = [name.rpartition(".")[2] for name in sorted(ORDER, key=ORDER.get)]
    return {"order": order, "numbers": first}


# --------------------------------------------------------------------------- own cases

#: Exercise functions the self-check cannot judge by comparing with one stored answer, and
#: why (the student script lists them, so a student knows what is still unchecked).
NOT_HERE = {
    "orient_outward": "judged by properties (consistent windings, normals pointing out): "
                      "every correct orientation passes, so no single answer can be stored",
    "clip_near": "the pieces of a clipped triangle may come in any order and be split in "
                 "several ways: judged by the area and the side of the plane they cover",
    "rasterize": "judged on whole images (coverage, cracks, overdraw, depth): draw the 7.6 "
                 "notebook's pictures",
}
#: Seed of the self-check's own inputs (not the grader's, not the public checks' draw).
OWN_SEED = 0x5E1F_0C4E


def _units(rng, shape, toward=None):
    v = rng.normal(size=(*shape, 3))
    if toward is not None:
        v = v + 2.0 * np.asarray(toward, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _mesh():
    """An irregular closed octahedron, counter-clockwise seen from outside."""
    v = np.array([[1.1, 0, 0], [-0.9, 0, 0], [0, 1.2, 0], [0, -0.8, 0], [0, 0, 1.3],
                  [0, 0, -0.7]])
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5],
                  [3, 1, 5], [0, 3, 5]])
    return v, f


def own_cases() -> list[tuple]:
    """The self-check's own cases, one or more for every exercise function it can compare:
    ``(section, function, label, args, kwargs, index, kind, condition)``. Their inputs are
    drawn here (:data:`OWN_SEED`), so no grader input is among them."""
    rng = np.random.default_rng(OWN_SEED)
    n = _units(rng, (6,))
    l = _units(rng, (6,), toward=n[0] * 0 + (0, 0, 1))
    n = _units(rng, (6,), toward=(0, 0, 1))
    v = _units(rng, (6,), toward=(0, 0.3, 1))
    verts, faces = _mesh()
    clip = np.column_stack([rng.uniform(-2, 2, (5, 3)), rng.uniform(0.5, 3, 5)])
    ndc = rng.uniform(-1, 1, (5, 3))
    bary = rng.uniform(0.05, 1, (4, 3))
    bary /= bary.sum(axis=-1, keepdims=True)
    cases = [
        ("color", "scale_rgb", "scale_rgb on (4, 3) colours, k = 1.5",
         (rng.integers(0, 256, (4, 3)), 1.5), {}, 0, "iu", 1.0),
        ("color", "srgb_to_linear", "srgb_to_linear on (6, 3), both sides of the knee",
         (np.concatenate([rng.uniform(0, 0.04, (2, 3)), rng.uniform(0.05, 1, (4, 3))]),),
         {}, 0, "f", 2.4),
        ("color", "linear_to_srgb", "linear_to_srgb on (6, 3), both sides of both knees",
         (np.concatenate([rng.uniform(0, 0.003, (2, 3)), rng.uniform(0.004, 0.04, (2, 3)),
                          rng.uniform(0.05, 1, (2, 3))]),),
         {}, 0, "f", 2.4),
        ("color", "encode_srgb8", "encode_srgb8 on (5, 3), some values outside [0, 1]",
         (rng.uniform(-0.2, 1.3, (5, 3)),), {}, 0, "iu", 1.0),
        ("color", "decode_srgb8", "decode_srgb8 of all 256 codes",
         (np.arange(256, dtype=np.uint8).reshape(-1, 1).repeat(3, axis=1),), {}, 0, "f", 2.4),
        ("color", "luminance", "luminance on (4, 3)", (rng.uniform(0, 2, (4, 3)),), {}, 0,
         "f", 1.0),
        ("color", "brighten", "brighten on (4, 3) colours, k = 1.7",
         (rng.integers(0, 256, (4, 3)), 1.7), {}, 0, "iu", 1.0),
        ("normals", "triangle_normal", "triangle_normal of the self-check's octahedron",
         (verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]), {}, 0, "f", 4.0),
        ("normals", "face_normals", "face_normals of the self-check's octahedron",
         (verts, faces), {}, 0, "f", 4.0),
        ("normals", "vertex_normals", "vertex_normals of the self-check's octahedron",
         (verts, faces), {}, 0, "f", 4.0),
        ("diffuse", "normalize", "normalize on (6, 3)", (rng.normal(size=(6, 3)) * 3,), {}, 0,
         "f", 1.0),
        ("diffuse", "directional_light_vector", "directional_light_vector for (4, 3) points",
         (rng.normal(size=3), rng.normal(size=(4, 3))), {}, 0, "f", 1.0),
        ("diffuse", "point_light_vector", "point_light_vector for (4, 3) points",
         (np.array([1.0, 2.0, 3.0]), rng.normal(size=(4, 3))), {}, 0, "f", 4.0),
        ("diffuse", "lambert", "lambert on (6, 3)", (n, l), {}, 0, "f", 1.0),
        ("diffuse", "spot_light_factor", "spot_light_factor across the cones 20-30 degrees",
         (-_units(rng, (8,), toward=(0, 0, -2)), np.array([0.0, 0.0, -1.0]), 20.0, 30.0),
         {}, 0, "f", 20.0),
        ("specular", "reflect", "reflect on (6, 3)", (l, n), {}, 0, "f", 2.0),
        ("specular", "phong", "phong on (6, 3), shininess 10", (n, l, v, 10.0), {}, 0, "f",
         10.0),
        ("specular", "half_vector", "half_vector on (6, 3)", (l, v), {}, 0, "f", 4.0),
        ("specular", "blinn_phong", "blinn_phong on (6, 3), shininess 10", (n, l, v, 10.0),
         {}, 0, "f", 10.0),
        ("specular", "highlight_angle", "highlight_angle at shininess 3 and 25",
         (np.array([3.0, 25.0]),), {}, 0, "f", 4.0),
        ("specular", "shade", "shade with the Phong model, shininess 16", (n, l, v),
         {"albedo": np.array([0.8, 0.3, 0.2]), "ambient": 0.1, "shininess": 16.0,
          "model": "phong"}, 0, "f", 16.0),
        ("specular", "shade", "shade with the Blinn-Phong model, shininess 16", (n, l, v),
         {"albedo": np.array([0.2, 0.5, 0.8]), "ks": 0.5, "shininess": 16.0,
          "model": "blinn"}, 0, "f", 16.0),
        ("cel", "outline_mask", "outline_mask on (6, 3)", (n, v), {"width": 0.35}, 0, "b",
         1.0),
        ("cel", "tone_index", "tone_index on 7 intensities, 4 tones",
         (np.array([-0.3, 0.1, 0.3, 0.6, 0.8, 1.0, 1.4]), 4), {}, 0, "iu", 1.0),
        ("cel", "cel_shade", "cel_shade on (6, 3), three tones", (n, l, v),
         {"albedo": np.array([0.9, 0.4, 0.1]), "width": 0.1}, 0, "f", 1.0),
        ("pipeline", "look_at", "look_at from (2, 3, 5)",
         (np.array([2.0, 3.0, 5.0]), np.array([0.0, 0.5, 0.0]), np.array([0.0, 1.0, 0.0])),
         {}, 0, "f", 10.0),
        ("pipeline", "perspective", "perspective(50, 1.5, 0.2, 80)", (50.0, 1.5, 0.2, 80.0),
         {}, 0, "f", 10.0),
        ("pipeline", "perspective_divide", "perspective_divide: NDC of (5, 4) clip points",
         (clip,), {}, 0, "f", 4.0),
        ("pipeline", "perspective_divide", "perspective_divide: the w it returns",
         (clip,), {}, 1, "f", 1.0),
        ("pipeline", "viewport", "viewport: pixel x, y of (5, 3) NDC points at 64 x 48",
         (ndc, 64, 48), {}, 0, "f", 64.0),
        ("pipeline", "viewport", "viewport: depth of (5, 3) NDC points", (ndc, 64, 48), {}, 1,
         "f", 4.0),
        ("pipeline", "edge_function", "edge_function on (5, 2) points",
         (np.array([1.0, 2.0]), np.array([6.0, 3.5]), rng.uniform(0, 8, (5, 2))), {}, 0, "f",
         16.0),
        ("pipeline", "perspective_correct", "perspective_correct on (4, 3) weights",
         (bary, rng.uniform(0.5, 4, (4, 3))), {}, 0, "f", 8.0),
    ]
    eye, target, up = np.array([1.5, 1.0, 4.0]), np.zeros(3), np.array([0.0, 1.0, 0.0])
    from solutions import pipeline as ref

    mvp = ref.perspective(40.0, 64 / 48, 0.5, 20.0) @ ref.look_at(eye, target, up)
    points = rng.uniform(-1, 1, (5, 3))
    for index, what in ((0, "pixel x, y (y down, centres at + 0.5)"), (1, "depth in [0, 1]"),
                        (2, "clip w")):
        cases.append(("pipeline", "project", f"project: {what} at 64 x 48", (points, mvp, 64, 48),
                      {}, index, "f", 64.0 if index == 0 else 8.0))
    # light from behind and along the surface (n·l < 0, n·l = 0 exactly, with the view where
    # a mirror highlight would be), l = -v, and a triangle without area: where the specular
    # models' and the normals' edge cases show
    nb, lb, vb = n.copy(), l.copy(), v.copy()
    lb[:2] = -lb[:2]
    nb[2], lb[2], vb[2] = (0.0, 0.0, 1.0), (0.6, 0.8, 0.0), (-0.6, -0.8, 0.0)
    vb[3] = -lb[3]
    cases += [
        ("specular", "phong", "phong with light from behind and along the surface",
         (nb, lb, vb, 10.0), {}, 0, "f", 10.0),
        ("specular", "blinn_phong", "blinn_phong with light from behind and along the surface",
         (nb, lb, vb, 10.0), {}, 0, "f", 10.0),
        ("specular", "half_vector", "half_vector where l = -v in one row", (lb, vb), {}, 0, "f",
         4.0),
        ("specular", "shade", "shade (Blinn-Phong) with light from behind in two rows",
         (nb, lb, vb), {"albedo": np.array([0.7, 0.6, 0.2]), "ambient": 0.2, "ks": 0.4,
                        "shininess": 12.0, "model": "blinn"}, 0, "f", 12.0),
        ("normals", "triangle_normal", "triangle_normal with a zero-area triangle",
         (np.array([[0.0, 0, 0], [1.0, 1, 1]]), np.array([[1.0, 0, 0], [2.0, 2, 2]]),
          np.array([[0.0, 1, 0], [3.0, 3, 3]])), {}, 0, "f", 4.0),
    ]
    return cases


def exercise_functions(chapters_dir: Path = CHAPTERS_DIR) -> dict[str, str]:
    """``function -> section`` of every function a student writes: those whose stub in
    ``chapters/`` still raises NotImplementedError."""
    out = {}
    for section in MODULES:
        tree = ast.parse((Path(chapters_dir) / f"{section}.py").read_text())
        for node in tree.body:
            if isinstance(node, ast.FunctionDef) and any(
                    isinstance(x, ast.Raise) and "NotImplementedError" in ast.unparse(x)
                    for x in ast.walk(node)):
                out[node.name] = section
    return out


def dependencies(chapters_dir: Path = CHAPTERS_DIR) -> dict[str, list[str]]:
    """``function -> the exercise functions it relies on`` (directly or through others): the
    grader's reading of the reference (:data:`autograder.judging.callgraph.REFERENCE_CALLS`),
    so ``brighten`` relies on the sRGB curves it calls and a wrong curve is named as the
    reason ``brighten`` is wrong, by the self-check as by the grader."""
    from autograder.judging.callgraph import REFERENCE_CALLS

    exercises = exercise_functions(chapters_dir)
    out = {}
    for qualified, reached in REFERENCE_CALLS.items():
        name = qualified.rpartition(".")[2]
        if name in exercises:
            out[name] = sorted({r.rpartition(".")[2] for r in reached} & set(exercises) - {name})
    return out


def _own_entries(arrays: dict, objects: dict | None = None) -> list[dict]:
    import importlib

    entries = []
    for number, (section, function, label, args, kwargs, index, kind, condition) in enumerate(
            own_cases()):
        reference = getattr(importlib.import_module(f"solutions.{section}"), function)
        result = reference(*args, **kwargs)
        expected = result[index] if isinstance(result, tuple) else result
        check = SimpleNamespace(section=section, name=f"own.{function}",
                                title=f"{function}: the self-check's own inputs")
        case = Case(label, Call(function, args, kwargs), expected=np.asarray(expected),
                    index=index, kind=kind, condition=condition, principal=True)
        entries.append(_case_entry(check, number, case, arrays))
        if objects is not None:
            objects[entries[-1]["id"]] = (f"{section}.{check.name}", case)
    return entries


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """A deterministic ``.npz``: one ``NAME.npy`` member per array, written without pickles."""

    members = []
    for name, array in sorted(arrays.items()):
        buf = io.BytesIO()
        np.lib.format.write_array(buf, np.array(array, order="C"), allow_pickle=False)
        members.append((f"{name}.npy", buf.getvalue()))
    return deterministic_zip(members)


def pack_files(checks=None) -> list[tuple[str, bytes]]:
    """The self-check's bundle files: (name, bytes) of the script, the cases and the data."""
    spec, arrays = build_pack(checks)
    text = json.dumps(spec, indent=1, sort_keys=True, allow_nan=False) + "\n"
    return [(SCRIPT_NAME, SCRIPT_SOURCE.read_bytes()),
            (CASES_NAME, text.encode("utf-8")),
            (DATA_NAME, npz_bytes(arrays))]
