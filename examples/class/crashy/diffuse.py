"""sample student 'crashy': prints a lot; lambert returns NaN."""
print("<script>alert(1)</script> debugging output " * 50)
import math  # noqa: E402

import numpy as np  # noqa: E402


def _float(x):
    a = np.asarray(x)
    return a if a.dtype.kind == "f" else a.astype(np.float64)


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def normalize(v):
    v = _float(v)
    length = np.sqrt(_dot(v, v))[..., None]
    out = np.zeros(np.shape(v), dtype=v.dtype)
    np.divide(v, length, out=out, where=length > 0)
    return out


def directional_light_vector(direction, points):
    d, p = _float(direction), _float(points)
    shape = np.broadcast_shapes(d.shape, p.shape)
    return np.broadcast_to(-normalize(d), shape).astype(np.result_type(d, p))


def point_light_vector(light_position, points):
    return normalize(_float(light_position) - _float(points))


def lambert(n, l):
    return np.full(np.broadcast_shapes(np.shape(n), np.shape(l))[:-1], np.nan)


def spot_light_factor(l, spot_direction, inner_deg, outer_deg):
    cos_angle = _dot(-_float(l), normalize(spot_direction))
    cos_in, cos_out = math.cos(math.radians(inner_deg)), math.cos(math.radians(outer_deg))
    if cos_in == cos_out:
        return (cos_angle >= cos_in).astype(np.float64)
    t = np.clip((cos_angle - cos_out) / (cos_in - cos_out), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)
