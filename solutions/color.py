"""7.1 Colour: 8-bit sRGB, linear light, and brightening a colour without changing its tint.

Three encodings of a colour appear in the course (every docstring says which one it takes):

``srgb8``
    integers 0..255 per channel, sRGB-encoded: what an image file or a colour picker holds.
``srgb``
    floats in [0, 1], sRGB-encoded: ``srgb8 / 255``.
``linear``
    floats, linear light (proportional to the light's power); may exceed 1 before output.

Light adds up in linear light, so lighting is computed there and the result is encoded to
``srgb8`` only at the very end. The sRGB curve (IEC 61966-2-1) is a short straight segment near
black followed by a power curve with exponent 2.4; it is *not* the same as a plain 2.2 gamma.

Details beyond the formulas, which your functions follow too:

- :func:`srgb_to_linear` clips its input to [0, 1] first, like :func:`linear_to_srgb` does, so
  both transfer curves are total (no NaN for a slightly negative value) and each is the inverse
  of the other on [0, 1].
- ``srgb8`` input (:func:`decode_srgb8`, :func:`scale_rgb`, :func:`brighten`) must hold whole
  numbers in 0..255, of an integer dtype or as integer-valued floats; anything else is a
  ``ValueError`` (a ``TypeError`` for non-numbers), never a silent clip or wrap-around.
- ``srgb8`` output is ``uint8``. The brightening factor ``k`` is a finite number ``>= 0`` or an
  array of them of the colours' leading shape ``(...)`` (one factor per colour).
- :func:`encode_srgb8` refuses NaN (there is no 8-bit code for it); elsewhere NaN propagates.

Every function broadcasts over leading axes. The transfer curves and the 8-bit codecs work
element by element on any shape (scalars in, scalars out); the others need a last axis of
length 3. float32 input to the float functions gives float32 output. Inputs are never modified.
"""

from __future__ import annotations

import numpy as np

#: Largest 8-bit code value.
SRGB8_MAX = 255


def _as_float(x, name):
    """``x`` as a float array of any shape; integers become float64, float32 stays float32."""
    a = np.asarray(x)
    if a.dtype.kind in "iu":
        a = a.astype(np.float64)
    elif a.dtype.kind != "f":
        raise TypeError(f"{name}: expected real numbers, got an array of dtype {a.dtype}")
    return a


def _need_rgb(a, name):
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"{name}: expected an array-like of shape (..., 3), got shape {a.shape}")
    return a


def _as_srgb8(c8, name):
    """``c8`` as an int64 array of 8-bit code values; ValueError/TypeError for anything else."""
    a = np.asarray(c8)
    if a.dtype.kind == "f":
        # Integer-valued floats (124.0) are accepted; 124.5, NaN and inf are not.
        with np.errstate(invalid="ignore"):
            whole = np.isfinite(a) & (a == np.floor(a))
        if not np.all(whole):
            bad = a[~whole].ravel()[0]
            raise ValueError(f"{name}: expected whole numbers 0..255 (srgb8), got {bad!r}")
    elif a.dtype.kind not in "iu":
        raise TypeError(
            f"{name}: expected integers 0..255 (srgb8), got an array of dtype {a.dtype}"
        )
    outside = (a < 0) | (a > SRGB8_MAX)
    if np.any(outside):
        bad = a[outside].ravel()[0]
        raise ValueError(f"{name}: expected srgb8 values in 0..255, got {bad!r}")
    return a.astype(np.int64)


def _as_factor(k, name):
    """``k`` as a float64 array of finite factors ``>= 0`` (any shape, broadcast by the caller)."""
    a = np.asarray(k)
    if a.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected a real number >= 0, got {k!r}")
    a = a.astype(np.float64)
    bad = ~(np.isfinite(a) & (a >= 0))
    if np.any(bad):
        raise ValueError(f"{name}: expected a finite factor >= 0, got {a[bad].ravel()[0]!r}")
    return a


### BEGIN SOLUTION module-level constants of the reference
# IEC 61966-2-1 (sRGB). Decoding is linear up to and including 0.04045; encoding is linear up
# to and including 0.0031308 (= 0.04045 / 12.92, the same knee seen from the other side).
_SRGB_KNEE = 0.04045
_LINEAR_KNEE = 0.0031308
_SLOPE = 12.92
_OFFSET = 0.055
_EXPONENT = 2.4

