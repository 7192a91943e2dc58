# Generated from solutions/pipeline.py by `lightlab stubs`. Do not edit it in the lightlab
# repository (`lightlab stubs --check` fails when it drifts); students edit their own copy.
"""7.6 The render pipeline: from triangles in the world to a lit image.

The stages, in the order an image is made:

1. **Model-view-projection.** :func:`look_at` moves the world into the camera's frame (the
   camera at the origin looking down its own -z, y up, as in OpenGL) and :func:`perspective`
   maps the viewing frustum to *clip space*: homogeneous 4-vectors ``(x, y, z, w)`` with
   ``w = -z_camera``.
2. **Clipping.** :func:`clip_near` cuts every triangle against the near plane ``z = -w`` while
   it is still in clip space, so no vertex behind the eye ever reaches the divide.
3. **Perspective divide and viewport.** :func:`perspective_divide` gives normalised device
   coordinates (NDC, each axis in [-1, 1] inside the frustum) and :func:`viewport` turns them
   into pixel coordinates. The viewport is the one place where y flips: NDC y points up, image
   rows count down. :func:`project` runs the three steps for a list of vertices.
4. **Rasterization.** :func:`rasterize` finds, for every pixel centre, the triangles that cover
   it (three :func:`edge_function` signs), keeps the nearest (the z-buffer) and returns its
   screen-space barycentric weights.
5. **Interpolation.** :func:`perspective_correct` turns screen-space weights into weights of the
   surface point itself, so positions and normals are interpolated correctly under perspective.
6. **Shading.** :func:`gbuffer` stores, per pixel, what lighting needs (position, normal, which
   object); :func:`shade_gbuffer` evaluates the 7.3-7.5 shading functions once on those whole
   buffers (deferred shading). :func:`render` runs everything and returns a linear image.

Conventions
-----------
- Pixel coordinates: x to the right, y down; the pixel in row ``i`` and column ``j`` has its
  centre at ``(j + 0.5, i + 0.5)``. Images are ``(H, W, ...)`` arrays, row 0 at the top.
- Depth is the NDC z mapped to [0, 1] (0 on the near plane, 1 on the far plane); smaller is
  nearer. Fragments beyond the far plane (depth > 1) are discarded by :func:`gbuffer`; this is
  exactly what clipping against the far plane would give, pixel by pixel, because a fragment
  beyond it can never hide one in front of it.
- Both windings are drawn (no back-face culling). A pixel centre lying exactly on an edge
  belongs to the triangle that has the edge on its top or left side (top-left fill rule), so the
  triangles of a closed mesh cover every pixel inside its outline and none twice.
- Colours are linear RGB floats; encoding to sRGB8 is the output stage's job
  (:func:`color.encode_srgb8`), not the renderer's.

Where the course's contract left a choice
-----------------------------------------------------
- ``rasterize`` snaps pixel coordinates to 1/256 pixel before testing coverage, as graphics
  hardware does (8 bits of sub-pixel precision). With snapped vertices and pixel centres on the
  half-pixel grid, every edge function below 2**18 pixels is computed exactly in float64, so
  the fill rule holds exactly, even at shared vertices. The change of geometry is at most 1/512
  pixel.
- ``clip_near`` returns, besides the cut triangles, the index of the source triangle and the
  weights that express each new vertex in the source triangle's vertices; any per-vertex
  attribute (position, normal, colour) is carried through clipping with those weights.
- ``perspective_divide`` and ``viewport`` are separate functions so that the renderer can
  divide clip-space vertices made by clipping; :func:`project` is just their composition.
- The renderer glue below the course functions (``gbuffer`` ... ``render``) carries no solution
  markers: students receive it as it is, and it runs on their own section functions.
"""

from __future__ import annotations

import numpy as np

#: Valid ``samples`` of :func:`render` / :func:`gbuffer` and the supersampling factor per axis.
SUPERSAMPLING = {1: 1, 4: 2, 16: 4}

#: Valid ``shading`` modes of :func:`render`.
SHADING_MODES = ("pixel", "gouraud")

