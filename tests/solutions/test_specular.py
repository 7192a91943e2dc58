"""Tests of the 7.4 reference (solutions/specular.py) and the wrong versions it rejects.

Same pattern as test_diffuse.py: ``check_*`` functions take a namespace of the section's
functions and raise AssertionError; the reference passes all, every mutant fails at least one
check of the function it replaces. Oracles: closed-form angles (the reflection of a direction
at polar angle t is at -t, the half vector of two in-plane directions bisects their angles),
hand-computed colours, plain-Python loops and the cap area of a cone on a sampled hemisphere.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import math
import sys
import types

import numpy as np
import pytest
from helpers import close, expect_error, strict
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import solutions.specular as ref
from autograder import SOLUTIONS_DIR
from autograder.authoring.stubs import flat_solution, make_stub
from solutions.diffuse import lambert

PUBLIC = ("reflect", "phong", "half_vector", "blinn_phong", "highlight_angle", "shade")

#: Round-off allowed on a few float64 operations on unit-size values.
TOL = 1e-12
#: float32 eps is ~1.2e-7; a handful of operations stay well within this.
TOL32 = 1e-5
#: The chapter's "bright" part of a highlight: at least 80 % of the peak.
BRIGHT = 0.8

HYPOTHESIS = settings(max_examples=50, deadline=None)
N_AXIS = np.array([0.0, 0.0, 1.0])


# ------------------------------------------------------------------ helpers (test side only)


def unit(theta_deg, phi_deg=0.0):
    """Unit vector at polar angle theta from +z, azimuth phi from +x (closed form)."""
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def in_plane(angle_deg):
    """Unit vector in the xz plane at a signed angle from +z (positive towards +x)."""
    a = math.radians(angle_deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


def random_units(rng, shape):
    v = rng.normal(size=tuple(shape) + (3,))
    return v / np.sqrt(np.sum(v * v, axis=-1, keepdims=True))


def dot_loop(a, b):
    return sum(float(x) * float(y) for x, y in zip(a, b, strict=True))


def hemisphere(count):
    """Deterministic, area-uniform directions on the upper hemisphere (a Fibonacci lattice).

    z uniform in (0, 1) is uniform in area (Archimedes); the golden-angle azimuths spread the
    points evenly, so the fraction of points in a region estimates its share of the area.
    """
    i = np.arange(count) + 0.5
    z = i / count
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


# ------------------------------------------------------------------ reflect


def check_reflect_values(impl):
    close(strict(impl.reflect, in_plane(45), N_AXIS), in_plane(-45), what="reflect 45 deg")
    close(strict(impl.reflect, N_AXIS, N_AXIS), N_AXIS, what="reflect along the normal")
    n = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    close(strict(impl.reflect, [1.0, 0.0, 0.0], n), [0.0, 1.0, 0.0], what="reflect about (1,1,0)")
    # Away from the surface: the reflection stays on the lit side.
    r = strict(impl.reflect, in_plane(70), N_AXIS)
    assert r[2] > 0, f"reflect points into the surface: {r}"


def check_reflect_loop_and_symmetry(impl):
    rng = np.random.default_rng(3)
    l = random_units(rng, (4, 1))
    n = random_units(rng, (5,))
    r = strict(impl.reflect, l, n)
    assert r.shape == (4, 5, 3), f"shape {r.shape}, expected (4, 5, 3)"
    for i, j in np.ndindex(4, 5):
        d = dot_loop(n[j], l[i, 0])
        want = [2 * d * float(nc) - float(lc) for nc, lc in zip(n[j], l[i, 0], strict=True)]
        close(r[i, j], want, what=f"reflect at {(i, j)}")
    close(strict(impl.reflect, r, n), np.broadcast_to(l, r.shape), what="reflect twice")
    close(np.sum(r * n, -1), np.sum(l * n, -1), what="n . reflect == n . l")


# ------------------------------------------------------------------ phong


def check_phong_values(impl):
    l = in_plane(30)  # its mirror image is in_plane(-30)
    for s in (1.0, 4.0, 32.0):
        assert float(strict(impl.phong, N_AXIS, l, in_plane(-30), s)) == pytest.approx(1.0)
        for a in (5.0, 20.0, 50.0):
            got = float(strict(impl.phong, N_AXIS, l, in_plane(-30 - a), s))
            want = math.cos(math.radians(a)) ** s
            assert got == pytest.approx(want, rel=1e-9), f"phong s={s} at {a} deg: {got}"
    # v on the far side of the reflection vector (v . r = cos 120 deg < 0): clamped, even power.
    assert float(strict(impl.phong, N_AXIS, in_plane(60), in_plane(60), 2.0)) == 0.0


def check_phong_guard(impl):
    # Light 10 deg below the horizon: r is below it too, but a v near the horizon still sees
    # v . r ~ 0.97. The light cannot reach the point, so there is no highlight.
    for s in (1.0, 3.0, 10.0):
        got = float(strict(impl.phong, N_AXIS, in_plane(100), in_plane(-85), s))
        assert got == 0.0, f"phong with the light behind the surface (s={s}): {got}"


def check_phong_extremes(impl):
    grazing_up = np.array([math.sqrt(1 - 1e-24), 0.0, 1e-12])
    grazing_down = np.array([math.sqrt(1 - 1e-24), 0.0, -1e-12])
    mirror = np.array([-math.sqrt(1 - 1e-24), 0.0, 1e-12])
    assert float(strict(impl.phong, N_AXIS, grazing_up, mirror, 8.0)) == pytest.approx(1.0)
    assert float(strict(impl.phong, N_AXIS, grazing_down, mirror, 8.0)) == 0.0
    # shininess 0: 0 ** 0 = 1 wherever n . l > 0, whatever v (documented convention).
    v = np.stack([in_plane(-30), in_plane(60), in_plane(-89)])
    close(strict(impl.phong, N_AXIS, in_plane(30), v, 0.0), [1.0, 1.0, 1.0], what="phong s=0")
    assert float(strict(impl.phong, N_AXIS, in_plane(100), in_plane(-30), 0.0)) == 0.0
    # shininess 1e6: closed form exp(s log cos a) near the peak, a clean 0 further out.
    a = 1e-3
    got = float(strict(impl.phong, N_AXIS, in_plane(30), in_plane(-30 - math.degrees(a)), 1e6))
    assert got == pytest.approx(math.exp(1e6 * math.log(math.cos(a))), rel=1e-6)
    assert float(strict(impl.phong, N_AXIS, in_plane(30), in_plane(-40), 1e6)) == 0.0
    expect_error(ValueError, "shininess", impl.phong, N_AXIS, N_AXIS, N_AXIS, -1.0)


def check_phong_float32(impl):
    rng = np.random.default_rng(4)
    n = random_units(rng, (200,)).astype(np.float32)
    l = random_units(rng, (200,)).astype(np.float32)
    v = (2 * np.sum(n * l, -1, keepdims=True) * n - l).astype(np.float32)  # v on the mirror ray
    for s in (1.0, 1e3, 1e6):
        got = strict(impl.phong, n, l, v, s)
        assert got.dtype in (np.float32, np.float64)
        assert np.all(np.isfinite(got)) and np.all((got >= 0) & (got <= 1)), f"s={s}: {got.max()}"


# ------------------------------------------------------------------ half vector


def check_half_values(impl):
    close(strict(impl.half_vector, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
          [math.sqrt(0.5), math.sqrt(0.5), 0.0], what="half of x and y")
    close(strict(impl.half_vector, in_plane(30), in_plane(-50)), in_plane(-10),
          what="half vector bisects")
    close(strict(impl.half_vector, N_AXIS, N_AXIS), N_AXIS, what="half of equal vectors")


def check_half_opposite(impl):
    got = strict(impl.half_vector, [[0.0, 0.6, 0.8], [1.0, 0.0, 0.0]],
                 [[0.0, -0.6, -0.8], [0.0, 0.0, 1.0]])
    close(got, [[0.0, 0.0, 0.0], [math.sqrt(0.5), 0.0, math.sqrt(0.5)]], what="l = -v")
    # Nearly opposite: the sum is tiny but not zero, so it still has a direction.
    e = 1e-8
    got = strict(impl.half_vector, [1.0, 0.0, 0.0], [-math.cos(e), math.sin(e), 0.0])
    close(got, [0.0, 1.0, 0.0], what="nearly opposite l and v")


def check_half_unit_and_symmetric(impl):
    rng = np.random.default_rng(5)
    l, v = random_units(rng, (3, 4)), random_units(rng, (4,))
    h = strict(impl.half_vector, l, v)
    assert h.shape == (3, 4, 3)
    close(np.sqrt(np.sum(h * h, -1)), np.ones((3, 4)), what="|h|")
    close(np.sum(h * l, -1), np.sum(h * v, -1), what="h . l == h . v")
    close(strict(impl.half_vector, v, l), h, what="half_vector(v, l)")


# ------------------------------------------------------------------ blinn-phong


def check_blinn_values(impl):
    for s in (1.0, 4.0, 32.0):
        # l and v mirror images about n: h = n, the peak.
        assert float(strict(impl.blinn_phong, N_AXIS, in_plane(30), in_plane(-30), s)) == (
            pytest.approx(1.0))
        # l at +30, v at -50 deg: h at -10 deg, so n . h = cos 10 deg.
        got = float(strict(impl.blinn_phong, N_AXIS, in_plane(30), in_plane(-50), s))
        assert got == pytest.approx(math.cos(math.radians(10)) ** s, rel=1e-9), f"s={s}: {got}"
    # h below the horizon is impossible for l, v above it, so test the clamp with n tilted:
    n = in_plane(-80)
    got = float(strict(impl.blinn_phong, n, in_plane(-5), in_plane(90 + 30), 2.0))
    assert got == 0.0, f"blinn with n . h < 0: {got}"


def check_blinn_guard_and_extremes(impl):
    # Light 10 deg below the horizon, eye 10 deg off the normal: h is 45 deg up (n . h > 0),
    # but the light cannot reach the point.
    for s in (1.0, 3.0):
        got = float(strict(impl.blinn_phong, N_AXIS, in_plane(100), in_plane(-10), s))
        assert got == 0.0, f"blinn with the light behind the surface (s={s}): {got}"
    grazing_up = np.array([math.sqrt(1 - 1e-24), 0.0, 1e-12])
    grazing_down = np.array([math.sqrt(1 - 1e-24), 0.0, -1e-12])
    mirror = np.array([-math.sqrt(1 - 1e-24), 0.0, 1e-12])
    assert float(strict(impl.blinn_phong, N_AXIS, grazing_down, mirror, 8.0)) == 0.0
    assert 0.0 < float(strict(impl.blinn_phong, N_AXIS, grazing_up, mirror, 8.0)) <= 1.0
    # l = -v: the half vector is zero; with n . l > 0 there is nothing to see, and no NaN.
    assert float(strict(impl.blinn_phong, N_AXIS, in_plane(30), -in_plane(30), 8.0)) == 0.0
    v = np.stack([in_plane(-30), in_plane(60), in_plane(-89)])
    close(strict(impl.blinn_phong, N_AXIS, in_plane(30), v, 0.0), [1, 1, 1], what="blinn s=0")
    a = 1e-3  # v at -30 - 2a: h at -a
    got = float(strict(impl.blinn_phong, N_AXIS, in_plane(30),
                       in_plane(-30 - 2 * math.degrees(a)), 1e6))
    assert got == pytest.approx(math.exp(1e6 * math.log(math.cos(a))), rel=1e-6)
    assert float(strict(impl.blinn_phong, N_AXIS, in_plane(30), in_plane(-60), 1e6)) == 0.0
    rng = np.random.default_rng(6)
    n, l, v = (random_units(rng, (100,)).astype(np.float32) for _ in range(3))
    got = strict(impl.blinn_phong, n, l, v, 1e6)
    assert np.all(np.isfinite(got)) and np.all((got >= 0) & (got <= 1))


# ------------------------------------------------------------------ highlight angle


def check_highlight_chapter(impl):
    assert float(strict(impl.highlight_angle, 1)) == pytest.approx(36.87, abs=0.005)
    assert float(strict(impl.highlight_angle, 10)) == pytest.approx(12.06, abs=0.005)
    sizes = [float(strict(impl.highlight_angle, s)) for s in (2, 10, 50)]
    assert sizes[0] > sizes[1] > sizes[2], f"not shrinking with shininess: {sizes}"


def check_highlight_closed_form(impl):
    # cos(a) ** s = t with a known angle: cos 60 = 1/2, cos 45 = sqrt(1/2).
    for s, t, want in ((1, 0.5, 60.0), (2, 0.5, 45.0), (2, 0.25, 60.0), (3, 0.125, 60.0),
                       (4, 0.25, 45.0)):
        got = float(strict(impl.highlight_angle, s, t))
        assert got == pytest.approx(want, abs=1e-10), f"highlight_angle({s}, {t}) = {got}"
    # The defining property, evaluated independently, including huge shininess.
    for s in (0.5, 1.0, 7.0, 1e3, 1e6):
        a = float(strict(impl.highlight_angle, s))
        assert math.cos(math.radians(a)) ** s == pytest.approx(BRIGHT, rel=1e-8), f"s={s}"
    # Small-angle asymptote for large s: a ~ sqrt(-2 ln t / s) radians.
    a = math.radians(float(strict(impl.highlight_angle, 1e6)))
    assert a == pytest.approx(math.sqrt(-2 * math.log(BRIGHT) / 1e6), rel=1e-6)


def check_highlight_extremes(impl):
    assert float(strict(impl.highlight_angle, 0)) == 90.0
    for s in (1e-300, 5e-324):
        assert float(strict(impl.highlight_angle, s)) == pytest.approx(90.0, abs=1e-9)
    got = strict(impl.highlight_angle, np.array([[0.0, 1.0], [2.0, 1e6]]))
    assert np.shape(got) == (2, 2)
    assert np.all(np.isfinite(got)) and np.all(np.diff(np.ravel(got)) < 0)
    for bad in (0.0, 1.0, 1.5, -0.2):
        expect_error(ValueError, "threshold", impl.highlight_angle, 10, bad)
    expect_error(ValueError, "shininess", impl.highlight_angle, -1)


def check_highlight_area_on_hemisphere(impl):
    """Sampled highlight area shrinks 2 -> 10 -> 50 and matches the cone's cap area."""
    v = hemisphere(40_000)
    l = in_plane(45)  # the mirror direction is 45 deg up: every cone below fits the hemisphere
    fractions = []
    for s in (2.0, 10.0, 50.0):
        bright = np.count_nonzero(strict(impl.phong, N_AXIS, l, v, s) >= BRIGHT) / len(v)
        a = math.radians(float(strict(impl.highlight_angle, s)))
        # A cone of half-angle a covers 2 pi (1 - cos a) of the hemisphere's 2 pi.
        assert bright == pytest.approx(1 - math.cos(a), rel=0.05, abs=2e-4), f"s={s}"
        fractions.append(bright)
    assert fractions[0] > fractions[1] > fractions[2]


