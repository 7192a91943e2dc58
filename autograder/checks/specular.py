"""Checks of 7.4 (specular): reflect, half vector, Phong and Blinn-Phong, the chapter's angles,
shade, and three renders."""

from __future__ import annotations

import numpy as np

from autograder.checks import scenes
from autograder.checks.base import cases_plan, check, close_case, rng_for
from autograder.checks.diffuse import unit_vectors
from autograder.checks.render_plan import render_plan
from autograder.judging import tolerances
from autograder.sandbox import Call
from solutions import diffuse as dref
from solutions import specular as ref

S = "specular"
R2 = np.sqrt(0.5)


@check(S, "reflect", "reflect: mirror about n, pointing away from the surface, n-d", public=True)
def _reflect():
    rng = rng_for("specular.reflect")
    l, n = unit_vectors(rng, (4, 5)), unit_vectors(rng, (4, 5))
    return cases_plan([
        close_case("reflect((1,1,0)/sqrt2, (0,1,0))", Call("reflect", ((R2, R2, 0.0),
                                                                       (0.0, 1.0, 0.0))),
                   np.array([-R2, R2, 0.0])),
        close_case("reflect(n, n) is n", Call("reflect", ((0.0, 0.0, 1.0), (0.0, 0.0, 1.0))),
                   np.array([0.0, 0.0, 1.0])),
        close_case("reflect on (4, 5, 3)", Call("reflect", (l, n)), ref.reflect(l, n),
                   principal=True),
    ])


@check(S, "half_vector", "half_vector: normalised l + v, zero where l = -v")
def _half_vector():
    rng = rng_for("specular.half_vector")
    l, v = unit_vectors(rng, (6,)), unit_vectors(rng, (6,))
    opposite = np.concatenate([l, -l[:2]])
    return cases_plan([
        close_case("half_vector((1,0,0), (0,1,0))", Call("half_vector", ((1.0, 0, 0),
                                                                         (0, 1.0, 0))),
                   np.array([R2, R2, 0.0])),
        close_case("half_vector of opposite vectors is zero (no NaN)",
                   Call("half_vector", (l[:2], -l[:2])), np.zeros((2, 3)), no_warning=True),
        close_case("half_vector on (8, 3) with two opposite pairs",
                   Call("half_vector", (opposite, np.concatenate([v, l[:2]]))),
                   ref.half_vector(opposite, np.concatenate([v, l[:2]])), no_warning=True,
                   principal=True),
    ])


def _specular_cases(name, fn, rng):
    n = unit_vectors(rng, (5, 6))
    l = unit_vectors(rng, (5, 6))
    v = unit_vectors(rng, (5, 6))
    l = np.where((np.sum(n * l, -1) < 0)[..., None], -l, l)  # mostly lit ...
    l[0] = -l[0]  # ... and one row from behind
    up = np.array([0.0, 0.0, 1.0])
    # light slightly below the surface; without the n . l test both terms would be ~0.5
    behind = dref.normalize(np.array([0.0, 0.9, -0.1]))
    graze = dref.normalize(np.array([[1.0, 0.0, 1e-12], [1.0, 0.0, -1e-12]]))
    mirror = np.array([-1.0, 0.0, 1e-12])  # v near the mirror direction of the grazing light
    mirror /= np.linalg.norm(mirror)
    k = tolerances.cond_power
    cases = [
        close_case(f"{name} on (5, 6, 3) buffers, shininess 32",
                   Call(name, (n, l, v, 32.0)), fn(n, l, v, 32.0), principal=True,
                   condition=k(32)),
        close_case(f"{name} with light from behind the surface is 0",
                   Call(name, (up, behind, (0.0, -0.6, 0.8), 1.0)), np.array(0.0)),
        # n . l = 0 exactly (0 * x is exact): the contract's "0 where n . l <= 0" at its
        # boundary; v on the mirror direction (row 0) and along n (row 1), so a "< 0" test
        # gives phong 1 or blinn_phong 0.5 ** 2 = 0.25 instead of 0
        close_case(f"{name} with n . l = 0 exactly is 0 (the boundary of n . l <= 0)",
                   Call(name, ((0.0, 0.0, 1.0), np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
                               np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), 4.0)),
                   np.zeros(2)),
        close_case(f"{name} with shininess 0", Call(name, (n, l, v, 0.0)), fn(n, l, v, 0.0),
                   no_warning=True),
        close_case(f"{name} with shininess 1", Call(name, (n, l, v, 1.0)), fn(n, l, v, 1.0)),
        close_case(f"{name} with shininess 1e6 (no overflow, NaN or warning; float32 cannot "
                   f"resolve c ** 1e6, so the values are judged to 0.95 absolute)",
                   Call(name, (n, l, v, 1e6)), fn(n, l, v, 1e6), no_warning=True,
                   condition=k(1e6)),
        close_case(f"{name} at grazing light (n . l = +-1e-12)",
                   Call(name, (up, graze, mirror, 8.0)), fn(up, graze, mirror, 8.0),
                   condition=k(8)),
        close_case(f"{name} of float32 buffers",
                   Call(name, tuple(a.astype(np.float32) for a in (n, l, v)) + (16.0,)),
                   fn(*(a.astype(np.float32).astype(np.float64) for a in (n, l, v)), 16.0),
                   dtype64=False, condition=k(16)),
    ]
    return cases


