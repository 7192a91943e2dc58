"""sample student 'gamma_shortcuts': pow(1/2.2) instead of the sRGB curve, unclamped
lambert, unnormalised half vector."""
import numpy as np

WEIGHTS = np.array([0.2126, 0.7152, 0.0722])


def _float(x):
    a = np.asarray(x)
    return a if a.dtype.kind == "f" else a.astype(np.float64)


def scale_rgb(c8, k):
    c = np.asarray(c8, dtype=np.float64) * k
    return np.clip(np.floor(c + 0.5), 0, 255).astype(np.int64)


def srgb_to_linear(c):
    c = _float(c)
    return np.power(np.maximum(c, 0.0), 2.2)  # the "gamma 2.2" shortcut


def linear_to_srgb(c):
    c = np.clip(_float(c), 0.0, 1.0)
    return np.power(c, 1 / 2.2)  # the "gamma 2.2" shortcut


def encode_srgb8(linear):
    s = linear_to_srgb(linear)
    return np.floor(255.0 * s + 0.5).astype(np.uint8)


def decode_srgb8(c8):
    return srgb_to_linear(np.asarray(c8, dtype=np.float64) / 255.0)


def luminance(linear):
    lin = _float(linear)
    return np.einsum("...c,c->...", lin, WEIGHTS.astype(lin.dtype))


def brighten(c8, k):
    lin = decode_srgb8(c8) * k
    top = lin.max(axis=-1, keepdims=True)
    factor = np.ones_like(top)
    np.divide(1.0, top, out=factor, where=top > 1.0)
    return encode_srgb8(lin * factor)
