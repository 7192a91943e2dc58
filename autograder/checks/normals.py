"""Checks of 7.2 (normals): triangle and mesh normals, precision, orienting closed meshes.

``orient_outward`` is judged by properties, not by comparing face order with the reference:
the result must hold the same triangles, every edge must be walked once in each direction
(consistent winding) and the signed volume must be positive (normals point out).
"""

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
    tolerance,
    value,
)
from autograder.judging import tolerances, vectors
from autograder.sandbox import Call
from solutions import normals as ref

S = "normals"


def _unit_angle_case(label, call, expected, principal=False):
    """Pass when the returned normals have unit length to the float32 budget and point within
    tolerances.NORMAL_ANGLE_TOL_RAD of expected (the angle from atan2, not arccos: a cosine of a
    float32-rounded unit vector would report 0.01 degrees where the true angle is 1e-6)."""
    _, length_tol = tolerance(None, None, single=True)

    def judge(res):
        got = value(res, 0, label)
        expect_array(got, expected, what=label, rtol=1.0, atol=1.0)  # shape, dtype, finiteness
        g = got.astype(np.float64)
        off = vectors.length_error(g)
        if np.any(off > length_tol):
            i = int(np.argmax(off))
            raise Fail(f"{label}: expected unit normals, got lengths "
                       f"{np.round(np.linalg.norm(g, axis=-1), 9).tolist()} (normal {i} is "
                       f"{off.flat[i]:.2g} from 1; tolerance {length_tol:.2g})")
        ang = vectors.angle(g, expected)
        if np.any(ang > tolerances.NORMAL_ANGLE_TOL_RAD):
            i = int(np.argmax(ang))
            raise Fail(f"{label}: normal {i} is {np.degrees(ang.flat[i]):.3g} degrees off "
                       f"(expected {np.round(expected.reshape(-1, 3)[i], 9).tolist()}, got "
                       f"{np.round(g.reshape(-1, 3)[i], 9).tolist()})")

    return Case(label, call, expected, judge=judge, principal=principal)


@check(S, "triangle_normal_basic", "triangle_normal: winding, broadcasting, dtype", public=True)
def _triangle_normal_basic():
    rng = rng_for("normals.triangle_normal_basic")
    p = rng.normal(size=(3, 4, 5, 3))
    o, x, y = np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    return cases_plan([
        close_case("triangle_normal((0,0,0), (1,0,0), (0,1,0)) (counter-clockwise)",
                   Call("triangle_normal", (o, x, y)), np.array([0.0, 0.0, 1.0])),
        close_case("triangle_normal((0,0,0), (0,1,0), (1,0,0)) (clockwise)",
                   Call("triangle_normal", (o, y, x)), np.array([0.0, 0.0, -1.0])),
        close_case("triangle_normal on (4, 5, 3) points", Call("triangle_normal", tuple(p)),
                   ref.triangle_normal(*p), principal=True),
        close_case("triangle_normal with one shared vertex broadcast",
                   Call("triangle_normal", (o, p[1], p[2])), ref.triangle_normal(o, p[1], p[2])),
    ])


@check(S, "triangle_normal_degenerate", "triangle_normal: zero for degenerate triangles, no NaN")
def _triangle_normal_degenerate():
    p0 = np.array([[0.0, 0, 0], [1, 2, 3], [5, 5, 5], [0, 0, 0]])
    p1 = np.array([[1.0, 1, 1], [1, 2, 3], [5, 5, 5], [0, 0, 0]])
    p2 = np.array([[2.0, 2, 2], [4, 4, 4], [5, 5, 5], [0, 0, 0]])
    return cases_plan([
        close_case("collinear, repeated and coincident points give (0, 0, 0)",
                   Call("triangle_normal", (p0, p1, p2)), np.zeros((4, 3)), no_warning=True),
        close_case("a degenerate triangle next to a valid one",
                   Call("triangle_normal", (np.zeros((2, 3)), np.array([[1.0, 0, 0], [1, 0, 0]]),
                                            np.array([[0, 1.0, 0], [2, 0, 0]]))),
                   np.array([[0.0, 0, 1], [0, 0, 0]]), no_warning=True, principal=True),
    ])


@check(S, "triangle_normal_precision",
       "triangle_normal: far from the origin (1e6..1e8) and nearly collinear edges")
