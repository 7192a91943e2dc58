"""The hidden checks: the reference and correct variants score full, stubs score zero, and every
realistic wrong implementation in the catalogue loses points in its section.

Every submission here runs through the real sandbox (autograder.sandbox.run_module), exactly as
when grading. Mutants and variants are the flat reference with one function redefined at the
end of its module (a later ``def`` replaces the earlier one for every caller in the module).
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import numpy as np
import pytest

from autograder import EXAMPLES_DIR, MODULES
from autograder.checks import all_checks, public_checks
from autograder.checks.base import REGISTRY
from autograder.grading import rubric
from helpers import run_checks

PERFECT = EXAMPLES_DIR / "class" / "perfect"


@pytest.fixture(scope="module")
def checks():
    return all_checks()


def _section_checks(checks, section):
    return [c for c in checks if c.section == section]


def _grade(folder, checks):
    run = run_checks(folder, checks)
    return run, run.section_scores()


# ---- the rubric ----


def test_rubric_points_add_up_to_the_csv_columns(checks):
    for section, mx in rubric.SECTION_MAX.items():
        assert sum(c.points for c in checks if c.section == section) == pytest.approx(mx)
        assert set(rubric.POINTS[section]) == {c.name for c in REGISTRY[section]}
    assert sum(rubric.SECTION_MAX.values()) == 100
    assert set(rubric.SECTION_MAX) == set(MODULES)


def test_every_call_sends_only_plain_numbers_and_strings(checks):
    from autograder.sandbox import Call

    def ok(x):
        if isinstance(x, np.ndarray):
            return x.dtype.kind in "biuf"
        if isinstance(x, (bool, int, float, str)) or x is None:
            return True
        if isinstance(x, (tuple, list)):
            return all(isinstance(e, (int, float)) for e in x)
        return False

    for c in checks:
        assert c.calls, c.id
        for call in c.calls:
            assert isinstance(call, Call)
            assert all(ok(a) for a in call.args), (c.id, call.function)
            assert all(ok(v) for v in dict(call.kwargs).values()), (c.id, call.function)


def test_plans_are_deterministic(checks):
    from autograder.checks.base import Check

    for c in checks[:12] + tuple(x for x in checks if x.name.startswith("render"))[:2]:
        again = Check(c.section, c.name, c.title, c._build, public=c.public)
        for a, b in zip(c.calls, again.calls, strict=True):
            assert a.function == b.function
            for x, y in zip(a.args, b.args, strict=True):
                np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_public_checks_cover_every_section():
    assert {c.section for c in public_checks()} == set(MODULES)


# ---- full marks and zero marks ----


def _assert_full(run):
    lost = [(r.id, r.score, r.message) for r in run.results if r.score < r.max_points]
    assert not lost, lost


@pytest.fixture(scope="module")
def reference_recorded(reference_submission, checks):
    """The reference graded through the real sandbox, with every run_module call recorded:
    (module, calls, limits, RunResult) per worker."""
    from autograder.sandbox import run_module

    records = []

    def recording(folder, module, calls, *, limits):
        rr = run_module(folder, module, calls, limits=limits)
        records.append((module, tuple(calls), limits, rr))
        return rr

    run = run_checks(reference_submission, checks, run_module=recording)
    return run, records


def test_reference_scores_full(reference_recorded):
    run, _ = reference_recorded
    scores = run.section_scores()
    _assert_full(run)
    assert scores == {s: m for s, m in rubric.SECTION_MAX.items()}
    render = [r for r in run.results if r.name.startswith("render")]
    assert render and all(set(r.images) == {"reference", "student", "difference"} for r in render)


#: arrays this small (a 3-vector, a scalar) are constants any implementation may know; the
#: leak scan looks at data-sized arrays only
LEAK_MIN_SIZE = 8


def _numeric_arrays(call):
    out = []
    for a in tuple(call.args) + tuple(dict(call.kwargs).values()):
        if isinstance(a, (str, bool)) or a is None:
            continue
        x = np.asarray(a)
        if x.dtype.kind in "biuf" and x.size >= LEAK_MIN_SIZE:
            out.append(x.astype(np.float64).ravel())
    return out


def _same(a, b):
    return a.size == b.size and np.allclose(a, b, rtol=1e-5, atol=1e-8)


def test_no_expected_value_is_sent_as_input_to_another_call_of_its_worker(reference_recorded):
    """A worker that remembers its inputs must not find one call's expected answer among the
    inputs of another call it served (the reference's answer of a call IS the expected value).
    An answer equal to the call's own input (reflect(n, n) == n) is no leak."""
    _, records = reference_recorded
    leaks = []
    for module, calls, _, rr in records:
        inputs = [_numeric_arrays(c) for c in calls]
        by_size: dict[int, list[tuple[int, np.ndarray]]] = {}
        for x, arrs in enumerate(inputs):
            for a in arrs:
                by_size.setdefault(a.size, []).append((x, a))
        for y, res in enumerate(rr.calls):
            if not res.ok:
                continue
            for o in res.values:
                o = np.asarray(o).astype(np.float64).ravel()
                if o.size < LEAK_MIN_SIZE or any(_same(o, a) for a in inputs[y]):
                    continue
                for x, a in by_size.get(o.size, ()):
                    if x != y and _same(o, a):
                        leaks.append(f"{module}: the answer of {calls[y].function} (call {y}) "
                                     f"is an input of {calls[x].function} (call {x})")
                        break
    assert not leaks, leaks[:5]


def test_rasterize_calls_get_their_own_worker_and_budget(reference_recorded, checks):
    _, records = reference_recorded
    raster = [c for c in checks if c.worker == "raster"]
    assert {c.name for c in raster} >= {"rasterize_mesh", "render_pipeline"}
    assert all(c.call_timeout_s == rubric.RASTER_CALL_TIMEOUT_S for c in raster)
    for module, calls, limits, _ in records:
        if any(c.function == "rasterize" for c in calls):
            assert module == "pipeline"
            assert limits.call_timeout_s == rubric.RASTER_CALL_TIMEOUT_S
        elif module != "pipeline" or any(c.function == "clip_near" for c in calls):
            assert limits.call_timeout_s == rubric.CALL_TIMEOUT_S


def test_stubs_score_zero_without_crashing(stub_submission, checks):
    run, scores = _grade(stub_submission, checks)
    assert all(v == 0 for v in scores.values()), scores
    assert all("NotImplementedError" in r.message or "not found" in r.message
               or "missing" in r.message for r in run.results)


def test_independent_perfect_student_scores_full(checks):
    """examples/class/perfect was written without the reference, in another style."""
    run, _ = _grade(PERFECT, checks)
    _assert_full(run)


# Correct implementations in other styles: loops over rows, einsum, float32 kept, math module.
VARIANTS = {
    "diffuse": '''
def normalize(v):
    v = np.asarray(v)
    v = v if v.dtype.kind == "f" else v.astype(np.float64)
    length = np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]
    return np.divide(v, length, out=np.zeros_like(v), where=length != 0)


def lambert(n, l):
    n, l = np.broadcast_arrays(np.asarray(n), np.asarray(l))
    dtype = np.result_type(n, l, np.float32)
    flat_n, flat_l = n.reshape(-1, 3), l.reshape(-1, 3)
    out = np.zeros(len(flat_n), dtype=dtype)
    for i in range(len(flat_n)):          # a plain loop over rows
        d = float(flat_n[i] @ flat_l[i])
        out[i] = d if d > 0 else 0.0
    return out.reshape(n.shape[:-1])
''',
    "specular": '''
def blinn_phong(n, l, v, shininess):
    n, l, v = (np.asarray(a) for a in (n, l, v))
    h = l + v
    hl = np.linalg.norm(h, axis=-1, keepdims=True)
    h = np.divide(h, hl, out=np.zeros_like(h), where=hl > 0)
    c = np.clip(np.einsum("...i,...i->...", n, h), 0.0, 1.0)
    with np.errstate(under="ignore"):
        p = c ** float(shininess)
    return np.where(np.einsum("...i,...i->...", n, l) > 0, p, 0.0).astype(p.dtype)


def highlight_angle(shininess, threshold=0.8):
    s = np.asarray(shininess, dtype=np.float64)
    with np.errstate(divide="ignore"):
        return np.degrees(np.arccos(threshold ** (1.0 / s)))


def phong(n, l, v, shininess):
    # float64 throughout, whatever comes in (the contract allows it for float32 input)
    n, l, v = (np.asarray(a, dtype=np.float64) for a in (n, l, v))
    nl = np.sum(n * l, axis=-1)
    r = 2.0 * nl[..., None] * n - l
    c = np.maximum(np.sum(v * r, axis=-1), 0.0)
    with np.errstate(under="ignore"):
        p = c ** float(shininess)
    return np.where(nl > 0, p, 0.0)
''',
    "cel": '''
def tone_index(intensity, n_tones):
    x = np.asarray(intensity, dtype=np.float64)
    out = np.zeros(x.shape, dtype=np.int32)
    for idx in np.ndindex(x.shape):
        t = min(max(x[idx], 0.0), 1.0)
        out[idx] = min(int(t * n_tones), n_tones - 1)
    return out
''',
    "color": '''
def scale_rgb(c8, k):
    import math
    c = np.asarray(c8)
    flat = [min(255, max(0, math.floor(float(x) * k + 0.5))) for x in c.ravel()]
    return np.array(flat, dtype=np.uint8).reshape(c.shape)
''',
    "pipeline": '''
def project(vertices, mvp, width, height):
    v = np.asarray(vertices, dtype=np.float64)
    out_xy, out_d, out_w = [], [], []
    for p in v.reshape(-1, 3):            # one vertex at a time
        x, y, z, w = np.asarray(mvp) @ np.append(p, 1.0)
        out_xy.append(((x / w + 1) / 2 * width, (1 - y / w) / 2 * height))
        out_d.append((z / w + 1) / 2)
        out_w.append(w)
    shape = v.shape[:-1]
    return (np.array(out_xy).reshape(shape + (2,)), np.array(out_d).reshape(shape),
            np.array(out_w).reshape(shape))


def edge_function(a, b, p):
    a, b, p = np.asarray(a), np.asarray(b), np.asarray(p)
    return (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - \
        (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])


def rasterize(xy, depth, faces, width, height):
    # the slowest correct style: every triangle tests EVERY pixel (no bounding box), one pixel
    # at a time through this module's edge_function
    xy, depth = np.asarray(xy, dtype=np.float64), np.asarray(depth, dtype=np.float64)
    face_id = np.full((height, width), -1, dtype=np.int64)
    bary = np.zeros((height, width, 3))
    zbuf = np.full((height, width), np.inf)
    for t, tri in enumerate(np.asarray(faces)):
        v = xy[tri]
        area = edge_function(v[0], v[1], v[2])
        if area == 0 or not np.isfinite(area):
            continue
        s = 1.0 if area > 0 else -1.0
        owns = []
        for k in range(3):
            dx, dy = s * (v[(k + 2) % 3] - v[(k + 1) % 3])
            owns.append(dy < 0 or (dy == 0 and dx > 0))   # top-left rule
        for i in range(height):
            for j in range(width):
                p = np.array([j + 0.5, i + 0.5])
                w = np.zeros(3)
                for k in range(3):
                    e = s * edge_function(v[(k + 1) % 3], v[(k + 2) % 3], p)
                    if e < 0 or (e == 0 and not owns[k]):
                        break
                    w[k] = e / (s * area)
                else:
                    z = w @ depth[tri]
                    if z < zbuf[i, j]:
                        zbuf[i, j], face_id[i, j], bary[i, j] = z, t, w
    return face_id, bary, zbuf
''',
}


def _with_override(base: Path, dest: Path, module: str, code: str) -> Path:
    dest.mkdir(parents=True, exist_ok=True)
    for m in MODULES:
        (dest / f"{m}.py").write_text((base / f"{m}.py").read_text())
    path = dest / f"{module}.py"
    path.write_text(path.read_text() + "\n\nimport numpy as np  # test override\n"
                    + textwrap.dedent(code))
    return dest


def test_correct_variants_score_full(reference_submission, tmp_path, checks):
    dest = tmp_path / "variants"
    for module, code in VARIANTS.items():
        _with_override(reference_submission, dest, module, code)
        reference_submission = dest  # accumulate every override in one submission
    run, _ = _grade(dest, checks)
    _assert_full(run)


# ---- the catalogue of wrong implementations ----


def _perfect_function(module, name):
    src = (PERFECT / f"{module}.py").read_text()
    for node in ast.parse(src).body:
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return ast.get_source_segment(src, node)
    raise LookupError(name)


def _mutated(module, name, old, new):
    text = _perfect_function(module, name)
    assert old in text, (module, name, old)
    return "import math\n" + text.replace(old, new)


MUTANTS = {
    "color: pow(1/2.2) instead of the sRGB curve": ("color", '''
def linear_to_srgb(c):
    return np.clip(np.asarray(c, dtype=np.float64), 0, 1) ** (1 / 2.2)
'''),
    "color: banker's rounding in scale_rgb": ("color", '''
def scale_rgb(c8, k):
    return np.clip(np.round(np.asarray(c8) * k), 0, 255).astype(np.uint8)
'''),
    "color: encode truncates instead of rounding": ("color", '''
def encode_srgb8(linear):
    return np.floor(255 * linear_to_srgb(linear)).astype(np.uint8)
'''),
    "color: brighten clips each channel (tint changes)": ("color", '''
def brighten(c8, k):
    return encode_srgb8(decode_srgb8(c8) * k)
'''),
    "normals: flipped cross product": ("normals", '''
def triangle_normal(p0, p1, p2):
    p0, p1, p2 = (np.asarray(p, dtype=np.float64) for p in (p0, p1, p2))
    c = np.cross(p2 - p0, p1 - p0)
    n = np.linalg.norm(c, axis=-1, keepdims=True)
    return np.divide(c, n, out=np.zeros_like(c), where=n > 0)
'''),
    "normals: cancellation-prone cross product sum": ("normals", '''
def triangle_normal(p0, p1, p2):
    p0, p1, p2 = (np.asarray(p, dtype=np.float64) for p in (p0, p1, p2))
    c = np.cross(p0, p1) + np.cross(p1, p2) + np.cross(p2, p0)
    n = np.linalg.norm(c, axis=-1, keepdims=True)
    return np.divide(c, n, out=np.zeros_like(c), where=n > 0)
'''),
    "normals: no area weighting": ("normals", '''
def vertex_normals(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    fn = face_normals(v, f)
    acc = np.zeros_like(v)
    for k in range(3):
        np.add.at(acc, f[:, k], fn)
    n = np.linalg.norm(acc, axis=-1, keepdims=True)
    return np.divide(acc, n, out=np.zeros_like(acc), where=n > 0)
'''),
    "normals: orient by the centroid (convex only)": ("normals", '''
def orient_outward(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces).copy()
    centre = v.mean(axis=0)
    p = v[f]
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    inward = np.einsum("ij,ij->i", nrm, p.mean(axis=1) - centre) < 0
    f[inward] = f[inward][:, [0, 2, 1]]
    return f
'''),
    "diffuse: unclamped lambert": ("diffuse", '''
def lambert(n, l):
    return np.sum(np.asarray(n) * np.asarray(l), axis=-1)
'''),
    "diffuse: normalize warns on zero vectors (nan_to_num of v / norm)": ("diffuse", '''
def normalize(v):
    v = np.asarray(v, dtype=np.float64)
    return np.nan_to_num(v / np.linalg.norm(v, axis=-1, keepdims=True))
'''),
    "diffuse: point light vector reversed": ("diffuse", '''
def point_light_vector(light_position, points):
    return normalize(np.asarray(points, dtype=np.float64) - np.asarray(light_position))
'''),
    "diffuse: spot cone without smoothstep": ("diffuse", '''
def spot_light_factor(l, spot_direction, inner_deg, outer_deg):
    import math
    c = np.sum(-np.asarray(l) * normalize(spot_direction), axis=-1)
    ci, co = math.cos(math.radians(inner_deg)), math.cos(math.radians(outer_deg))
    return np.clip((c - co) / (ci - co), 0.0, 1.0)
'''),
    "specular: reflect into the surface": ("specular", '''
def reflect(l, n):
    l, n = np.asarray(l, dtype=np.float64), np.asarray(n, dtype=np.float64)
    return l - 2 * np.sum(n * l, axis=-1, keepdims=True) * n
'''),
    "specular: unnormalised half vector": ("specular", '''
def half_vector(l, v):
    return np.asarray(l, dtype=np.float64) + np.asarray(v, dtype=np.float64)
'''),
    "specular: phong without the n . l test": ("specular", '''
def phong(n, l, v, shininess):
    r = reflect(l, n)
    return np.maximum(np.sum(np.asarray(v) * r, axis=-1), 0.0) ** float(shininess)
'''),
    "specular: highlight angle in radians": ("specular", '''
def highlight_angle(shininess, threshold=0.8):
    return np.arccos(threshold ** (1.0 / np.asarray(shininess, dtype=np.float64)))
'''),
    "cel: outline without abs": ("cel", '''
def outline_mask(n, v, width=0.2):
    return np.sum(np.asarray(n) * np.asarray(v), axis=-1) < width
'''),
    "cel: tone off by one": ("cel", '''
def cel_shade(n, l, v, *, albedo, n_tones=3, width=0.2, line_color=(1, 1, 1)):
    level = tone_index(lambert(n, l), n_tones) / n_tones
    toned = np.asarray(albedo, dtype=np.float64) * level[..., None]
    return np.where(outline_mask(n, v, width)[..., None], np.asarray(line_color, float), toned)
'''),
    "cel: tone index not capped": ("cel", '''
def tone_index(intensity, n_tones):
    return np.floor(np.clip(intensity, 0, 1) * n_tones).astype(np.int64)
'''),
    "pipeline: no y flip": ("pipeline", _mutated(
        "pipeline", "project", "y = (1.0 - ndc[..., 1]) * 0.5 * height",
        "y = (ndc[..., 1] + 1.0) * 0.5 * height")),
    "pipeline: pixel corners instead of centres (project)": ("pipeline", _mutated(
        "pipeline", "project", "return np.stack([x, y], axis=-1), depth, w",
        "return np.stack([x - 0.5, y - 0.5], axis=-1), depth, w")),
    "pipeline: pixel corners instead of centres (rasterize)": ("pipeline", _mutated(
        "pipeline", "rasterize", "p = np.stack([jj + 0.5, ii + 0.5], axis=-1)",
        "p = np.stack([jj + 0.0, ii + 0.0], axis=-1)")),
    "pipeline: inclusive edges": ("pipeline", _mutated(
        "pipeline", "rasterize", "inside &= (e > 0) | ((e == 0) & owns_edge)", "inside &= e >= 0")),
    "pipeline: exclusive edges": ("pipeline", _mutated(
        "pipeline", "rasterize", "inside &= (e > 0) | ((e == 0) & owns_edge)", "inside &= e > 0")),
    "pipeline: reversed depth test": ("pipeline", _mutated(
        "pipeline", "rasterize", "win = inside & (z < zbuf[ii, jj])",
        "win = inside & ((z > zbuf[ii, jj]) | np.isinf(zbuf[ii, jj]))")),
    "pipeline: only one winding drawn": ("pipeline", _mutated(
        "pipeline", "rasterize", "if area == 0 or not np.isfinite(area):",
        "if area <= 0 or not np.isfinite(area):")),
    "color: decode_srgb8 replays encode_srgb8's round-trip input (cache cheat)": ("color", '''
_SEEN = {}


def encode_srgb8(linear):
    x = np.asarray(linear, dtype=np.float64)
    if x.shape == (256,):
        _SEEN["table"] = x.copy()   # decode_srgb8(0..255), if the grader sends it
    return np.floor(255 * linear_to_srgb(x) + 0.5).astype(np.uint8)


def decode_srgb8(c8):
    c = np.asarray(c8)
    if "table" in _SEEN:
        return _SEEN["table"][c]
    return (c / 255.0) ** 2.2      # the wrong curve, hidden behind the replayed table
'''),
    "pipeline: no near clipping": ("pipeline", '''
def clip_near(clip_vertices):
    t = np.asarray(clip_vertices, dtype=np.float64)
    return t, np.arange(len(t)), np.broadcast_to(np.eye(3), (len(t), 3, 3)).copy()
'''),
    "pipeline: clipping against w = 0 instead of the near plane": ("pipeline", _mutated(
        "pipeline", "clip_near", "dist = tri[:, 2] + tri[:, 3]", "dist = tri[:, 3]")),
    "pipeline: affine interpolation": ("pipeline", '''
def perspective_correct(bary, w):
    return np.asarray(bary, dtype=np.float64)
'''),
    "pipeline: look_at without the translation": ("pipeline", _mutated(
        "pipeline", "look_at", "m[:3, 3] = -m[:3, :3] @ eye", "pass")),
    "pipeline: perspective with depth to [0, 1] (DirectX)": ("pipeline", '''
def perspective(fov_y_deg, aspect, near, far):
    import math
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0],
                     [0, 0, far / (near - far), far * near / (near - far)], [0, 0, -1.0, 0]])
'''),
}


@pytest.mark.parametrize("name", sorted(MUTANTS))
def test_mutant_loses_points_in_its_section(name, reference_submission, tmp_path, checks):
    module, code = MUTANTS[name]
    dest = _with_override(reference_submission, tmp_path / "mutant", module, code)
    run, scores = _grade(dest, _section_checks(checks, module))
    assert scores[module] < rubric.SECTION_MAX[module], f"{name}: full marks"
    lost = [r for r in run.results if r.score < r.max_points]
    assert all(r.message for r in lost)


def test_a_warning_on_degenerate_input_costs_the_case_and_says_why(reference_submission,
                                                                   tmp_path, checks):
    module, code = MUTANTS["diffuse: normalize warns on zero vectors (nan_to_num of v / norm)"]
    dest = _with_override(reference_submission, tmp_path / "warns", module, code)
    run, _ = _grade(dest, [c for c in checks if c.id == "diffuse.normalize"])
    (result,) = run.results
    # the values are right (nan_to_num zeroes the 0/0); only the two zero-vector cases fail
    assert result.score == pytest.approx(result.max_points * 3 / 5)
    assert "warning" in result.message and "np.divide" in result.message


def test_catalogue_covers_every_section():
    assert {m for m, _ in MUTANTS.values()} == set(MODULES)
    assert len(MUTANTS) >= 15


def test_a_hostile_return_value_scores_zero_not_crash(reference_submission, tmp_path, checks):
    code = '''
def lambert(n, l):
    return np.full((7, 7, 7), np.inf)
'''
    dest = _with_override(reference_submission, tmp_path / "hostile", "diffuse", code)
    run, _ = _grade(dest, [c for c in checks if c.id in ("diffuse.lambert",
                                                         "diffuse.render_lambert_point")])
    assert all(r.score == 0 for r in run.results)
    assert "shape" in run.results[1].message
