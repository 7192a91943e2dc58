"""7.5 cel shading (sample class: 'perfect')."""
import numpy as np
from diffuse import lambert


def outline_mask(n, v, width=0.2):
    return np.abs(np.einsum("...i,...i->...", np.asarray(n, float), np.asarray(v, float))) < width


def tone_index(intensity, n_tones):
    x = np.clip(np.asarray(intensity, dtype=np.float64), 0.0, 1.0)
    return np.minimum(np.floor(x * n_tones), n_tones - 1).astype(np.int64)


def cel_shade(n, l, v, *, albedo, n_tones=3, width=0.2, line_color=(1, 1, 1)):
    level = (tone_index(lambert(n, l), n_tones) + 1) / n_tones
    toned = np.asarray(albedo, dtype=np.float64) * level[..., None]
    line = outline_mask(n, v, width)[..., None]
    return np.where(line, np.asarray(line_color, dtype=np.float64), toned)