def check_blinn_lobe_wider_than_phong(impl):
    """At the same shininess the Blinn-Phong highlight covers more of the hemisphere."""
    v = hemisphere(40_000)
    l = in_plane(45)
    for s in (10.0, 20.0):
        phong = np.count_nonzero(strict(impl.phong, N_AXIS, l, v, s) >= BRIGHT)
        blinn = np.count_nonzero(strict(impl.blinn_phong, N_AXIS, l, v, s) >= BRIGHT)
        # Near the peak, the angle between n and h is about half the angle between v and r
        # (in the plane of incidence), so the Blinn lobe is about twice as long that way.
        assert blinn > 1.5 * phong, f"s={s}: blinn {blinn} vs phong {phong} directions"


# ------------------------------------------------------------------ shade

ALBEDO = np.array([0.5, 0.25, 1.0])
LIGHT = np.array([1.0, 0.5, 0.2])


def check_shade_hand_computed(impl):
    # n = z, l = (0, .6, .8), v = (0, -.6, .8): v is the mirror ray and h = n, so both
    # specular models give 1 and lambert gives 0.8. Channel by channel:
    #   0.1 * 0.5  + 1.0 * (0.5  * 0.8 + 0.3) = 0.75
    #   0.1 * 0.25 + 0.5 * (0.25 * 0.8 + 0.3) = 0.275
    #   0.1 * 1.0  + 0.2 * (1.0  * 0.8 + 0.3) = 0.32
    for model in ("phong", "blinn"):
        got = strict(impl.shade, N_AXIS, [0.0, 0.6, 0.8], [0.0, -0.6, 0.8], albedo=ALBEDO,
                     light_color=LIGHT, ambient=0.1, ks=0.3, shininess=16.0, model=model)
        close(got, [0.75, 0.275, 0.32], what=f"shade ({model})")
    got = strict(impl.shade, N_AXIS, [0.0, 0.6, 0.8], [0.0, -0.6, 0.8], albedo=ALBEDO)
    close(got, ALBEDO * 0.8 + 1.0, what="shade with the defaults")


