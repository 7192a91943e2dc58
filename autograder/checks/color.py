"""Checks of 7.1 (colour): the chapter's numbers, rounding, sRGB transfer curves, encoding."""

from __future__ import annotations

import numpy as np

from autograder.checks.base import (
    Case,
    Fail,
    cases_plan,
    check,
    close_case,
    expect_array,
    rng_for,
    value,
)
from autograder.judging import tolerances
from autograder.sandbox import Call
from solutions import color as ref

S = "color"


@check(S, "scale_rgb_chapter", "scale_rgb: the chapter's example and a clipped channel",
       public=True)
def _scale_rgb_chapter():
    # the chapter's own numbers (independent of the reference); the main case is a fresh draw
    # of the same kind (a colour with one channel that clips), so that the self-check pack,
    # which ships the chapter's example, holds no answer to a main case the grader sends
    rng = rng_for("color.scale_rgb_chapter")
    c8 = (int(rng.integers(128, 256)), int(rng.integers(0, 100)), int(rng.integers(0, 64)))
    return cases_plan([
        close_case("scale_rgb((124, 12, 64), 2)", Call("scale_rgb", ((124, 12, 64), 2)),
                   np.array([248, 24, 128]), kind="iu"),
        close_case(f"scale_rgb({c8}, 2) clips its first channel", Call("scale_rgb", (c8, 2)),
                   np.array([255, 2 * c8[1], 2 * c8[2]]), kind="iu", principal=True),
    ])


@check(S, "scale_rgb_rounding", "scale_rgb: round half up, clip, broadcast over (..., 3)")
def _scale_rgb_rounding():
    rng = rng_for("color.scale_rgb_rounding")
    c8 = rng.integers(0, 256, size=(4, 5, 3))
    k = float(np.round(rng.uniform(0.2, 3.0), 3))
    halves = np.array([1, 5, 9])  # * 0.5 -> 0.5, 2.5, 4.5: half up gives 1, 3, 5
    return cases_plan([
        close_case("scale_rgb((1, 5, 9), 0.5) rounds halves up",
                   Call("scale_rgb", (halves, 0.5)), np.array([1, 3, 5]), kind="iu"),
        close_case(f"scale_rgb(c8 of shape (4, 5, 3), {k})", Call("scale_rgb", (c8, k)),
                   ref.scale_rgb(c8, k), kind="iu", principal=True),
        close_case("scale_rgb(c8, 0) is black", Call("scale_rgb", (c8[0], 0)),
                   np.zeros((5, 3), int), kind="iu"),
    ])


def _float_cases(fn, name, special, rng, *, shape=(3, 4, 3)):
    nd = rng.uniform(0.0, 1.0, size=shape)
    k = tolerances.COND_SRGB
    return [
        close_case(f"{name}({special.tolist()})", Call(name, (special,)), fn(special),
                   condition=k),
        close_case(f"{name} on an array of shape {shape}", Call(name, (nd,)), fn(nd),
                   principal=True, condition=k),
        # float32 input: float32 or float64 answers are both right; the expected value is the
        # float64 reference on the same (float32-rounded) numbers
        close_case(f"{name} of a float32 array", Call(name, (nd.astype(np.float32),)),
                   fn(nd.astype(np.float32).astype(np.float64)), dtype64=False, condition=k),
        close_case(f"{name}(0.5) (a scalar)", Call(name, (0.5,)), fn(0.5), condition=k),
    ]


@check(S, "srgb_to_linear", "srgb_to_linear: both segments, the knee at 0.04045, n-d input")
def _srgb_to_linear():
    special = np.array([0.0, 1e-6, 0.04045, 0.04045 + 1e-9, 0.2, 0.5, 1.0])
    return cases_plan(_float_cases(ref.srgb_to_linear, "srgb_to_linear", special,
                                   rng_for("color.srgb_to_linear")))


@check(S, "linear_to_srgb", "linear_to_srgb: clipping, the knee at 0.0031308, n-d input")
def _linear_to_srgb():
    special = np.array([-0.5, 0.0, 1e-6, 0.0031308, 0.0031309, 0.18, 1.0, 2.5])
    return cases_plan(_float_cases(ref.linear_to_srgb, "linear_to_srgb", special,
                                   rng_for("color.linear_to_srgb")))


