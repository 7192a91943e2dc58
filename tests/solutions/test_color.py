"""Tests of solutions/color.py (7.1) against colour-science, exact arithmetic and the chapter.

Every check is a plain function ``check_xxx(impl)`` that takes a namespace providing the seven
functions and raises AssertionError when the implementation is wrong. The reference passes them
all; each mutant in ``MUTANTS`` (a realistic wrong version) must fail at least one of the checks
listed with it, which proves the checks can fail.
"""

from __future__ import annotations

import math
import types
import warnings
from fractions import Fraction

import colour
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from solutions import color as ref

# --------------------------------------------------------------------------- tolerances
#: The reference and colour-science evaluate the same closed-form curve with a different order
#: of operations: they agree to a few float64 roundings (~1e-15), far below what any wrong
#: curve differs by (a 2.2 gamma is ~2 % off at mid grey, a swapped knee ~10 % off near black).
CURVE_RTOL = 1e-12
#: Near the knee the two branches of IEC 61966-2-1 (with its rounded constants 0.04045 and
#: 0.0031308) differ by ~2e-6 relative, and colour-science puts the switch at 0.040449936
#: instead of 0.04045; within this window either branch is right.
KNEE_WINDOW = (0.04044, 0.04046)
KNEE_RTOL = 5e-6
#: float32 results: a few float32 roundings (eps = 1.2e-7) through clip, divide and power.
FLOAT32_RTOL = 2e-6
#: 8-bit rounding moves the Oklab hue of a colour with chroma >= HUE_MIN_CHROMA by at most
#: about 1.2 degrees (one code step is ~0.004 in Oklab a/b, atan(0.002 / 0.05) ~ 2.3 degrees in
#: the worst direction, typically far less); a hue-shifting brightening moves it by tens of
#: degrees once a channel clips.
HUE_TOL_DEG = 1.5
HUE_MIN_CHROMA = 0.05
#: An oracle value whose fractional part of 255 * srgb lies this close to 0.5 may round either
#: way under a different (equally correct) order of float operations; such points are skipped.
ROUNDING_GUARD = 1e-9

CODES = np.arange(256)


def _oracle_srgb8(srgb):
    """``floor(255 * srgb + 0.5)`` and a mask of the values safely away from a rounding tie."""
    scaled = 255.0 * np.asarray(srgb, dtype=np.float64)
    safe = np.abs(scaled - np.floor(scaled) - 0.5) > ROUNDING_GUARD
    return np.floor(scaled + 0.5).astype(np.int64), safe


def _oracle_brighten(c8, k):
    """brighten computed with colour-science's sRGB curves (independent of the reference)."""
    linear = colour.models.eotf_sRGB(np.asarray(c8, dtype=np.float64) / 255.0)
    k = np.broadcast_to(np.asarray(k, dtype=np.float64), linear.shape[:-1])[..., None]
    peak = linear.max(axis=-1, keepdims=True)
    factor = np.where(k * peak > 1.0, 1.0 / np.maximum(peak, 1e-300), k)
    return _oracle_srgb8(colour.models.eotf_inverse_sRGB(np.clip(linear * factor, 0, 1)))


def _oklch(c8):
    """Oklab lightness, chroma and hue (degrees) of srgb8 colours, via colour-science."""
    lab = colour.XYZ_to_Oklab(colour.sRGB_to_XYZ(np.asarray(c8, dtype=np.float64) / 255.0))
    return (
        lab[..., 0],
        np.hypot(lab[..., 1], lab[..., 2]),
        np.degrees(np.arctan2(lab[..., 2], lab[..., 1])),
    )


def _hue_difference(h0, h1):
    return np.abs((h0 - h1 + 180.0) % 360.0 - 180.0)


