"""A compiled rasterizer with exactly the reference's contract and arithmetic.

:func:`rasterize` is a drop-in replacement for ``solutions.pipeline.rasterize`` (the course's
NumPy reference): the same arguments, the same returns, and the same ``face_id``, ``zbuf``
(and ``bary``) bit for bit on the same input. The renderer takes it through its
``rasterizer=`` keyword::

    from autograder import fastraster
    from solutions import pipeline
    image = pipeline.render(scene, rasterizer=fastraster.rasterize)

The reference is vectorised over batches of (triangle, pixel) pairs; this module is the loop a
GPU runs instead, compiled with numba: for every triangle, in index order, walk the pixel
centres of its bounding box, evaluate the three edge functions, and keep the fragment if it is
nearer than what the z-buffer holds. Going through the triangles in index order and replacing
only on a strictly smaller depth is what makes equal depths go to the lower face index.

Bit-for-bit agreement comes from repeating the reference's arithmetic operation for operation
(see its docstring): vertices snapped to 1/256 pixel, each edge's endpoints in one canonical
order (smaller y, then smaller x), ``e = sdx * (py - ay) - sdy * (px - ax)`` with the sign of
the inside folded into ``sdx, sdy``, ``bary_k = e_k / |area_k|`` and depth
the plane through the three vertices anchored at vertex 0,
``(z_0 + dzdy * (py - y_0)) + dzdx * (px - x_0)``. numba does not contract ``a * b - c`` into
a fused multiply-add unless ``fastmath`` is on, so every operation rounds as NumPy's does.

numba is optional. Without it :func:`rasterize` calls the reference itself (same results,
slower); :data:`BACKEND` says which is in use. The first call compiles the kernel (or loads it
from numba's on-disk cache, ``cache=True``: ``__pycache__`` beside this file, or numba's
user-wide cache directory where that is not writable); :func:`warmup` does this on purpose
and returns the seconds it took, so benchmarks can report compilation apart from rendering.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["rasterize", "warmup", "BACKEND", "SUBPIXEL"]

#: Sub-pixel precision of vertex positions: the reference's 8 bits (1/256 pixel).
SUBPIXEL = 256.0
#: Beyond this magnitude a float64 is already a multiple of 1/SUBPIXEL (the reference's limit).
_SNAP_LIMIT = 2.0**44

try:  # numba is an optional accelerator; everything works without it.
    import numba as _numba
except ImportError:  # pragma: no cover - depends on the environment
    _numba = None

#: "numba" when the compiled kernel is used, "numpy" when falling back to the reference.
BACKEND = "numba" if _numba is not None else "numpy"


def _jit(function):
    """``numba.njit`` with an on-disk cache where numba finds a writable place for it.

    Compilation is lazy (first call). Without numba the plain function is returned (never
    called: :func:`rasterize` then delegates to the reference).
    """
    if _numba is None:  # pragma: no cover - depends on the environment
        return function
    try:
        return _numba.njit(cache=True, nogil=True)(function)
    except RuntimeError:  # pragma: no cover - no cache locator: compile in memory only
        return _numba.njit(cache=False, nogil=True)(function)


@_jit
def _edge(px, py, qx, qy, kx, ky):
    """Setup of the edge from ``p`` to ``q`` (the two vertices other than vertex ``k``).

    Returns ``(winding, ax, ay, sdx, sdy, absarea, owns)``: ``winding`` is +-1, or 0 when the
    edge's function vanishes at ``k`` (a degenerate triangle); ``a`` is the canonical first
    endpoint (smaller y, then smaller x); ``sdx, sdy`` the edge vector times the sign ``s``
    that makes the edge function positive inside; ``absarea`` its absolute value at ``k``;
    ``owns`` whether the top-left rule gives the edge's own pixel centres to this triangle.
    """
    swap = (py > qy) or (py == qy and px > qx)
    if swap:
        ax, ay, bx, by = qx, qy, px, py
    else:
        ax, ay, bx, by = px, py, qx, qy
    dx = bx - ax
    dy = by - ay
    area = dx * (ky - ay) - dy * (kx - ax)
    if not (area > 0.0 or area < 0.0):  # zero (or NaN): nothing to draw
        return 0.0, ax, ay, 0.0, 0.0, 0.0, False
    s = 1.0 if area > 0.0 else -1.0
    # Top-left rule: the inward normal s * (-dy, dx) points right (a left edge), or the edge
    # is horizontal with the interior below it (a top edge; y points down).
    gx = -s * dy
    gy = s * dx
    owns = gx > 0.0 or (gx == 0.0 and gy > 0.0)
    return (-s if swap else s), ax, ay, s * dx, s * dy, abs(area), owns


@_jit
def _pixel_range(lo, hi, size):
    """First and last index ``n`` in ``0..size-1`` with ``lo <= n + 0.5 <= hi``."""
    first = max(int(np.ceil(min(max(lo - 0.5, -1.0), float(size)))), 0)
    last = min(int(np.floor(min(max(hi - 0.5, -1.0), float(size)))), size - 1)
    return first, last


@_jit
def _kernel(xs, ys, zs, faces, width, height, face_id, bary, zbuf):  # pragma: no cover
    """The compiled loop: fills ``face_id``, ``bary``, ``zbuf`` (initially -1, 0, inf).

    ``xs, ys`` are the snapped vertex coordinates, ``zs`` the depths, ``faces (F, 3) int64``.
    """
    for f in range(faces.shape[0]):
        v0, v1, v2 = faces[f, 0], faces[f, 1], faces[f, 2]
        x0, y0, z0 = xs[v0], ys[v0], zs[v0]
        x1, y1, z1 = xs[v1], ys[v1], zs[v1]
        x2, y2, z2 = xs[v2], ys[v2], zs[v2]
        if not (np.isfinite(x0) and np.isfinite(y0) and np.isfinite(z0)
                and np.isfinite(x1) and np.isfinite(y1) and np.isfinite(z1)
                and np.isfinite(x2) and np.isfinite(y2) and np.isfinite(z2)):
            continue
        # Edge k is opposite vertex k and runs between the other two.
        w0, ax0, ay0, sdx0, sdy0, area0, own0 = _edge(x1, y1, x2, y2, x0, y0)
        w1, ax1, ay1, sdx1, sdy1, area1, own1 = _edge(x2, y2, x0, y0, x1, y1)
        w2, ax2, ay2, sdx2, sdy2, area2, own2 = _edge(x0, y0, x1, y1, x2, y2)
        if w0 == 0.0 or w1 != w0 or w2 != w0:
            continue
        j0, j1 = _pixel_range(min(x0, min(x1, x2)), max(x0, max(x1, x2)), width)
        i0, i1 = _pixel_range(min(y0, min(y1, y2)), max(y0, max(y1, y2)), height)
        if j0 > j1 or i0 > i1:
            continue
        # Depth is the plane through the three vertices, anchored at vertex 0 (face order).
        ex1, ey1, ez1 = x1 - x0, y1 - y0, z1 - z0
        ex2, ey2, ez2 = x2 - x0, y2 - y0, z2 - z0
        det = ex1 * ey2 - ex2 * ey1
        dzdx = 0.0
        dzdy = 0.0
        if det != 0.0:
            dzdx = (ez1 * ey2 - ez2 * ey1) / det
            dzdy = (ex1 * ez2 - ex2 * ez1) / det
        for i in range(i0, i1 + 1):
            pyc = i + 0.5
            across0 = sdx0 * (pyc - ay0)
            across1 = sdx1 * (pyc - ay1)
            across2 = sdx2 * (pyc - ay2)
            zrow = z0 + dzdy * (pyc - y0)
            for j in range(j0, j1 + 1):
                pxc = j + 0.5
                e0 = across0 - sdy0 * (pxc - ax0)
                if not (e0 > 0.0 or (own0 and e0 >= 0.0)):
                    continue
                e1 = across1 - sdy1 * (pxc - ax1)
                if not (e1 > 0.0 or (own1 and e1 >= 0.0)):
                    continue
                e2 = across2 - sdy2 * (pxc - ax2)
                if not (e2 > 0.0 or (own2 and e2 >= 0.0)):
                    continue
                z = zrow + dzdx * (pxc - x0)
                # Strictly nearer replaces (earlier = lower index wins ties); an infinite depth
                # still claims an empty pixel, as the reference's resolve does. NaN never wins.
                if z < zbuf[i, j] or (z == zbuf[i, j] and face_id[i, j] < 0):
                    zbuf[i, j] = z
                    face_id[i, j] = f
                    bary[i, j, 0] = e0 / area0
                    bary[i, j, 1] = e1 / area1
                    bary[i, j, 2] = e2 / area2


_COMPILE_SECONDS = None


def _check_inputs(xy, depth, faces, width, height):
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ValueError(f"{name}: expected a positive integer, got {value!r}")
    arrays = []
    for name, value, ndim in (("xy", xy, 2), ("depth", depth, 1)):
        try:
            a = np.asarray(value)
        except (TypeError, ValueError) as exc:
            got = type(value).__name__
            raise TypeError(f"{name}: expected a numeric array, got {got}") from exc
        if not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
            raise TypeError(f"{name}: expected a real numeric array, got dtype {a.dtype}")
        if a.ndim != ndim:
            raise ValueError(f"{name}: expected {ndim} dimensions, got shape {a.shape}")
        arrays.append(a.astype(np.float64))
    xy, depth = arrays
    if xy.shape[-1] != 2:
        raise ValueError(f"xy: expected shape (V, 2), got {xy.shape}")
    if depth.shape[0] != xy.shape[0]:
        raise ValueError(f"depth: expected shape ({xy.shape[0]},) like xy, got {depth.shape}")
    faces = np.asarray(faces)
    if faces.size == 0:
        faces = faces.reshape(0, 3).astype(np.int64)
    if not np.issubdtype(faces.dtype, np.integer):
        raise TypeError(f"faces: expected an integer array, got dtype {faces.dtype}")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"faces: expected shape (F, 3), got {faces.shape}")
    if faces.size and (faces.min() < 0 or faces.max() >= xy.shape[0]):
        raise ValueError(f"faces: expected indices in 0..{xy.shape[0] - 1}, got "
                         f"{faces.min()}..{faces.max()}")
    return xy, depth, np.ascontiguousarray(faces, dtype=np.int64), int(width), int(height)


def _snap(xy):
    """The reference's snapping to 1/SUBPIXEL pixel (round half to even), huge values kept."""
    with np.errstate(over="ignore", invalid="ignore"):
        return np.where(np.abs(xy) < _SNAP_LIMIT, np.rint(xy * SUBPIXEL) / SUBPIXEL, xy)


