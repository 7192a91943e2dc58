# Source of chapters/7.6_pipeline.ipynb. Edit this file, then run `lightlab notebooks`.
# Cells: `# %% [markdown]` (comment lines) and `# %%` (code); `# %magic` becomes `%magic`.

# %% [markdown]
# # 7.6 The render pipeline: from triangles to pixels
#
# The lighting of the previous sections needs, for every pixel, the surface point it shows and
# that point's normal. A rasterizer finds them, in a fixed order of stages:
#
# 1. **transform** the vertices from world space to the camera's view (`look_at`) and then to
#    clip space (`perspective`);
# 2. **clip** the triangles against the near plane, divide by $w$ and map to pixel
#    coordinates (`project`);
# 3. **rasterize**: find the pixels whose centres lie inside each triangle, keep the nearest
#    (`edge_function`, `rasterize`);
# 4. **interpolate** the vertex attributes (normals, positions) across the triangle, correctly
#    for perspective (`perspective_correct`);
# 5. **shade** every pixel with the functions of 7.3 to 7.5, and encode the result to 8-bit sRGB
#    (7.1).
#
# **Your task** is in `pipeline.py`. This notebook looks at the heart of it, the rasterizer,
# on a screen small enough to see every pixel.

# %%
# %load_ext autoreload
# %autoreload 2
import numpy as np

import pipeline
import plots
from nbhelpers import SelfCheck, stub_guard

# %% [markdown]
# ## The camera and the projection
#
# `look_at(eye, target, up)` moves the world so that the eye sits at the origin looking down
# its own $-z$ axis, with $y$ up (OpenGL's convention). `perspective(fov_y, aspect, near, far)`
# maps the visible pyramid to clip space; after the division by $w$, what is visible has $x$,
# $y$ and $z$ in $[-1, 1]$. `project` finally turns $x, y$ into pixel coordinates (x to the
# right, y *down*, the centre of pixel row $i$, column $j$ at $(j + 0.5, i + 0.5)$) and $z$ into a
# depth in $[0, 1]$, smaller meaning nearer.

# %%
with stub_guard():
    view = pipeline.look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    proj = pipeline.perspective(60.0, 16 / 12, 0.1, 100.0)
    xy, depth, w = pipeline.project(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]),
                                    proj @ view, 16, 12)
    print("pixel coordinates:\n", np.round(xy, 3))
    print("depth:", np.round(depth, 4), " w:", np.round(w, 4))

# %% [markdown]
# ## Inside or outside: the edge function
#
# For an edge from $a$ to $b$ and a point $p$, the 2-D cross product
#
# $$ E(a, b, p) = (b_x - a_x)(p_y - a_y) - (b_y - a_y)(p_x - a_x) $$
#
# is positive on one side of the line through $a$ and $b$, negative on the other and zero on
# it. A pixel centre is inside a triangle when its three edge functions have the same sign
# (either sign: both windings are drawn). Divided by the triangle's own $E(a, b, c)$, twice its
# signed area, the three values are the pixel's **barycentric weights**: how much of each corner
# to blend into the pixel.
#
# Two triangles that share an edge must not both claim a pixel centre lying exactly on it, or
# that pixel would be drawn twice; nor may both refuse it, or there would be a crack. The
# **top-left rule** settles it: such a pixel belongs to the triangle for which the edge is a
# top or a left edge. Below: the sign of one edge function over the screen, and the two
# triangles of a quad rasterised with your functions.

# %%
with stub_guard():
    plots.raster_triangles(pipeline.edge_function, pipeline.rasterize)

# %% [markdown]
# ## Depth and perspective
#
# Where triangles overlap, the fragment with the smaller depth wins (a z-buffer). And because
# the perspective division shrinks far things, weights that are linear on the *screen* are not
# linear on the *surface*: an attribute must be interpolated as $\sum_k b_k\,a_k / w_k$ divided by
# $\sum_k b_k / w_k$, which is what `perspective_correct` computes.

# %%
with stub_guard():
    bary = np.array([1 / 3, 1 / 3, 1 / 3])
    print("perspective-correct weights for w = (1, 2, 4):",
          np.round(pipeline.perspective_correct(bary, np.array([1.0, 2.0, 4.0])), 4))

# %% [markdown]
# ## Self-check

# %%
check = SelfCheck("7.6 pipeline")
with check("edge_function((0, 0), (1, 0), (0, 1)) is 1"):
    got = float(pipeline.edge_function(np.array([0.0, 0.0]), np.array([1.0, 0.0]),
                                       np.array([0.0, 1.0])))
    assert abs(got - 1) < 1e-12, f"got {got}"
with check("look_at puts the eye at the origin and the target on -z"):
    m = np.asarray(pipeline.look_at((1.0, 2.0, 3.0), (1.0, 2.0, -2.0), (0.0, 1.0, 0.0)))
    eye = m @ np.array([1.0, 2.0, 3.0, 1.0])
    target = m @ np.array([1.0, 2.0, -2.0, 1.0])
    assert np.allclose(eye[:3], 0) and np.allclose(target[:3], [0, 0, -5]), f"{eye}, {target}"
with check("the point the camera looks at lands in the middle of the image"):
    view = pipeline.look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    proj = pipeline.perspective(60.0, 16 / 12, 0.1, 100.0)
    xy, depth, w = pipeline.project(np.zeros((1, 3)), np.asarray(proj) @ np.asarray(view), 16, 12)
    assert np.allclose(xy, [[8.0, 6.0]]), f"got {xy}"
    assert 0 < float(depth[0]) < 1 and abs(float(w[0]) - 5) < 1e-9, f"depth {depth}, w {w}"
with check("a small triangle covers the right pixels"):
    tri = np.array([[0.0, 0.0], [4.2, 0.0], [0.0, 4.2]])
    face_id, bary, zbuf = pipeline.rasterize(tri, np.zeros(3), np.array([[0, 1, 2]]), 4, 4)
    i, j = np.mgrid[0:4, 0:4]
    want = (i + 0.5) + (j + 0.5) < 4.2
    assert np.array_equal(np.asarray(face_id) == 0, want), f"coverage\n{np.asarray(face_id)}"
    assert np.allclose(np.asarray(bary)[want].sum(axis=-1), 1), "weights should sum to 1"
with check("two triangles of a square: every pixel drawn exactly once"):
    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    counts = np.zeros((4, 4), dtype=int)
    for f in faces:
        fid, _, _ = pipeline.rasterize(square, np.zeros(4), f[None, :], 4, 4)
        counts += np.asarray(fid) == 0
    assert np.all(counts == 1), f"times each pixel is drawn:\n{counts} (the top-left rule)"
with check("perspective_correct leaves equal w alone"):
    bary = np.array([0.2, 0.3, 0.5])
    got = np.asarray(pipeline.perspective_correct(bary, np.array([2.0, 2.0, 2.0])))
    assert np.allclose(got, bary), f"got {got}"
check.done()