def _no_warnings(fn, *args):
    """Call ``fn``; a NumPy warning (overflow, invalid value) is a failed check."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return fn(*args)
        except Warning as w:  # pragma: no cover - only mutants get here
            raise AssertionError(f"{fn.__name__} warned: {w}") from None


def _grid():
    """sRGB / linear test values: a fine grid, the extremes and both knees with neighbours."""
    special = [0.0, 1e-300, 1e-6, 0.0031308, 0.04045, 0.5, 1.0]
    near = [np.nextafter(x, d) for x in (0.0031308, 0.04045) for d in (0.0, 1.0)]
    return np.unique(
        np.concatenate([np.linspace(0, 1, 4001), np.geomspace(1e-9, 1, 500), special, near])
    )


# --------------------------------------------------------------------------- checks


def check_srgb_to_linear_oracle(impl):
    x = _grid()
    got = np.asarray(impl.srgb_to_linear(x))
    want = colour.models.eotf_sRGB(x)
    assert got.shape == x.shape and got.dtype == np.float64
    knee = (x >= KNEE_WINDOW[0]) & (x <= KNEE_WINDOW[1])
    np.testing.assert_allclose(got[~knee], want[~knee], rtol=CURVE_RTOL, atol=0)
    np.testing.assert_allclose(got[knee], want[knee], rtol=KNEE_RTOL, atol=0)
    # The straight segment at the bottom, exactly as the standard writes it.
    assert impl.srgb_to_linear(1e-6) == pytest.approx(1e-6 / 12.92, rel=CURVE_RTOL)
    assert impl.srgb_to_linear(0.0) == 0.0 and impl.srgb_to_linear(1.0) == pytest.approx(1.0)


def check_srgb_to_linear_clips(impl):
    got = _no_warnings(impl.srgb_to_linear, np.array([-1e300, -0.5, -1e-9, 1.0 + 1e-9, 1.5, 1e300]))
    np.testing.assert_allclose(got, [0, 0, 0, 1, 1, 1], rtol=CURVE_RTOL, atol=0)


def check_linear_to_srgb_oracle(impl):
    x = _grid()
    got = np.asarray(impl.linear_to_srgb(x))
    want = colour.models.eotf_inverse_sRGB(x)
    assert got.shape == x.shape and got.dtype == np.float64
    np.testing.assert_allclose(got, want, rtol=CURVE_RTOL, atol=0)
    assert impl.linear_to_srgb(1e-6) == pytest.approx(12.92e-6, rel=CURVE_RTOL)


def check_linear_to_srgb_clips(impl):
    x = np.array([-1e300, -2.0, -1e-12, 1.0 + 1e-12, 7.0, 1e300])
    got = _no_warnings(impl.linear_to_srgb, x)
    np.testing.assert_allclose(got, [0, 0, 0, 1, 1, 1], rtol=CURVE_RTOL, atol=0)


def check_curves_float32(impl):
    x = _grid()[1:]  # skip 0 (relative tolerance)
    x32 = x.astype(np.float32)
    for fn, oracle in (
        (impl.srgb_to_linear, colour.models.eotf_sRGB),
        (impl.linear_to_srgb, colour.models.eotf_inverse_sRGB),
    ):
        got = np.asarray(fn(x32))
        assert got.dtype == np.float32, f"{fn.__name__}: float32 in gave {got.dtype} out"
        want = oracle(x32.astype(np.float64))
        knee = (x32 >= KNEE_WINDOW[0]) & (x32 <= KNEE_WINDOW[1])
        np.testing.assert_allclose(got[~knee], want[~knee], rtol=FLOAT32_RTOL, atol=1e-12)


def check_scalars_in_scalars_out(impl):
    for fn, arg in (
        (impl.srgb_to_linear, 0.5),
        (impl.linear_to_srgb, 0.2),
        (impl.encode_srgb8, 0.2),
        (impl.decode_srgb8, 124),
    ):
        out = fn(arg)
        assert np.ndim(out) == 0, f"{fn.__name__}({arg!r}) has shape {np.shape(out)}"
    assert np.ndim(impl.luminance((0.2, 0.3, 0.4))) == 0
    assert impl.encode_srgb8(np.float64(0.5)) == 188  # linear 0.5 is sRGB 0.7354, 187.5 -> 188


def check_encode_srgb8_oracle(impl):
    x = np.concatenate([_grid(), [-1.0, 2.0, 1e300]])
    got = np.asarray(impl.encode_srgb8(x))
    assert got.dtype == np.uint8, f"encode_srgb8 returned {got.dtype}, expected uint8"
    want, safe = _oracle_srgb8(colour.models.eotf_inverse_sRGB(np.clip(x, 0, 1)))
    np.testing.assert_array_equal(got[safe], want[safe])
    # Mid points of the codes (round half up): linear values whose sRGB is (c + 0.5 +- 1e-6)/255.
    c = np.arange(255)
    for offset, expect in ((+1e-6, c + 1), (-1e-6, c)):
        lin = colour.models.eotf_sRGB((c + 0.5 + offset) / 255.0)
        np.testing.assert_array_equal(impl.encode_srgb8(lin), expect)


def check_decode_srgb8_oracle(impl):
    got = np.asarray(impl.decode_srgb8(CODES))
    assert got.dtype.kind == "f" and got.shape == (256,)
    np.testing.assert_allclose(got, colour.models.eotf_sRGB(CODES / 255.0), rtol=CURVE_RTOL, atol=0)
    np.testing.assert_allclose(impl.decode_srgb8(np.arange(256, dtype=np.uint8)), got, rtol=0)
    np.testing.assert_allclose(impl.decode_srgb8(CODES.astype(np.float64)), got, rtol=0)


def check_round_trip_every_code(impl):
    for dtype in (np.int64, np.uint8, np.int32):
        back = np.asarray(impl.encode_srgb8(impl.decode_srgb8(CODES.astype(dtype))))
        np.testing.assert_array_equal(back, CODES, err_msg=f"srgb8 round trip, {dtype.__name__}")


def check_luminance_oracle(impl):
    rng = np.random.default_rng(71)
    rgb = np.concatenate([np.eye(3), [[1, 1, 1], [0, 0, 0]], rng.uniform(0, 4, (500, 3))])
    sRGB = colour.RGB_COLOURSPACES["sRGB"]
    want = colour.RGB_to_XYZ(rgb, sRGB, apply_cctf_decoding=False)[..., 1]
    got = np.asarray(impl.luminance(rgb))
    assert got.shape == (len(rgb),)
    np.testing.assert_allclose(got, want, rtol=CURVE_RTOL, atol=1e-15)
    np.testing.assert_allclose(impl.luminance(np.eye(3)), [0.2126, 0.7152, 0.0722], rtol=1e-12)
    got32 = np.asarray(impl.luminance(rgb.astype(np.float32)))
    assert got32.dtype == np.float32
    np.testing.assert_allclose(got32, want, rtol=FLOAT32_RTOL)


def check_scale_rgb_chapter(impl):
    np.testing.assert_array_equal(impl.scale_rgb((124, 12, 64), 2), (248, 24, 128))
    np.testing.assert_array_equal(impl.scale_rgb((200, 100, 50), 2), (255, 200, 100))
    out = np.asarray(impl.scale_rgb(np.array([200, 100, 50], dtype=np.uint8), 2))
    assert out.dtype.kind in "iu", f"scale_rgb returned {out.dtype}, expected integers"
    np.testing.assert_array_equal(out, (255, 200, 100))  # no uint8 wrap-around


def check_scale_rgb_exact(impl):
    """Against exact rational arithmetic, with factors whose products are exact in float."""
    rng = np.random.default_rng(72)
    c8 = rng.integers(0, 256, (400, 3))
    k = rng.integers(0, 64 * 3, 400) / 64  # multiples of 1/64 up to 3: many exact .5 ties
    want = [
        [min(255, math.floor(Fraction(int(c)) * Fraction(kk) + Fraction(1, 2))) for c in row]
        for row, kk in zip(c8, k, strict=True)
    ]
    np.testing.assert_array_equal(impl.scale_rgb(c8, k), want)
    np.testing.assert_array_equal(impl.scale_rgb((3, 5, 7), 1.5), (5, 8, 11))  # 4.5 7.5 10.5
    np.testing.assert_array_equal(_no_warnings(impl.scale_rgb, (1, 0, 3), 1e308), (255, 0, 255))


def check_brighten_chapter(impl):
    np.testing.assert_array_equal(impl.brighten((124, 12, 64), 2), (170, 21, 90))
    want, _ = _oracle_brighten((200, 100, 50), 2)
    np.testing.assert_array_equal(impl.brighten((200, 100, 50), 2), want)
    np.testing.assert_array_equal(impl.brighten((0, 0, 0), 5), (0, 0, 0))
    np.testing.assert_array_equal(impl.brighten((10, 20, 30), 0), (0, 0, 0))


def check_brighten_oracle(impl):
    rng = np.random.default_rng(73)
    c8 = rng.integers(0, 256, (3000, 3))
    k = rng.choice([0.25, 0.5, 1.0, 1.5, 2.0, 4.0, 50.0, 1e300], 3000)
    got = np.asarray(impl.brighten(c8, k))
    assert got.dtype == np.uint8 and got.shape == c8.shape
    want, safe = _oracle_brighten(c8, k)
    np.testing.assert_array_equal(got[safe], want[safe])


def check_brighten_keeps_hue(impl):
    rng = np.random.default_rng(74)
    c8 = rng.integers(0, 256, (4000, 3))
    k = rng.uniform(1.0, 8.0, 4000)
    _, chroma0, hue0 = _oklch(c8)
    _, chroma1, hue1 = _oklch(np.asarray(impl.brighten(c8, k)))
    judged = (chroma0 >= HUE_MIN_CHROMA) & (chroma1 >= HUE_MIN_CHROMA)
    assert judged.sum() > 3000
    shift = _hue_difference(hue0, hue1)[judged]
    assert shift.max() <= HUE_TOL_DEG, f"hue moved {shift.max():.2f} deg (tol {HUE_TOL_DEG})"


def check_brightening_in_srgb_shifts_hue(impl):
    """The chapter's point: scale_rgb changes the tint once a channel clips; brighten does not."""
    _, _, h_orig = _oklch((200, 100, 50))
    _, _, h_naive = _oklch(impl.scale_rgb((200, 100, 50), 2))
    _, _, h_kept = _oklch(impl.brighten((200, 100, 50), 2))
    assert _hue_difference(h_orig, h_naive) > 20.0  # ~35 degrees: orange turns yellow
    assert _hue_difference(h_orig, h_kept) <= HUE_TOL_DEG