def rasterize(xy, depth, faces, width, height):
    """Scan-convert triangles into per-pixel face ids, barycentrics and depths (a z-buffer).

    Same contract as ``solutions.pipeline.rasterize``: a pixel (row ``i``, column ``j``) is
    covered when its centre ``(j + 0.5, i + 0.5)`` is inside the triangle (either winding),
    a centre exactly on an edge only for the triangle whose top or left edge it is; the
    nearest fragment wins, equal depths go to the lower face index.

    Parameters
    ----------
    xy : array_like of shape (V, 2), float
        Vertex pixel coordinates (x right, y down).
    depth : array_like of shape (V,), float
        Vertex depths, smaller is nearer (not range-checked).
    faces : array_like of shape (F, 3), int
        Vertex indices of each triangle.
    width, height : int
        Image size in pixels.

    Returns
    -------
    face_id : ndarray of shape (height, width), int64
        Index of the visible triangle, -1 for background.
    bary : ndarray of shape (height, width, 3), float64
        Screen-space barycentric weights of the pixel centre (zero on background).
    zbuf : ndarray of shape (height, width), float64
        Interpolated depth of the visible triangle, inf on background.

    Raises
    ------
    ValueError, TypeError
        For arrays of the wrong shape or dtype, indices out of range or a non-positive size.
    """
    if _numba is None:
        from solutions.pipeline import rasterize as reference

        return reference(xy, depth, faces, width, height)
    xy, depth, faces, width, height = _check_inputs(xy, depth, faces, width, height)
    snapped = _snap(xy)
    xs = np.ascontiguousarray(snapped[:, 0])
    ys = np.ascontiguousarray(snapped[:, 1])
    face_id = np.full((height, width), -1, dtype=np.int64)
    bary = np.zeros((height, width, 3))
    zbuf = np.full((height, width), np.inf)
    _kernel(xs, ys, np.ascontiguousarray(depth), faces, width, height, face_id, bary, zbuf)
    return face_id, bary, zbuf


def warmup() -> float:
    """Compile (or load from the disk cache) the kernel now; seconds it took.

    Returns 0.0 with the NumPy fallback. Later calls return the first call's time.
    """
    global _COMPILE_SECONDS
    if _numba is None:
        return 0.0
    if _COMPILE_SECONDS is None:
        start = time.perf_counter()
        rasterize(np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]]), np.zeros(3),
                  np.array([[0, 1, 2]]), 2, 2)
        _COMPILE_SECONDS = time.perf_counter() - start
    return _COMPILE_SECONDS