def _triangle_normal_precision():
    rng = rng_for("normals.triangle_normal_precision")
    # unit-size triangles with random orientation, moved far away
    base = rng.normal(size=(6, 3, 3))
    offsets = np.array([1e6, -3e6, 1e7, 5e7, -1e8, 1e8])[:, None, None] * np.array([1, 0.7, -0.3])
    far = base + offsets
    # the expected normal of a triangle moved without rounding is that of the triangle at home
    exp_far = ref.triangle_normal(*(far - offsets).transpose(1, 0, 2))
    thin = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 1e-9, 0]])
    thin_far = thin + np.array([1e6, 1e6, 1e6])
    return cases_plan([
        _unit_angle_case("unit triangles 1e6..1e8 from the origin",
                         Call("triangle_normal", tuple(far.transpose(1, 0, 2))), exp_far,
                         principal=True),
        _unit_angle_case("a nearly collinear triangle (height 1e-9)",
                         Call("triangle_normal", tuple(thin)), np.array([0.0, 0, 1])),
        _unit_angle_case("a nearly collinear triangle 1e6 from the origin",
                         Call("triangle_normal", tuple(thin_far)),
                         ref.triangle_normal(*thin_far)),
    ])


def _random_mesh(rng, n_vertices=40, n_faces=60):
    v = rng.normal(size=(n_vertices, 3))
    f = np.array([rng.choice(n_vertices, 3, replace=False) for _ in range(n_faces)],
                 dtype=np.int64)
    return v, f


@check(S, "face_normals", "face_normals: (F, 3) unit normals of a mesh")
def _face_normals():
    import trimesh

    rng = rng_for("normals.face_normals")
    ico = trimesh.creation.icosphere(subdivisions=1)
    v = np.asarray(ico.vertices) + rng.normal(scale=0.05, size=ico.vertices.shape)
    f = np.asarray(ico.faces, dtype=np.int64)
    rv, rf = _random_mesh(rng)
    return cases_plan([
        close_case("face_normals of a jittered icosphere", Call("face_normals", (v, f)),
                   ref.face_normals(v, f), principal=True),
        close_case("face_normals of a random triangle soup", Call("face_normals", (rv, rf)),
                   ref.face_normals(rv, rf)),
    ])


@check(S, "vertex_normals", "vertex_normals: area-weighted average, zero for unused vertices")
def _vertex_normals():
    rng = rng_for("normals.vertex_normals")
    # a vertex shared by one large and one small face at an angle: area weighting matters
    v = np.array([[0.0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, 0.5], [0.5, 0, 0], [9, 9, 9]])
    f = np.array([[0, 1, 2], [0, 4, 3]], dtype=np.int64)  # vertex 5 is in no face
    rv, rf = _random_mesh(rng)
    return cases_plan([
        close_case("vertex_normals: a big and a small face meeting at vertex 0, vertex 5 unused",
                   Call("vertex_normals", (v, f)), ref.vertex_normals(v, f), no_warning=True),
        close_case("vertex_normals of a random mesh", Call("vertex_normals", (rv, rf)),
                   ref.vertex_normals(rv, rf), principal=True),
    ])


# ---- orient_outward ----


def _voxel_mesh(cells):
    """A closed, outward-wound mesh of the union of unit cubes at integer ``cells`` (x, y, z)."""
    cells = {tuple(c) for c in cells}
    vid: dict[tuple, int] = {}
    faces = []

    def vert(p):
        return vid.setdefault(p, len(vid))

    # for each axis and side: the quad's corners counter-clockwise seen from outside
    for (x, y, z) in sorted(cells):
        for axis in range(3):
            for side in (0, 1):
                nb = [x, y, z]
                nb[axis] += 1 if side else -1
                if tuple(nb) in cells:
                    continue
                u, w = [a for a in range(3) if a != axis]
                corner = []
                for du, dw in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    p = [x, y, z]
                    p[axis] += side
                    p[u] += du
                    p[w] += dw
                    corner.append(vert(tuple(p)))
                a, b, c, d = corner
                # e_u x e_w is +e_axis for axis x and z, -e_axis for y (u < w are the others)
                ccw = (side == 1) != (axis == 1)
                if ccw:
                    faces += [(a, b, c), (a, c, d)]
                else:
                    faces += [(a, c, b), (a, d, c)]
    verts = np.zeros((len(vid), 3))
    for p, i in vid.items():
        verts[i] = p
    return verts, np.array(faces, dtype=np.int64)