def check_shade_models(impl):
    # l at +30 deg, v at -50 deg: phong sees the mirror ray 20 deg away, blinn h 10 deg away.
    kw = dict(albedo=[0.0, 0.0, 0.0], shininess=4.0)
    phong = strict(impl.shade, N_AXIS, in_plane(30), in_plane(-50), model="phong", **kw)
    blinn = strict(impl.shade, N_AXIS, in_plane(30), in_plane(-50), model="blinn", **kw)
    close(phong, [math.cos(math.radians(20)) ** 4] * 3, what="shade model='phong'")
    close(blinn, [math.cos(math.radians(10)) ** 4] * 3, what="shade model='blinn'")
    for bad in ("Phong", "gouraud", ""):
        try:
            impl.shade(N_AXIS, N_AXIS, N_AXIS, albedo=ALBEDO, model=bad)
        except ValueError as exc:
            assert "phong" in str(exc) and "blinn" in str(exc), f"message: {exc}"
        else:
            raise AssertionError(f"shade accepted model={bad!r}")


def check_shade_ambient_once(impl):
    # The ambient term belongs to the material, not to the light: a black light leaves it.
    got = strict(impl.shade, N_AXIS, in_plane(30), in_plane(-30), albedo=ALBEDO,
                 light_color=[0.0, 0.0, 0.0], ambient=0.25)
    close(got, 0.25 * ALBEDO, what="shade with a black light")
    # Light from behind: only ambient remains, whatever the light colour.
    got = strict(impl.shade, N_AXIS, in_plane(120), in_plane(-30), albedo=ALBEDO,
                 light_color=LIGHT, ambient=0.25, model="phong")
    close(got, 0.25 * ALBEDO, what="shade with the light behind the surface")


