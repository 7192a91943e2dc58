"""Wrong versions of the reference: what each catalogued misconception computes.

Trusted code of the grader (never shipped to students): when a check fails, the diagnosis
(:mod:`autograder.grading.diagnose`) runs these on the very inputs the student's function was
given and compares. Each ``VARIANTS[function](R, flags, *args, **kwargs)`` computes
``function`` with the mistakes named in ``flags`` (a set of flag names; two flags at once is
two mistakes at once) and is the reference where ``flags`` is empty. ``R`` is a namespace of
the reference functions (``solutions``) used for the parts a mistake leaves alone.

Plain NumPy and ``math`` only: the tests hand these very functions in as students.
"""

import math

import numpy as np


def _wf(x):
    return np.asarray(x, dtype=np.float64)


def _wdot(a, b):
    return np.sum(_wf(a) * _wf(b), axis=-1)


def _wunit(v):
    v = _wf(v)
    n = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


# ---- 7.1 colour ----


def w_scale_rgb(R, flags, c8, k):
    x = _wf(c8) * np.asarray(k, dtype=np.float64)[..., None]
    if "bankers" in flags:
        y = np.round(x)
    elif "truncate" in flags:
        y = np.floor(x)
    else:
        y = np.floor(x + 0.5)
    if "no_clip" not in flags:
        y = np.clip(y, 0, 255)
    return y.astype(np.int64)