def check_brighten_saturates_at_white_point(impl):
    """A large k makes the largest channel exactly 255 and keeps the channel order."""
    rng = np.random.default_rng(75)
    c8 = rng.integers(1, 256, (500, 3))
    out = np.asarray(impl.brighten(c8, 1e6)).astype(int)
    assert np.all(out.max(axis=-1) == 255)
    order_in = np.argsort(np.argsort(c8, axis=-1, kind="stable"), axis=-1)
    lin = colour.models.eotf_sRGB(c8 / 255.0)
    distinct = np.all(
        np.abs(np.diff(np.sort(lin / lin.max(-1, keepdims=True), -1), axis=-1)) > 0.02, axis=-1
    )
    order_out = np.argsort(np.argsort(out, axis=-1, kind="stable"), axis=-1)
    np.testing.assert_array_equal(order_out[distinct], order_in[distinct])


def check_inputs_untouched(impl):
    c8 = np.array([[200, 100, 50], [1, 2, 3]])
    lin = np.array([[-0.5, 0.5, 2.0]])
    c8_copy, lin_copy = c8.copy(), lin.copy()
    impl.scale_rgb(c8, 2), impl.brighten(c8, 2), impl.decode_srgb8(c8)
    impl.srgb_to_linear(lin), impl.linear_to_srgb(lin), impl.encode_srgb8(lin), impl.luminance(lin)
    np.testing.assert_array_equal(c8, c8_copy)
    np.testing.assert_array_equal(lin, lin_copy)