def check_shade_per_pixel_light(impl):
    rng = np.random.default_rng(7)
    n = random_units(rng, (6, 5))
    n[..., 2] = np.abs(n[..., 2])
    l = in_plane(20)
    v = in_plane(-35)
    radiance = rng.uniform(0.0, 2.0, size=(6, 5, 3))
    got = strict(impl.shade, n, l, v, albedo=ALBEDO, light_color=radiance, ambient=0.1,
                 ks=0.5, shininess=8.0, model="phong")
    assert got.shape == (6, 5, 3), f"shape {got.shape}"
    for i, j in np.ndindex(6, 5):
        nl = dot_loop(n[i, j], l)
        r = [2 * nl * float(c) - float(lc) for c, lc in zip(n[i, j], l, strict=True)]
        spec = max(dot_loop(v, r), 0.0) ** 8 if nl > 0 else 0.0
        want = [0.1 * a + float(c) * (a * max(nl, 0.0) + 0.5 * spec)
                for a, c in zip(ALBEDO, radiance[i, j], strict=True)]
        close(got[i, j], want, what=f"shade pixel {(i, j)}")


def check_shade_extremes(impl):
    for s in (0.0, 1.0, 1e6):
        for model in ("phong", "blinn"):
            got = strict(impl.shade, np.float32(N_AXIS), np.float32(in_plane(30)),
                         np.float32(in_plane(-31)), albedo=ALBEDO, shininess=s, model=model)
            assert got.shape == (3,) and np.all(np.isfinite(got)), f"{model} s={s}: {got}"
    # Zero vectors (a background pixel, a point at the light): no light, ambient only.
    zero = np.zeros(3)
    for n, l, v in ((zero, N_AXIS, N_AXIS), (N_AXIS, zero, N_AXIS), (zero, zero, zero)):
        for model in ("phong", "blinn"):
            got = strict(impl.shade, n, l, v, albedo=ALBEDO, ambient=0.2, model=model)
            close(got, 0.2 * ALBEDO, what=f"shade with zero vectors ({model})")


