"""sample student 'sign_slips': flipped cross product, no area weighting, outline without
abs, tones off by one, no y flip."""
from collections import deque

import numpy as np


def _unit_rows(v):
    length = np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]
    out = np.zeros_like(v)
    np.divide(v, length, out=out, where=length > 0)
    return out


def triangle_normal(p0, p1, p2):
    p0, p1, p2 = (np.asarray(p, dtype=np.float64) for p in (p0, p1, p2))
    return _unit_rows(np.cross(p2 - p0, p1 - p0))  # operands swapped


def face_normals(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    return triangle_normal(v[f[:, 0]], v[f[:, 1]], v[f[:, 2]])


def vertex_normals(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    acc = np.zeros_like(v)
    for a, b, c in f:
        area_vector = triangle_normal(v[a], v[b], v[c])  # unit: no area weighting
        acc[a] += area_vector
        acc[b] += area_vector
        acc[c] += area_vector
    return _unit_rows(acc)


def orient_outward(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = [list(map(int, row)) for row in np.asarray(faces)]
    edge_faces = {}
    for i, (a, b, c) in enumerate(f):
        for e in ((a, b), (b, c), (c, a)):
            edge_faces.setdefault(frozenset(e), []).append(i)
    seen = [False] * len(f)
    for start in range(len(f)):
        if seen[start]:
            continue
        seen[start] = True
        component = [start]
        queue = deque([start])
        while queue:
            i = queue.popleft()
            a, b, c = f[i]
            for x, y in ((a, b), (b, c), (c, a)):
                for j in edge_faces[frozenset((x, y))]:
                    if seen[j]:
                        continue
                    p, q, r = f[j]
                    if (x, y) in ((p, q), (q, r), (r, p)):  # walked the same way: flip it
                        f[j] = [p, r, q]
                    seen[j] = True
                    component.append(j)
                    queue.append(j)
        volume = 0.0
        for i in component:
            a, b, c = f[i]
            volume += float(np.dot(v[a], np.cross(v[b], v[c])))
        if volume < 0:
            for i in component:
                a, b, c = f[i]
                f[i] = [a, c, b]
    return np.array(f, dtype=np.int64).reshape(-1, 3)