CHECKS = {
    f.__name__[len("check_") :]: f
    for f in [
        check_srgb_to_linear_oracle,
        check_srgb_to_linear_clips,
        check_linear_to_srgb_oracle,
        check_linear_to_srgb_clips,
        check_curves_float32,
        check_scalars_in_scalars_out,
        check_encode_srgb8_oracle,
        check_decode_srgb8_oracle,
        check_round_trip_every_code,
        check_luminance_oracle,
        check_scale_rgb_chapter,
        check_scale_rgb_exact,
        check_brighten_chapter,
        check_brighten_oracle,
        check_brighten_keeps_hue,
        check_brightening_in_srgb_shifts_hue,
        check_brighten_saturates_at_white_point,
        check_inputs_untouched,
    ]
}


# --------------------------------------------------------------------------- mutants


def _mutant(**replaced):
    ns = types.SimpleNamespace(
        **{
            name: getattr(ref, name)
            for name in (
                "scale_rgb",
                "srgb_to_linear",
                "linear_to_srgb",
                "encode_srgb8",
                "decode_srgb8",
                "luminance",
                "brighten",
            )
        }
    )
    for name, fn in replaced.items():
        setattr(ns, name, fn)
    return ns


def _piecewise(knee, straight, curve):
    def fn(c):
        c = np.clip(np.asarray(c, dtype=float), 0.0, 1.0)
        return np.where(c <= knee, straight(c), curve(c))

    return fn