def _scramble(rng, faces):
    """Random winding flips, vertex rotations and face order."""
    f = faces.copy()
    flip = rng.random(len(f)) < 0.5
    f[flip] = f[flip][:, [0, 2, 1]]
    f = np.array([np.roll(row, int(rng.integers(3))) for row in f], dtype=np.int64)
    return f[rng.permutation(len(f))]


def signed_volume(vertices, faces) -> float:
    """Signed volume of a closed triangle mesh (divergence theorem), positive when wound outward."""
    p = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    return float(np.sum(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2]))) / 6.0)


def judge_orientation(label, vertices, faces_in):
    """A judge of the properties an outward orientation must have."""
    want_rows = sorted(map(tuple, np.sort(faces_in, axis=1)))

    def judge(res):
        got = value(res, 0, label)
        if got.shape != faces_in.shape:
            raise Fail(f"{label}: expected faces of shape {faces_in.shape}, got {got.shape}")
        if got.dtype.kind not in "iu":
            raise Fail(f"{label}: expected integer vertex indices, got dtype {got.dtype}")
        g = got.astype(np.int64)
        if sorted(map(tuple, np.sort(g, axis=1))) != want_rows:
            raise Fail(f"{label}: the result does not hold the same triangles as the input")
        edges = np.concatenate([g[:, [0, 1]], g[:, [1, 2]], g[:, [2, 0]]])
        directed = set(map(tuple, edges))
        if len(directed) != len(edges) or any((b, a) not in directed for a, b in directed):
            raise Fail(f"{label}: windings are not consistent (some edge is walked twice in the "
                       f"same direction by its two triangles)")
        vol = signed_volume(vertices, g)
        if not vol > 0:
            raise Fail(f"{label}: windings are consistent but the normals point inward "
                       f"(signed volume {vol:.4g} <= 0)")

    return judge


def _orientation_cases(meshes, rng):
    out = []
    for k, (label, (v, f)) in enumerate(meshes):
        fin = _scramble(rng, f)
        out.append(Case(label, Call("orient_outward", (v, fin)),
                        judge=judge_orientation(label, v, fin), principal=k == 0))
    return out


@check(S, "orient_outward_convex", "orient_outward: a convex mesh with scrambled windings",
       public=True)
def _orient_convex():
    import trimesh

    rng = rng_for("normals.orient_outward_convex")
    ico = trimesh.creation.icosphere(subdivisions=1)
    box = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    return cases_plan(_orientation_cases([
        ("icosphere (80 faces)", (np.asarray(ico.vertices), np.asarray(ico.faces, np.int64))),
        ("box moved off the origin", (np.asarray(box.vertices) + 5.0,
                                      np.asarray(box.faces, np.int64))),
    ], rng))


@check(S, "orient_outward_nonconvex",
       "orient_outward: non-convex, non-star-shaped closed meshes (torus, U-shaped block)")
def _orient_nonconvex():
    import trimesh

    rng = rng_for("normals.orient_outward_nonconvex")
    tor = trimesh.creation.torus(major_radius=1.0, minor_radius=0.3, major_sections=24,
                                 minor_sections=12)
    # a U of unit cubes (arms 1 wide, gap 1 wide and 2 high): not star-shaped from any point
    u_cells = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (0, 2, 0), (2, 1, 0), (2, 2, 0)]
    # a spiral-like C that wraps around an off-centre point
    c_cells = [(x, 0, 0) for x in range(5)] + [(4, y, 0) for y in range(1, 5)] + \
              [(x, 4, 0) for x in range(0, 4)] + [(0, y, 0) for y in (2, 3)] + [(1, 2, 0),
                                                                                (2, 2, 0)]
    return cases_plan(_orientation_cases([
        ("torus (576 faces)", (np.asarray(tor.vertices), np.asarray(tor.faces, np.int64))),
        ("U-shaped block of cubes", _voxel_mesh(u_cells)),
        ("spiral block of cubes", _voxel_mesh(c_cells)),
    ], rng))