def _wdecode(c, flags):
    c = np.clip(_wf(c), 0.0, 1.0)
    if "gamma22" in flags:
        return c ** 2.2
    knee = 0.0031308 if "wrong_knee" in flags else 0.04045
    return np.where(c <= knee, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _wencode(c, flags):
    c = _wf(c)
    if "no_clip" not in flags:
        c = np.clip(c, 0.0, 1.0)
    with np.errstate(invalid="ignore"):
        if "gamma22" in flags:
            return c ** (1 / 2.2)
        knee = 0.04045 if "wrong_knee" in flags else 0.0031308
        return np.where(c <= knee, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def w_srgb_to_linear(R, flags, c):
    return _wdecode(c, flags)


def w_linear_to_srgb(R, flags, c):
    return _wencode(c, flags)


def w_encode_srgb8(R, flags, linear):
    lin = np.clip(_wf(linear), 0.0, 1.0)
    if "no_curve" in flags:
        s = lin
    elif "gamma22" in flags:
        s = lin ** (1 / 2.2)
    else:
        s = _wencode(lin, ())
    if "truncate" in flags:
        return np.floor(255 * s).astype(np.uint8)
    return np.floor(255 * s + 0.5).astype(np.uint8)


def w_decode_srgb8(R, flags, c8):
    c = _wf(c8) / 255.0
    if "no_curve" in flags:
        return c
    if "gamma22" in flags:
        return c ** 2.2
    return _wdecode(c, ())


def w_luminance(R, flags, linear):
    x = _wf(linear)
    if "rec601" in flags:
        w = (0.299, 0.587, 0.114)
    elif "mean" in flags:
        w = (1 / 3, 1 / 3, 1 / 3)
    else:
        w = (0.2126, 0.7152, 0.0722)
    return w[0] * x[..., 0] + w[1] * x[..., 1] + w[2] * x[..., 2]


def w_brighten(R, flags, c8, k):
    k = np.asarray(k, dtype=np.float64)[..., None]
    if "srgb_space" in flags:
        x = _wf(c8) / 255.0
        peak = np.max(x, axis=-1, keepdims=True)
        over = k * peak > 1.0
        y = x * np.where(over, 1.0 / np.where(over, peak, 1.0), k)
        return np.clip(np.floor(255 * y + 0.5), 0, 255).astype(np.int64)
    lin = R.decode_srgb8(np.asarray(c8))
    if "per_channel_clip" in flags:
        return R.encode_srgb8(lin * k).astype(np.int64)
    peak = np.max(lin, axis=-1, keepdims=True)
    over = k * peak > 1.0
    return R.encode_srgb8(lin * np.where(over, 1.0 / np.where(over, peak, 1.0), k)).astype(
        np.int64)


# ---- 7.2 normals ----


def w_triangle_normal(R, flags, p0, p1, p2):
    if "cancellation" in flags or "unnormalised" in flags or "no_guard" in flags:
        a, b, c = np.broadcast_arrays(_wf(p0), _wf(p1), _wf(p2))
        if "cancellation" in flags:
            n = np.cross(a, b) + np.cross(b, c) + np.cross(c, a)
        else:
            n = np.cross(b - a, c - a)
        if "flipped" in flags:
            n = -n
        if "unnormalised" in flags:
            return n
        if "no_guard" in flags:
            with np.errstate(invalid="ignore", divide="ignore"):
                return n / np.linalg.norm(n, axis=-1, keepdims=True)
        return _wunit(n)
    n = _wf(R.triangle_normal(p0, p1, p2))
    return -n if "flipped" in flags else n


def w_face_normals(R, flags, vertices, faces):
    v, f = _wf(vertices), np.asarray(faces)
    p = v[f]
    if "unnormalised" in flags:
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        return -n if "flipped" in flags else n
    n = _wf(R.face_normals(v, f))
    return -n if "flipped" in flags else n


def w_vertex_normals(R, flags, vertices, faces):
    v, f = _wf(vertices), np.asarray(faces)
    p = v[f]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    if "flipped" in flags:
        fn = -fn
    if "unweighted" in flags:
        fn = _wunit(fn)
    acc = np.zeros_like(v)
    for k in range(3):
        np.add.at(acc, f[:, k], fn)
    if "not_renormalised" in flags:
        return acc
    if not flags:
        return _wf(R.vertex_normals(v, f))
    return _wunit(acc)


def w_orient_outward(R, flags, vertices, faces):
    v = _wf(vertices)
    f = np.asarray(faces).copy()
    if "centroid" in flags:
        p = v[f]
        nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        inward = np.einsum("ij,ij->i", nrm, p.mean(axis=1) - v.mean(axis=0)) < 0
        f[inward] = f[inward][:, [0, 2, 1]]
        return f
    out = np.asarray(R.orient_outward(v, f)).copy()
    if "inward" in flags:
        out = out[:, [0, 2, 1]]
    return out


# ---- 7.3 diffuse ----


def w_normalize(R, flags, v):
    v = _wf(v)
    if "squared_length" in flags:
        q = np.sum(v * v, axis=-1, keepdims=True)
        return np.divide(v, q, out=np.zeros_like(v), where=q > 0)
    if "no_guard" in flags:
        with np.errstate(invalid="ignore", divide="ignore"):
            return v / np.linalg.norm(v, axis=-1, keepdims=True)
    return _wf(R.normalize(v))


def w_directional_light_vector(R, flags, direction, points):
    d = _wf(direction)
    d = d if "unnormalised" in flags else _wunit(d)
    d = d if "not_negated" in flags else -d
    return np.broadcast_to(d, np.broadcast_shapes(d.shape, np.shape(points))).copy()


def w_point_light_vector(R, flags, light_position, points):
    d = _wf(points) - _wf(light_position) if "reversed" in flags else \
        _wf(light_position) - _wf(points)
    return d if "unnormalised" in flags else _wunit(d)


def w_lambert(R, flags, n, l):
    d = _wdot(n, l)
    if "abs" in flags:
        return np.abs(d)
    if "unclamped" in flags:
        return d
    return np.maximum(d, 0.0)


def w_spot_light_factor(R, flags, l, spot_direction, inner_deg, outer_deg):
    axis = _wf(spot_direction) if "axis_unnormalised" in flags else _wunit(spot_direction)
    c = _wdot(l if "l_not_negated" in flags else -_wf(l), axis)
    rad = (lambda a: float(a)) if "radians" in flags else math.radians
    ci, co = math.cos(rad(inner_deg)), math.cos(rad(outer_deg))
    if ci == co:
        return np.where(c >= ci, 1.0, 0.0)
    t = np.clip((c - co) / (ci - co), 0.0, 1.0)
    return t if "linear" in flags else t * t * (3.0 - 2.0 * t)


# ---- 7.4 specular ----


def w_reflect(R, flags, l, n):
    l, n = _wf(l), _wf(n)
    k = 1.0 if "no_factor2" in flags else 2.0
    r = k * _wdot(n, l)[..., None] * n
    return l - r if "into_surface" in flags else r - l


def w_half_vector(R, flags, l, v):
    s = _wf(l) - _wf(v) if "difference" in flags else _wf(l) + _wf(v)
    if "unnormalised" in flags:
        return s
    if "no_guard" in flags:
        with np.errstate(invalid="ignore", divide="ignore"):
            return s / np.linalg.norm(s, axis=-1, keepdims=True)
    return _wunit(s)


def _wpower(c, facing, shininess, flags):
    base = c if "no_clamp" in flags else np.clip(c, 0.0, 1.0)
    with np.errstate(under="ignore", invalid="ignore", over="ignore"):
        p = np.power(base, float(shininess))
    if "no_nl_test" in flags:
        return p
    return np.where(facing, p, 0.0)


def _wfacing(n, l, flags):
    d = _wdot(n, l)
    return d >= 0.0 if "nl_strict" in flags else d > 0.0


def w_phong(R, flags, n, l, v, shininess):
    r = 2.0 * _wdot(n, l)[..., None] * _wf(n) - _wf(l)
    if "reflect_sign" in flags:
        r = -r
    return _wpower(_wdot(v, r), _wfacing(n, l, flags), shininess, flags)


def w_blinn_phong(R, flags, n, l, v, shininess):
    s = _wf(l) + _wf(v)
    h = s if "unnormalised_half" in flags else _wunit(s)
    c = _wdot(v, h) if "v_dot_h" in flags else _wdot(n, h)
    return _wpower(c, _wfacing(n, l, flags), shininess, flags)


def w_highlight_angle(R, flags, shininess, threshold=0.8):
    s = _wf(shininess)
    with np.errstate(divide="ignore", over="ignore", under="ignore"):
        if "inverse_power" in flags:
            c = float(threshold) ** s
        else:
            c = np.where(s > 0, float(threshold) ** np.divide(1.0, s, out=np.zeros_like(s),
                                                               where=s > 0), 0.0)
    a = np.arccos(np.clip(c, -1.0, 1.0))
    if not flags:
        return _wf(R.highlight_angle(shininess, threshold))
    return a if "radians" in flags else np.degrees(a)


def w_shade(R, flags, n, l, v, *, albedo, light_color=(1.0, 1.0, 1.0), ambient=0.0, ks=1.0,
            shininess=32.0, model="blinn"):
    if "models_swapped" in flags:
        model = {"phong": "blinn", "blinn": "phong"}.get(model, model)
    spec = {"phong": R.phong, "blinn": R.blinn_phong}.get(model)
    albedo, lc = _wf(albedo), _wf(light_color)
    s = _wf(spec(n, l, v, shininess)) if spec else np.zeros(np.shape(_wdot(n, l)))
    d = _wf(R.lambert(n, l))
    spec_col = float(ks) * s[..., None]
    if "specular_tinted" in flags:
        spec_col = albedo * spec_col
    if "ambient_lit" in flags:
        out = lc * (float(ambient) * albedo + albedo * d[..., None] + spec_col)
    else:
        out = float(ambient) * albedo + lc * (albedo * d[..., None] + spec_col)
    if "srgb_output" in flags:
        out = _wf(R.linear_to_srgb(out))
    return out


# ---- 7.5 cel ----


def w_outline_mask(R, flags, n, v, width=0.2):
    d = _wdot(n, v)
    d = d if "no_abs" in flags else np.abs(d)
    return d <= width if "inclusive" in flags else d < width


def w_tone_index(R, flags, intensity, n_tones):
    x = _wf(intensity)
    x = np.minimum(x, 1.0) if "no_clip" in flags else np.clip(x, 0.0, 1.0)
    t = np.round(x * n_tones) if "round" in flags else np.floor(x * n_tones)
    t = t.astype(np.int64)
    return t if "no_cap" in flags else np.minimum(t, n_tones - 1)


def w_cel_shade(R, flags, n, l, v, *, albedo, n_tones=3, width=0.2, line_color=(1, 1, 1)):
    albedo, lc = _wf(albedo), _wf(line_color)
    tone = np.asarray(R.tone_index(R.lambert(n, l), n_tones))
    level = tone / n_tones if "off_by_one" in flags else (tone + 1) / n_tones
    toned = albedo * level[..., None]
    line = np.asarray(R.outline_mask(n, v, width))
    if "line_inverted" in flags:
        line = ~line
    colour = albedo * lc if "line_times_albedo" in flags else lc
    return np.where(line[..., None], colour, toned)


# ---- 7.6 pipeline ----


def w_look_at(R, flags, eye, target, up):
    eye, target, up = _wf(eye), _wf(target), _wf(up)
    fwd = _wunit(target - eye)
    right = _wunit(np.cross(fwd, up))
    true_up = np.cross(right, fwd)
    m = np.eye(4)
    rot = np.stack([right, true_up, fwd if "forward_positive" in flags else -fwd])
    if "transposed" in flags:
        rot = rot.T
    m[:3, :3] = rot
    if "no_translation" not in flags:
        m[:3, 3] = -rot @ eye
    return m


def w_perspective(R, flags, fov_y_deg, aspect, near, far):
    fov = float(fov_y_deg) if "radians" in flags else math.radians(float(fov_y_deg))
    f = 1.0 / math.tan(fov if "full_angle" in flags else fov / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f * aspect if "aspect_inverted" in flags else f / aspect
    m[1, 1] = f
    if "directx" in flags:
        m[2, 2] = far / (near - far)
        m[2, 3] = far * near / (near - far)
    else:
        m[2, 2] = (far + near) / (near - far)
        m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def w_project(R, flags, vertices, mvp, width, height):
    v = _wf(vertices)
    clip = np.concatenate([v, np.ones_like(v[..., :1])], axis=-1) @ _wf(mvp).T
    w = clip[..., 3]
    if "no_divide" in flags:
        ndc = clip[..., :3]
    else:
        ndc = np.divide(clip[..., :3], w[..., None], out=np.zeros_like(clip[..., :3]),
                        where=w[..., None] != 0)
    x = (ndc[..., 0] + 1.0) * 0.5 * width
    y = (ndc[..., 1] + 1.0) * 0.5 * height if "no_yflip" in flags else \
        (1.0 - ndc[..., 1]) * 0.5 * height
    if "corners" in flags:
        x, y = x - 0.5, y - 0.5
    depth = ndc[..., 2] if "depth_ndc" in flags else (ndc[..., 2] + 1.0) * 0.5
    return np.stack([x, y], axis=-1), depth, w


def w_edge_function(R, flags, a, b, p):
    a, b, p = _wf(a), _wf(b), _wf(p)
    e = (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - \
        (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])
    return -e if "flipped" in flags else e


def _wedge(a, b, p):
    return (b[0] - a[0]) * (p[..., 1] - a[1]) - (b[1] - a[1]) * (p[..., 0] - a[0])


def w_rasterize(R, flags, xy, depth, faces, width, height):
    xy = np.rint(_wf(xy) * 256.0) / 256.0
    depth = _wf(depth)
    width, height = int(width), int(height)
    face_id = np.full((height, width), -1, dtype=np.int64)
    bary = np.zeros((height, width, 3))
    zbuf = np.full((height, width), np.inf)
    half = 0.0 if "corners" in flags else 0.5
    for t, tri in enumerate(np.asarray(faces)):
        v = xy[tri]
        area = _wedge(v[0], v[1], v[2])
        if area == 0 or not np.isfinite(area) or ("one_winding" in flags and area < 0):
            continue
        s = 1.0 if area > 0 else -1.0
        lo = np.floor(v.min(axis=0) - half).astype(int)
        hi = np.ceil(v.max(axis=0) - half).astype(int)
        x0, x1 = max(lo[0], 0), min(hi[0], width - 1)
        y0, y1 = max(lo[1], 0), min(hi[1], height - 1)
        if x0 > x1 or y0 > y1:
            continue
        jj, ii = np.meshgrid(np.arange(x0, x1 + 1), np.arange(y0, y1 + 1))
        p = np.stack([jj + half, ii + half], axis=-1)
        inside = np.ones(jj.shape, bool)
        weights = []
        for k in range(3):
            a, b = v[(k + 1) % 3], v[(k + 2) % 3]
            e = s * _wedge(a, b, p)
            dx, dy = s * (b - a)
            owns = dy < 0 or (dy == 0 and dx > 0)
            if "inclusive" in flags:
                inside &= e >= 0
            elif "exclusive" in flags:
                inside &= e > 0
            else:
                inside &= (e > 0) | ((e == 0) & owns)
            weights.append(e / (s * area))
        b0, b1, b2 = weights
        z = b0 * depth[tri[0]] + b1 * depth[tri[1]] + b2 * depth[tri[2]]
        old = zbuf[ii, jj]
        nearer = (z > old) | np.isinf(old) if "reversed_depth" in flags else z < old
        win = inside & nearer
        rows, cols = ii[win], jj[win]
        face_id[rows, cols] = t
        zbuf[rows, cols] = z[win]
        bary[rows, cols] = np.stack([b0[win], b1[win], b2[win]], axis=-1)
    return face_id, bary, zbuf


def w_clip_near(R, flags, clip_vertices):
    t = _wf(clip_vertices)
    if "none" in flags:
        return t, np.arange(len(t)), np.broadcast_to(np.eye(3), (len(t), 3, 3)).copy()
    if "w_plane" in flags:
        # the reference's clipper with d = w: shift z so that z' + w = w, clip, shift back
        shifted = t.copy()
        shifted[..., 2] = 0.0
        tri, src, wts = R.clip_near(shifted)
        out = np.einsum("mkj,mjc->mkc", _wf(wts), t[np.asarray(src)])
        return out, np.asarray(src), _wf(wts)
    return tuple(R.clip_near(t))


def w_perspective_correct(R, flags, bary, w):
    b, w = _wf(bary), _wf(w)
    if "affine" in flags:
        return np.broadcast_to(b, np.broadcast_shapes(b.shape, w.shape)).copy()
    q = b * w if "times_w" in flags else np.divide(b, w, out=np.zeros_like(b * w), where=w != 0)
    if "not_renormalised" in flags:
        return q
    s = np.sum(q, axis=-1, keepdims=True)
    return np.divide(q, s, out=np.zeros_like(q), where=s != 0)


#: function name -> its wrong-version implementation
VARIANTS = {name[2:]: fn for name, fn in list(globals().items())
            if name.startswith("w_") and callable(fn)}
