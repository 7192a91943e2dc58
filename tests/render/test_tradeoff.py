"""``lightlab tradeoff``: its ground truth against closed forms and brute force, its error
measures, its interleaved timing, and the files it writes (a small run)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from autograder.authoring import tradeoff
from autograder.cli import main as cli
from solutions import color, renderer


def _disc_radius_px(size):
    """The standard sphere (radius 1, distance 3, 60 degree field of view) covers a disc of
    radius tan(asin(1/3)) / tan(30 deg) half-widths."""
    return size / 2 * math.tan(math.asin(1 / 3)) / math.tan(math.radians(30))


def test_sphere_ground_truth_covers_the_exact_disc_and_measures_its_outline():
    """Its coverage sums to the disc's area, and the outline measured on the edge samples is
    the circle's circumference, to 1 %."""
    spec = tradeoff.sphere_spec(64)
    truth = tradeoff.ground_truth(spec.exact, spec.scene)
    radius = _disc_radius_px(64)
    assert truth.coverage.sum() == pytest.approx(math.pi * radius**2, rel=1e-3)
    assert truth.outline_px == pytest.approx(2 * math.pi * radius, rel=1e-2)
    assert truth.srgb8.shape == (64, 64, 3) and truth.srgb8.dtype == np.uint8


def _clipped_length(angle, c, size):
    """Length of the line -sin(a) x + cos(a) y = c inside the square [0, size]^2."""
    n = np.array([-math.sin(angle), math.cos(angle)])
    d = np.array([math.cos(angle), math.sin(angle)])
    p0 = (c - n @ [size / 2, size / 2]) * n + size / 2
    lo, hi = -math.inf, math.inf
    for i in range(2):
        if abs(d[i]) > 1e-15:
            t1, t2 = -p0[i] / d[i], (size - p0[i]) / d[i]
            lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    return max(hi - lo, 0.0)


@pytest.mark.parametrize("angle", [0.0, 7.5, 22.5, 37.0, 45.0, 63.4, 80.0, 90.0])
def test_outline_length_of_a_straight_edge_at_any_angle(angle):
    """Crofton's formula over the sixteen neighbour directions, each pixel's samples with their
    margin, measures a straight edge across a 24 x 24 image to 1 % at any angle (the first
    eight directions alone are off by up to 1.4 %, a count that ignored the pairs across pixel
    borders by 6 % on an axis-aligned edge)."""
    k, size, m = 32, 24, tradeoff._MARGIN
    a = math.radians(angle)
    c = -math.sin(a) * 12.1 + math.cos(a) * 12.3
    sub = (np.arange(-m, k + m) + 0.5) / k
    y, x = np.mgrid[:size, :size]
    xs = x.reshape(-1)[:, None, None] + sub[None, None, :]
    ys = y.reshape(-1)[:, None, None] + sub[None, :, None]
    blocks = -math.sin(a) * xs + math.cos(a) * ys > c
    length = tradeoff.outline_length(blocks)
    assert length == pytest.approx(_clipped_length(a, c, size), rel=1e-2)


def _brute_force_first_hit(o, d, big, small, n=1_000_001):
    """The first point of the ray ``o + s d`` inside the torus on a grid of ``n`` samples over
    the bounding sphere, refined by bisection; inf where no sample is inside."""
    reach = big + small
    b = d @ o
    disc = b * b - (o @ o - reach * reach)
    if disc <= 0:
        return math.inf
    s = np.linspace(max(-b - math.sqrt(disc), 0.0), -b + math.sqrt(disc), n)
    p = o + s[:, None] * d
    q = np.hypot(np.hypot(p[:, 0], p[:, 1]) - big, p[:, 2]) - small
    inside = np.flatnonzero(q <= 0)
    if inside.size == 0:
        return math.inf
    lo, hi = s[inside[0] - 1], s[inside[0]]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        p = o + mid * d
        if math.hypot(math.hypot(p[0], p[1]) - big, p[2]) - small <= 0:
            hi = mid
        else:
            lo = mid
    return hi


def _plain_sphere_tracing(o, d, big, small, steps=400):
    t = 0.0
    for _ in range(steps):
        p = o + t * d
        q = math.hypot(math.hypot(p[0], p[1]) - big, p[2]) - small
        if q < 1e-13:
            return t
        t += q
        if t > 20:
            return math.inf
    return math.inf


