"""7.4 Specular lighting: the reflection vector, Phong, the half vector and Blinn-Phong.

Conventions as in :mod:`diffuse`: array-likes with a last axis of length 3, broadcasting over
leading shapes, float results (float32 input may stay float32), inputs never modified. ``n`` is
the unit outward normal, ``l`` the unit vector towards the light and ``v`` the unit vector
towards the eye; all point away from the surface point.

Shininess
---------
The specular term is a clamped cosine raised to the power ``shininess``. Any shininess from 0 up
to 1e6 and beyond works without overflow, NaN or a NumPy warning: the clamped cosine lies in
[0, 1], so its power does too, and a power too small for a float is simply 0.

``shininess = 0`` follows the convention ``0 ** 0 = 1`` (Python's and NumPy's, and the limit of
``x ** s`` as ``s`` goes to 0 for any ``x > 0``): the clamped cosine is always ``>= 0``, so the
specular term is exactly 1 wherever ``n . l > 0`` (a fully "matte-white" highlight), and 0 where
``n . l <= 0``. :func:`highlight_angle` of 0 is correspondingly 90 degrees.
"""

from __future__ import annotations

import math

import numpy as np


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


def _as_nonnegative(x, name):
    """A finite, non-negative real scalar or array (float64), broadcasting over ``(...)``."""
    a = np.asarray(x)
    if a.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real numbers, got {x!r}")
    a = a.astype(np.float64)
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name}: expected finite values >= 0, got {x!r}")
    return a


### BEGIN SOLUTION module-level helpers of the reference
def _dot(a, b):
    """Dot product over the last axis, broadcasting: ``(..., 3), (..., 3) -> (...)``.

    The three products added left to right, as ``np.sum(a * b, axis=-1)`` adds them (and, like
    it, from +0.0), written out: NumPy reduces over such a short axis many times slower.
    """
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]) + a[..., 2] * b[..., 2] + 0.0


def _specular_power(cosine, facing, shininess):
    """``clip(cosine, 0, 1) ** shininess`` where ``facing``, else 0.

    Rounding can push the dot product of two unit vectors a little past 1, and ``(1 + eps) **
    1e6`` is visibly more than 1 in float32, so the base is clipped to [0, 1]. Then the power
    never exceeds 1; it can only underflow to 0, which is the right answer and not a warning.
    """
    base = np.clip(cosine, 0.0, 1.0)
    if np.ndim(shininess) == 0:  # a plain float keeps float32 input float32 (NEP 50)
        shininess = float(shininess)
    with np.errstate(under="ignore"):
        power = np.power(base, shininess)
    return np.where(facing, power, 0.0).astype(power.dtype)


### END SOLUTION


def reflect(l, n):
    """Mirror ``l`` about the normal ``n``: ``2 (n . l) n - l``.

    Parameters
    ----------
    l : array_like of shape (..., 3), float
        Unit vectors towards the light (pointing away from the surface).
    n : array_like of shape (..., 3), float
        Unit surface normals.

    Returns
    -------
    ndarray of shape broadcast(l, n), float
        The reflected direction, pointing away from the surface on the other side of ``n``
        (for ``n . l > 0``); unit length when ``l`` and ``n`` are. ``n . reflect(l, n) == n . l``
        and ``reflect(reflect(l, n), n) == l``.
    """
    ### BEGIN SOLUTION mirror l about n: 2 (n . l) n - l (it leaves the surface, never enters it)
    l = _as_vectors(l, "l")
    n = _as_vectors(n, "n")
    return 2.0 * _dot(n, l)[..., np.newaxis] * n - l
    ### END SOLUTION


def phong(n, l, v, shininess):
    """Phong specular intensity ``max(v . reflect(l, n), 0) ** shininess``.

    Parameters
    ----------
    n, l, v : array_like of shape (..., 3), float
        Unit normal, unit vector towards the light, unit vector towards the eye.
    shininess : float or array_like of shape (...)
        The exponent, finite and ``>= 0`` (see the module docstring for 0).

    Returns
    -------
    ndarray of shape (...), float
        In [0, 1]; 0 where ``n . l <= 0`` (the light is behind the surface, so nothing is
        mirrored towards the eye).

    Raises
    ------
    ValueError
        If ``shininess`` is negative or not finite.
    """
    ### BEGIN SOLUTION (r . v) clamped at 0, to the power shininess; 0 where n . l <= 0
    n = _as_vectors(n, "n")
    l = _as_vectors(l, "l")
    v = _as_vectors(v, "v")
    shininess = _as_nonnegative(shininess, "shininess")
    return _specular_power(_dot(v, reflect(l, n)), _dot(n, l) > 0.0, shininess)
    ### END SOLUTION