_decode_low_knee = _piecewise(
    0.0031308, lambda c: c / 12.92, lambda c: ((c + 0.055) / 1.055) ** 2.4
)
_encode_high_knee = _piecewise(
    0.04045, lambda c: 12.92 * c, lambda c: 1.055 * c ** (1 / 2.4) - 0.055
)


def _brighten_clip_channels(c8, k):
    """Scale in linear light but clip each channel: the tint shifts like scale_rgb's."""
    lin = ref.decode_srgb8(c8) * np.asarray(k, dtype=float)[..., None]
    return ref.encode_srgb8(np.clip(lin, 0.0, 1.0))


def _brighten_always_normalise(c8, k):
    lin = ref.decode_srgb8(c8)
    return ref.encode_srgb8(lin / np.maximum(lin.max(axis=-1, keepdims=True), 1e-300))


MUTANTS = {
    "decode_gamma_2.2": (
        _mutant(srgb_to_linear=lambda c: np.clip(np.asarray(c, dtype=float), 0, 1) ** 2.2),
        ["srgb_to_linear_oracle"],
    ),
    "encode_gamma_1/2.2": (
        _mutant(linear_to_srgb=lambda c: np.clip(np.asarray(c, dtype=float), 0, 1) ** (1 / 2.2)),
        ["linear_to_srgb_oracle"],
    ),
    "decode_knee_swapped_to_0.0031308": (
        _mutant(srgb_to_linear=_decode_low_knee),
        ["srgb_to_linear_oracle"],
    ),
    "encode_knee_swapped_to_0.04045": (
        _mutant(linear_to_srgb=_encode_high_knee),
        ["linear_to_srgb_oracle"],
    ),
    "decode_without_clip": (
        _mutant(
            srgb_to_linear=lambda c: np.where(
                np.asarray(c) <= 0.04045,
                np.asarray(c) / 12.92,
                ((np.abs(c) + 0.055) / 1.055) ** 2.4,
            )
        ),
        ["srgb_to_linear_clips"],
    ),
    "encode_srgb8_truncates": (
        _mutant(encode_srgb8=lambda x: np.floor(255 * ref.linear_to_srgb(x)).astype(np.uint8)),
        ["encode_srgb8_oracle", "round_trip_every_code"],
    ),
    # (Round half to even would be an equivalent mutant: 255 * srgb never lands exactly on .5.)
    "encode_srgb8_forgets_the_curve": (
        _mutant(encode_srgb8=lambda x: np.floor(255 * np.clip(x, 0, 1) + 0.5).astype(np.uint8)),
        ["encode_srgb8_oracle", "round_trip_every_code"],
    ),
    "decode_srgb8_divides_by_256": (
        _mutant(decode_srgb8=lambda c: ref.srgb_to_linear(np.asarray(c) / 256)),
        ["decode_srgb8_oracle", "round_trip_every_code"],
    ),
    "luminance_rec601_weights": (
        _mutant(luminance=lambda x: np.asarray(x) @ np.array([0.299, 0.587, 0.114])),
        ["luminance_oracle"],
    ),
    "luminance_channel_mean": (
        _mutant(luminance=lambda x: np.mean(x, axis=-1)),
        ["luminance_oracle"],
    ),
    "scale_rgb_truncates": (
        _mutant(
            scale_rgb=lambda c, k: np.clip(np.asarray(c) * np.asarray(k)[..., None], 0, 255).astype(
                np.uint8
            )
        ),
        ["scale_rgb_chapter", "scale_rgb_exact"],
    ),
    "scale_rgb_wraps_uint8": (
        _mutant(
            scale_rgb=lambda c, k: np.floor(np.asarray(c) * np.asarray(k)[..., None] + 0.5).astype(
                np.uint8
            )
        ),
        ["scale_rgb_chapter", "scale_rgb_exact"],
    ),
    "brighten_clips_each_channel": (
        _mutant(brighten=_brighten_clip_channels),
        ["brighten_oracle", "brighten_keeps_hue", "brightening_in_srgb_shifts_hue"],
    ),
    "brighten_in_srgb_space": (
        _mutant(brighten=lambda c, k: ref.scale_rgb(c, k)),
        ["brighten_chapter", "brighten_keeps_hue"],
    ),
    "brighten_always_normalises": (
        _mutant(brighten=_brighten_always_normalise),
        ["brighten_chapter", "brighten_oracle"],
    ),
}


