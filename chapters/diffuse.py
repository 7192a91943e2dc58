# diffuse.py: your code for section 7.3.
# Write the body of every function that still raises NotImplementedError; the message in
# the raise says what the function must do, and its docstring what it takes and returns.
# Keep the names, arguments and docstrings: the grader imports this file, calls each
# function on inputs of its own and compares the results with the reference's.
# `python selfcheck.py` and the notebook's self-check run a public sample of those checks.
# (Made from solutions/diffuse.py by `lightlab stubs`.)
"""7.3 Diffuse lighting: light vectors and Lambert's cosine law.

Every function takes array-likes whose last axis has length 3 and broadcasts over any leading
shape, so one call shades a single point, a list of points or a whole ``(H, W, 3)`` buffer.
Results are floating point: ``float64`` for float64 (or integer) input, ``float32`` for float32
input. Inputs are never modified.

Directions follow the course convention: they point *away* from the surface point. ``n`` is the
unit outward normal and ``l`` the unit vector from the point towards the light. ``lambert`` and
``spot_light_factor`` expect unit vectors (as made by :func:`normalize`) and do not normalise
them again.

Degenerate input gives zero, never NaN, inf or a NumPy warning: a zero vector normalises to the
zero vector, and a point at a point light's own position gets the zero light vector (so it
receives no diffuse light). NaN in the input is the caller's problem and may propagate.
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


def _as_angle(x, name):
    """A finite angle in degrees in [0, 180] as a Python float."""
    try:
        value = float(x)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a real number of degrees, got {x!r}") from None
    if not (0.0 <= value <= 180.0):
        raise ValueError(f"{name}: expected an angle in degrees in [0, 180], got {x!r}")
    return value




def normalize(v):
    """Unit vector along ``v``; the zero vector for a zero vector.

    Parameters
    ----------
    v : array_like of shape (..., 3), float
        Any vectors. Components may be as large as 1e300 or as small as 1e-300 (or the float32
        equivalents): the result must still have unit length, without overflow or underflow.

    Returns
    -------
    ndarray of shape (..., 3), float
        ``v / |v|``, and exactly ``(0, 0, 0)`` where ``v`` is the zero vector (no warning).
        float32 input gives float32 output.
    """
    # YOUR CODE HERE
    raise NotImplementedError('normalize: divide by the length; the zero vector stays zero; mind huge and tiny values')


def directional_light_vector(direction, points):
    """Light vector ``l`` of a directional light, the same at every point.

    Parameters
    ----------
    direction : array_like of shape (..., 3), float
        The direction the light *travels* (from the light into the scene); need not be unit.
    points : array_like of shape (..., 3), float
        Surface points; only their shape matters (a directional light is infinitely far away).

    Returns
    -------
    ndarray of shape broadcast(direction, points), float
        ``-normalize(direction)`` repeated over the points (a writable array). A zero
        ``direction`` gives zero vectors.
    """
    # YOUR CODE HERE
    raise NotImplementedError('directional_light_vector: l points towards the light: minus the direction it travels, unit length')


def point_light_vector(light_position, points):
    """Light vector ``l`` of a point (or spot) light at each surface point.

    Parameters
    ----------
    light_position : array_like of shape (..., 3), float
        World position of the light.
    points : array_like of shape (..., 3), float
        World positions of the surface points.

    Returns
    -------
    ndarray of shape broadcast(light_position, points), float
        ``normalize(light_position - points)``: unit vectors from each point towards the light;
        the zero vector at the light's own position.
    """
    # YOUR CODE HERE
    raise NotImplementedError('point_light_vector: from the point towards the light (L - P), unit length')


def lambert(n, l):
    """Diffuse (Lambert) intensity ``max(n . l, 0)``.

    Parameters
    ----------
    n : array_like of shape (..., 3), float
        Unit surface normals.
    l : array_like of shape (..., 3), float
        Unit vectors towards the light.

    Returns
    -------
    ndarray of shape (...), float
        The cosine of the angle between ``n`` and ``l``, clamped at zero: 1 for light straight
        along the normal, 0 at 90 degrees and for light from behind the surface. A zero ``n``
        or ``l`` gives 0.
    """
    # YOUR CODE HERE
    raise NotImplementedError('lambert: the cosine law, clamped at zero (light from behind adds nothing)')


def spot_light_factor(l, spot_direction, inner_deg, outer_deg):
    """How much of a spot light reaches each point: 1 inside the inner cone, 0 outside the outer.

    The angle is measured between ``-l`` (the direction from the light to the point) and the
    spot's axis. Between the cones the factor falls off with a smoothstep, ``3t^2 - 2t^3``, where
    ``t`` runs linearly *in cosine* from 0 at ``cos(outer_deg)`` to 1 at ``cos(inner_deg)`` (as
    in a GPU shader's ``smoothstep(cos_outer, cos_inner, cos_angle)``). With
    ``inner_deg == outer_deg`` the edge is hard: 1 where the angle is at most ``inner_deg``.

    Parameters
    ----------
    l : array_like of shape (..., 3), float
        Unit vectors from the surface points towards the light (see :func:`point_light_vector`).
        A zero ``l`` (the light's own position) is treated as 90 degrees off the axis.
    spot_direction : array_like of shape (..., 3), float
        The direction the spot shines in; need not be unit.
    inner_deg, outer_deg : float
        Half-angles of the inner and outer cones in degrees, ``0 <= inner_deg <= outer_deg
        <= 180``.

    Returns
    -------
    ndarray of shape broadcast(l, spot_direction)[:-1], float
        The factor in [0, 1].

    Raises
    ------
    ValueError
        If an angle is outside [0, 180] or ``inner_deg > outer_deg``.
    """
    # YOUR CODE HERE
    raise NotImplementedError('spot_light_factor: cosine of the angle to the axis, then smoothstep between the two cones')
