"""How fast does lightlab render, and what does speed cost in accuracy?

Run from the repository root::

    .venv/bin/python benchmarks/render.py [--quick] [--repeats N]

Part 1, speed. The standard scene: a unit icosphere (trimesh, subdivisions 5 and 6: 20 480 and
81 920 triangles), camera at distance 3 with a 60 degree vertical field of view, one
directional light, Blinn-Phong with shininess 32, 512^2 and 1024^2 pixels, sRGB8 out. For each
rasterizer plugged into the course renderer (``solutions.pipeline`` with ``rasterizer=``):

- ``naive``: the obvious per-triangle NumPy loop (below), a loop in Python over the triangles;
- ``reference``: the course's vectorised NumPy rasterizer (``solutions.pipeline.rasterize``);
- ``numba``: the compiled kernel (``autograder.render.compiled``);

and the fused fast path ``compiled.render(scene, srgb8=True)`` (rasterizer, resolve,
interpolation, shading and the sRGB8 encode all compiled; no full-frame G-buffer), whose
total is printed alone, with a check that its sRGB8 image is the reference path's (how many
pixels differ and by how many codes at most). It prints the median milliseconds per frame
and their split: raster (inside the rasterizer),
resolve (the rest of ``gbuffer``: transform, clipping, projection, perspective-correct
interpolation, G-buffer fill), shade (``shade_gbuffer``) and encode (``color.encode_srgb8``).
Next to them, Mesa llvmpipe through moderngl/EGL (``autograder.render.opengl``: draw, GLSL shading
and sRGB encode, 8-bit readback) where EGL is available, and each row's ratio to llvmpipe. The numba
kernel's compile time is reported apart (a cold compile and a cache load, each in a fresh process).

Part 2, speed against accuracy. Per-pixel, Gouraud and fused (per-pixel, compiled) shading with
1, 4 and 16 samples per pixel on the subdivision-5 sphere: milliseconds and the CIE ΔE2000
(colour-science) mean and 99th percentile against an analytic reference, a ray-cast *exact*
sphere with its exact normals, 16 samples per pixel on the renderer's own sample grid, shaded
with the same ``specular.shade``, box-filtered in linear light and encoded the same way. The
statistics run over the pixels the reference sphere touches, dilated by one pixel (so aliasing
on the outline counts).

Timings are medians of several runs in one process; the machine may be shared, so they are
noisy, and the load average is printed before and after. This is a measurement script, never
a test.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from autograder.render import compiled  # noqa: E402
from autograder.render import opengl as glref  # noqa: E402
from autograder.render import scene as S  # noqa: E402
from solutions import color, pipeline, specular  # noqa: E402

#: The standard scene's material and light.
ALBEDO = (0.8, 0.3, 0.2)
SHININESS = 32.0
LIGHT_DIRECTION = (-1.0, -1.0, -1.0)
DISTANCE = 3.0
FOV_Y_DEG = 60.0


def standard_scene(subdivisions: int, size: int) -> S.Scene:
    """The benchmark's scene: a unit icosphere seen from distance 3, one directional light."""
    camera = S.Camera(eye=(0.0, 0.0, DISTANCE), target=(0.0, 0.0, 0.0), fov_y_deg=FOV_Y_DEG,
                      width=size, height=size)
    material = S.Material(albedo=ALBEDO, ambient=0.0, ks=1.0, shininess=SHININESS, model="blinn")
    return S.Scene(camera, (S.icosphere(subdivisions, material=material),),
                   (S.DirectionalLight(direction=LIGHT_DIRECTION),))


# --------------------------------------------------------------------------- the naive baseline


