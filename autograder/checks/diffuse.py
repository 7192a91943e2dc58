"""Checks of 7.3 (diffuse): normalize, light vectors, Lambert, spot cones, three renders."""

from __future__ import annotations

import numpy as np

from autograder.checks import scenes
from autograder.checks.base import cases_plan, check, close_case, rng_for
from autograder.checks.render_plan import render_plan
from autograder.judging import tolerances
from autograder.sandbox import Call
from solutions import diffuse as ref

S = "diffuse"


def unit_vectors(rng, shape):
    v = rng.normal(size=shape + (3,))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@check(S, "normalize", "normalize: unit length, zero vector, n-d and float32 input", public=True)
def _normalize():
    rng = rng_for("diffuse.normalize")
    nd = rng.normal(size=(2, 3, 4, 3)) * rng.uniform(1e-3, 1e3, size=(2, 3, 4, 1))
    f32 = rng.normal(size=(5, 3)).astype(np.float32)
    return cases_plan([
        close_case("normalize((3, 4, 0))", Call("normalize", ((3.0, 4.0, 0.0),)),
                   np.array([0.6, 0.8, 0.0])),
        close_case("normalize((0, 0, 0)) is (0, 0, 0)", Call("normalize", (np.zeros(3),)),
                   np.zeros(3), no_warning=True),
        close_case("normalize on (2, 3, 4, 3) with a zero vector inside",
                   Call("normalize", (np.concatenate([nd.reshape(-1, 3), np.zeros((1, 3))]),)),
                   ref.normalize(np.concatenate([nd.reshape(-1, 3), np.zeros((1, 3))])),
                   no_warning=True),
        close_case("normalize on (2, 3, 4, 3)", Call("normalize", (nd,)), ref.normalize(nd),
                   principal=True),
        close_case("normalize of float32 input", Call("normalize", (f32,)),
                   ref.normalize(f32.astype(np.float64)), dtype64=False),
    ])


@check(S, "light_vectors", "directional_light_vector and point_light_vector: direction, shape")
def _light_vectors():
    rng = rng_for("diffuse.light_vectors")
    pts = rng.uniform(-2, 2, size=(4, 5, 3))
    d = np.array([1.0, -2.0, 0.5])
    lp = np.array([0.5, 3.0, -1.0])
    with_light = np.concatenate([pts.reshape(-1, 3), lp[None]])
    return cases_plan([
        close_case("directional_light_vector((1, -2, 0.5), points (4, 5, 3))",
                   Call("directional_light_vector", (d, pts)),
                   ref.directional_light_vector(d, pts), principal=True),
        close_case("directional_light_vector((0, -5, 0), one point)",
                   Call("directional_light_vector", ((0.0, -5.0, 0.0), (1.0, 2.0, 3.0))),
                   np.array([0.0, 1.0, 0.0])),
        close_case("point_light_vector at points (4, 5, 3)",
                   Call("point_light_vector", (lp, pts)), ref.point_light_vector(lp, pts),
                   principal=True),
        close_case("point_light_vector at the light's own position is zero",
                   Call("point_light_vector", (lp, with_light)),
                   ref.point_light_vector(lp, with_light), no_warning=True),
    ])


@check(S, "lambert", "lambert: cosine law, clamped at zero, grazing light, n-d", public=True)
def _lambert():
    rng = rng_for("diffuse.lambert")
    n = unit_vectors(rng, (3, 7))
    l = unit_vectors(rng, (3, 7))
    up = np.array([0.0, 0.0, 1.0])
    graze = np.array([[1.0, 0.0, 1e-12], [1.0, 0.0, -1e-12]])
    graze /= np.linalg.norm(graze, axis=-1, keepdims=True)
    return cases_plan([
        close_case("lambert((0,0,1), (0,0.6,0.8))", Call("lambert", (up, (0.0, 0.6, 0.8))),
                   np.array(0.8)),
        close_case("lambert with the light behind the surface is 0, not negative",
                   Call("lambert", (up, (0.0, 0.6, -0.8))), np.array(0.0)),
        close_case("lambert at grazing angles (+-1e-12)", Call("lambert", (up, graze)),
                   ref.lambert(up, graze)),
        close_case("lambert on (3, 7, 3) buffers", Call("lambert", (n, l)), ref.lambert(n, l),
                   principal=True),
        close_case("lambert of float32 buffers",
                   Call("lambert", (n.astype(np.float32), l.astype(np.float32))),
                   ref.lambert(n.astype(np.float32).astype(np.float64),
                               l.astype(np.float32).astype(np.float64)), dtype64=False),
    ])


@check(S, "spot_light_factor", "spot_light_factor: inside, outside and between the cones")
def _spot_light_factor():
    axis = np.array([0.0, -1.0, 0.0])
    ang = np.radians(np.linspace(0.0, 45.0, 31))
    # -l makes the angle ``ang`` with the axis: l points back up towards the light
    minus_l = np.stack([np.sin(ang), -np.cos(ang), np.zeros_like(ang)], axis=-1)
    l = -minus_l
    rng = rng_for("diffuse.spot_light_factor")
    lr = unit_vectors(rng, (4, 6))
    return cases_plan([
        close_case("spot_light_factor from 0 to 45 degrees off the axis (inner 20, outer 30)",
                   Call("spot_light_factor", (l, axis, 20.0, 30.0)),
                   ref.spot_light_factor(l, axis, 20.0, 30.0), principal=True,
                   condition=tolerances.cond_spot(20.0, 30.0)),
        close_case("spot_light_factor is 1 on the axis", Call("spot_light_factor",
                                                              (l[0], axis, 20.0, 30.0)),
                   np.array(1.0), condition=tolerances.cond_spot(20.0, 30.0)),
        close_case("spot_light_factor on (4, 6, 3) with an unnormalised spot direction",
                   Call("spot_light_factor", (lr, (1.0, -3.0, 0.5), 25.0, 60.0)),
                   ref.spot_light_factor(lr, (1.0, -3.0, 0.5), 25.0, 60.0),
                   condition=tolerances.cond_spot(25.0, 60.0)),
    ])


def _lambert_calls(b):
    return [Call("lambert", (b.n, b.l))]


def _lambert_compose(b, vals):
    albedo = np.asarray(b.material.albedo)
    return albedo * b.radiance * vals[0][:, None]


@check(S, "render_lambert_directional", "render: a sphere and a floor under a directional light",
       public=True)
def _render_lambert_directional():
    scn = scenes.lambert_directional()
    return render_plan(scn, ref, _lambert_calls, _lambert_compose, need_v=False,
                       what="lambert under a directional light")


@check(S, "render_lambert_point", "render: a torus and a floor under a point light")
def _render_lambert_point():
    scn = scenes.lambert_point()
    return render_plan(scn, ref, _lambert_calls, _lambert_compose, need_v=False,
                       what="lambert under a point light")


@check(S, "render_spot", "render: a spot light's cone on a floor (lambert * spot_light_factor)")
def _render_spot():
    scn = scenes.spot()
    light = scn.lights[0]

    def calls(b):
        return [Call("lambert", (b.n, b.l)),
                Call("spot_light_factor", (b.l, np.asarray(light.direction),
                                           float(light.inner_deg), float(light.outer_deg)))]

    def compose(b, vals):
        albedo = np.asarray(b.material.albedo)
        return albedo * b.radiance * (vals[0] * vals[1])[:, None]

    return render_plan(scn, ref, calls, compose, need_v=False,
                       what="lambert times the spot light's cone")