def half_vector(l, v):
    """The unit vector halfway between ``l`` and ``v``: ``normalize(l + v)``.

    Parameters
    ----------
    l, v : array_like of shape (..., 3), float
        Unit vectors towards the light and towards the eye.

    Returns
    -------
    ndarray of shape broadcast(l, v), float
        The half vector; exactly zero where ``l + v`` is the zero vector (``l = -v``, when no
        direction lies halfway), without NaN or warning.
    """
    ### BEGIN SOLUTION normalise l + v (its length is not 1); a zero sum stays zero
    from .diffuse import normalize

    l = _as_vectors(l, "l")
    v = _as_vectors(v, "v")
    total = l + v
    # As in pbrt: test the sum for zero length before normalising, so opposite vectors give a
    # zero half vector by definition rather than by whatever the division would make of it.
    zero = total == 0.0  # (each component on its own: np.all over the last axis is slow)
    opposite = zero[..., 0] & zero[..., 1] & zero[..., 2]
    half = normalize(total)
    half[opposite] = 0.0
    return half
    ### END SOLUTION


def blinn_phong(n, l, v, shininess):
    """Blinn-Phong specular intensity ``max(n . half_vector(l, v), 0) ** shininess``.

    Parameters
    ----------
    n, l, v : array_like of shape (..., 3), float
        Unit normal, unit vector towards the light, unit vector towards the eye.
    shininess : float or array_like of shape (...)
        The exponent, finite and ``>= 0`` (see the module docstring for 0).

    Returns
    -------
    ndarray of shape (...), float
        In [0, 1]; 0 where ``n . l <= 0``. At the same shininess its highlight is wider than
        Phong's (the angle between ``n`` and ``h`` is about half the angle between ``v`` and the
        reflection vector).

    Raises
    ------
    ValueError
        If ``shininess`` is negative or not finite.
    """
    ### BEGIN SOLUTION (n . h) clamped at 0, to the power shininess; 0 where n . l <= 0
    n = _as_vectors(n, "n")
    l = _as_vectors(l, "l")
    v = _as_vectors(v, "v")
    shininess = _as_nonnegative(shininess, "shininess")
    return _specular_power(_dot(n, half_vector(l, v)), _dot(n, l) > 0.0, shininess)
    ### END SOLUTION


def highlight_angle(shininess, threshold=0.8):
    """Half-angle in degrees of the cone around the reflection vector where the highlight is bright.

    The angle ``a`` solves ``cos(a) ** shininess = threshold``, so that ``cos(a) ** shininess >=
    threshold`` exactly for angles up to ``a``: ``a = degrees(arccos(threshold ** (1 /
    shininess)))``. ``highlight_angle(1)`` is about 36.87 and ``highlight_angle(10)`` about 12.06
    (the chapter's two examples); it shrinks as the shininess grows.

    ``shininess = 0`` is defined as 90 degrees: ``cos(a) ** 0 = 1`` meets any threshold for every
    angle up to the horizon (see the module docstring).

    Parameters
    ----------
    shininess : float or array_like
        Finite, ``>= 0``; any shape.
    threshold : float
        The fraction of the peak intensity, strictly between 0 and 1.

    Returns
    -------
    ndarray of the shape of ``shininess``, float64
        Angles in degrees in (0, 90]; accurate for very large shininess too (1e6 gives about
        0.038 degrees).

    Raises
    ------
    ValueError
        If ``shininess`` is negative or not finite, or ``threshold`` is not in (0, 1).
    """
    ### BEGIN SOLUTION solve cos(a) ** s = threshold for a, in degrees; s = 0 on its own
    shininess = _as_nonnegative(shininess, "shininess")
    try:
        t = float(threshold)
    except (TypeError, ValueError):
        raise TypeError(f"threshold: expected a real number, got {threshold!r}") from None
    if not (0.0 < t < 1.0):
        raise ValueError(f"threshold: expected a value strictly between 0 and 1, got {threshold!r}")
    # cos(a) = t ** (1/s) = exp(log(t) / s). For large s that cosine is 1 - tiny, where arccos
    # loses digits; use 1 - cos(a) = -expm1(log(t) / s) and a = 2 arcsin(sqrt((1 - cos a) / 2)),
    # which keeps full precision. A tiny s makes log(t) / s overflow to -inf: cos(a) = 0, 90 deg.
    positive = shininess > 0
    with np.errstate(over="ignore"):
        exponent = np.divide(math.log(t), shininess, out=np.full_like(shininess, -np.inf),
                             where=positive)
    one_minus_cos = -np.expm1(exponent)
    angle = np.degrees(2.0 * np.arcsin(np.sqrt(0.5 * one_minus_cos)))
    return np.where(positive, np.minimum(angle, 90.0), 90.0)
    ### END SOLUTION


