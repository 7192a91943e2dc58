"""Checks of 7.6 (the render pipeline): matrices, pixel conventions, near-plane clipping, the
rasterizer's coverage and depth test, perspective-correct weights, and an end-to-end image made
by chaining the student's own functions (the grader shades the student's buffers with the
reference)."""

from __future__ import annotations

import numpy as np

from autograder.checks.base import (
    Case,
    Fail,
    More,
    Outcome,
    Plan,
    cases_plan,
    check,
    close_case,
    expect_array,
    fmt,
    rng_for,
    value,
)
from autograder.judging import budgets, compare, tolerances
from autograder.sandbox import Call
from solutions import color as cref
from solutions import diffuse as dref
from solutions import pipeline as ref
from solutions import specular as sref

S = "pipeline"

#: the reference snaps to 1/256 pixel (``pipeline._snap``); inputs sent to the student's
#: rasterize are already on that grid, so implementations that snap and ones that do not see
#: exactly the same geometry
_snap = ref._snap


@check(S, "look_at", "look_at: world-to-camera matrix (camera looks down -z, y up)",
       public=True)
def _look_at():
    rng = rng_for("pipeline.look_at")
    cams = [((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
            ((3.0, 2.0, 4.0), (0.0, 0.5, 0.0), (0.0, 1.0, 0.0)),
            ((-2.0, 1.0, -3.0), (1.0, 0.0, 2.0), (0.3, 1.0, 0.2)),
            (tuple(rng.uniform(-5, 5, 3)), tuple(rng.uniform(-1, 1, 3)), (0.0, 1.0, 0.0))]
    return cases_plan([
        close_case(f"look_at(eye={np.round(e, 3).tolist()}, target={np.round(t, 3).tolist()}, "
                   f"up={list(u)})", Call("look_at", (e, t, u)), ref.look_at(e, t, u),
                   rtol=0.0, atol=tolerances.MATRIX_ATOL, principal=k == len(cams) - 1)
        for k, (e, t, u) in enumerate(cams)])


@check(S, "perspective", "perspective: OpenGL projection (NDC z in [-1, 1])")
def _perspective():
    params = [(60.0, 1.0, 0.1, 100.0), (45.0, 16 / 9, 0.5, 20.0), (90.0, 0.75, 1.0, 10.0)]
    return cases_plan([
        close_case(f"perspective{tuple(round(x, 4) for x in p)}", Call("perspective", p),
                   ref.perspective(*p), rtol=0.0, atol=tolerances.MATRIX_ATOL, principal=k == 0)
        for k, p in enumerate(params)])


def _project_judge(label, expected_xy, width, height):
    def judge(res):
        got = value(res, 0, label)
        try:
            expect_array(got, expected_xy, rtol=0.0, atol=tolerances.PIXEL_ATOL, what=label)
        except Fail as exc:
            if got.shape == expected_xy.shape and np.all(np.isfinite(got)):
                g = got.astype(np.float64)
                hint = ""
                flipped = expected_xy.copy()
                flipped[:, 1] = height - flipped[:, 1]
                if np.allclose(g, flipped, atol=1e-4):
                    hint = " (y is not flipped: image rows count downwards)"
                elif np.allclose(np.abs(g - expected_xy), 0.5, atol=1e-4) or \
                        np.allclose(g, (expected_xy - 0.5) * [width / (width - 1),
                                                              height / (height - 1)], atol=1e-3):
                    hint = (" (off by half a pixel: pixel (i, j) is centred at (j + 0.5, i + 0.5),"
                            " the image spans 0..width)")
                raise Fail(f"{exc}{hint}") from None
            raise
    return Case(label, None, expected_xy, judge=judge)


@check(S, "project", "project: pixel coordinates (y down, centres at +0.5), depth in [0, 1], w",
       public=True)
def _project():
    rng = rng_for("pipeline.project")
    width, height = 96, 64
    eye, target = np.array([1.0, 2.0, 6.0]), np.array([0.0, 0.5, 0.0])
    mvp = ref.perspective(50.0, width / height, 0.5, 30.0) @ ref.look_at(eye, target, (0, 1, 0))
    pts = rng.uniform(-1.5, 1.5, size=(30, 3)) + target
    verts = np.concatenate([target[None], target[None] + [0.0, 1.0, 0.0], pts])
    xy, depth, w = ref.project(verts, mvp, width, height)
    call = Call("project", (verts, mvp, width, height))
    xy_case = _project_judge("project: pixel coordinates xy", xy, width, height)
    cases = [
        Case(xy_case.label, call, xy_case.expected, judge=xy_case.judge, principal=True),
        close_case("project: the target lands on the image centre (48, 32)",
                   Call("project", (target[None], mvp, width, height)), np.array([[48.0, 32.0]]),
                   rtol=0.0, atol=tolerances.PIXEL_ATOL),
        close_case("project: depth", call, depth, index=1, rtol=0.0, atol=tolerances.PIXEL_ATOL),
        close_case("project: clip-space w", call, w, index=2, rtol=0.0, atol=tolerances.PIXEL_ATOL),
    ]
    return cases_plan(cases)


@check(S, "edge_function", "edge_function: the 2-D cross product, sign and broadcasting")
def _edge_function():
    rng = rng_for("pipeline.edge_function")
    a, b, p = (rng.uniform(-10, 10, size=(4, 5, 2)) for _ in range(3))
    return cases_plan([
        close_case("edge_function((0,0), (1,0), (0,1))",
                   Call("edge_function", ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))), np.array(1.0)),
        close_case("edge_function((0,0), (0,1), (1,0))",
                   Call("edge_function", ((0.0, 0.0), (0.0, 1.0), (1.0, 0.0))), np.array(-1.0)),
        close_case("edge_function on (4, 5, 2)", Call("edge_function", (a, b, p)),
                   ref.edge_function(a, b, p), principal=True, atol=tolerances.EDGE_ATOL),
        close_case("edge_function with one edge and many points",
                   Call("edge_function", (a[0, 0], b[0, 0], p)),
                   ref.edge_function(a[0, 0], b[0, 0], p), atol=tolerances.EDGE_ATOL),
    ])