# ------------------------------------------------------------------ the catalogue

CHECKS = {
    "reflect": (check_reflect_values, check_reflect_loop_and_symmetry),
    "phong": (check_phong_values, check_phong_guard, check_phong_extremes, check_phong_float32,
              check_highlight_area_on_hemisphere),
    "half_vector": (check_half_values, check_half_opposite, check_half_unit_and_symmetric),
    "blinn_phong": (check_blinn_values, check_blinn_guard_and_extremes,
                    check_blinn_lobe_wider_than_phong),
    "highlight_angle": (check_highlight_chapter, check_highlight_closed_form,
                        check_highlight_extremes, check_highlight_area_on_hemisphere),
    "shade": (check_shade_hand_computed, check_shade_models, check_shade_ambient_once,
              check_shade_per_pixel_light, check_shade_extremes),
}


def _d(a, b):
    return np.sum(np.asarray(a) * np.asarray(b), axis=-1)


def _reflect_into_surface(l, n):
    n = np.asarray(n, float)
    return np.asarray(l, float) - 2 * _d(n, l)[..., None] * n


def _phong_no_guard(n, l, v, shininess):
    return np.maximum(_d(v, ref.reflect(l, n)), 0.0) ** shininess


def _phong_unclamped_base(n, l, v, shininess):
    spec = _d(v, ref.reflect(l, n)) ** shininess
    return np.where(_d(n, l) > 0, spec, 0.0)


