"""The relation finder: each relation is found for a mutant that has it, never for correct
code, and an answer that does not vary is only ever ``constant``.

Every mutant below is a plain NumPy rewrite of one function with one realistic mistake; the
expected values come from the reference in ``solutions/``, never from the code under test.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from autograder.judging import relations
from autograder.judging.relations import VOCABULARY, Comparison, Relation, describe, describe_all
from solutions import cel, color, diffuse, pipeline, specular

TOL = (1e-6, 1e-6)


def _unit(rng, shape):
    v = rng.normal(size=shape)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.fixture
def rng():
    return np.random.default_rng(19)


def test_the_record_is_plain_json_and_names_come_from_the_vocabulary(rng):
    n, l = _unit(rng, (30, 3)), _unit(rng, (30, 3))
    r = describe(-diffuse.lambert(n, l), diffuse.lambert(n, l), inputs={"n": n, "l": l},
                 what="lambert")
    assert isinstance(r, Relation) and r.name in VOCABULARY
    back = json.loads(json.dumps(r.to_json()))
    assert back == {"kind": "relation", "name": "negated", "where": None, "words": r.words}
    with pytest.raises(AttributeError):
        r.name = "scaled"  # frozen


def test_correct_values_have_no_relation(rng):
    n, l = _unit(rng, (30, 3)), _unit(rng, (30, 3))
    e = diffuse.lambert(n, l)
    r = describe(e.astype(np.float32).astype(np.float64), e, inputs={"n": n, "l": l})
    assert r.name is None and r.where is None


def test_a_crash_is_a_crash():
    r = relations.crash("Traceback...\nZeroDivisionError: division by zero", what="lambert")
    assert r.name == "crash" and "ZeroDivisionError" in r.words


# --------------------------------------------------------------------------------------------
# each detector: a mutant that has the relation, and correct code that has none
# --------------------------------------------------------------------------------------------


def _lambert_inputs(rng, n=60):
    return {"n": _unit(rng, (n, 3)), "l": _unit(rng, (n, 3))}


def _cases(rng):
    """(relation, where or None, got, expected, inputs, reference): one realistic mutant per
    relation, the expected values from the reference."""
    out = []
    li = _lambert_inputs(rng)
    dot = np.einsum("ij,ij->i", li["n"], li["l"])
    lam = diffuse.lambert(**li)
    out.append(("negated", None, -lam, lam, li, None))
    out.append(("scaled", None, np.pi * lam, lam, li, None))  # a stray factor pi
    out.append(("offset", None, lam + 0.05, lam, li, None))
    out.append(("power", None, lam ** 2, lam, li, None))
    out.append(("clamp_missing", "where n·l < 0", dot, lam, li, None))
    out.append(("region", "where n·l < 0", np.abs(dot), lam, li, None))
    v = rng.normal(size=(40, 3)) * 3
    out.append(("unnormalized", None, v / np.linalg.norm(v), diffuse.normalize(v), {"v": v},
                None))  # one global norm for the whole batch
    zero = v.copy()
    zero[[3, 17]] = 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        noguard = zero / np.linalg.norm(zero, axis=-1, keepdims=True)
    out.append(("nonfinite", "where v is the zero vector", noguard, diffuse.normalize(zero),
                {"v": zero}, None))
    sh = {"n": li["n"], "l": li["l"], "v": _unit(rng, (60, 3))}
    albedo = np.array([0.8, 0.3, 0.1])
    shade = specular.shade(**sh, albedo=albedo, ambient=0.1)
    out.append(("permuted_channels", None, shade[:, ::-1], shade, sh, None))  # BGR
    out.append(("clamp_extra", None, np.clip(shade * 3, 0, 1), shade * 3, sh, None))
    r = specular.reflect(li["l"], li["n"])
    out.append(("swapped_arguments", None, specular.reflect(li["n"], li["l"]), r,
                {"l": li["l"], "n": li["n"]}, specular.reflect))
    eye, target, up = np.array([1.0, 2.0, 5.0]), np.zeros(3), np.array([0.0, 1.0, 0.0])
    m = pipeline.look_at(eye, target, up)
    out.append(("transposed", None, m.T, m, {"eye": eye, "target": target, "up": up}, None))
    img = rng.random((12, 16))
    out.append(("flipped_axis", None, img[::-1], img, {}, None))  # rows bottom-up
    out.append(("shifted", None, np.roll(img, 1, axis=1), img, {}, None))
    out.append(("shifted", None, (img + np.roll(img, -1, axis=0)) / 2, img, {}, None))
    x = np.linspace(0.0, 1.0, 41)
    out.append(("wrong_threshold", None, np.minimum(np.round(x * 3), 2).astype(np.int64),
                cel.tone_index(x, 3), {"intensity": x, "n_tones": 3}, None))
    nv = {"n": li["n"], "v": sh["v"]}
    out.append(("wrong_threshold", None, np.abs(np.einsum("ij,ij->i", nv["n"], nv["v"])) < 0.5,
                cel.outline_mask(**nv, width=0.2), {**nv, "width": 0.2}, None))
    lin = rng.random((5, 6, 3))
    out.append(("rounding", None, np.floor(255 * color.linear_to_srgb(lin)).astype(np.uint8),
                color.encode_srgb8(lin), {"linear": lin}, None))  # truncated
    c = np.linspace(0.0, 1.0, 101)
    power_only = ((c + 0.055) / 1.055) ** 2.4  # the curve's power used below the knee too
    out.append(("region", "where c < 0.04045 (the sRGB knee)", power_only,
                color.srgb_to_linear(c), {"c": c}, None))
    out.append(("constant", None, np.zeros_like(lam), lam, li, None))
    out.append(("constant", None, v.copy(), diffuse.normalize(v), {"v": v}, None))
    out.append(("dtype_or_shape", None, np.sum(li["n"] * li["l"], axis=0), lam, li, None))
    out.append(("dtype_or_shape", None, cel.tone_index(x, 3).astype(np.float64),
                cel.tone_index(x, 3), {"intensity": x, "n_tones": 3}, None))
    return out


def test_every_relation_of_the_vocabulary_has_a_mutant_here(rng):
    named = {name for name, *_ in _cases(rng)}
    assert named | {"crash"} == set(VOCABULARY), set(VOCABULARY) - named


CASES = _cases(np.random.default_rng(19))


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}-{k}" for k, c in enumerate(CASES)])
def test_each_detector_finds_its_mutant(case):
    name, where, got, expected, inputs, reference = case
    r = describe(got, expected, inputs=inputs, tolerance=TOL, reference=reference, what="f")
    assert r.name == name, (name, r)
    if where is not None:
        assert r.where == where, (where, r)


def _float32_of(fn, *args, **kwargs):
    """``fn`` computed on float32 copies of its float inputs, handed back as float64."""
    single = [np.asarray(a, dtype=np.float32) if np.asarray(a).dtype.kind == "f" else a
              for a in args]
    kw = {k: np.asarray(a, dtype=np.float32) if np.asarray(a).dtype.kind == "f" else a
          for k, a in kwargs.items()}
    out = fn(*single, **kw)
    return np.asarray(out).astype(np.float64) if np.asarray(out).dtype.kind == "f" else out


def test_correct_code_in_other_styles_has_no_relation(rng):
    """The same cases answered by correct code (float32, einsum, loops): never a relation."""
    for name, _, _, expected, inputs, reference in _cases(rng):
        if name in ("flipped_axis", "shifted"):
            continue  # plain arrays, no function
        tol = (9.5e-7 * 4, 9.5e-7 * 4)  # the float32 budget of a short formula
        if name in ("rounding", "wrong_threshold", "dtype_or_shape"):
            got = np.array(expected, copy=True)
        else:
            got = np.asarray(expected, dtype=np.float32).astype(np.float64)
        r = describe(got, expected, inputs=inputs, tolerance=tol, reference=reference)
        assert r.name is None and r.where is None, (name, r)
    li = _lambert_inputs(rng)
    loops = np.array([max(sum(a * b for a, b in zip(n, l, strict=True)), 0.0)
                      for n, l in zip(li["n"], li["l"], strict=True)])
    assert describe(loops, diffuse.lambert(**li), inputs=li).name is None
    assert describe(_float32_of(diffuse.lambert, **li), diffuse.lambert(**li), inputs=li,
                    tolerance=(4e-6, 4e-6)).name is None
    einsum = np.maximum(np.einsum("ij,ij->i", li["n"], li["l"]), 0.0)
    assert describe(einsum, diffuse.lambert(**li), inputs=li).name is None


def test_nothing_simple_fits_is_said_in_the_students_terms(rng):
    """A gamma applied twice is no simple relation of the right curve: the answer says so and
    names the parameter with its index and value."""
    c = rng.random((3, 4, 3))
    twice = color.srgb_to_linear(color.srgb_to_linear(c))
    r = describe(twice, color.srgb_to_linear(c), inputs={"c": c}, what="srgb_to_linear")
    assert r.name is None and r.words.startswith("nothing simple fits")
    assert "c[" in r.words and "argument" not in r.words, r.words


@pytest.mark.parametrize("answer", ["zeros", "ones", "input"])
def test_an_answer_that_does_not_vary_is_only_constant(rng, answer):
    """Zeros coincide with a clamped lambert on the unlit half, ones with a scaled one ...:
    only ``constant`` is named."""
    li = _lambert_inputs(rng)
    lam = diffuse.lambert(**li)
    v = 3.0 * rng.normal(size=(60, 3))
    got = {"zeros": np.zeros(60), "ones": np.ones(60), "input": v}[answer]
    exp = lam if answer != "input" else diffuse.normalize(v)
    inputs = li if answer != "input" else {"v": v}
    r = describe(got, exp, inputs=inputs)
    assert r.name == "constant", r


def test_relations_hold_on_every_comparison_or_not_at_all(rng):
    """Two calls, the factor 2 on one and 3 on the other: no one factor, so not scaled."""
    a, b = _lambert_inputs(rng), _lambert_inputs(rng)
    la, lb = diffuse.lambert(**a), diffuse.lambert(**b)
    r = describe_all([Comparison(2 * la, la, a, TOL), Comparison(3 * lb, lb, b, TOL)])
    assert r.name != "scaled"
    r = describe_all([Comparison(2 * la, la, a, TOL), Comparison(2 * lb, lb, b, TOL)])
    assert r.name == "scaled" and dict(r.detail)["factor"] == pytest.approx(2.0)


def test_the_documented_vocabulary_is_the_code_s():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "feedback-relations.md").read_text()
    rows = {line.split("`")[1] for line in doc.splitlines() if line.startswith("| `")}
    assert rows == set(VOCABULARY)


# ---- named conditions of the check (region for property-judged and label outputs) ----


def test_a_named_condition_is_the_smallest_that_covers_every_wrong_element():
    from autograder.judging.relations import named_condition, region_of

    wrong = np.zeros(20, bool)
    wrong[[2, 3]] = True
    small, large, partial = (np.zeros(20, bool) for _ in range(3))
    small[[2, 3, 4]] = True
    large[:10] = True
    partial[[2]] = True
    conditions = {"where a": large, "where b": small, "where c": partial}
    assert named_condition([wrong], [conditions])[1] == "where b"
    rel = region_of([wrong], [conditions], what="clip_near")
    assert (rel.name, rel.where) == ("region", "where b")
    # a condition that leaves nothing right out says nothing; one that misses a wrong element
    # is no condition of it; nothing wrong is no region
    assert named_condition([wrong], [{"where all": np.ones(20, bool)}]) is None
    assert named_condition([wrong], [{"where c": partial}]) is None
    assert region_of([np.zeros(20, bool)], [conditions]) is None


def test_named_conditions_hold_over_every_comparison_at_once():
    from autograder.judging.relations import Comparison, describe_all

    e = np.arange(12).reshape(3, 4)
    g = e.copy()
    g[0, 0] = 99
    tie = np.zeros((3, 4), bool)
    tie[0, :2] = True
    cs = [Comparison(g, e, {}, (0.0, 0.0), None, {"at equal depths": tie}),
          Comparison(e, e, {}, (0.0, 0.0), None, {"at equal depths": np.zeros((3, 4), bool)})]
    rel = describe_all(cs, what="rasterize")
    assert (rel.name, rel.where) == ("region", "at equal depths")
    # wrong outside the condition in the second call: the condition does not hold
    g2 = e.copy()
    g2[2, 3] = -5
    cs[1] = Comparison(g2, e, {}, (0.0, 0.0), None, {"at equal depths": np.zeros((3, 4), bool)})
    assert describe_all(cs, what="rasterize").where != "at equal depths"


def _condition_element_by_element(mask, fields, values=()):
    """The threshold search of ``relations._condition`` written the plain way, one boolean
    array per threshold (what the sorted search must agree with)."""
    mask = np.asarray(mask, dtype=bool)
    n_in, n_out = int(mask.sum()), int((~mask).sum())
    if n_in == 0 or n_out == 0:
        return None
    best = None
    for label, f in fields.items():
        if f.shape != mask.shape or not np.all(np.isfinite(f)):
            continue
        fin = f[mask]
        rank = 1 if label == "the expected value" else 0
        raw = not any(ch in label for ch in "·|.− ")
        named = [(v, note) for v, note in relations._NAMED_VALUES if raw or not note]
        if np.unique(fin).size < 2 or np.ptp(f) <= 1e-6 * max(1.0, float(np.abs(f).max())):
            continue  # (no exact-value branch: the test's labels never take it)
        for v, note in (*named, *values):
            for lower, inclusive in ((True, False), (True, True), (False, False),
                                     (False, True)):
                cover = (f <= v if inclusive else f < v) if lower else \
                    (f >= v if inclusive else f > v)
                if not np.all(cover[mask]) or \
                        int((~cover).sum()) < max(2, relations.MIN_RIGHT * f.size):
                    continue
                if inclusive and not np.any(f == v):
                    continue
                n_cover = int(cover.sum())
                right_inside = cover & ~mask
                if right_inside.any() and (
                        (lower and not f[right_inside].min() > fin.max()) or
                        (not lower and not f[right_inside].max() < fin.min())):
                    continue
                key = (n_cover != n_in, rank, n_cover)
                if best is None or key < best[0]:
                    best = (key, relations._threshold_words(label, lower, v, inclusive, note))
    return best


def test_the_counted_threshold_search_agrees_with_the_plain_one(rng):
    # fields on a grid of named values and knees (ties at thresholds, inclusive bounds),
    # masks drawn as thresholds with noise, as runs of a region and at random
    grid = np.array([-1.0, -0.5, 0.0, 0.0031308, 0.04045, 0.2, 0.5, 1.0, 1.5])
    found = 0
    for trial in range(600):
        size = int(rng.integers(3, 60))
        if trial % 3 == 0:
            f = rng.choice(grid, size)
        elif trial % 3 == 1:
            f = rng.uniform(-1.5, 1.5, size)
        else:
            f = np.round(rng.normal(0, 0.6, size), 2)
        kind = trial % 4
        if kind == 0:
            mask = f < rng.choice(grid)
        elif kind == 1:
            mask = f >= rng.choice(grid)
        elif kind == 2:
            mask = (f < rng.choice(grid)) ^ (rng.random(size) < 0.05)
        else:
            mask = rng.random(size) < 0.3
        # an input itself (every named value, the knees too) and a component (no knees);
        # neither is a derived field, so the exact-value branch is never taken
        label = ("c", "n.x")[trial % 2]
        values = [(0.2, " (width)")] if trial % 5 == 0 else []
        want = _condition_element_by_element(mask, {label: f}, values)
        assert relations._condition(mask, {label: f}, values) == want, (f, mask, label)
        found += want is not None
    assert found > 100  # the draws reach thresholds, not only "nothing fits"
