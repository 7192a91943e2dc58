"""Checks of 7.5 (cel shading): the outline, the tones, cel_shade and two renders."""

from __future__ import annotations

import numpy as np

from autograder.checks import scenes
from autograder.checks.base import cases_plan, check, close_case, rng_for
from autograder.checks.diffuse import unit_vectors
from autograder.checks.render_plan import render_plan
from autograder.sandbox import Call
from solutions import cel as ref

S = "cel"


@check(S, "outline_mask", "outline_mask: abs(n . v) < width, boolean, n-d", public=True)
def _outline_mask():
    rng = rng_for("cel.outline_mask")
    n, v = unit_vectors(rng, (4, 6)), unit_vectors(rng, (4, 6))
    up = np.array([0.0, 0.0, 1.0])
    vs = np.array([[0.0, 0.995, 0.1], [0.0, 0.995, -0.1], [0.0, 0.8, 0.6], [0.0, 0.0, 1.0]])
    # n . v is exactly the z of v (0 * x is exact): +-width itself is not on the line
    edge = np.array([[0.0, 0.8, 0.25], [0.0, 0.8, -0.25], [0.0, 0.9, 0.25 - 2.0 ** -20]])
    return cases_plan([
        close_case("outline_mask for n . v = 0.1, -0.1, 0.6, 1 (width 0.2)",
                   Call("outline_mask", (up, vs, 0.2)), np.array([True, True, False, False]),
                   kind="b"),
        close_case("outline_mask at its boundary: n . v = 0.25, -0.25 exactly (width 0.25) "
                   "are not on the line, 0.25 - 2**-20 is",
                   Call("outline_mask", (up, edge, 0.25)), np.array([False, False, True]),
                   kind="b"),
        close_case("outline_mask on (4, 6, 3), width 0.3", Call("outline_mask", (n, v, 0.3)),
                   ref.outline_mask(n, v, 0.3), kind="b", principal=True),
        close_case("outline_mask with the default width", Call("outline_mask", (n, v)),
                   ref.outline_mask(n, v), kind="b"),
    ])


@check(S, "tone_index", "tone_index: floor, clip, the cap at n_tones - 1, integer", public=True)
def _tone_index():
    rng = rng_for("cel.tone_index")
    # every boundary exact in float32 and float64 (x * 4 is exact): just below a boundary
    # (x - 2**-20), on it (a knee of floor), the cap at 1.0 and the clip on both sides
    e = 2.0 ** -20
    x = np.array([-0.5, 0.0, 0.25 - e, 0.25, 0.5 - e, 0.5, 0.75, 1.0 - e, 1.0, 3.0])
    nd = rng.uniform(-0.2, 1.2, size=(3, 4, 5))
    # the expected tones are worked out by hand for 4 tones: [0, 1/4) [1/4, 1/2) ... [3/4, 1]
    return cases_plan([
        close_case("tone_index at and just below every boundary of 4 tones (0.25 - 2**-20, "
                   "0.25, 0.5 - 2**-20, 0.5, 0.75, 1 - 2**-20, 1), and beyond [0, 1]",
                   Call("tone_index", (x, 4)),
                   np.array([0, 0, 0, 1, 1, 2, 3, 3, 3, 3]), kind="iu"),
        close_case("tone_index(1.0, 2) is 1 (capped)", Call("tone_index", (1.0, 2)),
                   np.array(1), kind="iu"),
        close_case("tone_index on (3, 4, 5), 4 tones", Call("tone_index", (nd, 4)),
                   ref.tone_index(nd, 4), kind="iu", principal=True),
        close_case("tone_index with 1 tone is always 0", Call("tone_index", (nd, 1)),
                   np.zeros(nd.shape, int), kind="iu"),
    ])


@check(S, "cel_shade", "cel_shade: line colour on the outline, flat tones elsewhere")
def _cel_shade():
    rng = rng_for("cel.cel_shade")
    n, l, v = (unit_vectors(rng, (5, 6)) for _ in range(3))
    albedo = rng.uniform(0, 1, size=(5, 6, 3))
    kw = dict(albedo=albedo, n_tones=4, width=0.3, line_color=np.array([0.1, 0.2, 0.3]))
    return cases_plan([
        close_case("cel_shade on (5, 6, 3) buffers, 4 tones, width 0.3",
                   Call("cel_shade", (n, l, v), kw), ref.cel_shade(n, l, v, **kw),
                   principal=True),
        close_case("cel_shade with the defaults",
                   Call("cel_shade", (n, l, v), {"albedo": albedo}),
                   ref.cel_shade(n, l, v, albedo=albedo)),
    ])


def _cel_render(scn, what):
    def calls(b):
        m = b.material
        return [Call("cel_shade", (b.n, b.l, b.v),
                     {"albedo": np.asarray(m.albedo), "n_tones": int(m.n_tones),
                      "width": float(m.outline_width), "line_color": np.asarray(m.line_color)})]

    def compose(b, vals):
        # cel shading is not lit by the light's colour (the tones are fractions of the albedo)
        return vals[0]

    return render_plan(scn, ref, calls, compose, need_v=True, what=what)


@check(S, "render_cel", "render: a cel-shaded torus (3 tones) and sphere (4 tones), white line")
def _render_cel():
    return _cel_render(scenes.cel(), "cel shading")


@check(S, "render_cel_two_tones", "render: two tones and a dark line on a light background",
       public=True)
def _render_cel_two():
    return _cel_render(scenes.cel_two_tones(), "cel shading with two tones")