#: Material models the renderer knows (lambert, phong and blinn go through specular.shade).
MATERIAL_MODELS = ("lambert", "phong", "blinn", "cel")

#: A degenerate camera basis (eye on target, up along the view direction) is below this length.
_BASIS_EPS = 1e-12


# --------------------------------------------------------------------------- input checks


def _as_array(x, name, *, last=None, ndim=None, dtype=None):
    try:
        a = np.asarray(x, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: expected a numeric array, got {type(x).__name__}") from exc
    if dtype is None and not np.issubdtype(a.dtype, np.number):
        raise TypeError(f"{name}: expected a numeric array, got dtype {a.dtype}")
    if dtype is None and not np.issubdtype(a.dtype, np.floating):
        a = a.astype(np.float64)
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name}: expected {ndim} dimensions, got shape {a.shape}")
    if last is not None and (a.ndim == 0 or a.shape[-1] != last):
        raise ValueError(f"{name}: expected shape (..., {last}), got {a.shape}")
    return a


def _as_size(x, name):
    if isinstance(x, bool) or not isinstance(x, int | np.integer) or x < 1:
        raise ValueError(f"{name}: expected a positive integer, got {x!r}")
    return int(x)


def _as_positive(x, name):
    try:
        value = float(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: expected a number, got {type(x).__name__}") from exc
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"{name}: expected a finite number > 0, got {x!r}")
    return value


def _unit(v):
    """Normalise along the last axis; zero stays zero (no warning)."""
    length = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


# --------------------------------------------------------------------------- 1. transforms


def look_at(eye, target, up):
    """World-to-camera matrix of a camera at ``eye`` looking at ``target`` (OpenGL convention).

    In camera space the eye is at the origin, looks down -z, and ``up`` (projected onto the
    image plane) is +y; x points to the right.

    Parameters
    ----------
    eye, target, up : array_like of shape (3,), float
        Camera position, the point it looks at, and the world direction that should appear up.

    Returns
    -------
    ndarray of shape (4, 4), float64
        ``M`` with ``M @ [p, 1]`` the camera-space coordinates of the world point ``p``.

    Raises
    ------
    ValueError
        If ``eye`` equals ``target`` or ``up`` is parallel to the viewing direction.
    """
    # YOUR CODE HERE
    raise NotImplementedError('look_at: an orthonormal basis (right, up, back) as rows, then move the eye to 0')


def perspective(fov_y_deg, aspect, near, far):
    """OpenGL perspective projection (as ``gluPerspective``).

    Maps camera space to clip space; after the divide by ``w = -z_camera`` the visible frustum
    becomes the cube [-1, 1]^3, with NDC z = -1 on the near plane and +1 on the far plane.

    Parameters
    ----------
    fov_y_deg : float
        Vertical field of view in degrees, in (0, 180).
    aspect : float
        Width / height of the image, > 0.
    near, far : float
        Distances of the near and far planes, ``0 < near < far``.

    Returns
    -------
    ndarray of shape (4, 4), float64

    Raises
    ------
    ValueError
        For a field of view outside (0, 180), a non-positive aspect, or not ``0 < near < far``.
    """
    # YOUR CODE HERE
    raise NotImplementedError('perspective: scale x and y by cot(fov/2); map z so that near -> -1 and far -> +1')


def perspective_divide(clip):
    """Normalised device coordinates of clip-space points.

    Parameters
    ----------
    clip : array_like of shape (..., 4), float
        Homogeneous clip-space points ``(x, y, z, w)``.

    Returns
    -------
    ndc : ndarray of shape (..., 3), float
        ``(x, y, z) / w``. Points with ``w <= 0`` lie behind the eye and must be clipped before
        the divide (see :func:`clip_near`); for ``w == 0`` the result is 0, never a warning.
    w : ndarray of shape (...), float
        The clip-space ``w``.
    """
    # YOUR CODE HERE
    raise NotImplementedError('perspective_divide: divide x, y, z by w (guard w == 0)')


