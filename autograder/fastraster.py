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


def _kernel_source(xs, ys, zs, faces, width, height, face_id, bary, zbuf):  # pragma: no cover
    """The compiled loop (plain Python, numba-compatible). Fills the three output buffers.

    ``xs, ys`` are the snapped vertex coordinates, ``zs`` the depths, ``faces (F, 3) int64``.
    Outputs start as -1 / 0 / inf. Not executed by the interpreter (too slow); see
    :func:`_compiled`.
    """
    n_faces = faces.shape[0]
    vx = np.zeros(3)
    vy = np.zeros(3)
    vz = np.zeros(3)
    sdx = np.zeros(3)
    sdy = np.zeros(3)
    ax = np.zeros(3)
    ay = np.zeros(3)
    absarea = np.zeros(3)
    owns = np.zeros(3, dtype=np.bool_)
    for f in range(n_faces):
        finite = True
        for c in range(3):
            v = faces[f, c]
            vx[c] = xs[v]
            vy[c] = ys[v]
            vz[c] = zs[v]
            if not (np.isfinite(vx[c]) and np.isfinite(vy[c]) and np.isfinite(vz[c])):
                finite = False
        if not finite:
            continue
        # Edge k is opposite vertex k, from vertex k+1 to k+2, endpoints in canonical order.
        drawable = True
        winding0 = 0.0
        for k in range(3):
            p = (k + 1) % 3
            q = (k + 2) % 3
            px, py, qx, qy = vx[p], vy[p], vx[q], vy[q]
            swap = (py > qy) or (py == qy and px > qx)
            if swap:
                a_x, a_y, b_x, b_y = qx, qy, px, py
            else:
                a_x, a_y, b_x, b_y = px, py, qx, qy
            dx = b_x - a_x
            dy = b_y - a_y
            area = dx * (vy[k] - a_y) - dy * (vx[k] - a_x)
            if area == 0.0:
                drawable = False
                break
            s = 1.0 if area > 0.0 else -1.0
            winding = -s if swap else s
            if k == 0:
                winding0 = winding
            elif winding != winding0:
                drawable = False
                break
            ax[k] = a_x
            ay[k] = a_y
            sdx[k] = s * dx
            sdy[k] = s * dy
            absarea[k] = abs(area)
            # Top-left rule: the inward normal s * (-dy, dx) points right (a left edge), or
            # the edge is horizontal with the interior below it (a top edge; y down).
            gx = -s * dy
            gy = s * dx
            owns[k] = gx > 0.0 or (gx == 0.0 and gy > 0.0)
        if not drawable:
            continue
        # Pixel centres j + 0.5 inside [xmin, xmax] (clip first: no huge float -> int).
        xmin = min(vx[0], min(vx[1], vx[2]))
        xmax = max(vx[0], max(vx[1], vx[2]))
        ymin = min(vy[0], min(vy[1], vy[2]))
        ymax = max(vy[0], max(vy[1], vy[2]))
        j0 = max(int(np.ceil(min(max(xmin - 0.5, -1.0), float(width)))), 0)
        j1 = min(int(np.floor(min(max(xmax - 0.5, -1.0), float(width)))), width - 1)
        i0 = max(int(np.ceil(min(max(ymin - 0.5, -1.0), float(height)))), 0)
        i1 = min(int(np.floor(min(max(ymax - 0.5, -1.0), float(height)))), height - 1)
        if j0 > j1 or i0 > i1:
            continue
        # Depth is the plane through the three vertices, anchored at vertex 0 (face order).
        ex1 = vx[1] - vx[0]
        ey1 = vy[1] - vy[0]
        ez1 = vz[1] - vz[0]
        ex2 = vx[2] - vx[0]
        ey2 = vy[2] - vy[0]
        ez2 = vz[2] - vz[0]
        det = ex1 * ey2 - ex2 * ey1
        dzdx = 0.0
        dzdy = 0.0
        if det != 0.0:
            dzdx = (ez1 * ey2 - ez2 * ey1) / det
            dzdy = (ex1 * ez2 - ex2 * ez1) / det
        for i in range(i0, i1 + 1):
            pyc = i + 0.5
            across0 = sdx[0] * (pyc - ay[0])
            across1 = sdx[1] * (pyc - ay[1])
            across2 = sdx[2] * (pyc - ay[2])
            zrow = vz[0] + dzdy * (pyc - vy[0])
            for j in range(j0, j1 + 1):
                pxc = j + 0.5
                e0 = across0 - sdy[0] * (pxc - ax[0])
                if not (e0 > 0.0 or (owns[0] and e0 >= 0.0)):
                    continue
                e1 = across1 - sdy[1] * (pxc - ax[1])
                if not (e1 > 0.0 or (owns[1] and e1 >= 0.0)):
                    continue
                e2 = across2 - sdy[2] * (pxc - ax[2])
                if not (e2 > 0.0 or (owns[2] and e2 >= 0.0)):
                    continue
                b0 = e0 / absarea[0]
                b1 = e1 / absarea[1]
                b2 = e2 / absarea[2]
                z = zrow + dzdx * (pxc - vx[0])
                # Strictly nearer replaces (earlier = lower index wins ties); an infinite depth
                # still claims an empty pixel, as the reference's resolve does. NaN never wins.
                if z < zbuf[i, j] or (z == zbuf[i, j] and face_id[i, j] < 0):
                    zbuf[i, j] = z
                    face_id[i, j] = f
                    bary[i, j, 0] = b0
                    bary[i, j, 1] = b1
                    bary[i, j, 2] = b2


_COMPILED = None
_COMPILE_SECONDS = None


def _compiled():
    """The numba dispatcher, built on first use (cached on disk where numba can write)."""
    global _COMPILED
    if _COMPILED is None:
        try:
            _COMPILED = _numba.njit(cache=True, nogil=True)(_kernel_source)
        except RuntimeError:  # no writable cache location at all: compile in memory only
            _COMPILED = _numba.njit(cache=False, nogil=True)(_kernel_source)
    return _COMPILED


def _check_inputs(xy, depth, faces, width, height):
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ValueError(f"{name}: expected a positive integer, got {value!r}")
    arrays = []
    for name, value, ndim in (("xy", xy, 2), ("depth", depth, 1)):
        try:
            a = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{name}: expected a numeric array, got {type(value).__name__}") from exc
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
    _compiled()(xs, ys, np.ascontiguousarray(depth), faces, width, height, face_id, bary, zbuf)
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