# ---- clip_near ----


def _clip_inputs(rng):
    """Clip-space triangles made by a real projection (near 0.5): vertices in front of the near
    plane (camera z in [-6, -1]), and behind it, between the camera and the near plane (w > 0
    but z < -w: the plane a wrong ``w = 0`` clipper misses) or behind the camera (w < 0)."""
    proj = ref.perspective(60.0, 1.0, 0.5, 20.0)

    def pts(k, front):
        z = rng.uniform(-6.0, -1.0, k) if front else rng.uniform(-0.45, 1.5, k)
        return np.column_stack([rng.uniform(-2, 2, k), rng.uniform(-2, 2, k), z, np.ones(k)])

    def tri(n_front, first_front_at=0):
        flags = np.zeros(3, bool)
        flags[[(first_front_at + i) % 3 for i in range(n_front)]] = True
        cam = np.concatenate([pts(1, f) for f in flags])
        if n_front in (1, 2):  # keep the cut clear of the vertices behind (no slivers)
            cam[~flags, 2] = rng.uniform(-0.2, 1.5, int((~flags).sum()))
        return cam @ proj.T

    groups = {
        "all in front": np.stack([tri(3) for _ in range(3)]),
        "all behind": np.stack([tri(0) for _ in range(2)]),
        "one vertex behind": np.stack([tri(2, k) for k in range(3)]),
        "two vertices behind": np.stack([tri(1, k) for k in range(3)]),
    }
    mixed = np.concatenate([g[:2] for g in groups.values()])
    mixed[1::2] = mixed[1::2][:, [0, 2, 1]]  # the other winding
    groups["a mix of all four kinds, both windings"] = mixed[rng.permutation(len(mixed))]
    return groups


#: One plane cuts a triangle into at most two pieces (a quad split in two).
MAX_CLIP_PIECES = 2


def clip_reply_bytes(n_src: int) -> int:
    """The largest reply a correct clip_near of ``n_src`` triangles sends: at most two
    (3, 4) triangles, one source index and one (3, 3) weight block per triangle, as 8-byte
    numbers (twice that, for a student's own dtype choices and the .npy headers, plus 4 KiB)."""
    per_piece = (3 * 4 + 1 + 3 * 3) * 8
    return 2 * MAX_CLIP_PIECES * n_src * per_piece + 4096


