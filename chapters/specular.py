# specular.py: your code for section 7.4.
# Write the body of every function that still raises NotImplementedError; the message in
# the raise says what the function must do, and its docstring what it takes and returns.
# Keep the names, arguments and docstrings: the grader imports this file, calls each
# function on inputs of its own and compares the results with the reference's.
# `python selfcheck.py` and the notebook's self-check run a public sample of those checks.
# (Made from solutions/specular.py by `lightlab stubs`.)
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
    # YOUR CODE HERE
    raise NotImplementedError('reflect: mirror l about n: 2 (n . l) n - l (it leaves the surface, never enters it)')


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
    # YOUR CODE HERE
    raise NotImplementedError('phong: (r . v) clamped at 0, to the power shininess; 0 where n . l <= 0')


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
    # YOUR CODE HERE
    raise NotImplementedError('half_vector: normalise l + v (its length is not 1); a zero sum stays zero')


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
    # YOUR CODE HERE
    raise NotImplementedError('blinn_phong: (n . h) clamped at 0, to the power shininess; 0 where n . l <= 0')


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
    # YOUR CODE HERE
    raise NotImplementedError('highlight_angle: solve cos(a) ** s = threshold for a, in degrees; s = 0 on its own')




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
    # YOUR CODE HERE
    raise NotImplementedError('shade: ambient * albedo + light colour * (albedo * lambert + ks * specular)')