# Rec. 709 / sRGB luminance weights: the Y row of the sRGB-to-XYZ matrix.
_LUMA_WEIGHTS = (0.2126, 0.7152, 0.0722)

# floor(k * c + 0.5) saturates at 255 for every c >= 1 once k >= 256, so capping k there gives
# the same result and keeps k * 255 finite for any finite k.
_SATURATING_FACTOR = 256.0
### END SOLUTION


def scale_rgb(c8, k):
    """The chapter's naive brightening: multiply every 8-bit channel by ``k``.

    Parameters
    ----------
    c8 : array_like of shape (..., 3), srgb8
        Colours as whole numbers 0..255 (sRGB-encoded).
    k : float or array_like of shape (...), float
        The factor, finite and ``>= 0``; an array gives one factor per colour.

    Returns
    -------
    ndarray of shape (..., 3), uint8, srgb8
        ``clip(floor(k * c8 + 0.5), 0, 255)`` per channel (round half up).
        ``scale_rgb((124, 12, 64), 2)`` is ``(248, 24, 128)``, but
        ``scale_rgb((200, 100, 50), 2)`` is ``(255, 200, 100)``: the red channel clipped, so
        the ratios between the channels, and with them the tint, changed.

    Raises
    ------
    ValueError
        If ``c8`` is not whole numbers in 0..255 of shape (..., 3), or ``k`` is negative or
        not finite.
    """
    ### BEGIN SOLUTION per channel on the 8-bit codes: multiply, round half up, clip to 0..255
    c8 = _need_rgb(_as_srgb8(c8, "c8"), "c8")
    k = _as_factor(k, "k")
    k = np.minimum(k, _SATURATING_FACTOR)[..., np.newaxis]  # one factor for the three channels
    scaled = np.floor(c8 * k + 0.5)
    return np.clip(scaled, 0, SRGB8_MAX).astype(np.uint8)
    ### END SOLUTION


def srgb_to_linear(c):
    """Decode sRGB-encoded floats to linear light (IEC 61966-2-1).

    Parameters
    ----------
    c : array_like of any shape, srgb (floats in [0, 1])
        sRGB-encoded values; anything outside [0, 1] is clipped into it first.

    Returns
    -------
    ndarray (or scalar) of the same shape, float, linear
        ``c / 12.92`` for ``c <= 0.04045``, else ``((c + 0.055) / 1.055) ** 2.4``.
        float32 input gives float32 output.
    """
    ### BEGIN SOLUTION the sRGB curve, not a 2.2 gamma: x / 12.92 near black, then a 2.4 power
    c = _as_float(c, "c")
    c = np.clip(c, 0.0, 1.0)
    straight = c / _SLOPE
    curve = ((c + _OFFSET) / (1.0 + _OFFSET)) ** _EXPONENT
    return np.where(c <= _SRGB_KNEE, straight, curve)
    ### END SOLUTION


def linear_to_srgb(c):
    """Encode linear light to sRGB floats (IEC 61966-2-1), the inverse of :func:`srgb_to_linear`.

    Parameters
    ----------
    c : array_like of any shape, linear
        Linear-light values; clipped to [0, 1] first (brighter than white is white).

    Returns
    -------
    ndarray (or scalar) of the same shape, float, srgb (in [0, 1])
        ``12.92 * c`` for ``c <= 0.0031308``, else ``1.055 * c ** (1 / 2.4) - 0.055``.
        float32 input gives float32 output.
    """
    ### BEGIN SOLUTION clip to [0, 1]; the inverse sRGB curve: 12.92 x near black, then 1/2.4
    c = _as_float(c, "c")
    c = np.clip(c, 0.0, 1.0)
    straight = _SLOPE * c
    curve = (1.0 + _OFFSET) * c ** (1.0 / _EXPONENT) - _OFFSET
    return np.where(c <= _LINEAR_KNEE, straight, curve)
    ### END SOLUTION