def naive_rasterize(xy, depth, faces, width, height):
    """The obvious rasterizer: a Python loop over triangles, NumPy over each bounding box.

    Same return convention as the course's ``rasterize`` (edge functions at pixel centres,
    both windings, nearest wins); centres on an edge count as inside for every triangle (no
    fill rule: this is the baseline a student writes first).
    """
    xy = np.asarray(xy, dtype=np.float64)
    depth = np.asarray(depth, dtype=np.float64)
    face_id = np.full((height, width), -1, dtype=np.int64)
    bary = np.zeros((height, width, 3))
    zbuf = np.full((height, width), np.inf)
    for f, (i0, i1, i2) in enumerate(np.asarray(faces)):
        a, b, c = xy[i0], xy[i1], xy[i2]
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if area == 0 or not np.isfinite(area):
            continue
        lo = np.minimum(np.minimum(a, b), c)
        hi = np.maximum(np.maximum(a, b), c)
        j0, j1 = max(math.ceil(lo[0] - 0.5), 0), min(math.floor(hi[0] - 0.5), width - 1)
        r0, r1 = max(math.ceil(lo[1] - 0.5), 0), min(math.floor(hi[1] - 0.5), height - 1)
        if j0 > j1 or r0 > r1:
            continue
        px, py = np.meshgrid(np.arange(j0, j1 + 1) + 0.5, np.arange(r0, r1 + 1) + 0.5)
        w0 = ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0])) / area
        w1 = ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])) / area
        w2 = 1.0 - w0 - w1
        inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
        z = w0 * depth[i0] + w1 * depth[i1] + w2 * depth[i2]
        tile = zbuf[r0:r1 + 1, j0:j1 + 1]
        win = inside & (z < tile)
        tile[win] = z[win]
        face_id[r0:r1 + 1, j0:j1 + 1][win] = f
        bary[r0:r1 + 1, j0:j1 + 1][win] = np.stack([w0, w1, w2], axis=-1)[win]
    return face_id, bary, zbuf


# --------------------------------------------------------------------------- timing


class _TimedRasterizer:
    """Wraps a rasterizer and accumulates the seconds spent inside it."""

    def __init__(self, rasterize):
        self.rasterize = rasterize
        self.seconds = 0.0

    def __call__(self, *args):
        start = time.perf_counter()
        out = self.rasterize(*args)
        self.seconds += time.perf_counter() - start
        return out


def time_lightlab(scene, rasterize, repeats):
    """Median ms of (raster, resolve, shade, encode, total) over ``repeats`` frames."""
    rows = []
    for _ in range(repeats):
        timed = _TimedRasterizer(rasterize)
        t0 = time.perf_counter()
        planned = pipeline.plan(scene)
        gb = pipeline.gbuffer(scene, rasterizer=timed, buffers=planned.buffers)
        t1 = time.perf_counter()
        image = pipeline.shade_gbuffer(scene, gb, planned)
        t2 = time.perf_counter()
        color.encode_srgb8(image)
        t3 = time.perf_counter()
        raster = timed.seconds
        rows.append((raster, t1 - t0 - raster, t2 - t1, t3 - t2, t3 - t0))
        del gb, image
    return [1e3 * statistics.median(column) for column in zip(*rows, strict=True)]


