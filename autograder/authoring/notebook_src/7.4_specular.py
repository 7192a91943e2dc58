# Source of chapters/7.4_specular.ipynb. Edit this file, then run `lightlab notebooks`.
# Cells: `# %% [markdown]` (comment lines) and `# %%` (code); `# %magic` becomes `%magic`.

# %% [markdown]
# # 7.4 Specular light: highlights
#
# Shiny surfaces do not only scatter light, they also *mirror* the light source: a bright
# highlight that moves when you move your head. Unlike diffuse light it depends on where the
# viewer is.
#
# **Your task** is in `specular.py`: `reflect`, `phong`, `half_vector`, `blinn_phong`,
# `highlight_angle` and `shade`. `specular.py` uses your `normalize` and `lambert` from
# `diffuse.py`, so finish 7.3 first.

# %%
# %load_ext autoreload
# %autoreload 2
import color
import numpy as np
import plots
import specular
from nbhelpers import SelfCheck, display_encoder, stub_guard

N = np.array([0.0, 0.0, 1.0])

# %% [markdown]
# ## The mirror direction
#
# Let $l$ point from the surface towards the light and $n$ be the unit normal. The projection
# of $l$ on $n$ has length $d = n \cdot l$. Going from the tip of $l$ down by $d\,n$ lands on the
# surface's plane; going down by $d\,n$ once more lands on the mirror image of the tip, below the
# plane. Turning that vector around (so it points away from the surface again) gives the
# reflection
#
# $$ r = 2\,(n \cdot l)\,n - l, $$
#
# which makes the same angle with $n$ as $l$, on the other side.

# %%
l = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
with stub_guard():
    print("l =", np.round(l, 4), " reflect(l, n) =", np.round(specular.reflect(l, N), 4))

# %% [markdown]
# ## How sharp is a highlight?
#
# Phong's specular term compares the reflection with the view vector $v$ (towards the eye):
# $I_s = \max(v \cdot r, 0)$, the cosine of the angle $a$ between them. A plain cosine falls off
# slowly: it stays above 0.8 up to $a = \arccos 0.8 \approx 37°$, a huge blurry highlight.
# Raising it to a power, the **shininess** $s$,
#
# $$ I_s = \max(v \cdot r,\ 0)^{s}, $$
#
# makes it fall off faster: with $s = 10$ the intensity stays above 0.8 only up to
# $a = \arccos(0.8^{1/10}) \approx 12°$. `highlight_angle(s, 0.8)` is that angle. The curves
# below use your `phong` (with the light straight above, so $r = n$, and $v$ tilted by $a$);
# the green band uses your `highlight_angle`.

# %%
with stub_guard():
    print(f"highlight_angle(1) = {float(specular.highlight_angle(1)):.2f} degrees, "
          f"highlight_angle(10) = {float(specular.highlight_angle(10)):.2f} degrees")
    plots.cosine_power(specular.phong, specular.highlight_angle)

# %% [markdown]
# ## The half vector (Blinn-Phong)
#
# Instead of reflecting $l$, Blinn's variant takes the direction halfway between the light and
# the eye, $h = (l + v) / \lVert l + v \rVert$, and compares it with the normal:
# $I_s = \max(n \cdot h, 0)^{s}$. Note that $l + v$ is not a unit vector (it is shorter the
# further apart $l$ and $v$ are), so the normalisation is needed, and when $l = -v$ the sum is
# zero and $h$ is defined as zero.
#
# For the same shininess the Blinn-Phong highlight is larger than Phong's, and on a flat
# surface seen at an angle it is stretched rather than round.
#
# ## The whole surface colour
#
# `shade` adds everything up, in linear light:
# $\text{ambient} \cdot \text{albedo} + \text{light colour} \cdot
# (\text{albedo} \cdot \max(n \cdot l, 0) + k_s \cdot I_s)$. The spheres below are shaded with
# your `shade`; growing shininess shrinks the highlight. Images are encoded for display with
# your `encode_srgb8` from 7.1 when it works.

# %%
encode = display_encoder(color.encode_srgb8)
with stub_guard():
    plots.highlight_size(specular.shade, encode)

# %% [markdown]
# ## Self-check

# %%
check = SelfCheck("7.4 specular")
s2 = 1.0 / np.sqrt(2.0)
with check("reflect((1, 0, 1)/sqrt 2, n) is (-1, 0, 1)/sqrt 2"):
    got = np.asarray(specular.reflect((s2, 0.0, s2), N))
    assert np.allclose(got, [-s2, 0.0, s2]), f"got {got}"
with check("highlight_angle(1) is about 36.87 and highlight_angle(10) about 12.06 degrees"):
    a1, a10 = float(specular.highlight_angle(1)), float(specular.highlight_angle(10))
    assert abs(a1 - 36.87) < 0.01 and abs(a10 - 12.06) < 0.01, f"got {a1:.3f}, {a10:.3f}"
with check("phong is 1 looking straight along the reflection"):
    got = float(specular.phong(N, (s2, 0.0, s2), (-s2, 0.0, s2), 10))
    assert abs(got - 1) < 1e-9, f"got {got}"
with check("phong with shininess 1 is 0.8 at 36.87 degrees from the reflection"):
    a = np.arccos(0.8)
    got = float(specular.phong(N, N, (np.sin(a), 0.0, np.cos(a)), 1))
    assert abs(got - 0.8) < 1e-9, f"got {got}"
with check("no highlight when the light is behind the surface"):
    got = float(specular.phong(N, (0.0, 0.0, -1.0), (0.0, 0.0, -1.0), 10))
    assert got == 0.0, f"got {got}; the specular term needs n·l > 0"
with check("half_vector: opposite l and v give zero, equal ones give themselves"):
    zero = np.asarray(specular.half_vector((0.0, 0.0, 1.0), (0.0, 0.0, -1.0)))
    same = np.asarray(specular.half_vector((0.0, 1.0, 0.0), (0.0, 1.0, 0.0)))
    assert np.array_equal(zero, [0, 0, 0]) and np.allclose(same, [0, 1, 0]), f"{zero}, {same}"
with check("blinn_phong is 1 when l = v = n"):
    got = float(specular.blinn_phong(N, N, N, 50))
    assert abs(got - 1) < 1e-9, f"got {got}"
with check("shade: only ambient light when the light is behind"):
    got = np.asarray(specular.shade(N, (0.0, 0.0, -1.0), N, albedo=(0.5, 0.5, 0.5),
                                    ambient=0.2))
    assert np.allclose(got, [0.1, 0.1, 0.1]), f"got {got}; ambient * albedo = 0.1"
check.done()