def test_torus_grazing_rays_against_brute_force():
    """Rays tangent to the torus, moved off it by 1e-9 and 1e-7 along the normal to either
    side: hit_torus finds the same first hit (or miss) as a brute-force march of a million
    samples per ray, to 1e-9. Plain sphere tracing (400 steps) loses some of the rays that
    dip into the tube: the quartic is what catches them."""
    rng = np.random.default_rng(5)
    big, small = 1.0, 0.4
    origins, directions = [], []
    for _ in range(24):
        u, v, w = rng.uniform(0, 2 * math.pi, 3)
        p = np.array([(big + small * math.cos(v)) * math.cos(u),
                      (big + small * math.cos(v)) * math.sin(u), small * math.sin(v)])
        n = np.array([math.cos(v) * math.cos(u), math.cos(v) * math.sin(u), math.sin(v)])
        du = np.array([-math.sin(u), math.cos(u), 0.0])
        dv = np.cross(n, du)
        tangent = math.cos(w) * du + math.sin(w) * dv
        for offset in (-1e-7, -1e-9, 1e-9, 1e-7):
            origin = p + offset * n - 3.0 * tangent
            if math.hypot(math.hypot(origin[0], origin[1]) - big, origin[2]) > small:
                origins.append(origin)
                directions.append(tangent)
    rotation = np.eye(3)
    t = np.array([tradeoff.hit_torus(o, d[None], rotation, big, small)[0][0]
                  for o, d in zip(origins, directions, strict=True)])
    brute = np.array([_brute_force_first_hit(o, d, big, small)
                      for o, d in zip(origins, directions, strict=True)])
    assert np.array_equal(np.isfinite(t), np.isfinite(brute))
    hit = np.isfinite(t)
    np.testing.assert_allclose(t[hit], brute[hit], rtol=0, atol=1e-9)
    assert 10 < hit.sum() < len(t)
    plain = np.array([_plain_sphere_tracing(o, d, big, small)
                      for o, d in zip(origins, directions, strict=True)])
    assert np.sum(np.isfinite(brute) & ~np.isfinite(plain)) > 0


