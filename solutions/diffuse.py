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


### BEGIN SOLUTION module-level helpers of the reference
def _dot(a, b):
    """Dot product over the last axis, broadcasting: ``(..., 3), (..., 3) -> (...)``.

    The three products added left to right, as ``np.sum(a * b, axis=-1)`` adds them (and, like
    it, from +0.0), written out: NumPy reduces over such a short axis many times slower.
    """
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]) + a[..., 2] * b[..., 2] + 0.0


### END SOLUTION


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
    ### BEGIN SOLUTION divide by the length; the zero vector stays zero; mind huge and tiny values
    v = _as_vectors(v, "v")
    # Squaring 1e200 overflows and squaring 1e-200 underflows to zero, so first divide by the
    # largest absolute component: the scaled vector has its largest component at +-1 and a
    # length between 1 and sqrt(3), which squares safely in any precision.
    # (Component by component on 1-D arrays, not np.max/np.sum over the last axis: NumPy
    # reduces and broadcasts over an axis of length 3 many times slower.)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    biggest = np.maximum(np.maximum(np.abs(x), np.abs(y)), np.abs(z))
    # Underflow of a component that is tiny next to the largest one is harmless (it adds
    # nothing to the length); inf input would give inf/inf, which we leave as NaN quietly.
    with np.errstate(under="ignore", invalid="ignore"):
        x, y, z = x / biggest, y / biggest, z / biggest
        length = np.sqrt((x * x + y * y) + z * z)  # the squares added left to right
        unit = np.empty_like(v)  # in v's memory layout (component-major buffers stay so)
        unit[..., 0], unit[..., 1], unit[..., 2] = x / length, y / length, z / length
    unit[biggest == 0] = 0.0  # exactly the zero vectors (0/0 above); NaN input stays NaN
    return unit
    ### END SOLUTION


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
    ### BEGIN SOLUTION l points towards the light: minus the direction it travels, unit length
    direction = _as_vectors(direction, "direction")
    points = _as_vectors(points, "points")
    shape = np.broadcast_shapes(direction.shape, points.shape)
    dtype = np.result_type(direction, points)
    return np.broadcast_to(-normalize(direction), shape).astype(dtype, copy=True)
    ### END SOLUTION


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
    ### BEGIN SOLUTION from the point towards the light (L - P), unit length
    light_position = _as_vectors(light_position, "light_position")
    points = _as_vectors(points, "points")
    return normalize(light_position - points)
    ### END SOLUTION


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
    ### BEGIN SOLUTION the cosine law, clamped at zero (light from behind adds nothing)
    n = _as_vectors(n, "n")
    l = _as_vectors(l, "l")
    # Light arriving from behind the surface does not make it darker than unlit: clamp.
    return np.maximum(_dot(n, l), 0.0)
    ### END SOLUTION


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
    ### BEGIN SOLUTION cosine of the angle to the axis, then smoothstep between the two cones
    l = _as_vectors(l, "l")
    axis = normalize(_as_vectors(spot_direction, "spot_direction"))
    inner = _as_angle(inner_deg, "inner_deg")
    outer = _as_angle(outer_deg, "outer_deg")
    if inner > outer:
        raise ValueError(
            f"inner_deg: expected at most outer_deg ({outer_deg!r}), got {inner_deg!r}"
        )
    cos_angle = _dot(-l, axis)
    cos_inner = math.cos(math.radians(inner))
    cos_outer = math.cos(math.radians(outer))
    if cos_inner == cos_outer:  # a hard edge (also catches angles so close they round equal)
        return np.where(cos_angle >= cos_inner, 1.0, 0.0).astype(cos_angle.dtype)
    t = np.clip((cos_angle - cos_outer) / (cos_inner - cos_outer), 0.0, 1.0)
    with np.errstate(under="ignore"):  # t**2 of a tiny t is zero, as it should be
        return t * t * (3.0 - 2.0 * t)
    ### END SOLUTION
