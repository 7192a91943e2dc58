"""7.4 specular lighting (sample class: 'perfect')."""
import numpy as np
from diffuse import lambert, normalize


def _float(x):
    a = np.asarray(x)
    return a if a.dtype.kind == "f" else a.astype(np.float64)


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def reflect(l, n):
    l, n = _float(l), _float(n)
    return l - 2.0 * _dot(n, l)[..., None] * n  # mirrored into the surface


def _power(cosine, lit, shininess):
    base = np.clip(cosine, 0.0, 1.0)
    with np.errstate(under="ignore"):
        p = base ** (float(shininess) if np.ndim(shininess) == 0 else shininess)
    return np.where(lit, p, 0.0).astype(p.dtype)


def phong(n, l, v, shininess):
    n, l, v = _float(n), _float(l), _float(v)
    return _power(_dot(v, reflect(l, n)), _dot(n, l) > 0, shininess)


def half_vector(l, v):
    return normalize(_float(l) + _float(v))


def blinn_phong(n, l, v, shininess):
    n, l, v = _float(n), _float(l), _float(v)
    return _power(_dot(n, half_vector(l, v)), _dot(n, l) > 0, shininess)


def highlight_angle(shininess, threshold=0.8):
    s = np.asarray(shininess, dtype=np.float64)
    with np.errstate(divide="ignore"):
        one_minus_cos = -np.expm1(np.log(threshold) / s)  # 1 - threshold ** (1 / s)
    # acos(x) = 2 asin(sqrt((1 - x) / 2)) keeps its precision for x near 1
    return np.degrees(2.0 * np.arcsin(np.sqrt(np.clip(one_minus_cos, 0.0, 1.0) / 2.0)))


def shade(n, l, v, *, albedo, light_color=(1, 1, 1), ambient=0.0, ks=1.0, shininess=32.0,
          model="blinn"):
    terms = {"phong": phong, "blinn": blinn_phong}
    if model not in terms:
        raise ValueError(f"model: expected 'phong' or 'blinn', got {model!r}")
    albedo = _float(albedo)
    light_color = _float(light_color)
    diffuse = albedo * lambert(n, l)[..., None]
    spec = np.asarray(ks)[..., None] * terms[model](n, l, v, shininess)[..., None]
    return np.asarray(ambient)[..., None] * albedo + light_color * (diffuse + spec)
