"""Tests of the 7.3 reference (solutions/diffuse.py) and the wrong versions it rejects.

Each ``check_*`` takes a namespace providing the section's functions and raises AssertionError
on a wrong answer. The reference passes every check; each mutant (a realistic wrong version of
one function) must fail at least one check of that function. Oracles are independent of the
code under test: closed-form values, ``math.hypot`` (overflow-safe) and plain Python loops.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import itertools
import math
import sys
import types

import numpy as np
import pytest
from helpers import close, expect_error, strict
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import solutions.diffuse as ref
from autograder import SOLUTIONS_DIR
from autograder.authoring.stubs import flat_solution, make_stub

PUBLIC = ("normalize", "directional_light_vector", "point_light_vector", "lambert",
          "spot_light_factor")

#: Round-off allowed on results of a few float64 operations on unit-size values.
TOL = 1e-12
#: float32 has a 24-bit mantissa (eps ~ 1.2e-7); a few operations stay within this.
TOL32 = 1e-6

HYPOTHESIS = settings(max_examples=50, deadline=None)


# ------------------------------------------------------------------ helpers (test side only)


def hypot_normalize(v):
    """Independent oracle: per-vector ``math.hypot`` (scaled internally, overflow-safe)."""
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros(v.shape)
    for idx in np.ndindex(v.shape[:-1]):
        x, y, z = (float(c) for c in v[idx])
        h = math.hypot(x, y, z)
        if h > 0:
            out[idx] = (x / h, y / h, z / h)
    return out


def unit(theta_deg, phi_deg=0.0):
    """Unit vector at polar angle theta from +z, azimuth phi from +x (closed form)."""
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def random_vectors(rng, shape):
    return rng.normal(size=tuple(shape) + (3,))


# ------------------------------------------------------------------ normalize


def check_normalize_values(impl):
    close(strict(impl.normalize, [3.0, 4.0, 0.0]), [0.6, 0.8, 0.0], what="normalize(3,4,0)")
    close(strict(impl.normalize, [0.0, 0.0, -2.0]), [0.0, 0.0, -1.0], what="normalize(0,0,-2)")
    close(strict(impl.normalize, [1, 1, 1]), [1 / math.sqrt(3)] * 3, what="normalize(int 1,1,1)")
    rng = np.random.default_rng(1)
    v = random_vectors(rng, (4, 5))
    close(strict(impl.normalize, v), hypot_normalize(v), what="normalize(random (4,5,3))")


def check_normalize_zero(impl):
    got = strict(impl.normalize, np.zeros((2, 3, 3)))
    close(got, np.zeros((2, 3, 3)), what="normalize(zero vectors)")
    got = strict(impl.normalize, [[0.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
    close(got, [[0, 0, 0], [0, 1, 0]], what="normalize(mixed zero / non-zero)")


def check_normalize_magnitudes(impl):
    for scale in (1e-200, 1e200, 1e-300, 1e300, 5e-324):
        v = np.array([[1.0, 2.0, 2.0], [1.0, 0.0, 0.0]]) * scale
        got = strict(impl.normalize, v)
        want = [[1 / 3, 2 / 3, 2 / 3], [1.0, 0.0, 0.0]]
        if scale == 5e-324:  # the smallest subnormal: (1, 2, 2) * it is not exactly that ratio
            want = hypot_normalize(v)
        close(got, want, what=f"normalize(components ~ {scale:g})")
    mixed = np.array([1e200, -1e200, 1e-200])
    close(strict(impl.normalize, mixed), [math.sqrt(0.5), -math.sqrt(0.5), 0.0],
          what="normalize(1e200, -1e200, 1e-200)")


def check_normalize_float32(impl):
    for scale in (1e30, 1e-30, 1e-40):  # squares overflow / underflow float32; 1e-40 subnormal
        v = np.array([3.0, 0.0, -4.0], dtype=np.float32) * np.float32(scale)
        got = strict(impl.normalize, v)
        assert got.dtype == np.float32, f"float32 input gave {got.dtype}"
        close(got, [0.6, 0.0, -0.8], tol=TOL32, what=f"normalize(float32 ~ {scale:g})")


def check_normalize_shapes(impl):
    v = np.arange(2 * 3 * 4 * 3, dtype=np.float64).reshape(2, 3, 4, 3) - 30.0
    before = v.copy()
    got = strict(impl.normalize, v)
    assert got.shape == v.shape, f"shape {got.shape}, expected {v.shape}"
    assert np.array_equal(v, before), "normalize modified its input"
    close(got, hypot_normalize(v), what="normalize(4-d input)")


# ------------------------------------------------------------------ light vectors


def check_directional(impl):
    points = np.zeros((4, 5, 3))
    got = strict(impl.directional_light_vector, [0.0, 0.0, -2.0], points)
    close(got, np.broadcast_to([0.0, 0.0, 1.0], (4, 5, 3)), what="directional (0,0,-2)")
    got = strict(impl.directional_light_vector, [1.0, -1.0, 0.0], [[7.0, 8.0, 9.0]])
    close(got, [[-math.sqrt(0.5), math.sqrt(0.5), 0.0]], what="directional (1,-1,0)")
    got = strict(impl.directional_light_vector, [0.0, 0.0, 0.0], np.ones((2, 3)))
    close(got, np.zeros((2, 3)), what="directional with a zero direction")


def check_point_light(impl):
    light = np.array([1.0, 2.0, 3.0])
    points = np.array([[1.0, 2.0, 1.0], [4.0, 6.0, 3.0], [1.0, 2.0, 3.0]])
    got = strict(impl.point_light_vector, light, points)
    close(got, [[0, 0, 1], [-0.6, -0.8, 0], [0, 0, 0]], what="point light (hand-computed)")
    # Far from the origin: the difference is exact in float64, so is the answer.
    far = strict(impl.point_light_vector, [1e6 + 1.0, 1e6, 1e6], [1e6, 1e6, 1e6])
    close(far, [1.0, 0.0, 0.0], what="point light far from the origin")
    grid = np.stack(np.meshgrid(np.arange(3.0), np.arange(4.0), [0.0], indexing="ij"), -1)
    got = strict(impl.point_light_vector, light, grid[:, :, 0, :])
    assert got.shape == (3, 4, 3), f"shape {got.shape}, expected (3, 4, 3)"
    close(got, hypot_normalize(light - grid[:, :, 0, :]), what="point light over a grid")


# ------------------------------------------------------------------ lambert


#: The chapter's four situations: a plane with normal (0, 0, 1) and a light at growing angles
#: from the normal, 0 (straight above), 30, 60 and 90 degrees (on the horizon). Light positions
#: are given relative to the lit point at the origin, with the cosines in closed form.
CHAPTER_LIGHTS = (
    ((0.0, 0.0, 2.0), 1.0),
    ((1.0, 0.0, math.sqrt(3.0)), math.sqrt(3.0) / 2.0),
    ((math.sqrt(3.0), 0.0, 1.0), 0.5),
    ((2.0, 0.0, 0.0), 0.0),
)


def check_lambert_chapter(impl):
    n = np.array([0.0, 0.0, 1.0])
    got = []
    for position, cosine in CHAPTER_LIGHTS:
        l = hypot_normalize(np.array(position))
        value = float(strict(impl.lambert, n, l))
        assert math.isclose(value, cosine, abs_tol=TOL), f"lambert at {position}: {value}"
        got.append(value)
    assert got[0] == pytest.approx(1.0) and got[-1] == pytest.approx(0.0, abs=TOL)
    assert all(a > b for a, b in itertools.pairwise(got)), f"not decreasing with the angle: {got}"


def check_lambert_clamp(impl):
    n = np.array([0.0, 0.0, 1.0])
    for theta in (100.0, 135.0, 180.0):
        value = float(strict(impl.lambert, n, unit(theta)))
        assert value == 0.0, f"lambert for light {theta} deg from the normal: {value}"
    grazing = np.array([[math.sqrt(1 - 1e-24), 0.0, 1e-12], [math.sqrt(1 - 1e-24), 0.0, -1e-12]])
    got = strict(impl.lambert, n, grazing)
    assert got[0] == pytest.approx(1e-12, rel=1e-9), f"grazing n.l = +1e-12 gave {got[0]}"
    assert got[1] == 0.0, f"grazing n.l = -1e-12 gave {got[1]}"
    assert float(strict(impl.lambert, np.zeros(3), unit(0))) == 0.0, "zero normal"


def check_lambert_loop_oracle(impl):
    rng = np.random.default_rng(2)
    n = hypot_normalize(random_vectors(rng, (3, 1, 4)))
    l = hypot_normalize(random_vectors(rng, (5, 1)))
    got = strict(impl.lambert, n, l)
    assert got.shape == (3, 5, 4), f"shape {got.shape}, expected (3, 5, 4)"
    for i, j, k in np.ndindex(3, 5, 4):
        a, b = n[i, 0, k], l[j, 0]
        want = max(sum(float(x) * float(y) for x, y in zip(a, b, strict=True)), 0.0)
        assert math.isclose(got[i, j, k], want, abs_tol=TOL), f"lambert at {(i, j, k)}"


def check_lambert_float32(impl):
    n = np.array([0.0, 0.6, 0.8], dtype=np.float32)
    l = np.array([0.0, 0.0, 1.0], dtype=np.float32)
    got = strict(impl.lambert, n, l)
    assert got.dtype == np.float32, f"float32 input gave {got.dtype}"
    assert float(got) == pytest.approx(0.8, rel=TOL32)


# ------------------------------------------------------------------ spot light


def _spot_l(theta_deg):
    """l for a point at angle theta off the axis of a spot shining straight down (-z)."""
    return -np.array([math.sin(math.radians(theta_deg)), 0.0, -math.cos(math.radians(theta_deg))])


def _theta_for_t(t, inner=20.0, outer=30.0):
    """The angle whose cosine sits a fraction t of the way from cos(outer) to cos(inner)."""
    co, ci = math.cos(math.radians(outer)), math.cos(math.radians(inner))
    return math.degrees(math.acos(co + t * (ci - co)))


def check_spot_values(impl):
    axis = [0.0, 0.0, -3.0]  # not unit on purpose
    for theta, want in ((0.0, 1.0), (10.0, 1.0), (20.0 - 1e-9, 1.0), (30.0 + 1e-9, 0.0),
                        (45.0, 0.0), (120.0, 0.0)):
        got = float(strict(impl.spot_light_factor, _spot_l(theta), axis, 20.0, 30.0))
        assert got == pytest.approx(want, abs=1e-9), f"spot at {theta} deg: {got}"
    # smoothstep(t) = 3t^2 - 2t^3 in closed form: t = 1/2 -> 1/2, 1/4 -> 5/32, 3/4 -> 27/32.
    for t, want in ((0.5, 0.5), (0.25, 5 / 32), (0.75, 27 / 32)):
        got = float(strict(impl.spot_light_factor, _spot_l(_theta_for_t(t)), axis, 20.0, 30.0))
        assert got == pytest.approx(want, abs=1e-9), f"spot at t = {t}: {got}, expected {want}"


def check_spot_shape_and_monotone(impl):
    thetas = np.linspace(0.0, 90.0, 181)
    l = np.stack([_spot_l(t) for t in thetas]).reshape(181, 1, 3)
    got = strict(impl.spot_light_factor, l, np.array([[0.0, 0.0, -1.0]] * 2), 15.0, 40.0)
    assert got.shape == (181, 2), f"shape {got.shape}, expected (181, 2)"
    assert np.all((got >= 0) & (got <= 1)), "factor outside [0, 1]"
    assert np.all(np.diff(got[:, 0]) <= 0), "factor grows with the angle"


def check_spot_hard_edge_and_errors(impl):
    axis = [0.0, 0.0, -1.0]
    assert float(strict(impl.spot_light_factor, _spot_l(24.9), axis, 25.0, 25.0)) == 1.0
    assert float(strict(impl.spot_light_factor, _spot_l(25.1), axis, 25.0, 25.0)) == 0.0
    expect_error(ValueError, "inner_deg", impl.spot_light_factor, _spot_l(0), axis, 40.0, 30.0)
    expect_error(ValueError, "outer_deg", impl.spot_light_factor, _spot_l(0), axis, 20.0, 200.0)


# ------------------------------------------------------------------ the catalogue

CHECKS = {
    "normalize": (check_normalize_values, check_normalize_zero, check_normalize_magnitudes,
                  check_normalize_float32, check_normalize_shapes),
    "directional_light_vector": (check_directional,),
    "point_light_vector": (check_point_light,),
    "lambert": (check_lambert_chapter, check_lambert_clamp, check_lambert_loop_oracle,
                check_lambert_float32),
    "spot_light_factor": (check_spot_values, check_spot_shape_and_monotone,
                          check_spot_hard_edge_and_errors),
}


def _normalize_no_zero_guard(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _normalize_unscaled(v):  # zero guard, but squares the raw components
    v = np.asarray(v)
    v = v.astype(np.result_type(v, np.float32))
    length = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


def _directional_not_negated(direction, points):
    d = ref.normalize(direction)
    return np.broadcast_to(d, np.broadcast_shapes(d.shape, np.shape(points))).copy()


def _directional_not_broadcast(direction, points):
    return -ref.normalize(direction)


def _point_reversed(light_position, points):
    return ref.normalize(np.asarray(points, float) - np.asarray(light_position, float))


def _point_unnormalised(light_position, points):
    return np.asarray(light_position, float) - np.asarray(points, float)


def _lambert_unclamped(n, l):
    return np.sum(np.asarray(n) * np.asarray(l), axis=-1)


def _lambert_abs(n, l):  # two-sided lighting: lights the back as well
    return np.abs(np.sum(np.asarray(n) * np.asarray(l), axis=-1))


def _spot_linear(l, spot_direction, inner_deg, outer_deg):
    c = np.sum(-np.asarray(l) * ref.normalize(spot_direction), axis=-1)
    ci, co = math.cos(math.radians(inner_deg)), math.cos(math.radians(outer_deg))
    if ci == co:
        return np.where(c >= ci, 1.0, 0.0)
    return np.clip((c - co) / (ci - co), 0.0, 1.0)


def _spot_in_degrees(l, spot_direction, inner_deg, outer_deg):
    c = np.sum(-np.asarray(l) * ref.normalize(spot_direction), axis=-1)
    angle = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
    if inner_deg == outer_deg:
        return np.where(angle <= inner_deg, 1.0, 0.0)
    t = np.clip((outer_deg - angle) / (outer_deg - inner_deg), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _spot_uses_l(l, spot_direction, inner_deg, outer_deg):
    flipped = -np.asarray(l, dtype=float)
    return ref.spot_light_factor(flipped, spot_direction, inner_deg, outer_deg)


def _spot_no_validation(l, spot_direction, inner_deg, outer_deg):
    lo, hi = sorted((inner_deg, outer_deg))
    return ref.spot_light_factor(l, spot_direction, lo, min(hi, 180.0))


MUTANTS = {
    "normalize without zero guard": ("normalize", _normalize_no_zero_guard),
    "normalize without max-abs scaling": ("normalize", _normalize_unscaled),
    "directional not negated": ("directional_light_vector", _directional_not_negated),
    "directional not broadcast": ("directional_light_vector", _directional_not_broadcast),
    "point light reversed (points - light)": ("point_light_vector", _point_reversed),
    "point light not normalised": ("point_light_vector", _point_unnormalised),
    "lambert unclamped dot product": ("lambert", _lambert_unclamped),
    "lambert abs of dot product": ("lambert", _lambert_abs),
    "spot linear instead of smoothstep": ("spot_light_factor", _spot_linear),
    "spot smoothstep in degrees": ("spot_light_factor", _spot_in_degrees),
    "spot measured with l instead of -l": ("spot_light_factor", _spot_uses_l),
    "spot without inner <= outer validation": ("spot_light_factor", _spot_no_validation),
}


def reference_namespace():
    return types.SimpleNamespace(**{name: getattr(ref, name) for name in PUBLIC})


@pytest.mark.parametrize(
    "check", [c for checks in CHECKS.values() for c in checks], ids=lambda c: c.__name__
)
def test_reference_passes(check):
    check(reference_namespace())


@pytest.mark.parametrize("mutant", sorted(MUTANTS))
def test_mutant_rejected(mutant):
    name, wrong = MUTANTS[mutant]
    impl = reference_namespace()
    setattr(impl, name, wrong)
    failed = []
    for check in CHECKS[name]:
        try:
            check(impl)
        except AssertionError:
            failed.append(check.__name__)
    assert failed, f"no check of {name} rejects the mutant {mutant!r}"


def test_every_public_function_has_checks():
    public = {n for n, f in inspect.getmembers(ref, inspect.isfunction)
              if not n.startswith("_") and f.__module__ == ref.__name__}
    assert public == set(PUBLIC) == set(CHECKS)


# ------------------------------------------------------------------ hypothesis properties

vector_shapes = hnp.array_shapes(min_dims=0, max_dims=3, min_side=1, max_side=4)
seeds = st.integers(0, 2**32 - 1)


@HYPOTHESIS
@given(shape=vector_shapes, seed=seeds, log_scale=st.floats(-250, 250))
def test_normalize_unit_length_and_direction(shape, seed, log_scale):
    v = random_vectors(np.random.default_rng(seed), shape) * 10.0**log_scale
    got = strict(ref.normalize, v)
    assert got.shape == v.shape
    close(got, hypot_normalize(v), tol=1e-12, what="normalize vs hypot")
    length = np.sqrt(np.sum(got * got, axis=-1))
    assert np.allclose(length, 1.0, rtol=0, atol=1e-14)


@HYPOTHESIS
@given(shapes=hnp.mutually_broadcastable_shapes(num_shapes=2, min_dims=0, max_dims=3,
                                                max_side=3),
       seed=seeds)
def test_lambert_and_point_light_broadcast(shapes, seed):
    rng = np.random.default_rng(seed)
    a_shape, b_shape = shapes.input_shapes
    n = hypot_normalize(random_vectors(rng, a_shape))
    l = hypot_normalize(random_vectors(rng, b_shape))
    got = strict(ref.lambert, n, l)
    assert got.shape == shapes.result_shape
    nb, lb = np.broadcast_arrays(n, l)
    for idx in np.ndindex(shapes.result_shape):
        want = max(float(nb[idx] @ lb[idx]), 0.0)
        assert math.isclose(got[idx], want, abs_tol=TOL)
    pl = strict(ref.point_light_vector, n, l)
    assert pl.shape == shapes.result_shape + (3,)
    close(pl, hypot_normalize(nb - lb), what="point_light_vector vs hypot")


@HYPOTHESIS
@given(theta=st.floats(0.0, 180.0), inner=st.floats(0.0, 90.0), extra=st.floats(0.0, 90.0))
def test_spot_factor_in_range_and_ends(theta, inner, extra):
    outer = inner + extra
    got = float(strict(ref.spot_light_factor, _spot_l(theta), [0.0, 0.0, -1.0], inner, outer))
    assert 0.0 <= got <= 1.0
    if theta < inner - 1e-6:
        assert got == pytest.approx(1.0)
    if theta > outer + 1e-6:
        assert got == 0.0


def test_errors_name_the_argument():
    with pytest.raises(ValueError, match="v"):
        ref.normalize([1.0, 2.0])
    with pytest.raises(TypeError, match="n"):
        ref.lambert(["a", "b", "c"], [0, 0, 1])
    with pytest.raises(ValueError, match="points"):
        ref.point_light_vector([0, 0, 0], np.zeros((4, 2)))


# ------------------------------------------------------------------ stub and flat forms


@contextlib.contextmanager
def flat_modules(folder, names):
    """Import modules from a flat folder (a submission), restoring sys.modules afterwards."""
    saved = {n: sys.modules.pop(n) for n in list(sys.modules) if n in ("diffuse", "specular",
                                                                         "cel")}
    sys.path.insert(0, str(folder))
    try:
        yield [importlib.import_module(n) for n in names]
    finally:
        sys.path.remove(str(folder))
        for n in ("diffuse", "specular", "cel"):
            sys.modules.pop(n, None)
        sys.modules.update(saved)


def test_flat_reference_passes(tmp_path):
    (tmp_path / "diffuse.py").write_text(flat_solution((SOLUTIONS_DIR / "diffuse.py").read_text()))
    with flat_modules(tmp_path, ["diffuse"]) as (flat,):
        for checks in CHECKS.values():
            for check in checks:
                check(flat)


STUB_ARGS = {
    "normalize": ([1.0, 0.0, 0.0],),
    "directional_light_vector": ([0.0, 0.0, -1.0], [0.0, 0.0, 0.0]),
    "point_light_vector": ([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
    "lambert": ([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]),
    "spot_light_factor": ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0], 20.0, 30.0),
}


def test_stub_imports_and_raises(tmp_path):
    source = (SOLUTIONS_DIR / "diffuse.py").read_text()
    (tmp_path / "diffuse.py").write_text(make_stub(source, "solutions/diffuse.py"))
    with flat_modules(tmp_path, ["diffuse"]) as (stub,):
        for name in PUBLIC:
            with pytest.raises(NotImplementedError, match=name):
                getattr(stub, name)(*STUB_ARGS[name])