def viewport(ndc, width, height):
    """Pixel coordinates and [0, 1] depth of NDC points: the one place where y flips.

    NDC x = -1 is the left border of column 0 and +1 the right border of column ``width - 1``;
    NDC y = +1 is the top border of row 0. The centre of the pixel in row ``i``, column ``j``
    is at ``(j + 0.5, i + 0.5)``.

    Parameters
    ----------
    ndc : array_like of shape (..., 3), float
        Normalised device coordinates.
    width, height : int
        Image size in pixels.

    Returns
    -------
    xy : ndarray of shape (..., 2), float
        Pixel coordinates, x right, y down.
    depth : ndarray of shape (...), float
        ``(ndc_z + 1) / 2``: 0 on the near plane, 1 on the far plane.
    """
    # YOUR CODE HERE
    raise NotImplementedError('viewport: map [-1, 1] onto the image; remember that rows count downwards')


def project(vertices, mvp, width, height):
    """Project world-space vertices to pixel coordinates.

    Parameters
    ----------
    vertices : array_like of shape (V, 3), float
        World-space points (any leading shape works).
    mvp : array_like of shape (4, 4), float
        ``perspective(...) @ look_at(...)`` (times a model matrix if there is one).
    width, height : int
        Image size in pixels.

    Returns
    -------
    xy : ndarray of shape (V, 2), float
        Pixel coordinates, x right, y down, pixel ``(i, j)`` centred at ``(j + 0.5, i + 0.5)``.
    depth : ndarray of shape (V,), float
        Depth in [0, 1] for points inside the frustum, smaller is nearer.
    w : ndarray of shape (V,), float
        Clip-space w (the distance in front of the eye along its view axis).
    """
    # YOUR CODE HERE
    raise NotImplementedError('project: homogeneous coordinates times mvp, then perspective_divide and viewport')


def edge_function(a, b, p):
    """The 2-D cross product ``(b - a) x (p - a)``.

    Zero when ``p`` is on the line through ``a`` and ``b``; its sign tells the side. In pixel
    coordinates (y down) it is positive when ``p`` lies clockwise of ``a -> b`` as seen on the
    screen. For a triangle, ``edge_function(a, b, c)`` is twice its signed area.

    Parameters
    ----------
    a, b, p : array_like of shape (..., 2), float
        Points; the leading shapes broadcast.

    Returns
    -------
    ndarray of shape broadcast(a, b, p)[:-1], float
    """
    # YOUR CODE HERE
    raise NotImplementedError('edge_function: the z component of a 2-D cross product')


# --------------------------------------------------------------------------- 2. clipping


def clip_near(clip_vertices):
    """Cut triangles against the near plane in clip space (keep the part where ``z >= -w``).

    A triangle with all three vertices in front of the near plane is kept as it is, one with
    all three behind is dropped, one with a single vertex in front becomes one smaller
    triangle, one with two in front becomes a quadrilateral, returned as two triangles. The
    winding of every piece is that of its source. A cut point on the edge from an inside
    vertex ``I`` to an outside vertex ``O`` is ``I + t (O - I)`` with
    ``t = d_I / (d_I - d_O)``, ``d = z + w``; it is computed from the two endpoints only, so
    two triangles sharing the edge get the very same point (no crack along a clipped edge).

    Parameters
    ----------
    clip_vertices : array_like of shape (F, 3, 4), float
        The clip-space vertices of ``F`` triangles.

    Returns
    -------
    triangles : ndarray of shape (M, 3, 4), float
        The clipped triangles, ordered by source triangle.
    source : ndarray of shape (M,), int64
        For each, the index of the triangle it comes from.
    weights : ndarray of shape (M, 3, 3), float
        ``triangles[m, k] == weights[m, k] @ clip_vertices[source[m]]``: each new vertex as a
        combination of its source's vertices (rows sum to 1). Interpolate any vertex attribute
        through clipping with the same weights.
    """
    # YOUR CODE HERE
    raise NotImplementedError('clip_near: classify vertices by d = z + w; keep, drop, cut to 1 or split into 2')


# --------------------------------------------------------------------------- 3. rasterization