### BEGIN SOLUTION module-level dispatch table of the reference
#: model name -> specular term ``f(n, l, v, shininess)``; None for no specular term.
_SPECULAR_MODELS = {
    "phong": phong,
    "blinn": blinn_phong,
    "lambert": None,
}


### END SOLUTION


def shade(n, l, v, *, albedo, light_color=(1, 1, 1), ambient=0.0, ks=1.0, shininess=32.0,
          model="blinn"):
    """Colour of a surface point lit by one light, in linear RGB.

    ``ambient * albedo + light_color * (albedo * lambert(n, l) + ks * specular(n, l, v))``.
    The ambient term is not tied to the light: when several lights are summed, add it once.

    Parameters
    ----------
    n, l, v : array_like of shape (..., 3), float
        Unit normal, unit vector towards the light, unit vector towards the eye.
    albedo : array_like of shape (..., 3), float
        Diffuse surface colour, linear RGB in [0, 1].
    light_color : array_like of shape (..., 3), float
        Linear RGB radiance of the light (colour times intensity, times a spot factor); may be
        a per-pixel buffer.
    ambient : float or array_like of shape (...)
        Ambient fraction of the albedo, ``>= 0``.
    ks : float or array_like of shape (...)
        Specular weight, ``>= 0`` (the highlight takes the light's colour).
    shininess : float or array_like of shape (...)
        Specular exponent, ``>= 0``.
    model : {"blinn", "phong", "lambert"}
        The specular term: :func:`blinn_phong`, :func:`phong`, or none (diffuse only).

    Returns
    -------
    ndarray of shape broadcast(all inputs) + (3,), float
        Linear RGB; may exceed 1 (clipping is the output stage's job).

    Raises
    ------
    ValueError
        For an unknown ``model`` (the message lists the valid ones), a negative or non-finite
        ``ambient``, ``ks`` or ``shininess``, or vectors whose last axis is not 3.
    """
    ### BEGIN SOLUTION ambient * albedo + light colour * (albedo * lambert + ks * specular)
    from .diffuse import lambert

    if not isinstance(model, str) or model not in _SPECULAR_MODELS:
        valid = ", ".join(repr(name) for name in _SPECULAR_MODELS)
        raise ValueError(f"model: expected one of {valid}, got {model!r}")
    n = _as_vectors(n, "n")
    l = _as_vectors(l, "l")
    v = _as_vectors(v, "v")
    albedo = _as_vectors(albedo, "albedo")
    light_color = _as_vectors(light_color, "light_color")
    ambient = _as_nonnegative(ambient, "ambient")[..., np.newaxis]
    ks = _as_nonnegative(ks, "ks")[..., np.newaxis]
    shininess = _as_nonnegative(shininess, "shininess")
    specular_term = _SPECULAR_MODELS[model]
    if specular_term is None:
        specular = np.zeros(np.broadcast_shapes(n.shape, l.shape, v.shape)[:-1])
    else:
        specular = specular_term(n, l, v, shininess)
    diffuse = lambert(n, l)
    return ambient * albedo + light_color * (
        albedo * diffuse[..., np.newaxis] + ks * specular[..., np.newaxis]
    )
    ### END SOLUTION