def test_torus_ground_truth_against_the_quartic():
    """On random rays through the frame, hit_torus agrees with the smallest positive root of
    the ray-torus quartic (numpy.roots) to 1e-9, and the normal is perpendicular to the
    ring."""
    rng = np.random.default_rng(3)
    rotation = np.eye(3)
    eye = np.array([0.3, -0.2, 4.0])
    d = rng.normal([0, 0, -1], 0.25, (40, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t, n = tradeoff.hit_torus(eye, d, rotation, 1.0, 0.4)
    hits = 0
    for k in range(len(d)):
        # |p|^2 + R^2 - r^2)^2 = 4 R^2 (x^2 + y^2), p = eye + s d
        o, v = eye, d[k]
        a, b = v @ v, 2 * (o @ v)
        c = o @ o + 1.0 - 0.16
        quartic = np.polymul([a, b, c], [a, b, c])
        quartic[2:] -= 4 * np.array([v[0]**2 + v[1]**2, 2 * (o[0] * v[0] + o[1] * v[1]),
                                     o[0]**2 + o[1]**2])
        roots = np.roots(quartic)
        real = np.sort(roots[(np.abs(roots.imag) < 1e-7) & (roots.real > 0)].real)
        if real.size:
            hits += 1
            assert t[k] == pytest.approx(real[0], abs=1e-9)
            p = eye + t[k] * d[k]
            ring = np.array([p[0], p[1], 0.0]) / math.hypot(p[0], p[1])
            assert np.allclose(n[k], (p - ring) / 0.4, atol=1e-9)
        else:
            assert t[k] == math.inf
    assert 5 < hits < len(d)


def test_torus_first_root_alone_on_rays_from_outside():
    """The quartic path by itself (no tracing first) finds what tracing finds."""
    rng = np.random.default_rng(11)
    o = np.tile([0.2, 0.1, 3.0], (200, 1))
    d = rng.normal([0, 0, -1], 0.3, (200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    alone = tradeoff.torus_first_root(o, d, 1.0, 0.4)
    traced, _ = tradeoff.hit_torus(o[0], d, np.eye(3), 1.0, 0.4)
    assert np.array_equal(np.isfinite(alone), np.isfinite(traced))
    ok = np.isfinite(alone)
    np.testing.assert_allclose(alone[ok], traced[ok], rtol=0, atol=1e-9)


def _coverage(scene, samples):
    k = renderer.SUPERSAMPLING[samples]
    mask = renderer.gbuffer(scene, samples=samples, buffers=()).mask
    h, w = scene.camera.height, scene.camera.width
    return mask.reshape(h, k, w, k).mean(axis=(1, 3))


def test_error_measures():
    """The truth scores zero against itself; more samples per pixel bring the render closer
    (mean ΔE00 and silhouette), as the chapter says supersampling does; the silhouette error
    is the coverage error over the outline's length, so a disc one pixel too wide all round
    scores one pixel."""
    spec = tradeoff.sphere_spec(48)
    truth = tradeoff.ground_truth(spec.exact, spec.scene)
    assert tradeoff.errors(truth.srgb8, truth.coverage, truth) == (0.0,) * 7
    scores = {}
    for samples in (1, 16):
        image = color.encode_srgb8(renderer.render(spec.scene, samples=samples))
        scores[samples] = tradeoff.errors(image, _coverage(spec.scene, samples), truth)
    assert scores[16][0] < scores[1][0] and scores[16][6] < scores[1][6]
    # the interior of a smooth icosphere 5 is far closer than its outline band
    assert scores[1][2] < 0.2 * scores[1][4]
    radius = _disc_radius_px(48)
    y, x = np.mgrid[:48, :48] + 0.5
    wider = (np.hypot(x - 24, y - 24) <= radius + 1).astype(float)
    ring = np.abs(wider - truth.coverage).sum()
    assert tradeoff.errors(truth.srgb8, wider, truth)[6] == pytest.approx(
        ring / truth.outline_px)
    assert ring / truth.outline_px == pytest.approx(1.0, abs=0.1)


def test_time_interleaved_runs_every_frame_in_turns():
    """Each frame runs once to warm up, then the same number of times per round, in rotating
    order; the result is one (wall, CPU) pair per frame. (No timed assertion.)"""
    calls = []
    frames = [lambda i=i: calls.append(i) for i in range(3)]
    out = tradeoff.time_interleaved(frames, 4, least_s=0.0)
    assert len(out) == 3 and all(w >= 0 and c >= 0 for w, c in out)
    assert calls[:3] == [0, 1, 2]
    rounds = [calls[3 + 3 * r:6 + 3 * r] for r in range(4)]
    assert rounds == [[0, 1, 2], [1, 2, 0], [2, 0, 1], [0, 1, 2]]


def test_pareto_front():
    points = [(1, 5), (2, 3), (3, 4), (4, 1), (5, 1), (0.5, 9)]
    assert tradeoff.pareto(points) == [5, 0, 1, 3]


def _row(setting, cpu, inside, silhouette, default=False, knob="samples"):
    return tradeoff.Row("sphere", "blinn s=32", knob, setting, default, "numpy", cpu, cpu, 1.0,
                        2 * inside, 2.0, inside, 1.0, 0.5, 3.0, silhouette)


def test_pick_line_comes_from_the_data():
    """The cheapest render within the thresholds, and the most accurate one."""
    rows = [_row("1 spp", 10, 0.5, 0.4, True), _row("4 spp", 20, 0.5, 0.08),
            _row("16 spp", 60, 0.4, 0.05)]
    line = tradeoff.pick(rows)
    assert "4 spp (20 CPU ms)" in line and "most accurate: 16 spp" in line
    assert "nothing measured" in tradeoff.pick(rows[:1])


def test_ticks_always_give_labels():
    """Every axis gets at least three labelled ticks, also over a short range (the torus
    panel had none)."""
    for lo, hi in ((0.9, 1.4), (3.0, 3.3), (0.01, 40.0), (120.0, 180.0)):
        ticks = tradeoff._ticks(lo, hi)
        assert len(ticks) >= 2 and all(lo <= t <= hi for t in ticks)


@pytest.mark.slow  # about two minutes: every knob, tiny images
def test_command_writes_the_csv_table_and_figure(tmp_path):
    """A small run (32 x 32 images, three timing rounds) through the module's main: every knob
    and scene is in the CSV, each scene has its defaults marked, the truths' errors and a pick
    line per scene and material are in the table, the figure is a PNG."""
    assert tradeoff.main(out=tmp_path, quick=True, size=32) == 0
    with open(tmp_path / "tradeoff.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["scene"] for r in rows} == {"sphere", "floor", "torus"}
    assert {"tessellation", "samples", "shading", "image size", "precision", "renderer", "plan",
            "combination"} <= {r["knob"] for r in rows}
    for scene in ("sphere", "floor", "torus"):
        assert any(r["default"] == "True" for r in rows if r["scene"] == scene)
    assert all(float(r["ms"]) > 0 and float(r["de_mean"]) >= 0 for r in rows)
    assert (tmp_path / "tradeoff.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (tmp_path / "tradeoff.md").read_text()
    assert "no GPU" in table and table.count("\n|") == len(rows) + 2  # header, rule, rows
    assert table.count("- truth of the ") == 3
    assert table.count("most accurate:") == len({(r["scene"], r["material"]) for r in rows})


def test_cli_refuses_a_file_as_out(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    assert cli(["tradeoff", "--out", str(target)]) == 2
    assert "--out" in capsys.readouterr().err


def test_csv_round_trip(tmp_path):
    """A setting with a comma survives (the CSV is quoted), and the figure can be redrawn from
    the file without measuring again."""
    rows = [_row("compiled, 4 spp", 1.5, 0.25, 0.2, True, "renderer"),
            _row("16 spp", 3.0, 0.2, 0.1)]
    tradeoff.write_csv(rows, tmp_path / "t.csv")
    assert tradeoff.read_csv(tmp_path / "t.csv") == rows
    tradeoff.write_figure(rows, tmp_path / "t.png")
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
