"""Tests of the 7.5 reference (solutions/cel.py) and the wrong versions it rejects.

Same pattern as test_diffuse.py. Oracles: exact rational arithmetic (``fractions``) for
the tone boundaries, closed-form cosines for the line test, plain-Python loops for broadcasting.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import math
import sys
import types
from fractions import Fraction

import numpy as np
import pytest
from helpers import close, expect_error, strict
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import solutions.cel as ref
from autograder import SOLUTIONS_DIR
from autograder.authoring.stubs import flat_solution, make_stub

PUBLIC = ("outline_mask", "tone_index", "cel_shade")

#: Round-off allowed on a few float64 operations on unit-size values.
TOL = 1e-12

HYPOTHESIS = settings(max_examples=60, deadline=None)
N_AXIS = np.array([0.0, 0.0, 1.0])
ALBEDO = np.array([0.9, 0.45, 0.3])


# ------------------------------------------------------------------ helpers (test side only)


def in_plane(angle_deg):
    """Unit vector in the xz plane at a signed angle from +z (positive towards +x)."""
    a = math.radians(angle_deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


def random_units(rng, shape):
    v = rng.normal(size=tuple(shape) + (3,))
    return v / np.sqrt(np.sum(v * v, axis=-1, keepdims=True))


def exact_tone(x: Fraction, n_tones: int) -> int:
    """The contract in exact rational arithmetic."""
    x = min(max(x, Fraction(0)), Fraction(1))
    return min(math.floor(x * n_tones), n_tones - 1)


# ------------------------------------------------------------------ outline_mask


def check_outline_values(impl):
    # n . v = cos(theta): on the line within about 78.5..101.5 deg for width 0.2.
    thetas = [0, 30, 60, 75, 80, 85, 90, 95, 100, 105, 120, 150, 180]
    v = np.stack([in_plane(t) for t in thetas])
    got = strict(impl.outline_mask, N_AXIS, v, 0.2)
    want = [abs(math.cos(math.radians(t))) < 0.2 for t in thetas]
    assert got.dtype == np.bool_, f"dtype {got.dtype}, expected bool"
    assert got.tolist() == want, f"outline for {thetas}: {got.tolist()}"
    assert strict(impl.outline_mask, N_AXIS, in_plane(85)).tolist() is True, "default width"


def check_outline_boundary(impl):
    # 0.6 * 0 + 0.8 * 1 is exactly 0.8: on the boundary, which is not on the line (strict <).
    v = np.array([[0.0, 0.6, 0.8], [0.0, 0.6, -0.8], [0.0, 0.6, 0.7999999]])
    got = strict(impl.outline_mask, N_AXIS, v, 0.8)
    assert got.tolist() == [False, False, True], f"boundary cases: {got.tolist()}"
    # Width 0 draws nothing, not even an exactly perpendicular view.
    got = strict(impl.outline_mask, N_AXIS, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], 0.0)
    assert got.tolist() == [False, False], f"width 0: {got.tolist()}"
    expect_error(ValueError, "width", impl.outline_mask, N_AXIS, N_AXIS, -0.1)


def check_outline_loop(impl):
    rng = np.random.default_rng(8)
    n = random_units(rng, (4, 1))
    v = random_units(rng, (6,))
    got = strict(impl.outline_mask, n, v, 0.3)
    assert got.shape == (4, 6), f"shape {got.shape}"
    for i, j in np.ndindex(4, 6):
        d = sum(float(a) * float(b) for a, b in zip(n[i, 0], v[j], strict=True))
        assert bool(got[i, j]) == (abs(d) < 0.3), f"outline at {(i, j)}: n.v = {d}"


# ------------------------------------------------------------------ tone_index


def check_tone_exact(impl):
    # Dyadic intensities j/64 and small tone counts: x * n is exact in float64, so the
    # rational oracle and a correct float implementation agree exactly, boundaries included.
    xs = np.arange(65) / 64.0
    for n_tones in range(1, 9):
        got = strict(impl.tone_index, xs, n_tones)
        want = [exact_tone(Fraction(j, 64), n_tones) for j in range(65)]
        assert np.asarray(got).tolist() == want, f"n_tones={n_tones}: {np.asarray(got).tolist()}"


def check_tone_ends_and_type(impl):
    got = strict(impl.tone_index, [-0.5, 0.0, 0.25, 1.0, 1.5], 4)
    assert np.issubdtype(np.asarray(got).dtype, np.integer), f"dtype {np.asarray(got).dtype}"
    assert np.asarray(got).tolist() == [0, 0, 1, 3, 3], f"ends: {np.asarray(got).tolist()}"
    assert int(strict(impl.tone_index, 1.0, 3)) == 2, "intensity 1 with 3 tones"
    assert np.shape(strict(impl.tone_index, np.zeros((2, 3)), 3)) == (2, 3)
    assert np.asarray(strict(impl.tone_index, np.float32(0.999999), 3)).tolist() == 2
    expect_error((ValueError, TypeError), "n_tones", impl.tone_index, 0.5, 0)
    expect_error((ValueError, TypeError), "n_tones", impl.tone_index, 0.5, 2.5)


def check_tone_thirds(impl):
    # 3 tones, as in the chapter's picture: [0, 1/3) -> 0, [1/3, 2/3) -> 1, [2/3, 1] -> 2.
    got = strict(impl.tone_index, [0.1, 0.3, 0.34, 0.5, 0.66, 0.67, 0.9], 3)
    assert np.asarray(got).tolist() == [0, 0, 1, 1, 1, 2, 2], np.asarray(got).tolist()


# ------------------------------------------------------------------ cel_shade


def check_cel_values(impl):
    v = N_AXIS  # looking straight at the surface: never on the line
    # lambert = cos(theta); 3 tones: cos 0 = 1 -> tone 2, cos 60 = .5 -> tone 1, cos 80 -> 0,
    # light behind -> lambert 0 -> tone 0. Colour = albedo * (tone + 1) / 3.
    for theta, level in ((0, 3), (60, 2), (80, 1), (120, 1)):
        got = strict(impl.cel_shade, N_AXIS, in_plane(theta), v, albedo=ALBEDO)
        close(got, ALBEDO * level / 3, what=f"cel_shade light at {theta} deg")
    got = strict(impl.cel_shade, N_AXIS, in_plane(0), in_plane(89), albedo=ALBEDO,
                 line_color=[0.1, 0.2, 0.3])
    close(got, [0.1, 0.2, 0.3], what="cel_shade on the line")
    got = strict(impl.cel_shade, N_AXIS, in_plane(60), v, albedo=ALBEDO, n_tones=2)
    close(got, ALBEDO, what="cel_shade 2 tones, lambert 0.5")
    # A zero normal has n . v = 0: on the line (documented), and no NaN.
    got = strict(impl.cel_shade, np.zeros(3), in_plane(0), v, albedo=ALBEDO,
                 line_color=[0.1, 0.2, 0.3])
    close(got, [0.1, 0.2, 0.3], what="cel_shade with a zero normal")


def check_cel_buffer(impl):
    rng = np.random.default_rng(9)
    n = random_units(rng, (5, 7))
    l, v = in_plane(25), in_plane(-40)
    albedo = rng.uniform(size=(5, 7, 3))
    got = strict(impl.cel_shade, n, l, v, albedo=albedo, n_tones=4, width=0.25,
                 line_color=[1.0, 0.0, 0.5])
    assert got.shape == (5, 7, 3), f"shape {got.shape}"
    for i, j in np.ndindex(5, 7):
        nv = sum(float(a) * float(b) for a, b in zip(n[i, j], v, strict=True))
        nl = sum(float(a) * float(b) for a, b in zip(n[i, j], l, strict=True))
        if abs(nv) < 0.25:
            want = [1.0, 0.0, 0.5]
        else:
            tone = exact_tone(Fraction(max(nl, 0.0)), 4)
            want = albedo[i, j] * (tone + 1) / 4
        close(got[i, j], want, what=f"cel pixel {(i, j)}")


# ------------------------------------------------------------------ the catalogue

CHECKS = {
    "outline_mask": (check_outline_values, check_outline_boundary, check_outline_loop),
    "tone_index": (check_tone_exact, check_tone_ends_and_type, check_tone_thirds),
    "cel_shade": (check_cel_values, check_cel_buffer),
}


def _d(a, b):
    return np.sum(np.asarray(a) * np.asarray(b), axis=-1)


def _outline_ge(n, v, width=0.2):
    return np.abs(_d(n, v)) <= width


def _outline_no_abs(n, v, width=0.2):
    return _d(n, v) < width


def _tone_ceil(intensity, n_tones):
    x = np.clip(np.asarray(intensity, float), 0, 1)
    return np.minimum(np.ceil(x * n_tones).astype(np.int64), n_tones - 1)


def _tone_uncapped(intensity, n_tones):
    return np.floor(np.clip(np.asarray(intensity, float), 0, 1) * n_tones).astype(np.int64)


def _tone_rounded(intensity, n_tones):
    x = np.clip(np.asarray(intensity, float), 0, 1)
    return np.minimum(np.round(x * n_tones).astype(np.int64), n_tones - 1)


def _tone_float(intensity, n_tones):  # right values, float dtype
    return np.minimum(np.floor(np.clip(np.asarray(intensity, float), 0, 1) * n_tones),
                      n_tones - 1)


def _tone_unclipped(intensity, n_tones):
    return np.minimum(np.floor(np.asarray(intensity, float) * n_tones).astype(np.int64),
                      n_tones - 1)


def _cel_with(level_of_tone=lambda t, k: (t + 1) / k, use_line_color=True):
    def cel_shade(n, l, v, *, albedo, n_tones=3, width=0.2, line_color=(1, 1, 1)):
        line = ref.outline_mask(n, v, width)[..., None]
        tone = ref.tone_index(np.maximum(_d(n, l), 0.0), n_tones)
        toned = np.asarray(albedo, float) * level_of_tone(tone, n_tones)[..., None]
        return np.where(line, line_color if use_line_color else 1.0, toned)
    return cel_shade


MUTANTS = {
    "outline with <=/>= instead of <": ("outline_mask", _outline_ge),
    "outline without abs": ("outline_mask", _outline_no_abs),
    "tone_index with ceil": ("tone_index", _tone_ceil),
    "tone_index not capped (1 gives n_tones)": ("tone_index", _tone_uncapped),
    "tone_index rounding": ("tone_index", _tone_rounded),
    "tone_index returning floats": ("tone_index", _tone_float),
    "tone_index without clipping": ("tone_index", _tone_unclipped),
    "cel_shade using tone/n_tones": ("cel_shade", _cel_with(lambda t, k: t / k)),
    "cel_shade ignoring line_color": ("cel_shade", _cel_with(use_line_color=False)),
    "cel_shade with smooth lambert": ("cel_shade", _cel_with(lambda t, k: t * 0 + 1.0)),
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


@HYPOTHESIS
@given(x=hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=4),
                    elements=st.floats(-2.0, 3.0)),
       n_tones=st.integers(1, 1000))
def test_tone_index_range_and_integer(x, n_tones):
    got = np.asarray(strict(ref.tone_index, x, n_tones))
    assert got.shape == x.shape
    assert np.issubdtype(got.dtype, np.integer)
    assert np.all((got >= 0) & (got <= n_tones - 1))
    for idx in np.ndindex(x.shape):
        # The contract's formula in IEEE double arithmetic (Python floats, not NumPy): the
        # product x * n_tones is rounded before the floor, so an x just below k / n_tones may
        # land on tone k (0.93 * 100 == 93.0); the exact rational floor may be one lower.
        x_ = min(max(float(x[idx]), 0.0), 1.0)
        assert got[idx] == min(math.floor(x_ * n_tones), n_tones - 1)
        assert got[idx] - exact_tone(Fraction(float(x[idx])), n_tones) in (0, 1)


@HYPOTHESIS
@given(shapes=hnp.mutually_broadcastable_shapes(num_shapes=3, min_dims=0, max_dims=3,
                                                max_side=3),
       seed=st.integers(0, 2**32 - 1), n_tones=st.integers(1, 6),
       width=st.floats(0.0, 1.0))
def test_cel_shade_broadcasts_to_tones_or_line(shapes, seed, n_tones, width):
    rng = np.random.default_rng(seed)
    n, l, v = (random_units(rng, s) for s in shapes.input_shapes)
    got = strict(ref.cel_shade, n, l, v, albedo=ALBEDO, n_tones=n_tones, width=width,
                 line_color=[1.0, 1.0, 1.0])
    assert got.shape == shapes.result_shape + (3,)
    mask = np.broadcast_to(strict(ref.outline_mask, n, v, width), shapes.result_shape)
    assert np.all(got[mask] == 1.0)
    levels = got[~mask] / ALBEDO  # every other pixel is a whole tone of the albedo
    assert np.allclose(levels * n_tones, np.round(levels * n_tones), atol=1e-9)


def test_tone_index_nan_is_darkest():
    assert np.asarray(strict(ref.tone_index, [np.nan, 0.9], 3)).tolist() == [0, 2]


# ------------------------------------------------------------------ stub and flat forms


@contextlib.contextmanager
def flat_modules(folder, names):
    """Import modules from a flat folder (a submission), restoring sys.modules afterwards."""
    ours = ("diffuse", "specular", "cel")
    saved = {n: sys.modules.pop(n) for n in ours if n in sys.modules}
    sys.path.insert(0, str(folder))
    try:
        yield [importlib.import_module(n) for n in names]
    finally:
        sys.path.remove(str(folder))
        for n in ours:
            sys.modules.pop(n, None)
        sys.modules.update(saved)


def test_flat_reference_passes(tmp_path):
    for name in ("diffuse", "cel"):
        src = (SOLUTIONS_DIR / f"{name}.py").read_text()
        (tmp_path / f"{name}.py").write_text(flat_solution(src, f"{name}.py"))
    with flat_modules(tmp_path, ["cel"]) as (flat,):
        for checks in CHECKS.values():
            for check in checks:
                check(flat)


def test_stub_imports_and_raises(tmp_path):
    for name in ("diffuse", "cel"):
        src = (SOLUTIONS_DIR / f"{name}.py").read_text()
        (tmp_path / f"{name}.py").write_text(make_stub(src, f"solutions/{name}.py"))
    calls = {
        "outline_mask": ((N_AXIS, N_AXIS), {}),
        "tone_index": ((0.5, 3), {}),
        "cel_shade": ((N_AXIS, N_AXIS, N_AXIS), {"albedo": ALBEDO}),
    }
    with flat_modules(tmp_path, ["cel"]) as (stub,):
        for name in PUBLIC:
            args, kwargs = calls[name]
            with pytest.raises(NotImplementedError, match=name):
                getattr(stub, name)(*args, **kwargs)