def encode_srgb8(linear):
    """Encode linear light to 8-bit sRGB: the output stage of the renderer.

    Parameters
    ----------
    linear : array_like of any shape, linear
        Linear-light values (an ``(H, W, 3)`` image, one colour, or a single channel).

    Returns
    -------
    ndarray (or scalar) of the same shape, uint8, srgb8
        ``floor(255 * linear_to_srgb(linear) + 0.5)``: clip to [0, 1], encode, round half up.

    Raises
    ------
    ValueError
        If ``linear`` contains NaN (no 8-bit value stands for it).
    """
    ### BEGIN SOLUTION linear_to_srgb, then scale to 0..255 and round half up (not down)
    linear = _as_float(linear, "linear")
    if np.any(np.isnan(linear)):
        raise ValueError("linear: expected numbers, got NaN (it has no srgb8 code)")
    # float64 for the rounding, so float32 input rounds exactly like float64 input.
    srgb = linear_to_srgb(linear.astype(np.float64, copy=False))
    return np.floor(SRGB8_MAX * srgb + 0.5).astype(np.uint8)
    ### END SOLUTION


def decode_srgb8(c8):
    """Decode 8-bit sRGB to linear light.

    Parameters
    ----------
    c8 : array_like of any shape, srgb8
        Whole numbers 0..255 (integer dtype, or integer-valued floats).

    Returns
    -------
    ndarray (or scalar) of the same shape, float64, linear
        ``srgb_to_linear(c8 / 255)``. ``encode_srgb8(decode_srgb8(c8)) == c8`` for every
        value 0..255.

    Raises
    ------
    ValueError
        If a value is not a whole number in 0..255.
    """
    ### BEGIN SOLUTION codes to [0, 1], then srgb_to_linear: codes are encoded, light is not
    c8 = _as_srgb8(c8, "c8")
    return srgb_to_linear(c8 / SRGB8_MAX)
    ### END SOLUTION


def luminance(linear):
    """Relative luminance Y of linear-light sRGB / Rec. 709 colours.

    Parameters
    ----------
    linear : array_like of shape (..., 3), linear
        Linear RGB (not sRGB-encoded: decode first).

    Returns
    -------
    ndarray of shape (...), float
        ``0.2126 R + 0.7152 G + 0.0722 B`` (white 1, black 0); float32 input gives float32.
    """
    ### BEGIN SOLUTION weights 0.2126, 0.7152, 0.0722 on the linear channels
    linear = _need_rgb(_as_float(linear, "linear"), "linear")
    wr, wg, wb = _LUMA_WEIGHTS
    return wr * linear[..., 0] + wg * linear[..., 1] + wb * linear[..., 2]
    ### END SOLUTION


def brighten(c8, k):
    """Brighten 8-bit colours by ``k`` without changing their tint.

    The scaling happens in linear light, where multiplying all three channels by one factor
    keeps the colour's chromaticity (hue and saturation) and only changes its intensity. Where
    the brightest channel would go past 1 (the brightest the display can show), the whole colour
    is scaled down instead until that channel is exactly 1, so the channels keep their ratios:
    the colour gets as bright as it can while keeping its tint.

    Parameters
    ----------
    c8 : array_like of shape (..., 3), srgb8
        Colours as whole numbers 0..255 (sRGB-encoded).
    k : float or array_like of shape (...), float
        The factor in linear light, finite and ``>= 0`` (``k < 1`` darkens).

    Returns
    -------
    ndarray of shape (..., 3), uint8, srgb8
        ``encode_srgb8(decode_srgb8(c8) * s)`` with ``s = k``, or ``s = 1 / max channel`` of
        the decoded colour where ``k * max channel > 1``. ``brighten((124, 12, 64), 2)`` is
        ``(170, 21, 90)``. Black stays black.

    Raises
    ------
    ValueError
        If ``c8`` is not whole numbers in 0..255 of shape (..., 3), or ``k`` is negative or
        not finite.
    """
    ### BEGIN SOLUTION k times the linear colour (decode, multiply, encode); cap by the largest
    c8 = _need_rgb(_as_srgb8(c8, "c8"), "c8")
    k = _as_factor(k, "k")
    linear = decode_srgb8(c8)
    k = k[..., np.newaxis]  # one factor for the three channels
    peak = np.max(linear, axis=-1, keepdims=True)
    # Choosing the factor first (instead of computing k * linear and dividing by its maximum)
    # keeps every intermediate value in [0, 1] however large k is.
    too_bright = k * peak > 1.0
    factor = np.where(too_bright, 1.0 / np.where(too_bright, peak, 1.0), k)
    return encode_srgb8(linear * factor)
    ### END SOLUTION