def _strictly_inside(uv: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Which points ``q`` (N×2) lie strictly inside the counter-clockwise triangle ``uv``."""
    inside = np.ones(len(q), bool)
    for i in range(3):
        p0, p1 = uv[i], uv[(i + 1) % 3]
        inside &= ((p1[0] - p0[0]) * (q[:, 1] - p0[1]) - (p1[1] - p0[1]) * (q[:, 0] - p0[0])) > 0
    return inside


def _clip_judge(label, src_tris, rng):
    """Judge clip_near's pieces by what they cover, not by their order or split: per source
    triangle, random interior points (in its barycentric plane) must be covered exactly once
    where they are in front of the near plane and never behind it."""
    src_tris = np.asarray(src_tris, np.float64)
    n_src = len(src_tris)
    samples = rng.dirichlet(np.ones(3), size=(n_src, 96))  # barycentric points per source
    d_src = src_tris[..., 2] + src_tris[..., 3]  # (F, 3) signed distance to the near plane
    d_samples = np.einsum("fsk,fk->fs", samples, d_src)
    scale = np.abs(d_src).max(axis=1, keepdims=True)
    # points within rounding distance of the cut are left out (either answer is right there)
    front = d_samples > 1e-6 * scale
    back = d_samples < -1e-6 * scale

    def judge(res):
        tris = value(res, 0, label).astype(np.float64)
        source = value(res, 1, label)
        weights = value(res, 2, label)
        if tris.ndim != 3 or tris.shape[1:] != (3, 4):
            raise Fail(f"{label}: triangles should have shape (M, 3, 4), got {tris.shape}")
        m = len(tris)
        if m > MAX_CLIP_PIECES * n_src:  # before any per-piece work: the grader's time is bounded
            raise Fail(f"{label}: {m} triangles back from {n_src}; clipping against one plane "
                       f"gives at most {MAX_CLIP_PIECES} pieces per triangle")
        if source.shape != (m,) or source.dtype.kind not in "iu":
            raise Fail(f"{label}: source should be {m} integers (one per triangle), got "
                       f"{source.dtype} {source.shape}")
        if weights.shape != (m, 3, 3):
            raise Fail(f"{label}: weights should have shape ({m}, 3, 3), got {weights.shape}")
        if not (np.all(np.isfinite(tris)) and np.all(np.isfinite(weights.astype(float)))):
            raise Fail(f"{label}: NaN or inf in the clipped triangles or weights")
        source = source.astype(np.int64)
        if m and (source.min() < 0 or source.max() >= n_src):
            raise Fail(f"{label}: source indices should be in 0..{n_src - 1}, got "
                       f"{source.min()}..{source.max()}")
        d = tris[..., 2] + tris[..., 3]
        if m and (d.min() < -tolerances.CLIP_PLANE_ATOL or tris[..., 3].min() <= 0):
            k = np.unravel_index(np.argmin(np.minimum(d, tris[..., 3])), d.shape)
            hint = ("at or behind the camera (w <= 0)" if tris[k][3] <= 0 else
                    "between the camera and the near plane")
            raise Fail(f"{label}: triangle {k[0]} has a vertex {hint}: z + w = {fmt(d[k])}, "
                       f"w = {fmt(tris[k][3])}; clip against the near plane z = -w (not w = 0): "
                       f"everything kept must satisfy z + w >= 0")
        weights = weights.astype(np.float64)
        rebuilt = np.einsum("mkj,mjc->mkc", weights, src_tris[source]) if m else tris
        if m and (not np.allclose(weights.sum(-1), 1.0, atol=tolerances.CLIP_VERTEX_ATOL)
                  or not np.allclose(rebuilt, tris, rtol=0, atol=tolerances.CLIP_VERTEX_ATOL
                                     * max(1.0, float(np.abs(tris).max())))):
            raise Fail(f"{label}: weights @ clip_vertices[source] should rebuild every "
                       f"clipped vertex (rows summing to 1)")
        # each piece's vertices in its source's barycentric coordinates, from the vertices
        # themselves: solve b @ S = p with sum(b) = 1 (least squares, 5 equations)
        count = np.zeros((n_src, samples.shape[1]), int)
        for k in range(m):
            f = source[k]
            a = np.vstack([src_tris[f].T, np.ones(3)])  # (5, 3)
            rhs = np.vstack([tris[k].T, np.ones(3)])     # (5, 3): one column per vertex
            b, *_ = np.linalg.lstsq(a, rhs, rcond=None)
            if not np.allclose(a @ b, rhs, rtol=0, atol=tolerances.CLIP_VERTEX_ATOL
                               * max(1.0, float(np.abs(src_tris[f]).max()))):
                raise Fail(f"{label}: triangle {k} does not lie in the plane of its source "
                           f"triangle {f}")
            uv = b.T[:, 1:]  # (3, 2): the piece in the (b1, b2) plane of its source
            area = ((uv[1, 0] - uv[0, 0]) * (uv[2, 1] - uv[0, 1])
                    - (uv[2, 0] - uv[0, 0]) * (uv[1, 1] - uv[0, 1]))
            if not area > 1e-12:  # the source itself has +1 here
                raise Fail(f"{label}: triangle {k} has the opposite winding of its source "
                           f"triangle {f} (or no area); pieces must keep the source's winding")
            count[f] += _strictly_inside(uv, samples[f][:, 1:])
        if (count[back] > 0).any():
            f = int(np.argwhere(count * back > 0)[0][0])
            raise Fail(f"{label}: the pieces of triangle {f} cover part of it that lies behind "
                       f"the near plane")
        if (count[front] != 1).any():
            f, _ = np.argwhere((count != 1) & front)[0]
            how = "twice" if count[f][front[f]].max() > 1 else "not at all"
            raise Fail(f"{label}: part of triangle {int(f)} in front of the near plane is "
                       f"covered {how} by its pieces (the part with z >= -w must be kept "
                       f"exactly once)")

    return judge


def clip_conditions(src_tris) -> dict[str, np.ndarray]:
    """Named conditions on clip_near's input, one value per source triangle (the elements
    :func:`_clip_wrong` judges), in the words a student reads."""
    t = np.asarray(src_tris, np.float64)
    w, d = t[..., 3], t[..., 2] + t[..., 3]
    return {"where w < 0": (w < 0).any(axis=1),
            "where a vertex lies between the eye and the near plane":
                ((w > 0) & (d < 0)).any(axis=1),
            "where a triangle crosses the near plane": (d < 0).any(axis=1) & (d >= 0).any(axis=1),
            "where a triangle lies wholly behind the near plane": (d < 0).all(axis=1)}


def _clip_wrong(src_tris, rng_state):
    """``elements(result)``: which source triangles clip_near's pieces get wrong (a piece
    behind the near plane, off its source's plane or wound the other way, or a part in front
    not covered exactly once, or a part behind covered), judged on the same sample points as
    :func:`_clip_judge` (``rng_state``: its generator's state); None where the result cannot
    be read as pieces."""
    src_tris = np.asarray(src_tris, np.float64)
    n_src = len(src_tris)
    rng = np.random.default_rng()
    rng.bit_generator.state = rng_state
    samples = rng.dirichlet(np.ones(3), size=(n_src, 96))
    d_src = src_tris[..., 2] + src_tris[..., 3]
    d_samples = np.einsum("fsk,fk->fs", samples, d_src)
    scale = np.abs(d_src).max(axis=1, keepdims=True)
    front, back = d_samples > 1e-6 * scale, d_samples < -1e-6 * scale

    def elements(res):
        try:
            tris = value(res, 0).astype(np.float64)
            source = value(res, 1)
        except Fail:
            return None
        m = len(tris)
        if tris.ndim != 3 or tris.shape[1:] != (3, 4) or m > MAX_CLIP_PIECES * n_src or \
                source.shape != (m,) or source.dtype.kind not in "iu" or \
                not np.all(np.isfinite(tris)):
            return None
        source = source.astype(np.int64)
        if m and (source.min() < 0 or source.max() >= n_src):
            return None
        wrong = np.zeros(n_src, bool)
        count = np.zeros((n_src, samples.shape[1]), int)
        for k in range(m):
            f = source[k]
            if (tris[k, :, 2] + tris[k, :, 3]).min() < -tolerances.CLIP_PLANE_ATOL or \
                    tris[k, :, 3].min() <= 0:
                wrong[f] = True
            a = np.vstack([src_tris[f].T, np.ones(3)])
            rhs = np.vstack([tris[k].T, np.ones(3)])
            b, *_ = np.linalg.lstsq(a, rhs, rcond=None)
            uv = b.T[:, 1:]
            area = ((uv[1, 0] - uv[0, 0]) * (uv[2, 1] - uv[0, 1])
                    - (uv[2, 0] - uv[0, 0]) * (uv[1, 1] - uv[0, 1]))
            if not np.allclose(a @ b, rhs, rtol=0, atol=tolerances.CLIP_VERTEX_ATOL
                               * max(1.0, float(np.abs(src_tris[f]).max()))) or \
                    not area > 1e-12:
                wrong[f] = True
                continue
            count[f] += _strictly_inside(uv, samples[f][:, 1:])
        wrong |= ((count > 0) & back).any(axis=1) | ((count != 1) & front).any(axis=1)
        return wrong

    return elements


@check(S, "clip_near", "clip_near: keep, drop, cut to one or split in two against z = -w")
def _clip_near():
    rng = rng_for("pipeline.clip_near")
    cases = []
    for what, tris in _clip_inputs(rng).items():
        label = f"clip_near of triangles {what}"
        call = Call("clip_near", (tris,), max_reply_bytes=clip_reply_bytes(len(tris)))
        state = rng.bit_generator.state  # the judge's sample points, for elements() too
        cases.append(Case(label, call, judge=_clip_judge(label, tris, rng),
                          principal=what.startswith("a mix"),
                          conditions=clip_conditions(tris), elements=_clip_wrong(tris, state)))
    return cases_plan(cases)


# ---- rasterize ----


def _lattice_mesh(rng):
    """A 4 x 4 grid of 3-pixel cells whose every edge runs through pixel centres; windings mixed."""
    coords = 0.5 + 3.0 * np.arange(5)
    gx, gy = np.meshgrid(coords, coords)
    xy = np.stack([gx.ravel(), gy.ravel()], axis=-1)
    faces = []
    for r in range(4):
        for c in range(4):
            i00, i01, i10, i11 = r * 5 + c, r * 5 + c + 1, (r + 1) * 5 + c, (r + 1) * 5 + c + 1
            if (r + c) % 2:
                faces += [(i00, i01, i11), (i00, i11, i10)]
            else:
                faces += [(i00, i01, i10), (i01, i11, i10)]
    faces = np.array(faces, dtype=np.int64)
    flip = rng.random(len(faces)) < 0.5
    faces[flip] = faces[flip][:, [0, 2, 1]]
    return xy, faces


#: the rasterizer checks run in their own worker with the larger per-call budget of
#: budgets.RASTER_CALL_TIMEOUT_S (a correct loop rasterizer without a bounding box is slow)
RASTER = dict(worker="raster", call_timeout_s=budgets.RASTER_CALL_TIMEOUT_S)


@check(S, "rasterize_coverage",
       "rasterize: shared edges through pixel centres: no cracks, no pixel drawn twice, top-left",
       **RASTER)
def _rasterize_coverage():
    rng = rng_for("pipeline.rasterize_coverage")
    size = 16
    xy, faces = _lattice_mesh(rng)
    depth = np.full(len(xy), 0.5)
    calls = [Call("rasterize", (xy, depth, faces[k:k + 1], size, size)) for k in range(len(faces))]
    calls.append(Call("rasterize", (xy, depth, faces, size, size)))
    ref_count = sum((ref.rasterize(xy, depth, faces[k:k + 1], size, size)[0] >= 0).astype(int)
                    for k in range(len(faces)))
    centres = np.arange(size) + 0.5
    inside = ((centres[:, None] > 0.5) & (centres[:, None] < 12.5)
              & (centres[None, :] > 0.5) & (centres[None, :] < 12.5))
    # pixel centres off the lattice's closed square are background whatever the edge rule
    beyond = (centres[:, None] > 12.5) | (centres[None, :] > 12.5)

    def evaluate(results):
        names = ["no pixel drawn twice", "no cracks inside the mesh",
                 "pixels on the mesh's outline follow the top-left rule",
                 "the whole mesh at once draws the same pixels"]
        try:
            count = np.zeros((size, size), int)
            owner = np.full((size, size), -1)
            for k, res in enumerate(results[:-1]):
                fid = value(res, 0, f"rasterize of triangle {k}")
                if fid.shape != (size, size):
                    raise Fail(f"rasterize: face_id should have shape ({size}, {size}), got "
                               f"{fid.shape}")
                cov = fid >= 0
                count += cov
                owner[cov] = k
            whole = value(results[-1], 0, "rasterize of the whole mesh")
            if whole.shape != (size, size):
                raise Fail(f"rasterize: face_id should have shape ({size}, {size}), got "
                           f"{whole.shape}")
        except Fail as exc:
            return Outcome(0.0, str(exc))
        # the principal property: the whole mesh covers its inside and nothing beyond it; the
        # edge properties below earn points only on top of it
        if not ((whole[inside] >= 0).all() and (whole[beyond] < 0).all()):
            return Outcome(0.0, f"rasterize of the whole mesh: {int((whole[inside] < 0).sum())} "
                                f"pixel centres inside the mesh are not covered and "
                                f"{int((whole[beyond] >= 0).sum())} outside it are, so the edge "
                                f"rules earn nothing")
        fails = []
        if (count > 1).any():
            fails.append(f"{names[0]}: {int((count > 1).sum())} pixel centres on shared edges "
                         f"are covered by two triangles (edges must not be inclusive on both "
                         f"sides)")
        if (count[inside] == 0).any():
            fails.append(f"{names[1]}: {int((count[inside] == 0).sum())} pixel centres on "
                         f"shared edges are covered by no triangle")
        if not np.array_equal(count[~inside], ref_count[~inside]):
            fails.append(f"{names[2]}: {int((count[~inside] != ref_count[~inside]).sum())} "
                         f"outline pixels differ from the top-left rule")
        single = count == 1
        if not (np.array_equal(whole >= 0, count >= 1)
                and np.array_equal(whole[single], owner[single])):
            fails.append(f"{names[3]}: the mesh drawn at once differs from its triangles drawn "
                         f"one by one")
        frac = (len(names) - len(fails)) / len(names)
        return Outcome(frac, "all 4 coverage properties hold" if not fails else "; ".join(fails))

    return Plan(tuple(calls), evaluate)


def raster_conditions(xy, depth, faces, width, height) -> dict[str, np.ndarray]:
    """Named conditions on a rasterize call's inputs, one value per pixel (its centre), in the
    words a student reads: where two triangles' depths are equal (to the depth tolerance),
    where two or more triangles cover it, where it lies on a triangle's edge."""
    xy, depth = np.asarray(xy, np.float64), np.asarray(depth, np.float64)
    jj, ii = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    p = np.stack([jj, ii], axis=-1)
    covers = np.zeros((height, width), int)
    on_edge = np.zeros((height, width), bool)
    depths = [np.full((height, width), np.inf)]
    for tri in np.asarray(faces):
        v = xy[tri]
        area = float(ref.edge_function(v[0], v[1], v[2]))
        if area == 0 or not np.isfinite(area):
            continue
        s = 1.0 if area > 0 else -1.0
        e = np.stack([s * ref.edge_function(v[(k + 1) % 3], v[(k + 2) % 3], p)
                      for k in range(3)])
        closed = np.all(e >= 0, axis=0)
        covers += closed
        on_edge |= closed & np.any(e == 0, axis=0)
        z = np.einsum("khw,k->hw", e / (s * area), depth[tri])
        depths.append(np.where(closed, z, np.inf))
    zs = np.stack(depths)
    nearest = zs.min(axis=0)
    with np.errstate(invalid="ignore"):  # inf - inf off every triangle
        near = np.isfinite(zs) & (np.abs(zs - nearest) <= tolerances.DEPTH_ATOL)
    tied = near.sum(axis=0) >= 2
    return {"at equal depths": tied, "where triangles overlap": covers >= 2,
            "on a triangle's edge": on_edge}


def _raster_cases(label, xy, depth, faces, size, principal=False):
    fid, bary, z = ref.rasterize(xy, depth, faces, size[0], size[1])
    call = Call("rasterize", (xy, depth, faces, size[0], size[1]))

    def judge(res):
        g_fid = value(res, 0, label)
        expect_array(g_fid, fid, kind="iu", what=f"{label}: face_id")
        g_z = value(res, 2, label)
        m = fid >= 0
        if g_z.shape != z.shape:
            raise Fail(f"{label}: zbuf should have shape {z.shape}, got {g_z.shape}")
        if not np.all(np.isinf(g_z[~m])):
            raise Fail(f"{label}: zbuf should be inf on the background")
        expect_array(g_z[m], z[m], rtol=0.0, atol=tolerances.DEPTH_ATOL, what=f"{label}: zbuf")

    return Case(label, call, fid, judge=judge, principal=principal,
                conditions=raster_conditions(xy, depth, faces, size[0], size[1]))


@check(S, "rasterize_depth", "rasterize: the nearest fragment wins, ties to the lower index, "
       "both windings", **RASTER)
def _rasterize_depth():
    size = (24, 20)
    xy = np.array([[2.0, 2.0], [20.0, 3.0], [4.0, 17.0],      # triangle 0 (counter-clockwise)
                   [21.0, 16.0], [3.5, 6.0], [18.0, 1.5]])    # triangle 1 (the other winding)
    faces = np.array([[0, 1, 2], [3, 4, 5]], dtype=np.int64)
    near_far = np.array([0.3, 0.3, 0.3, 0.6, 0.6, 0.6])
    sloped = np.array([0.2, 0.8, 0.5, 0.2, 0.7, 0.9])        # the two interpenetrate
    equal = np.zeros(6)  # zero interpolates to exactly zero in any formula: a true tie
    return cases_plan([
        _raster_cases("triangle 0 in front", xy, near_far, faces, size),
        _raster_cases("triangle 0 behind", xy, 1.0 - near_far, faces, size),
        _raster_cases("interpenetrating triangles", xy, sloped, faces, size, principal=True),
        _raster_cases("equal depths: the lower face index wins", xy, equal, faces[::-1].copy(),
                      size),
    ])


def _mesh_scene():
    """A sphere and a tilted quad as one vertex list (80 + 2 triangles), projected by the
    reference camera. Small on purpose: the sphere shows smooth-normal interpolation and
    occlusion, the large tilted floor shows perspective-correct weights; more triangles or
    pixels would only make a correct but slow rasterizer slower."""
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    v1 = np.asarray(ico.vertices, np.float64)
    f1 = np.asarray(ico.faces, np.int64)
    n1 = v1.copy()
    quad = np.array([[-2.5, -1.2, -2.5], [2.5, -1.0, -2.5], [2.5, -1.0, 2.5], [-2.5, -1.2, 2.5]])
    f2 = np.array([[0, 2, 1], [0, 3, 2]], dtype=np.int64) + len(v1)
    n2 = np.tile(dref.normalize(np.cross(quad[2] - quad[1], quad[0] - quad[1])), (4, 1))
    return (np.concatenate([v1, quad]), np.concatenate([f1, f2]), np.concatenate([n1, n2]),
            np.array([0] * len(f1) + [1] * len(f2)))


CAMERA = dict(eye=(2.0, 1.8, 3.6), target=(0.0, -0.2, 0.0), up=(0.0, 1.0, 0.0), fov=50.0,
              near=0.5, far=20.0, width=64, height=48)


@check(S, "rasterize_mesh", "rasterize: a projected sphere on a floor (82 triangles) against "
       "the reference, face ids, barycentrics and depths", **RASTER)
def _rasterize_mesh():
    c = CAMERA
    verts, faces, _, _ = _mesh_scene()
    mvp = ref.perspective(c["fov"], c["width"] / c["height"], c["near"], c["far"]) @ \
        ref.look_at(c["eye"], c["target"], c["up"])
    xy, depth, _ = ref.project(verts, mvp, c["width"], c["height"])
    xy = _snap(xy)
    fid, bary, z = ref.rasterize(xy, depth, faces, c["width"], c["height"])
    call = Call("rasterize", (xy, depth, faces, c["width"], c["height"]))
    label = "rasterize of the sphere and floor"

    def judge(res):
        g_fid = value(res, 0, label)
        if g_fid.shape != fid.shape or g_fid.dtype.kind not in "iu":
            raise Fail(f"{label}: face_id should be integers of shape {fid.shape}, got "
                       f"{g_fid.dtype} {g_fid.shape}")
        same = g_fid == fid
        frac = float(same.mean())
        if frac < tolerances.FACE_ID_MATCH_FRACTION:
            raise Fail(f"{label}: face_id matches the reference on {100 * frac:.2f} % of the "
                       f"pixels ({100 * tolerances.FACE_ID_MATCH_FRACTION:.1f} % needed)")
        m = same & (fid >= 0)
        g_bary, g_z = value(res, 1, label), value(res, 2, label)
        if g_bary.shape != bary.shape or g_z.shape != z.shape:
            raise Fail(f"{label}: bary / zbuf should have shapes {bary.shape} / {z.shape}, got "
                       f"{g_bary.shape} / {g_z.shape}")
        expect_array(g_bary[m], bary[m], rtol=0.0, atol=tolerances.BARY_ATOL,
                     what=f"{label}: barycentric weights")
        expect_array(g_z[m], z[m], rtol=0.0, atol=tolerances.DEPTH_ATOL, what=f"{label}: zbuf")

    return cases_plan([Case(label, call, fid, judge=judge, principal=True,
                            conditions=raster_conditions(xy, depth, faces, c["width"],
                                                         c["height"]))])


@check(S, "perspective_correct", "perspective_correct: (b / w) renormalised, zero background")
def _perspective_correct():
    rng = rng_for("pipeline.perspective_correct")
    bary = rng.dirichlet(np.ones(3), size=(6, 5))
    w = rng.uniform(0.5, 20.0, size=(6, 5, 3))
    bary[0, 0] = 0.0
    return cases_plan([
        close_case("perspective_correct((0.5, 0.5, 0), w=(1, 3, 2))",
                   Call("perspective_correct", ((0.5, 0.5, 0.0), (1.0, 3.0, 2.0))),
                   np.array([0.75, 0.25, 0.0])),
        close_case("perspective_correct on (6, 5, 3) with a background pixel",
                   Call("perspective_correct", (bary, w)), ref.perspective_correct(bary, w),
                   no_warning=True, principal=True),
    ])


# ---- the end-to-end image ----------------------------------------------------------------------


def _shade_image(mask, face_id, weights, verts, faces, normals, part, width, height):
    """Interpolate normals/positions with ``weights`` and shade with the reference (blinn)."""
    materials = [dict(albedo=np.array([0.8, 0.35, 0.2]), ks=0.6, shininess=24.0),
                 dict(albedo=np.array([0.5, 0.55, 0.6]), ks=0.1, shininess=4.0)]
    eye = np.asarray(CAMERA["eye"])
    fids = face_id[mask]
    tri = faces[fids]
    n = dref.normalize(np.einsum("nk,nkc->nc", weights, normals[tri]))
    p = np.einsum("nk,nkc->nc", weights, verts[tri])
    l = dref.directional_light_vector((-0.5, -1.0, -0.7), p)
    v = dref.normalize(eye - p)
    col = np.zeros((len(fids), 3))
    for k, m in enumerate(materials):
        sel = part[fids] == k
        if sel.any():
            col[sel] = sref.shade(n[sel], l[sel], v[sel], ambient=0.05, model="blinn", **m)
    img = np.tile([0.02, 0.02, 0.03], (height, width, 1))
    img[mask] = col
    return cref.encode_srgb8(img)


@check(S, "render_pipeline", "render: the whole pipeline with your look_at, perspective, "
       "project, rasterize and perspective_correct (shaded by the reference)", public=True,
       **RASTER)
def _render_pipeline():
    c = CAMERA
    W, H = c["width"], c["height"]
    verts, faces, normals, part = _mesh_scene()
    # the reference image, made by the same chain of reference functions
    mvp = ref.perspective(c["fov"], W / H, c["near"], c["far"]) @ \
        ref.look_at(c["eye"], c["target"], c["up"])
    xy, depth, w = ref.project(verts, mvp, W, H)
    fid, bary, _ = ref.rasterize(xy, depth, faces, W, H)
    rmask = fid >= 0
    weights = ref.perspective_correct(bary[rmask], w[faces[fid[rmask]]])
    reference8 = _shade_image(rmask, fid, weights, verts, faces, normals, part, W, H)

    def bad(msg):
        return Outcome(0.0, f"end-to-end image not made: {msg}")

    def stage_matrices(results):
        try:
            view = value(results[0], 0, "look_at")
            proj = value(results[1], 0, "perspective")
            for name, m in (("look_at", view), ("perspective", proj)):
                if m.shape != (4, 4) or m.dtype.kind not in "fiu" or not np.all(np.isfinite(m)):
                    raise Fail(f"{name} should return a finite (4, 4) matrix, got {m.dtype} "
                               f"{m.shape}")
        except Fail as exc:
            return bad(str(exc))
        smvp = proj.astype(np.float64) @ view.astype(np.float64)
        return More((Call("project", (verts, smvp, W, H)),), stage_project)

    def stage_project(results):
        try:
            sxy, sdepth, sw = (value(results[0], i, "project") for i in range(3))
            if sxy.shape != (len(verts), 2) or sdepth.shape != (len(verts),) or \
                    sw.shape != (len(verts),):
                raise Fail(f"project returned shapes {sxy.shape}, {sdepth.shape}, {sw.shape}")
            if not (np.all(np.isfinite(sxy)) and np.all(np.isfinite(sdepth))
                    and np.all(np.isfinite(sw))):
                raise Fail("project returned NaN or inf")
        except Fail as exc:
            return bad(str(exc))
        sw = sw.astype(np.float64)

        def stage_raster(results):
            try:
                sfid = value(results[0], 0, "rasterize")
                sbary = value(results[0], 1, "rasterize")
                if sfid.shape != (H, W) or sfid.dtype.kind not in "iu" or \
                        sbary.shape != (H, W, 3):
                    raise Fail(f"rasterize returned face_id {sfid.dtype} {sfid.shape} and bary "
                               f"{sbary.shape}")
                smask = sfid >= 0
                if (sfid[smask] >= len(faces)).any():
                    raise Fail("rasterize returned face ids out of range")
            except Fail as exc:
                return bad(str(exc))
            sfid = sfid.astype(np.int64)
            wv = sw[faces[sfid[smask]]]

            def stage_weights(results):
                try:
                    sweights = value(results[0], 0, "perspective_correct")
                    if sweights.shape != wv.shape or not np.all(np.isfinite(sweights)):
                        raise Fail(f"perspective_correct returned shape {sweights.shape} "
                                   f"(expected {wv.shape}) or non-finite values")
                except Fail as exc:
                    return bad(str(exc))
                student8 = _shade_image(smask, sfid, sweights.astype(np.float64), verts, faces,
                                        normals, part, W, H)
                judged = rmask | smask
                cmp = compare.compare_images(reference8, student8, judged)
                images = {"reference": reference8, "student": student8,
                          "difference": compare.heatmap(cmp.delta_e, judged)}
                return Outcome(cmp.score, f"end-to-end image: {cmp.summary()}", images)

            return More((Call("perspective_correct", (sbary[smask].astype(np.float64), wv)),),
                        stage_weights)

        return More((Call("rasterize", (sxy.astype(np.float64), sdepth.astype(np.float64),
                                        faces, W, H)),), stage_raster)

    calls = (Call("look_at", (c["eye"], c["target"], c["up"])),
             Call("perspective", (c["fov"], W / H, c["near"], c["far"])))
    return Plan(calls, stage_matrices)