@pytest.mark.parametrize("name", CHECKS)
def test_reference_passes(name):
    CHECKS[name](ref)


@pytest.mark.parametrize("name", MUTANTS)
def test_mutant_is_rejected(name):
    impl, relevant = MUTANTS[name]
    with pytest.raises(AssertionError):
        for check in relevant:
            CHECKS[check](impl)


def test_every_function_has_a_mutant():
    replaced = set()
    for impl, _ in MUTANTS.values():
        replaced |= {n for n, fn in vars(impl).items() if fn is not getattr(ref, n)}
    assert replaced == {
        "scale_rgb",
        "srgb_to_linear",
        "linear_to_srgb",
        "encode_srgb8",
        "decode_srgb8",
        "luminance",
        "brighten",
    }


# --------------------------------------------------------------------------- properties

srgb8_arrays = hnp.arrays(
    np.int64,
    hnp.array_shapes(min_dims=1, max_dims=4, max_side=4).map(lambda s: (*s, 3)),
    elements=st.integers(0, 255),
)
unit_floats = st.floats(0.0, 1.0, allow_subnormal=False)


@settings(max_examples=60, deadline=None)
@given(srgb8_arrays, st.floats(0.0, 10.0, allow_subnormal=False))
def test_brighten_and_scale_broadcast_over_leading_shapes(c8, k):
    flat = c8.reshape(-1, 3)
    for fn in (ref.brighten, ref.scale_rgb):
        out = fn(c8, k)
        assert out.shape == c8.shape and out.dtype == np.uint8
        rows = np.array([fn(tuple(c), k) for c in flat])
        np.testing.assert_array_equal(out.reshape(-1, 3), rows)
    # One factor per colour: k of the leading shape.
    ks = np.linspace(0.5, 3.0, c8[..., 0].size).reshape(c8.shape[:-1])
    per = ref.brighten(c8, ks).reshape(-1, 3)
    rows = np.array([ref.brighten(tuple(c), kk) for c, kk in zip(flat, ks.ravel(), strict=True)])
    np.testing.assert_array_equal(per, rows)