def _phong_no_upper_clip(n, l, v, shininess):  # max(., 0) but rounding can exceed 1
    spec = np.maximum(_d(v, ref.reflect(l, n)), 0.0) ** shininess
    return np.where(_d(n, l) > 0, spec, 0.0)


def _half_not_normalised(l, v):
    return np.asarray(l, float) + np.asarray(v, float)


def _half_no_zero_check(l, v):
    s = np.asarray(l, float) + np.asarray(v, float)
    return s / np.sqrt(np.sum(s * s, axis=-1, keepdims=True))


def _blinn_v_dot_h(n, l, v, shininess):
    spec = np.maximum(_d(v, ref.half_vector(l, v)), 0.0) ** shininess
    return np.where(_d(n, l) > 0, spec, 0.0)


def _blinn_no_guard(n, l, v, shininess):
    return np.clip(_d(n, ref.half_vector(l, v)), 0.0, 1.0) ** shininess


def _highlight_threshold_to_s(shininess, threshold=0.8):
    return np.degrees(np.arccos(np.float64(threshold) ** shininess))


def _highlight_naive(shininess, threshold=0.8):  # no special case for s = 0
    return np.degrees(np.arccos(threshold ** (1.0 / np.asarray(shininess, dtype=float))))


def _highlight_radians(shininess, threshold=0.8):
    return np.arccos(threshold ** (1.0 / np.maximum(np.asarray(shininess, float), 1e-300)))


