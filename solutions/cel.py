"""7.5 Cel ("cell" or toon) shading: silhouette lines and a few flat tones.

A pixel lies on the line where the surface turns away from the eye, i.e. where the normal is
nearly perpendicular to the view vector: ``abs(n . v) < width``. Every other pixel gets one of
``n_tones`` flat shades of its albedo, chosen by quantising the Lambert intensity.

Conventions as in :mod:`diffuse`: vectors are array-likes with a last axis of length 3,
broadcasting over leading shapes; colours are linear RGB floats; inputs are never modified.
A zero normal or view vector has ``n . v = 0`` and so counts as on the line: callers mask out
the background themselves.
"""

from __future__ import annotations

import numpy as np

#: Upper bound on ``n_tones``. Intensities are at best float64, and the index is computed as
#: ``floor(intensity * n_tones)`` in float64, exact for products below 2**53; far fewer tones
#: than that can ever be told apart, so 2**31 is a generous, safe cap.
MAX_TONES = 2**31


def _as_vectors(x, name):
    """``x`` as a float array of shape ``(..., 3)``; integers become float64, float32 stays."""
    a = np.asarray(x)
    if a.dtype.kind in "biu":
        a = a.astype(np.float64)
    elif a.dtype.kind != "f":
        raise TypeError(f"{name}: expected real numbers, got an array of dtype {a.dtype}")
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name}: expected an array-like of shape (..., 3), got shape {a.shape}")
    return a


def _as_tones(n_tones):
    """``n_tones`` as a Python int in [1, MAX_TONES]."""
    if isinstance(n_tones, bool) or not isinstance(n_tones, int | np.integer):
        raise TypeError(f"n_tones: expected an integer, got {n_tones!r}")
    if not (1 <= n_tones <= MAX_TONES):
        raise ValueError(f"n_tones: expected an integer in [1, {MAX_TONES}], got {n_tones!r}")
    return int(n_tones)


def _as_width(width):
    """``width`` as a finite Python float >= 0."""
    try:
        value = float(width)
    except (TypeError, ValueError):
        raise TypeError(f"width: expected a real number, got {width!r}") from None
    if not (0.0 <= value < float("inf")):
        raise ValueError(f"width: expected a finite number >= 0, got {width!r}")
    return value


### BEGIN SOLUTION module-level helpers of the reference
def _dot(a, b):
    """Dot product over the last axis, broadcasting: ``(..., 3), (..., 3) -> (...)``.

    The three products added left to right, as ``np.sum(a * b, axis=-1)`` adds them (and, like
    it, from +0.0), written out: NumPy reduces over such a short axis many times slower.
    """
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]) + a[..., 2] * b[..., 2] + 0.0


### END SOLUTION


def outline_mask(n, v, width=0.2):
    """Which pixels lie on the silhouette line: ``abs(n . v) < width``.

    Parameters
    ----------
    n : array_like of shape (..., 3), float
        Unit surface normals.
    v : array_like of shape (..., 3), float
        Unit vectors towards the eye.
    width : float
        Line width as a bound on ``abs(n . v)``, finite and ``>= 0``; 0 draws no line, and
        anything above 1 covers everything. The comparison is strict.

    Returns
    -------
    ndarray of shape (...), bool
        True on the line. The absolute value makes a surface seen edge-on from either side
        (front or back face) count alike.
    """
    ### BEGIN SOLUTION |n . v| below the width: the normal nearly perpendicular to the view
    n = _as_vectors(n, "n")
    v = _as_vectors(v, "v")
    width = _as_width(width)
    return np.abs(_dot(n, v)) < width
    ### END SOLUTION


def tone_index(intensity, n_tones):
    """Which of ``n_tones`` flat tones an intensity falls into.

    ``floor(clip(intensity, 0, 1) * n_tones)``, capped at ``n_tones - 1`` so that intensity 1
    lands in the brightest tone rather than one past it. Tone ``k`` covers intensities in
    ``[k / n_tones, (k + 1) / n_tones)`` (the last one includes 1).

    Parameters
    ----------
    intensity : float or array_like of any shape
        Intensities, usually Lambert values in [0, 1]; values outside are clipped, and NaN is
        treated as 0 (the darkest tone), since an integer cannot hold NaN.
    n_tones : int
        Number of tones, ``1 <= n_tones <= MAX_TONES``.

    Returns
    -------
    ndarray of the shape of ``intensity``, int64
        Indices in ``0 .. n_tones - 1``.

    Raises
    ------
    TypeError, ValueError
        If ``n_tones`` is not an integer in range, or ``intensity`` is not real.
    """
    ### BEGIN SOLUTION clip to [0, 1], times n_tones, round down (not to nearest), cap the top
    n_tones = _as_tones(n_tones)
    x = np.asarray(intensity)
    if x.dtype.kind not in "biuf":
        raise TypeError(f"intensity: expected real numbers, got an array of dtype {x.dtype}")
    # fmax/fmin (not clip) ignore NaN, so NaN becomes 0 here instead of an invalid cast.
    x = np.fmin(np.fmax(x.astype(np.float64), 0.0), 1.0)
    index = np.floor(x * n_tones).astype(np.int64)
    return np.minimum(index, n_tones - 1)
    ### END SOLUTION


def cel_shade(n, l, v, *, albedo, n_tones=3, width=0.2, line_color=(1, 1, 1)):
    """Cel-shaded colour in linear RGB: a line colour on the silhouette, flat tones elsewhere.

    Off the line the colour is ``albedo * (tone_index(lambert(n, l), n_tones) + 1) / n_tones``:
    the darkest tone is ``albedo / n_tones`` (never black) and the brightest is the albedo.

    Parameters
    ----------
    n, l, v : array_like of shape (..., 3), float
        Unit normal, unit vector towards the light, unit vector towards the eye.
    albedo : array_like of shape (..., 3), float
        Surface colour, linear RGB.
    n_tones : int
        Number of tones, ``>= 1``.
    width : float
        Line width as in :func:`outline_mask`.
    line_color : array_like of shape (..., 3), float
        Colour of the line, linear RGB.

    Returns
    -------
    ndarray of shape broadcast(all inputs) + (3,), float
        Linear RGB.
    """
    ### BEGIN SOLUTION line colour on the outline, else albedo times its tone (diffuse.lambert)
    from .diffuse import lambert

    n = _as_vectors(n, "n")
    l = _as_vectors(l, "l")
    v = _as_vectors(v, "v")
    albedo = _as_vectors(albedo, "albedo")
    line_color = _as_vectors(line_color, "line_color")
    n_tones = _as_tones(n_tones)
    on_line = outline_mask(n, v, width)
    # Tone k of n shows (k + 1) / n of the albedo, so even the unlit side keeps some colour.
    level = (tone_index(lambert(n, l), n_tones) + 1) / n_tones
    toned = albedo * level[..., np.newaxis]
    return np.where(on_line[..., np.newaxis], line_color, toned)
    ### END SOLUTION