@settings(max_examples=60, deadline=None)
@given(srgb8_arrays)
def test_brighten_by_one_is_identity_and_luminance_grows(c8):
    np.testing.assert_array_equal(ref.brighten(c8, 1.0), c8)
    brighter = ref.brighten(c8, 2.0)
    assert np.all(
        ref.luminance(ref.decode_srgb8(brighter)) >= ref.luminance(ref.decode_srgb8(c8)) - 1e-12
    )


@settings(max_examples=80, deadline=None)
@given(
    hnp.arrays(
        np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=5), elements=unit_floats
    )
)
def test_transfer_curves_are_inverse_monotone_and_keep_shape(x):
    lin = ref.srgb_to_linear(x)
    assert np.shape(lin) == x.shape
    back = ref.linear_to_srgb(lin)
    knee = (x >= KNEE_WINDOW[0]) & (x <= KNEE_WINDOW[1])
    np.testing.assert_allclose(back[~knee], x[~knee], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(back[knee], x[knee], rtol=KNEE_RTOL)
    s = np.sort(x.ravel())
    assert np.all(np.diff(ref.srgb_to_linear(s)) >= 0)
    assert np.all(np.diff(ref.linear_to_srgb(s)) >= 0)
    assert np.all((lin >= 0) & (lin <= 1))


@settings(max_examples=60, deadline=None)
@given(
    hnp.arrays(
        np.float32,
        hnp.array_shapes(min_dims=1, max_dims=3, max_side=5).map(lambda s: (*s, 3)),
        elements=st.floats(-2.0, 4.0, width=32),
    )
)
def test_float32_stays_float32_and_matches_float64(x):
    for fn in (ref.srgb_to_linear, ref.linear_to_srgb, ref.luminance):
        got, want = fn(x), fn(x.astype(np.float64))
        assert got.dtype == np.float32
        np.testing.assert_allclose(got, want, rtol=FLOAT32_RTOL, atol=1e-7)
    np.testing.assert_array_equal(ref.encode_srgb8(x), ref.encode_srgb8(x.astype(np.float64)))


def test_every_code_value_round_trips():
    np.testing.assert_array_equal(ref.encode_srgb8(ref.decode_srgb8(CODES)), CODES)


def test_validation_errors_name_the_argument():
    """The reference's own input checking (not part of what the grader asks of students)."""
    impl = ref
    bad_c8 = [(256, 0, 0), (-1, 0, 0), (1.5, 0, 0), (np.nan, 0, 0)]
    for c8 in bad_c8:
        fns = (impl.decode_srgb8, lambda c: impl.scale_rgb(c, 2), lambda c: impl.brighten(c, 2))
        for fn in fns:
            with pytest.raises(ValueError, match="c8"):
                fn(c8)
    with pytest.raises(TypeError, match="c8"):
        impl.decode_srgb8("red")
    with pytest.raises(TypeError, match="c"):
        impl.srgb_to_linear("0.5")
    for k in (-1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="k"):
            impl.scale_rgb((1, 2, 3), k)
        with pytest.raises(ValueError, match="k"):
            impl.brighten((1, 2, 3), k)
    for fn in (impl.scale_rgb, impl.brighten):
        with pytest.raises(ValueError, match=r"c8.*shape"):
            fn((1, 2), 2)
    with pytest.raises(ValueError, match=r"linear.*shape"):
        impl.luminance((0.1, 0.2))
    with pytest.raises(ValueError, match="linear.*NaN"):
        impl.encode_srgb8([0.5, np.nan])