def _shade_with(diffuse_albedo=True, ambient_per_light=False, specular_albedo=False,
                swap=False, check_model=True):
    def shade(n, l, v, *, albedo, light_color=(1, 1, 1), ambient=0.0, ks=1.0, shininess=32.0,
              model="blinn"):
        if check_model and model not in ("phong", "blinn", "lambert"):
            raise ValueError(f"model: expected 'phong' or 'blinn', got {model!r}")
        albedo, light = np.asarray(albedo, float), np.asarray(light_color, float)
        use_phong = (model == "phong") != swap
        spec = (ref.phong if use_phong else ref.blinn_phong)(n, l, v, shininess)[..., None]
        diff = lambert(n, l)[..., None] * (albedo if diffuse_albedo else 1.0)
        spec = ks * spec * (albedo if specular_albedo else 1.0)
        amb = ambient * albedo
        if ambient_per_light:
            return light * (amb + diff + spec)
        return amb + light * (diff + spec)
    return shade


MUTANTS = {
    "reflect as l - 2(n.l)n (into the surface)": ("reflect", _reflect_into_surface),
    "phong without the n.l <= 0 guard": ("phong", _phong_no_guard),
    "phong with an unclamped base": ("phong", _phong_unclamped_base),
    "phong base not clipped at 1": ("phong", _phong_no_upper_clip),
    "half vector not normalised": ("half_vector", _half_not_normalised),
    "half vector without the zero check (NaN)": ("half_vector", _half_no_zero_check),
    "blinn using v.h": ("blinn_phong", _blinn_v_dot_h),
    "blinn without the n.l <= 0 guard": ("blinn_phong", _blinn_no_guard),
    "highlight_angle using threshold**s": ("highlight_angle", _highlight_threshold_to_s),
    "highlight_angle without the s = 0 case": ("highlight_angle", _highlight_naive),
    "highlight_angle in radians": ("highlight_angle", _highlight_radians),
    "shade adding ambient per light": ("shade", _shade_with(ambient_per_light=True)),
    "shade forgetting albedo on diffuse": ("shade", _shade_with(diffuse_albedo=False)),
    "shade tinting the highlight with albedo": ("shade", _shade_with(specular_albedo=True)),
    "shade with the models swapped": ("shade", _shade_with(swap=True)),
    "shade accepting any model name": ("shade", _shade_with(check_model=False)),
}


def reference_namespace():
    return types.SimpleNamespace(**{name: getattr(ref, name) for name in PUBLIC})