@check(S, "encode_srgb8", "encode_srgb8: uint8 output, clipping, round trip of all 256 values")
def _encode_srgb8():
    rng = rng_for("color.encode_srgb8")
    all_codes = ref.decode_srgb8(np.arange(256))
    special = np.array([-1.0, 0.0, 1e-6, 0.0031308, 0.2, 0.5, 1.0, 7.0])
    nd = rng.uniform(-0.2, 1.3, size=(4, 6, 3))

    def uint8_case(name, call, label, expected, principal=False):
        def judge(res):
            got = value(res, 0, label)
            if got.dtype != np.uint8:
                raise Fail(f"{label}: expected dtype uint8 (srgb8), got {got.dtype}")
            expect_array(got, expected, kind="u", what=label)
        return Case(name, call, expected, kind="u", judge=judge, principal=principal)

    return cases_plan([
        uint8_case("encode_srgb8(decode_srgb8(0..255)) == 0..255",
                   Call("encode_srgb8", (all_codes,)),
                   "encode_srgb8 of the 256 decoded codes", np.arange(256, dtype=np.uint8)),
        uint8_case("encode_srgb8 of extremes", Call("encode_srgb8", (special,)),
                   f"encode_srgb8({special.tolist()})", ref.encode_srgb8(special)),
        uint8_case("encode_srgb8 on (4, 6, 3)", Call("encode_srgb8", (nd,)),
                   "encode_srgb8 on an array of shape (4, 6, 3)", ref.encode_srgb8(nd), True),
    ])


# Its own worker: encode_srgb8's round trip sends decode_srgb8(0..255) as INPUT, exactly the
# table this check expects back; in a shared worker a decode_srgb8 could replay it.
@check(S, "decode_srgb8", "decode_srgb8: all 256 codes, uint8 input, n-d", worker="decode")
def _decode_srgb8():
    rng = rng_for("color.decode_srgb8")
    codes = np.arange(256)
    nd = rng.integers(0, 256, size=(2, 5, 3)).astype(np.uint8)
    return cases_plan([
        close_case("decode_srgb8(0..255)", Call("decode_srgb8", (codes,)), ref.decode_srgb8(codes),
                   principal=True, condition=tolerances.COND_SRGB),
        close_case("decode_srgb8 of a uint8 array (2, 5, 3)", Call("decode_srgb8", (nd,)),
                   ref.decode_srgb8(nd), condition=tolerances.COND_SRGB),
    ])


@check(S, "luminance", "luminance: Rec. 709 weights, shape (...)")
def _luminance():
    rng = rng_for("color.luminance")
    nd = rng.uniform(0.0, 2.0, size=(3, 4, 3))
    weights = np.array([0.2126, 0.7152, 0.0722])  # IEC 61966-2-1 / Rec. 709
    return cases_plan([
        close_case("luminance of pure red, green, blue and white",
                   Call("luminance", (np.vstack([np.eye(3), np.ones(3)]),)),
                   np.array([0.2126, 0.7152, 0.0722, 1.0])),
        close_case("luminance on (3, 4, 3)", Call("luminance", (nd,)), nd @ weights,
                   principal=True),
    ])


@check(S, "brighten", "brighten: the chapter's colour, tint kept when a channel saturates",
       public=True)
def _brighten():
    rng = rng_for("color.brighten")
    c8 = rng.integers(0, 256, size=(6, 3))
    k = float(np.round(rng.uniform(1.5, 3.0), 3))
    return cases_plan([
        close_case("brighten((124, 12, 64), 2)", Call("brighten", ((124, 12, 64), 2)),
                   ref.brighten((124, 12, 64), 2), kind="iu"),
        close_case("brighten((200, 100, 50), 2) keeps the tint",
                   Call("brighten", ((200, 100, 50), 2)), ref.brighten((200, 100, 50), 2),
                   kind="iu"),
        close_case(f"brighten(c8 of shape (6, 3), {k})", Call("brighten", (c8, k)),
                   ref.brighten(c8, k), kind="iu", principal=True),
        close_case("brighten(c8, 1) leaves colours unchanged", Call("brighten", (c8, 1.0)),
                   c8, kind="iu"),
    ])