@check(S, "phong", "phong: values, n . l <= 0, shininess 0 / 1 / 1e6, grazing light")
def _phong():
    rng = rng_for("specular.phong")
    return cases_plan([
        close_case("phong with v on the mirror direction is 1",
                   Call("phong", ((0.0, 1.0, 0.0), (R2, R2, 0.0), (-R2, R2, 0.0), 50.0)),
                   np.array(1.0), condition=tolerances.cond_power(50)),
    ] + _specular_cases("phong", ref.phong, rng))


@check(S, "blinn_phong", "blinn_phong: values, n . l <= 0, shininess 0 / 1 / 1e6, grazing")
def _blinn():
    rng = rng_for("specular.blinn_phong")
    return cases_plan([
        close_case("blinn_phong with n halfway between l and v is 1",
                   Call("blinn_phong", ((0.0, 1.0, 0.0), (R2, R2, 0.0), (-R2, R2, 0.0), 50.0)),
                   np.array(1.0), condition=tolerances.cond_power(50)),
    ] + _specular_cases("blinn_phong", ref.blinn_phong, rng))


@check(S, "highlight_angle", "highlight_angle: the chapter's 36.87 and 12.06 degrees",
       public=True)
def _highlight_angle():
    # the main case's exponents: fixed extremes and a fresh draw between them (see
    # color.scale_rgb_chapter: the self-check pack must not hold the grader's main case)
    rng = rng_for("specular.highlight_angle")
    s = np.concatenate([[1.0, 2.0], np.round(rng.uniform(5.0, 200.0, 3), 2), [1000.0, 1e6]])
    tol = tolerances.CHAPTER_ANGLE_ATOL_DEG
    return cases_plan([
        close_case("highlight_angle(1) (the chapter: about 36.87)",
                   Call("highlight_angle", (1.0,)), np.array(36.87), rtol=0.0, atol=tol),
        close_case("highlight_angle(10) (the chapter: about 12.06)",
                   Call("highlight_angle", (10.0,)), np.array(12.06), rtol=0.0, atol=tol),
        close_case(f"highlight_angle({s.tolist()})", Call("highlight_angle", (s,)),
                   ref.highlight_angle(s), principal=True),
        close_case("highlight_angle(10, threshold=0.5)",
                   Call("highlight_angle", (10.0,), {"threshold": 0.5}),
                   ref.highlight_angle(10.0, threshold=0.5)),
    ])


@check(S, "shade", "shade: ambient + light colour * (albedo * lambert + ks * specular)")
def _shade():
    rng = rng_for("specular.shade")
    n, l, v = (unit_vectors(rng, (4, 5)) for _ in range(3))
    albedo = rng.uniform(0, 1, size=(4, 5, 3))
    lc = np.array([1.0, 0.9, 0.7])
    kw = dict(albedo=albedo, light_color=lc, ambient=0.1, ks=0.5, shininess=20.0)
    cases = []
    for model in ("phong", "blinn"):
        cases.append(close_case(f"shade(..., model={model!r}) on (4, 5, 3) buffers",
                                Call("shade", (n, l, v), dict(kw, model=model)),
                                ref.shade(n, l, v, **kw, model=model), principal=True,
                                condition=tolerances.cond_power(20)))
    cases.append(close_case("shade with the defaults (white light, no ambient, blinn)",
                            Call("shade", (n, l, v), {"albedo": albedo}),
                            ref.shade(n, l, v, albedo=albedo), condition=tolerances.cond_power(32)))
    return cases_plan(cases)


# ---- renders ----


def _specular_render(scn, fname, what):
    def calls(b):
        m = b.material
        if m.model not in ("phong", "blinn"):
            return []
        return [Call(fname, (b.n, b.l, b.v, float(m.shininess)))]

    def compose(b, vals):
        m = b.material
        albedo = np.asarray(m.albedo)
        diffuse = albedo * dref.lambert(b.n, b.l)[:, None]
        spec = float(m.ks) * vals[0][:, None] if vals else 0.0
        return float(m.ambient) * albedo + b.radiance * (diffuse + spec)

    return render_plan(scn, ref, calls, compose, need_v=True, what=what)


@check(S, "render_phong", "render: a Phong highlight on a sphere (shininess 10)")
def _render_phong():
    return _specular_render(scenes.phong(), "phong", "Phong highlight")


@check(S, "render_blinn", "render: broad and tight Blinn-Phong highlights (shininess 8, 64)",
       public=True)
def _render_blinn():
    return _specular_render(scenes.blinn(), "blinn_phong", "Blinn-Phong highlights")


@check(S, "render_shade", "render: shade() on Phong, Blinn and diffuse-ish materials, point light")
def _render_shade():
    scn = scenes.shade()

    def calls(b):
        m = b.material
        return [Call("shade", (b.n, b.l, b.v),
                     {"albedo": np.asarray(m.albedo), "light_color": b.radiance,
                      "ambient": float(m.ambient), "ks": float(m.ks),
                      "shininess": float(m.shininess), "model": m.model})]

    def compose(b, vals):
        return vals[0]

    return render_plan(scn, ref, calls, compose, need_v=True, what="shade")