@pytest.mark.parametrize(
    "check", sorted({c for checks in CHECKS.values() for c in checks}, key=lambda c: c.__name__),
    ids=lambda c: c.__name__,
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

seeds = st.integers(0, 2**32 - 1)
HALF_TURN = st.floats(-89.0, 89.0)


@HYPOTHESIS
@given(shapes=hnp.mutually_broadcastable_shapes(num_shapes=2, min_dims=0, max_dims=3,
                                                max_side=3),
       seed=seeds)
def test_reflect_properties(shapes, seed):
    rng = np.random.default_rng(seed)
    l = random_units(rng, shapes.input_shapes[0])
    n = random_units(rng, shapes.input_shapes[1])
    r = strict(ref.reflect, l, n)
    assert r.shape == shapes.result_shape + (3,)
    close(strict(ref.reflect, r, n), np.broadcast_to(l, r.shape), tol=1e-12, what="involution")
    close(np.sum(n * r, -1), np.sum(n * l, -1) * np.ones(shapes.result_shape), what="n.r")
    close(np.sqrt(np.sum(r * r, -1)), np.ones(shapes.result_shape), what="|r|")


@HYPOTHESIS
@given(shapes=hnp.mutually_broadcastable_shapes(num_shapes=3, min_dims=0, max_dims=3,
                                                max_side=3),
       seed=seeds, shininess=st.sampled_from([0.0, 1.0, 2.5, 32.0, 1e3, 1e6]))
def test_specular_broadcast_and_range(shapes, seed, shininess):
    rng = np.random.default_rng(seed)
    n, l, v = (random_units(rng, s) for s in shapes.input_shapes)
    for f in (ref.phong, ref.blinn_phong):
        got = strict(f, n, l, v, shininess)
        assert got.shape == shapes.result_shape
        assert np.all((got >= 0) & (got <= 1))
        lit = np.broadcast_to(np.sum(n * l, -1), shapes.result_shape) > 0
        assert np.all(got[~lit] == 0)
    h = strict(ref.half_vector, l, v)
    close(np.sqrt(np.sum(h * h, -1)), np.ones(np.broadcast_shapes(l.shape, v.shape)[:-1]),
          what="|h|")


@HYPOTHESIS
@given(a=HALF_TURN, b=HALF_TURN, s=st.floats(0.0, 200.0))
def test_blinn_in_plane_closed_form(a, b, s):
    # l at a deg and v at b deg in the xz plane: h is at (a + b) / 2 from the normal.
    got = float(strict(ref.blinn_phong, N_AXIS, in_plane(a), in_plane(b), s))
    want = math.cos(math.radians((a + b) / 2)) ** s
    assert got == pytest.approx(want, rel=1e-9, abs=1e-300)


@HYPOTHESIS
@given(s=st.floats(0.0, 1e6), t=st.floats(0.01, 0.99))
def test_highlight_angle_inverts(s, t):
    a = float(strict(ref.highlight_angle, s, t))
    assert 0.0 < a <= 90.0
    if s > 0 and a < 89.0:
        assert math.cos(math.radians(a)) ** s == pytest.approx(t, rel=1e-7)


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
    for name in ("diffuse", "specular"):
        src = (SOLUTIONS_DIR / f"{name}.py").read_text()
        (tmp_path / f"{name}.py").write_text(flat_solution(src, f"{name}.py"))
    with flat_modules(tmp_path, ["specular"]) as (flat,):
        for check in {c for checks in CHECKS.values() for c in checks}:
            check(flat)


STUB_ARGS = {
    "reflect": (N_AXIS, N_AXIS),
    "phong": (N_AXIS, N_AXIS, N_AXIS, 8.0),
    "half_vector": (N_AXIS, N_AXIS),
    "blinn_phong": (N_AXIS, N_AXIS, N_AXIS, 8.0),
    "highlight_angle": (10.0,),
    "shade": (N_AXIS, N_AXIS, N_AXIS),
}


def test_stub_imports_and_raises(tmp_path):
    for name in ("diffuse", "specular"):
        src = (SOLUTIONS_DIR / f"{name}.py").read_text()
        (tmp_path / f"{name}.py").write_text(make_stub(src, f"solutions/{name}.py"))
    with flat_modules(tmp_path, ["specular"]) as (stub,):
        for name in PUBLIC:
            kwargs = {"albedo": ALBEDO} if name == "shade" else {}
            with pytest.raises(NotImplementedError, match=name):
                getattr(stub, name)(*STUB_ARGS[name], **kwargs)