def time_fused(scene, repeats):
    """Median ms per frame of ``compiled.render(scene, srgb8=True)``, and the image."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        image = compiled.render(scene, srgb8=True)
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times), image


def time_gl(scene, repeats):
    """Median ms per frame of llvmpipe: draw + GLSL shading + 8-bit readback (the scene's
    buffers uploaded once, outside the timing, as a real-time renderer keeps them)."""
    with glref.GLRenderer(scene) as renderer:
        renderer.draw(srgb8=True)
        renderer.read_srgb8()  # first frame: shader compilation, allocation
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            renderer.draw(srgb8=True)
            renderer.read_srgb8()
            times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


CONFIGS = [(5, 512), (5, 1024), (6, 512), (6, 1024)]


def gl_single_thread_times(repeats):
    """{(subdivisions, size): ms} of llvmpipe restricted to one thread (LP_NUM_THREADS=1),
    measured in a fresh process (Mesa reads the variable when the context is made)."""
    env = {**os.environ, "LP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--gl-only",
                           "--repeats", str(repeats)], env=env, capture_output=True, text=True,
                          cwd=ROOT, check=False)
    times = {}
    for line in done.stdout.splitlines():
        sub, size, ms = line.split()
        times[int(sub), int(size)] = float(ms)
    return times


def numba_compile_times():
    """(cold compile s, cache load s) of the kernel, each measured in a fresh process."""
    if compiled.BACKEND != "numba":
        return None
    code = "from autograder.render import compiled; print(compiled.warmup())"
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(ROOT)}
        out = []
        for _ in range(2):  # first: empty cache (compile); second: load what the first wrote
            done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                  text=True, check=True, cwd=ROOT)
            out.append(float(done.stdout.strip().splitlines()[-1]))
    return tuple(out)


# --------------------------------------------------------------------------- accuracy


def analytic_sphere(scene, k=4):
    """Linear image of the exact unit sphere, ray cast on a k x k sample grid per pixel."""
    cam = scene.camera
    width, height = cam.width, cam.height
    eye = np.asarray(cam.eye, dtype=np.float64)
    forward = np.asarray(cam.target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(cam.up, dtype=np.float64))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_half = math.tan(math.radians(cam.fov_y_deg) / 2)
    # Sample positions in pixels: j + (s + 0.5) / k, as the renderer's k-times-larger grid.
    xs = (np.arange(width * k) + 0.5) / k
    ys = (np.arange(height * k) + 0.5) / k
    px, py = np.meshgrid(xs, ys)
    ndc_x = 2 * px / width - 1
    ndc_y = 1 - 2 * py / height
    d = (ndc_x[..., None] * tan_half * cam.width / cam.height * right
         + ndc_y[..., None] * tan_half * up + forward)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    # |eye + t d| = 1: t^2 + 2 (eye.d) t + |eye|^2 - 1 = 0
    b = d @ eye
    disc = b * b - (eye @ eye - 1.0)
    hit = disc >= 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    points = eye + t[..., None] * d
    normals = points  # unit sphere at the origin
    material = scene.objects[0].material
    light = scene.lights[0]
    l = -np.asarray(light.direction, dtype=np.float64)
    l = np.broadcast_to(l / np.linalg.norm(l), points.shape)
    v = eye - points
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    shaded = specular.shade(normals[hit], l[hit], v[hit], albedo=material.albedo,
                            light_color=np.asarray(light.color) * light.intensity,
                            ambient=material.ambient, ks=material.ks,
                            shininess=material.shininess, model=material.model)
    image = np.zeros(points.shape)
    image[:] = np.asarray(scene.background, dtype=np.float64)
    image[hit] = shaded
    coverage = hit.reshape(height, k, width, k).any(axis=(1, 3))
    box = image.reshape(height, k, width, k, 3).mean(axis=(1, 3))  # linear-light box filter
    return box, coverage


def delta_e_stats(srgb8, reference8, region):
    import colour

    def lab(c8):
        return colour.XYZ_to_Lab(colour.sRGB_to_XYZ(c8.astype(np.float64) / 255.0))

    delta = colour.delta_E(lab(srgb8[region]), lab(reference8[region]), method="CIE 2000")
    return float(delta.mean()), float(np.percentile(delta, 99))


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="fewer repeats, the naive loop run once, accuracy at 256^2")
    parser.add_argument("--repeats", type=int, default=None, help="frames per configuration")
    parser.add_argument("--gl-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    if args.gl_only:  # the child process of gl_single_thread_times
        for subdivisions, size in CONFIGS:
            print(subdivisions, size, time_gl(standard_scene(subdivisions, size), repeats))
        return 0
    naive_repeats = 1 if args.quick else 3

    gl_ok, gl_reason = glref.gl_available()
    print(f"lightlab render benchmark  (numpy {np.__version__}, rasterizer backend "
          f"{compiled.BACKEND}, {os.cpu_count()} cpus, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    print(f"OpenGL: {gl_reason if gl_ok else 'unavailable: ' + gl_reason}")
    print(f"medians of {repeats} frames ({naive_repeats} for the naive loop); shared machine: "
          "numbers are noisy\n")

    compile_times = numba_compile_times()
    compiled.warmup()
    if compile_times:
        print(f"numba kernel: cold compile {compile_times[0]:.2f} s, cache load "
              f"{compile_times[1]:.2f} s (fresh processes; not in the frame times)\n")

    gl_one = gl_single_thread_times(repeats) if gl_ok else {}
    header = (f"{'mesh':>10} {'size':>5} {'renderer':>22} {'raster':>8} {'resolve':>8} "
              f"{'shade':>8} {'encode':>8} {'total ms':>9} {'x llvmpipe':>10} {'x 1 thread':>10}")
    print(header)
    print("-" * len(header))
    fused_checks = []
    for subdivisions, size in CONFIGS:
        scene = standard_scene(subdivisions, size)
        mesh = f"ico{subdivisions} {len(scene.objects[0].faces)}"
        gl_ms = time_gl(scene, repeats) if gl_ok else None
        one = gl_one.get((subdivisions, size))

        def ratios(total, gl_ms=gl_ms, one=one):
            return "".join(f"{total / ms:10.1f}" if ms else f"{'-':>10}" for ms in (gl_ms, one))

        rows = [("lightlab + naive loop", naive_rasterize, naive_repeats),
                ("lightlab + reference", pipeline.rasterize, repeats),
                ("lightlab + numba", compiled.rasterize, repeats)]
        for name, rasterize, n in rows:
            raster, resolve, shade, encode, total = time_lightlab(scene, rasterize, n)
            print(f"{mesh:>10} {size:>5} {name:>22} {raster:8.1f} {resolve:8.1f} {shade:8.1f} "
                  f"{encode:8.1f} {total:9.1f}{ratios(total)}")
        fused_ms, fused8 = time_fused(scene, max(repeats, 5))
        print(f"{mesh:>10} {size:>5} {'fused (numba)':>22} {'':>8} {'':>8} {'':>8} {'':>8} "
              f"{fused_ms:9.1f}{ratios(fused_ms)}")
        reference8 = color.encode_srgb8(pipeline.render(scene, rasterizer=compiled.rasterize))
        off = np.abs(fused8.astype(np.int64) - reference8)
        fused_checks.append(f"ico{subdivisions} {size}^2: {int(np.any(off, axis=-1).sum())} "
                            f"pixels differ, by at most {int(off.max())} codes")
        for name, ms in (("llvmpipe (moderngl)", gl_ms), ("llvmpipe, 1 thread", one)):
            if ms:
                print(f"{mesh:>10} {size:>5} {name:>22} {'':>8} {'':>8} {'':>8} {'':>8} "
                      f"{ms:9.1f}{ratios(ms)}")
    print("\nfused sRGB8 against the reference path's: " + "; ".join(fused_checks) + "\n")

    size = 256 if args.quick else 512
    scene = standard_scene(5, size)
    reference, coverage = analytic_sphere(scene, k=4)
    reference8 = color.encode_srgb8(reference)
    from scipy import ndimage

    region = ndimage.binary_dilation(coverage, iterations=1)
    print(f"speed / accuracy: ico5 at {size}^2, numba rasterizer; ΔE2000 against a ray-cast "
          f"exact sphere (16 spp), over {int(region.sum())} pixels (sphere + 1 px)")
    header = f"{'shading':>8} {'spp':>4} {'ms':>9} {'ΔE mean':>8} {'ΔE p99':>8}"
    print(header)
    print("-" * len(header))
    for shading in ("pixel", "gouraud", "fused"):
        for samples in (1, 4, 16):
            n = max(1, repeats // (2 if samples == 16 else 1))
            times = []
            for _ in range(n):
                start = time.perf_counter()
                if shading == "fused":  # per pixel, compiled.render
                    out = compiled.render(scene, samples=samples, srgb8=True)
                else:
                    image = pipeline.render(scene, samples=samples, shading=shading,
                                            rasterizer=compiled.rasterize)
                    out = color.encode_srgb8(image)
                times.append(time.perf_counter() - start)
            mean, p99 = delta_e_stats(out, reference8, region)
            print(f"{shading:>8} {samples:>4} {1e3 * statistics.median(times):9.1f} "
                  f"{mean:8.3f} {p99:8.3f}")
    print(f"\nload average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