def rasterize(xy, depth, faces, width, height):
    """Scan-convert triangles into per-pixel face ids, barycentrics and depths (a z-buffer).

    A pixel is covered by a triangle when its centre ``(j + 0.5, i + 0.5)`` is inside: the
    three edge functions have the sign of the triangle's area (both windings are drawn). A
    centre exactly on an edge is inside only if the edge is a top or left edge of the
    triangle (top-left rule). Of all triangles covering a pixel the nearest (smallest
    interpolated depth) wins; on equal depth the lower face index.

    Exact arithmetic (so that other implementations, e.g. a compiled one, can match it bit for
    bit): vertices are snapped to 1/256 pixel, ``rint(xy * 256) / 256``. Edge ``k`` joins the
    two vertices other than ``k``, ordered so that ``a`` has the smaller y (then the smaller x),
    and is evaluated as ``e_k = (bx - ax) * (py - ay) - (by - ay) * (px - ax)``. Its value at
    vertex ``k`` is ``area_k``; the triangle is drawn only when the three ``area_k`` are
    non-zero and agree on the winding. A centre is inside when every ``sign(area_k) * e_k`` is
    positive, or zero on an edge the top-left rule gives to the triangle.
    ``bary_k = e_k / area_k``. Depth is the plane through the three snapped vertices,
    ``(z_0 + dzdy * (py - y_0)) + dzdx * (px - x_0)`` with
    ``dzdx = ((z_1 - z_0)(y_2 - y_0) - (z_2 - z_0)(y_1 - y_0)) / D``,
    ``dzdy = ((x_1 - x_0)(z_2 - z_0) - (x_2 - x_0)(z_1 - z_0)) / D``,
    ``D = (x_1 - x_0)(y_2 - y_0) - (x_2 - x_0)(y_1 - y_0)``.
    Depth is not range-checked here (the renderer discards depth > 1).

    Parameters
    ----------
    xy : array_like of shape (V, 2), float
        Vertex pixel coordinates (x right, y down), as from :func:`project`.
    depth : array_like of shape (V,), float
        Vertex depths, smaller is nearer.
    faces : array_like of shape (F, 3), int
        Vertex indices of each triangle, either winding.
    width, height : int
        Image size in pixels.

    Returns
    -------
    face_id : ndarray of shape (height, width), int64
        Index of the visible triangle, -1 for background.
    bary : ndarray of shape (height, width, 3), float64
        Screen-space barycentric weights of the pixel centre in that triangle (zero on
        background).
    zbuf : ndarray of shape (height, width), float64
        Interpolated depth of the visible triangle, inf on background.

    Raises
    ------
    ValueError, TypeError
        For arrays of the wrong shape or dtype, vertex indices out of range or a non-positive
        size. Degenerate (zero-area) and off-screen triangles simply draw nothing.
    """
    # YOUR CODE HERE
    raise NotImplementedError('rasterize: bounding box, edge functions at pixel centres with the top-left rule, z-test')


def perspective_correct(bary, w):
    """Perspective-correct barycentric weights from screen-space ones.

    Screen-space weights interpolate linearly on the image, but the image of a surface is
    distorted by the divide by ``w``: attributes of the surface point itself are interpolated
    with ``(b_k / w_k) / sum_j (b_j / w_j)``.

    Parameters
    ----------
    bary : array_like of shape (..., 3), float
        Screen-space barycentric weights.
    w : array_like of shape (..., 3), float
        Clip-space w of the triangle's three vertices (> 0 after near clipping).

    Returns
    -------
    ndarray of shape (..., 3), float
        Weights that sum to 1; zero where all the weights are zero (background).
    """
    # YOUR CODE HERE
    raise NotImplementedError("perspective_correct: divide each weight by its vertex's w, then renormalise to sum 1")


# --------------------------------------------------------------------------- 4. the renderer
# The glue from a scene to an image. It calls only the functions above and the section
# functions of 7.2-7.5, so a student's own modules render with it unchanged.


def _samples_factor(samples):
    if isinstance(samples, bool) or samples not in SUPERSAMPLING:
        valid = ", ".join(str(s) for s in SUPERSAMPLING)
        raise ValueError(f"samples: expected one of {valid}, got {samples!r}")
    return SUPERSAMPLING[samples]


