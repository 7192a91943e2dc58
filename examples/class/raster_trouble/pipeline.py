"""sample student 'raster_trouble': inclusive edges, affine interpolation, reflect into
the surface."""
import math

import numpy as np


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / math.sqrt(float(v @ v))


def look_at(eye, target, up):
    eye = np.asarray(eye, dtype=np.float64)
    back = _unit(eye - np.asarray(target, dtype=np.float64))
    right = _unit(np.cross(up, back))
    true_up = np.cross(back, right)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = right, true_up, back
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y_deg, aspect, near, far):
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def project(vertices, mvp, width, height):
    v = np.asarray(vertices, dtype=np.float64)
    clip = np.einsum("ij,...j->...i", np.asarray(mvp, dtype=np.float64),
                     np.concatenate([v, np.ones(v.shape[:-1] + (1,))], axis=-1))
    w = clip[..., 3]
    ndc = clip[..., :3] / w[..., None]
    x = (ndc[..., 0] + 1.0) * 0.5 * width
    y = (1.0 - ndc[..., 1]) * 0.5 * height
    depth = (ndc[..., 2] + 1.0) * 0.5
    return np.stack([x, y], axis=-1), depth, w


def edge_function(a, b, p):
    a, b, p = (np.asarray(x, dtype=np.float64) for x in (a, b, p))
    return (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - \
        (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])


def rasterize(xy, depth, faces, width, height):
    xy = np.asarray(xy, dtype=np.float64)
    depth = np.asarray(depth, dtype=np.float64)
    face_id = np.full((height, width), -1, dtype=np.int64)
    bary = np.zeros((height, width, 3))
    zbuf = np.full((height, width), np.inf)
    for t, (i0, i1, i2) in enumerate(np.asarray(faces)):
        v = xy[[i0, i1, i2]]
        area = edge_function(v[0], v[1], v[2])
        if area == 0 or not np.isfinite(area):
            continue
        s = 1.0 if area > 0 else -1.0
        xmin = max(int(math.ceil(v[:, 0].min() - 0.5)), 0)
        xmax = min(int(math.floor(v[:, 0].max() - 0.5)), width - 1)
        ymin = max(int(math.ceil(v[:, 1].min() - 0.5)), 0)
        ymax = min(int(math.floor(v[:, 1].max() - 0.5)), height - 1)
        if xmin > xmax or ymin > ymax:
            continue
        jj, ii = np.meshgrid(np.arange(xmin, xmax + 1), np.arange(ymin, ymax + 1))
        p = np.stack([jj + 0.5, ii + 0.5], axis=-1)
        inside = np.ones(jj.shape, bool)
        weights = []
        for k in range(3):
            a, b = v[(k + 1) % 3], v[(k + 2) % 3]
            e = s * edge_function(a, b, p)
            dx, dy = s * (b - a)
            owns_edge = dy < 0 or (dy == 0 and dx > 0)  # noqa: F841 (computed, then not used)
            inside &= e >= 0  # inclusive on every edge
            weights.append(e / (s * area))
        b0, b1, b2 = weights
        z = b0 * depth[i0] + b1 * depth[i1] + b2 * depth[i2]
        win = inside & (z < zbuf[ii, jj])
        rows, cols = ii[win], jj[win]
        face_id[rows, cols] = t
        zbuf[rows, cols] = z[win]
        bary[rows, cols] = np.stack([b0[win], b1[win], b2[win]], axis=-1)
    return face_id, bary, zbuf


def perspective_correct(bary, w):
    return np.asarray(bary, dtype=np.float64)  # affine: ignores w
    bary, w = np.asarray(bary, dtype=np.float64), np.asarray(w, dtype=np.float64)
    scaled = np.zeros(np.broadcast_shapes(bary.shape, w.shape))
    np.divide(bary, w, out=scaled, where=w != 0)
    total = scaled.sum(axis=-1, keepdims=True)
    out = np.zeros_like(scaled)
    np.divide(scaled, total, out=out, where=total != 0)
    return out


def clip_near(clip_vertices):
    # Sutherland-Hodgman against the single plane z + w = 0, one triangle at a time; the kept
    # polygon (3 or 4 corners) is cut into a fan from its first corner, so the winding stays.
    tris = np.asarray(clip_vertices, dtype=np.float64)
    pieces, sources, weights = [], [], []
    eye3 = np.eye(3)
    for f, tri in enumerate(tris):
        dist = tri[:, 2] + tri[:, 3]
        poly = []  # (point, weight) pairs
        for k in range(3):
            j = (k + 1) % 3
            if dist[k] >= 0:
                poly.append((tri[k], eye3[k]))
            if (dist[k] >= 0) != (dist[j] >= 0):
                # the same formula from the inside end whichever way the edge is walked
                i, o = (k, j) if dist[k] >= 0 else (j, k)
                t = dist[i] / (dist[i] - dist[o])
                poly.append((tri[i] + t * (tri[o] - tri[i]), eye3[i] + t * (eye3[o] - eye3[i])))
        for a in range(1, len(poly) - 1):
            corner = [poly[0], poly[a], poly[a + 1]]
            pieces.append(np.array([c[0] for c in corner]))
            weights.append(np.array([c[1] for c in corner]))
            sources.append(f)
    if not pieces:
        return np.zeros((0, 3, 4)), np.zeros(0, dtype=np.int64), np.zeros((0, 3, 3))
    return np.array(pieces), np.array(sources, dtype=np.int64), np.array(weights)