def camera_matrix(camera):
    """``perspective @ look_at`` of a scene camera (duck-typed: eye, target, up, fov_y_deg,
    near, far, width, height)."""
    view = look_at(camera.eye, camera.target, camera.up)
    proj = perspective(camera.fov_y_deg, camera.width / camera.height, camera.near, camera.far)
    return proj @ view


def _face_normals(vertices, faces):
    from normals import face_normals

    return face_normals(vertices, faces)


def _scene_geometry(scene, mvp):
    """All objects' triangles, clipped against the near plane, in one set of arrays.

    Faces of all objects are numbered one after the other ("global" faces), and so are their
    vertices. Returns a dict: ``clip (N, 4)`` clip-space vertices (the objects' own, then the
    new ones made by clipping), ``tri (T, 3)`` the triangles to draw as indices into ``clip``,
    ``face (T,)`` the global face each comes from (in increasing order, so the rasterizer's
    "lower index wins" is "lower face wins"), ``weights (T, 3, 3)`` clipping weights or None
    when nothing was clipped; per global face ``object``, ``local`` (index in its object) and
    ``faces (Fg, 3)`` (indices into ``world``); ``world (Vg, 3)``, ``normals (Vg, 3)`` (zero
    for objects without normals), ``flat (n_objects,)`` and ``face_normal (Fg, 3)`` or None.
    """
    clips, tris, srcs, weights = [], [], [], []
    objects, locals_, gfaces, worlds, normals, flat, face_normal = [], [], [], [], [], [], []
    n_clip = n_world = n_faces = 0
    any_clipped = False
    for index, obj in enumerate(scene.objects):
        vertices = np.asarray(obj.vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(obj.faces, dtype=np.int64).reshape(-1, 3)
        clip = np.concatenate([vertices, np.ones((len(vertices), 1))], axis=1) @ mvp.T
        behind = (clip[:, 2] + clip[:, 3] < 0)[faces].any(axis=1)
        if not behind.any():
            tri, src, w = faces + n_clip, np.arange(len(faces)), None
        else:
            any_clipped = True
            kept, crossing = np.flatnonzero(~behind), np.flatnonzero(behind)
            cut, source, cut_weights = clip_near(clip[faces[crossing]])
            new = n_clip + len(vertices) + np.arange(3 * len(cut)).reshape(-1, 3)
            tri = np.concatenate([faces[kept] + n_clip, new])
            src = np.concatenate([kept, crossing[source]])
            w = np.concatenate([np.broadcast_to(np.eye(3), (kept.size, 3, 3)), cut_weights])
            order = np.argsort(src, kind="stable")
            tri, src, w = tri[order], src[order], w[order]
            clip = np.concatenate([clip, cut.reshape(-1, 4)])
        clips.append(clip)
        tris.append(tri)
        srcs.append(src + n_faces)
        weights.append(w)
        objects.append(np.full(len(faces), index, dtype=np.int64))
        locals_.append(np.arange(len(faces), dtype=np.int64))
        gfaces.append(faces + n_world)
        worlds.append(vertices)
        flat.append(obj.normals is None)
        if obj.normals is None:
            normals.append(np.zeros_like(vertices))
            face_normal.append(_face_normals(vertices, faces))
        else:
            normals.append(np.asarray(obj.normals, dtype=np.float64).reshape(-1, 3))
            face_normal.append(np.zeros((len(faces), 3)))
        n_clip += len(clip)
        n_world += len(vertices)
        n_faces += len(faces)

    def join(parts, shape, dtype=np.float64):
        return np.concatenate(parts) if parts else np.zeros(shape, dtype=dtype)

    if any_clipped:
        weights = [np.broadcast_to(np.eye(3), (len(t), 3, 3)) if w is None else w
                   for t, w in zip(tris, weights, strict=True)]
    return {
        "clip": join(clips, (0, 4)),
        "tri": join(tris, (0, 3), np.int64),
        "face": join(srcs, (0,), np.int64),
        "weights": join(weights, (0, 3, 3)) if any_clipped else None,
        "object": join(objects, (0,), np.int64),
        "local": join(locals_, (0,), np.int64),
        "faces": join(gfaces, (0, 3), np.int64),
        "world": join(worlds, (0, 3)),
        "normals": join(normals, (0, 3)),
        "flat": np.array(flat, dtype=bool),
        "face_normal": join(face_normal, (0, 3)) if any(flat) else None,
    }


def _interpolate(weights, values, corners):
    """``sum_k weights[:, k] * values[corners[:, k]]`` for per-vertex values ``(V, C)``."""
    return (weights[:, 0, None] * values[corners[:, 0]] + weights[:, 1, None] * values[
        corners[:, 1]]) + weights[:, 2, None] * values[corners[:, 2]]


def gbuffer(scene, *, samples=1, rasterizer=None):
    """Rasterize a scene into per-pixel geometry buffers (the G-buffer).

    Parameters
    ----------
    scene : Scene
        Duck-typed: ``camera`` (eye, target, up, fov_y_deg, near, far, width, height),
        ``objects`` (each with vertices (V, 3), faces (F, 3), normals (V, 3) or None).
    samples : {1, 4, 16}
        Samples per pixel; the buffers are ``k = sqrt(samples)`` times larger on each axis.
    rasterizer : callable, optional
        A function with the signature and contract of :func:`rasterize` (default: it).

    Returns
    -------
    dict of ndarray, with ``H, W = camera.height * k, camera.width * k``:
        ``mask (H, W) bool`` covered pixels; ``object_id (H, W) int64`` index into
        ``scene.objects``, -1 on background; ``face_id (H, W) int64`` face of that object, -1;
        ``position (H, W, 3) float64`` world position; ``normal (H, W, 3) float64`` unit world
        normal (perspective-correct interpolation of the vertex normals, renormalised; the face
        normal for objects without normals); ``depth (H, W) float64`` in [0, 1], inf on
        background; ``bary (H, W, 3) float64`` perspective-correct weights of the face's three
        vertices at the pixel (used for Gouraud shading). Zero on background unless stated.
    """
    k = _samples_factor(samples)
    camera = scene.camera
    width, height = int(camera.width) * k, int(camera.height) * k
    mvp = camera_matrix(camera)
    geo = _scene_geometry(scene, mvp)
    ndc, w = perspective_divide(geo["clip"])
    xy, depth = viewport(ndc, width, height)
    raster = rasterize if rasterizer is None else rasterizer
    tri_id, bary, zbuf = raster(xy, depth, geo["tri"], width, height)
    tri_id = np.asarray(tri_id)
    mask = (tri_id >= 0) & (zbuf <= 1.0)  # depth > 1: beyond the far plane
    t = tri_id[mask]
    weights = perspective_correct(np.asarray(bary)[mask], w[geo["tri"][t]])
    if geo["weights"] is not None:  # back from clipped pieces to their source faces
        weights = np.einsum("nk,nkj->nj", weights, geo["weights"][t])
    face = geo["face"][t]
    corners = geo["faces"][face]
    position = _interpolate(weights, geo["world"], corners)
    normal = _unit(_interpolate(weights, geo["normals"], corners))
    if geo["face_normal"] is not None:  # objects without normals: flat shading
        flat = geo["flat"][geo["object"][face]]
        normal[flat] = geo["face_normal"][face[flat]]

    def buffer(values, fill, dtype=np.float64):
        out = np.full(mask.shape + values.shape[1:], fill, dtype=dtype)
        out[mask] = values
        return out

    return {
        "mask": mask,
        "object_id": buffer(geo["object"][face], -1, np.int64),
        "face_id": buffer(geo["local"][face], -1, np.int64),
        "position": buffer(position, 0.0),
        "normal": buffer(normal, 0.0),
        "depth": buffer(np.asarray(zbuf)[mask], np.inf),
        "bary": buffer(weights, 0.0),
    }


def view_vectors(scene, position, mask=None):
    """Unit vectors from surface points towards the eye, ``normalize(camera.eye - position)``.

    Parameters
    ----------
    scene : Scene
        Only ``scene.camera.eye`` is used.
    position : array_like of shape (..., 3), float
        World positions (a G-buffer's, or a compact list of points).
    mask : array_like of shape (...), bool, optional
        Where there is a surface; the result is zero elsewhere (the background).

    Returns
    -------
    ndarray of shape (..., 3), float64
    """
    from diffuse import normalize

    position = _as_array(position, "position", last=3)
    v = normalize(np.asarray(scene.camera.eye, dtype=np.float64) - position)
    if mask is not None:
        v = np.where(np.asarray(mask, dtype=bool)[..., None], v, 0.0)
    return v


def light_vectors(light, position):
    """Direction towards one light and the radiance it brings, at every surface point.

    Parameters
    ----------
    light : Light
        Duck-typed by ``kind``: "directional" (direction), "point" (position) or "spot"
        (position, direction, inner_deg, outer_deg); all with ``color`` and ``intensity``.
    position : array_like of shape (..., 3), float
        World positions.

    Returns
    -------
    l : ndarray of shape (..., 3), float64
        Unit vectors towards the light (see 7.3).
    radiance : ndarray of shape (..., 3), float64
        Linear RGB ``color * intensity * spot_factor`` (no attenuation with distance).

    Raises
    ------
    ValueError
        For an unknown light kind.
    """
    from diffuse import directional_light_vector, point_light_vector, spot_light_factor

    position = _as_array(position, "position", last=3)
    strength = np.asarray(light.color, dtype=np.float64) * float(light.intensity)
    kind = getattr(light, "kind", None)
    if kind == "directional":
        l = directional_light_vector(light.direction, position)
        return l, np.broadcast_to(strength, l.shape).copy()
    if kind == "point":
        l = point_light_vector(light.position, position)
        return l, np.broadcast_to(strength, l.shape).copy()
    if kind == "spot":
        l = point_light_vector(light.position, position)
        factor = spot_light_factor(l, light.direction, light.inner_deg, light.outer_deg)
        return l, strength * factor[..., None]
    raise ValueError(f"light.kind: expected 'directional', 'point' or 'spot', got {kind!r}")


def _shade_points(scene, object_id, position, normal):
    """Linear colours (N, 3) of surface points; ``object_id (N,)`` picks each one's material."""
    from cel import cel_shade
    from specular import shade

    colour = np.zeros(position.shape)
    present = np.unique(object_id)
    materials = {int(i): scene.objects[int(i)].material for i in present}
    for i, m in materials.items():
        if m.model not in MATERIAL_MODELS:
            valid = ", ".join(repr(x) for x in MATERIAL_MODELS)
            raise ValueError(f"objects[{i}].material.model: expected one of {valid}, "
                             f"got {m.model!r}")
    lights = [light_vectors(light, position) for light in scene.lights]
    needs_v = any(m.model != "lambert" for m in materials.values())
    v = view_vectors(scene, position) if needs_v else None
    for i, m in materials.items():
        sel = object_id == i
        n = normal[sel]
        albedo = np.asarray(m.albedo, dtype=np.float64)
        if m.model == "cel":
            if len(lights) != 1:
                raise ValueError(f"objects[{i}].material: a 'cel' material needs exactly one "
                                 f"light, the scene has {len(lights)}")
            colour[sel] = cel_shade(n, lights[0][0][sel], v[sel], albedo=albedo,
                                    n_tones=m.n_tones, width=m.outline_width,
                                    line_color=m.line_color)
            continue
        if not lights:  # no light: only the ambient term
            colour[sel] = m.ambient * albedo
            continue
        out = np.zeros(n.shape)
        for index, (l, radiance) in enumerate(lights):
            # The ambient term is added once, with the first light. The lambert model has no
            # specular term and never reads v, so n stands in for it (no v buffer needed).
            out += shade(n, l[sel], n if v is None else v[sel], albedo=albedo,
                         light_color=radiance[sel], ambient=m.ambient if index == 0 else 0.0,
                         ks=m.ks, shininess=m.shininess, model=m.model)
        colour[sel] = out
    return colour


def shade_gbuffer(scene, gb):
    """Deferred shading: light every covered pixel of a G-buffer with its object's material.

    Per pixel, lights summed: ``ambient * albedo + sum radiance * (albedo * lambert + ks * spec)``
    through ``specular.shade`` (the ambient term once), or ``cel.cel_shade`` with the single
    light for a "cel" material. Only the covered pixels are shaded, as compact (N, 3) arrays;
    the view vectors are computed only when a material needs them.

    Parameters
    ----------
    scene : Scene
        Lights, materials (``scene.objects[i].material``) and ``background`` (linear RGB).
    gb : dict
        A G-buffer from :func:`gbuffer` (``mask``, ``object_id``, ``position``, ``normal``).

    Returns
    -------
    ndarray of shape (H, W, 3), float64
        Linear RGB; the background colour outside the mask.
    """
    mask = np.asarray(gb["mask"], dtype=bool)
    image = np.zeros(mask.shape + (3,))
    image[:] = np.asarray(scene.background, dtype=np.float64)
    if mask.any():
        image[mask] = _shade_points(scene, gb["object_id"][mask], gb["position"][mask],
                                    gb["normal"][mask])
    return image


def _gouraud(scene, gb):
    """Per-vertex colours, interpolated over the pixels with the G-buffer's weights."""
    mask = np.asarray(gb["mask"], dtype=bool)
    image = np.zeros(mask.shape + (3,))
    image[:] = np.asarray(scene.background, dtype=np.float64)
    for i in np.unique(gb["object_id"][mask]):
        obj = scene.objects[int(i)]
        sel = mask & (gb["object_id"] == i)
        vertices = np.asarray(obj.vertices, dtype=np.float64)
        faces = np.asarray(obj.faces, dtype=np.int64).reshape(-1, 3)
        face = gb["face_id"][sel]
        if obj.normals is None:  # flat: each corner lit with its face's normal
            normals = np.repeat(_face_normals(vertices, faces)[face], 3, axis=0)
            points = vertices[faces[face]].reshape(-1, 3)
            corner = _shade_points(scene, np.full(len(points), i), points, normals)
            corner = corner.reshape(-1, 3, 3)
        else:
            normals = _unit(np.asarray(obj.normals, dtype=np.float64))
            colours = _shade_points(scene, np.full(len(vertices), i), vertices, normals)
            corner = colours[faces[face]]
        image[sel] = np.einsum("nk,nkc->nc", gb["bary"][sel], corner)
    return image


def _downsample(image, k):
    """Box filter in linear light: the mean of each ``k x k`` block.

    ``(H * k, W * k, ...)`` to ``(H, W, ...)``.
    """
    image = np.asarray(image)
    h, w = image.shape[0] // k, image.shape[1] // k
    return image.reshape(h, k, w, k, *image.shape[2:]).mean(axis=(1, 3))


def render(scene, *, samples=1, shading="pixel", rasterizer=None):
    """Render a scene to a linear RGB image.

    Transform, clip against the near plane, rasterize, interpolate (perspective-correct),
    shade, and with ``samples > 1`` average the samples of each pixel (box filter in linear
    light, on a regular k x k grid of sample positions inside the pixel).

    Parameters
    ----------
    scene : Scene
        Camera, objects, lights, background (see :func:`gbuffer` and :func:`shade_gbuffer`).
    samples : {1, 4, 16}
        Samples per pixel.
    shading : {"pixel", "gouraud"}
        "pixel": lighting evaluated at every pixel (deferred); "gouraud": at the vertices, the
        colours interpolated across the triangles.
    rasterizer : callable, optional
        Replacement for :func:`rasterize` with the same contract.

    Returns
    -------
    ndarray of shape (camera.height, camera.width, 3), float64
        Linear RGB (may exceed 1; encode with ``color.encode_srgb8``).
    """
    k = _samples_factor(samples)
    if shading not in SHADING_MODES:
        valid = ", ".join(repr(s) for s in SHADING_MODES)
        raise ValueError(f"shading: expected one of {valid}, got {shading!r}")
    gb = gbuffer(scene, samples=samples, rasterizer=rasterizer)
    image = shade_gbuffer(scene, gb) if shading == "pixel" else _gouraud(scene, gb)
    return _downsample(image, k) if k > 1 else image
