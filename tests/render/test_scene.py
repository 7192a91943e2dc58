"""The scene model (autograder.render.scene) and its TOML edge (autograder.render.scenefile).

Oracles: hand-computed values (face counts of an icosphere, volumes of a sphere, torus and box by
the divergence theorem, the normal of an ellipsoid, a two-triangle fan with known area weights),
and the exact message format the modules promise. Mutants at the bottom prove the checks bite.
"""

from __future__ import annotations

import dataclasses
import math
import types
from pathlib import Path

import numpy as np
import pytest

from autograder import EXAMPLES_DIR
from autograder.render import scene as S
from autograder.render import scenefile as SF

CAM = dict(eye=(0, 0, 3), target=(0, 0, 0))
TRI = dict(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0]], faces=[[0, 1, 2]])


def signed_volume(vertices, faces):
    """Divergence theorem: sum over faces of det[p0, p1, p2] / 6 (positive when outward)."""
    p = np.asarray(vertices)[np.asarray(faces)]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


# ---------------------------------------------------------------------------------------------
# field validation: (class, valid keyword arguments, field, bad value, exception, expected text)
# ---------------------------------------------------------------------------------------------

BAD_FIELDS = [
    (S.Camera, CAM, "eye", (0, 0), ValueError, "3 finite numbers"),
    (S.Camera, CAM, "eye", (0, 0, np.nan), ValueError, "3 finite numbers"),
    (S.Camera, CAM, "target", "origin", TypeError, "3 finite numbers"),
    (S.Camera, CAM, "target", (0, 0, 3), ValueError, "different from Camera.eye"),
    (S.Camera, CAM, "up", (0, 0, 0), ValueError, "not all zero"),
    (S.Camera, CAM, "up", (0, 0, 2), ValueError, "not parallel"),
    (S.Camera, CAM, "fov_y_deg", 0, ValueError, "a number > 0 and < 180"),
    (S.Camera, CAM, "fov_y_deg", 180, ValueError, "a number > 0 and < 180"),
    (S.Camera, CAM, "fov_y_deg", "60", TypeError, "a number"),
    (S.Camera, CAM, "near", 0, ValueError, "a number > 0"),
    (S.Camera, CAM, "far", 0.05, ValueError, "a number > 0.1"),
    (S.Camera, CAM, "width", 0, ValueError, "an integer >= 1"),
    (S.Camera, CAM, "width", 10.5, TypeError, "an integer >= 1"),
    (S.Camera, CAM, "height", True, TypeError, "an integer >= 1"),
    (
        S.DirectionalLight,
        {"direction": (0, -1, 0)},
        "direction",
        (0, 0, 0),
        ValueError,
        "not all zero",
    ),
    (S.DirectionalLight, {"direction": (0, -1, 0)}, "color", (1, -0.1, 1), ValueError, ">= 0"),
    (S.DirectionalLight, {"direction": (0, -1, 0)}, "intensity", -1, ValueError, ">= 0"),
    (S.PointLight, {"position": (0, 1, 0)}, "position", (1, 2, 3, 4), ValueError, "3 finite"),
    (S.PointLight, {"position": (0, 1, 0)}, "intensity", math.inf, ValueError, "a number >= 0"),
    (
        S.SpotLight,
        {"position": (0, 1, 0), "direction": (0, -1, 0)},
        "direction",
        (0, 0, 0),
        ValueError,
        "not all zero",
    ),
    (
        S.SpotLight,
        {"position": (0, 1, 0), "direction": (0, -1, 0)},
        "inner_deg",
        -5,
        ValueError,
        ">= 0",
    ),
    (
        S.SpotLight,
        {"position": (0, 1, 0), "direction": (0, -1, 0)},
        "outer_deg",
        10,
        ValueError,
        ">= 20",
    ),
    (S.Material, {}, "albedo", (0.5, 1.5, 0.5), ValueError, "[0, 1]"),
    (S.Material, {}, "albedo", (0.5, 0.5), ValueError, "3 finite numbers"),
    (S.Material, {}, "ambient", -0.1, ValueError, "a number >= 0"),
    (S.Material, {}, "ks", -1, ValueError, "a number >= 0"),
    (S.Material, {}, "shininess", -3, ValueError, "a number >= 0"),
    (S.Material, {}, "model", "blin", ValueError, "did you mean 'blinn'"),
    (S.Material, {}, "model", 3, TypeError, "one of 'lambert'"),
    (S.Material, {}, "n_tones", 0, ValueError, "an integer >= 1"),
    (S.Material, {}, "n_tones", 2.5, TypeError, "an integer >= 1"),
    (S.Material, {}, "outline_width", 1.5, ValueError, "<= 1"),
    (S.Material, {}, "line_color", (1, 1, -1), ValueError, ">= 0"),
    (S.Object, TRI, "vertices", [[0, 0], [1, 0], [0, 1]], ValueError, "(N, 3)"),
    (S.Object, TRI, "vertices", [[0, 0, 0], [1, 0, np.inf], [0, 1, 0]], ValueError, "NaN or inf"),
    (S.Object, TRI, "faces", [[0, 1, 3]], ValueError, "indices in [0, 3)"),
    (S.Object, TRI, "faces", [[0, 1, -1]], ValueError, "indices in [0, 3)"),
    (S.Object, TRI, "faces", [[0, 1.5, 2]], TypeError, "integers"),
    (S.Object, TRI, "normals", [[0, 0, 1]], ValueError, "shape (3, 3)"),
    (S.Object, TRI, "material", "shiny", TypeError, "a Material"),
    (S.Object, TRI, "name", 7, TypeError, "a string"),
]


@pytest.mark.parametrize(
    "cls, base, name, bad, exc, text",
    BAD_FIELDS,
    ids=[f"{c.__name__}.{n}={b!r}" for c, _, n, b, *_ in BAD_FIELDS],
)
def test_bad_field_is_named(cls, base, name, bad, exc, text):
    with pytest.raises(exc) as info:
        cls(**{**base, name: bad})
    message = str(info.value)
    assert message.startswith(f"{cls.__name__}.{name}: expected"), message
    assert text in message
    assert "\n" not in message


def test_message_example_from_the_brief():
    with pytest.raises(ValueError, match=r"^Material\.shininess: expected a number >= 0, got -3$"):
        S.Material(shininess=-3)


def test_scene_fields():
    cam = S.Camera(**CAM)
    with pytest.raises(TypeError, match=r"^Scene\.camera: expected a Camera"):
        S.Scene(camera="cam")
    with pytest.raises(TypeError, match=r"^Scene\.objects\[0\]: expected a Object"):
        S.Scene(cam, objects=[S.Material()])
    with pytest.raises(TypeError, match=r"^Scene\.lights\[1\]: expected a DirectionalLight"):
        S.Scene(cam, lights=[S.PointLight((0, 0, 1)), (0, 0, 1)])
    with pytest.raises(TypeError, match=r"^Scene\.lights: expected a sequence"):
        S.Scene(cam, lights=S.PointLight((0, 0, 1)))
    with pytest.raises(ValueError, match=r"^Scene\.background: expected 3 finite numbers >= 0"):
        S.Scene(cam, background=(0, 0, -1))
    cel = S.Object(**TRI, material=S.Material(model="cel"), name="toon")
    with pytest.raises(ValueError, match=r"^Scene\.lights: expected exactly 1 light .*toon.*got 2"):
        S.Scene(cam, [cel], [S.PointLight((0, 0, 1)), S.PointLight((0, 1, 1))])
    S.Scene(cam, [cel], [S.PointLight((0, 0, 1))])  # one light is fine


def test_defaults_and_storage():
    cam = S.Camera(**CAM)
    assert (cam.fov_y_deg, cam.near, cam.far, cam.width, cam.height) == (60.0, 0.1, 100.0, 256, 256)
    assert cam.up.tolist() == [0.0, 1.0, 0.0] and cam.aspect == 1.0
    for a in (cam.eye, cam.target, cam.up):
        assert a.dtype == np.float64 and a.shape == (3,) and not a.flags.writeable
    m = S.Material()
    assert m.albedo.tolist() == [0.8, 0.8, 0.8]
    assert (m.ambient, m.ks, m.shininess, m.model, m.n_tones, m.outline_width) == (
        0.0,
        1.0,
        32.0,
        "blinn",
        3,
        0.2,
    )
    assert m.line_color.tolist() == [1.0, 1.0, 1.0]
    assert S.SpotLight((0, 0, 0), (0, 0, -1)).inner_deg == 20.0
    assert S.SpotLight((0, 0, 0), (0, 0, -1)).outer_deg == 30.0
    assert [
        L.kind
        for L in (
            S.DirectionalLight((0, -1, 0)),
            S.PointLight((0, 0, 0)),
            S.SpotLight((0, 0, 0), (0, 0, 1)),
        )
    ] == ["directional", "point", "spot"]
    o = S.Object(**TRI)
    assert o.vertices.dtype == np.float64 and o.faces.dtype == np.int64 and o.normals is None
    assert not o.vertices.flags.writeable and not o.faces.flags.writeable
    src = np.array(TRI["vertices"], dtype=np.float64)
    o2 = S.Object(src, TRI["faces"])
    src[0, 0] = 9.0  # the object keeps its own copy
    assert o2.vertices[0, 0] == 0.0
    scene = S.Scene(cam, [o], [S.PointLight((0, 0, 1))])
    assert isinstance(scene.objects, tuple) and isinstance(scene.lights, tuple)
    assert scene.background.tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.camera = cam  # type: ignore[misc]


def test_equality_and_hash_by_value():
    assert S.Material(albedo=(0.1, 0.2, 0.3)) == S.Material(albedo=[0.1, 0.2, 0.3])
    assert S.Material(shininess=10) != S.Material(shininess=11)
    assert hash(S.Camera(**CAM)) == hash(S.Camera(eye=[0.0, 0, 3], target=(0, 0, 0)))
    assert S.Object(**TRI) == S.Object(**TRI)


@pytest.mark.parametrize(
    "model, view, spec",
    [("lambert", False, False), ("phong", True, True), ("blinn", True, True), ("cel", True, False)],
)
def test_needs_flags(model, view, spec):
    cam = S.Camera(**CAM)
    scene = S.Scene(
        cam, [S.Object(**TRI, material=S.Material(model=model))], [S.PointLight((0, 0, 1))]
    )
    assert scene.needs_view_vectors is view
    assert scene.needs_specular is spec
    assert scene.models == {model}


def test_needs_flags_mixed_and_ks_zero():
    cam = S.Camera(**CAM)
    dull = S.Object(**TRI, material=S.Material(model="blinn", ks=0.0))
    flat = S.Object(**TRI, material=S.Material(model="lambert"))
    assert not S.Scene(cam, [dull, flat]).needs_specular
    assert S.Scene(cam, [dull, flat]).needs_view_vectors
    assert not S.Scene(cam, [flat]).needs_view_vectors
    assert not S.Scene(cam).needs_view_vectors  # no objects: nothing needed


def test_with_camera():
    scene = S.Scene(S.Camera(**CAM, width=512, height=256))
    small = scene.with_camera(width=64, height=32)
    assert (small.camera.width, small.camera.height) == (64, 32)
    assert small.camera.eye.tolist() == [0.0, 0.0, 3.0] and scene.camera.width == 512


# ---------------------------------------------------------------------------------------------
# meshes
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sub", [0, 1, 3])
def test_icosphere_counts_radius_normals(sub):
    o = S.icosphere(sub, radius=2.0)
    assert o.faces.shape == (20 * 4**sub, 3)
    assert o.vertices.shape == (10 * 4**sub + 2, 3)  # Euler: V - E + F = 2, E = 3F/2
    np.testing.assert_allclose(np.linalg.norm(o.vertices, axis=1), 2.0, rtol=1e-12)
    np.testing.assert_allclose(o.normals, o.vertices / 2.0, atol=1e-12)
    assert signed_volume(o.vertices, o.faces) > 0  # outward winding


def test_primitive_volumes_outward():
    r, big, small = 1.0, 1.0, 0.3
    sphere = S.uv_sphere(r, (48, 48))
    assert signed_volume(sphere.vertices, sphere.faces) == pytest.approx(4 / 3 * math.pi, rel=0.01)
    t = S.torus(big, small, 96, 48)
    assert signed_volume(t.vertices, t.faces) == pytest.approx(
        2 * math.pi**2 * big * small**2, rel=0.01
    )
    b = S.box((1.0, 2.0, 3.0))
    assert signed_volume(b.vertices, b.faces) == pytest.approx(6.0, rel=1e-12)
    assert b.normals is None  # a box is flat-shaded by default
    # torus normals: unit, perpendicular to the core circle's tangent, pointing away from it
    n, v = t.normals, t.vertices
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    core = v.copy()
    core[:, 2] = 0
    core *= big / np.linalg.norm(core, axis=1, keepdims=True)
    np.testing.assert_allclose(core + small * n, v, atol=1e-9)


def test_quad_is_the_chapters_quad():
    q = S.quad((2.0, 4.0))
    assert q.vertices.tolist() == [[-1, -2, 0], [1, -2, 0], [1, 2, 0], [-1, 2, 0]]
    assert q.faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    p = q.vertices[q.faces]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert cross.tolist() == [[0, 0, 8], [0, 0, 8]]  # both face +z; |cross| = 2 * area 4
    assert q.normals is None and S.quad(smooth=True).normals.tolist() == [[0, 0, 1]] * 4


def test_compose_known_matrices():
    m = S.compose(center=(1, 2, 3), scale=2.0, rotate_deg=(0, 0, 90))
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 4, 3, 1], atol=1e-12)  # x -> y, scaled, moved
    m = S.compose(rotate_deg=(90, 0, 0))
    np.testing.assert_allclose(m[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-12)  # y -> z about x
    m = S.compose(rotate_deg=(0, 90, 0))
    np.testing.assert_allclose(m[:3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-12)  # z -> x about y
    with pytest.raises(ValueError, match="scale: expected a number > 0"):
        S.compose(scale=0)


def test_transformed_normals_ellipsoid():
    """A unit sphere scaled by (a, b, c) is an ellipsoid whose normal is ~ (x/a^2, y/b^2, z/c^2)."""
    a = np.array([2.0, 1.0, 0.5])
    o = S.icosphere(2, transform=S.compose(scale=a, center=(0.5, 0, 0)))
    p = o.vertices - [0.5, 0, 0]
    expected = p / a**2
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    np.testing.assert_allclose(o.normals, expected, atol=1e-12)


def test_mirror_transform_keeps_outward_winding():
    o = S.icosphere(1, transform=np.diag([-1.0, 1, 1, 1]))
    assert signed_volume(o.vertices, o.faces) > 0


def test_from_trimesh_area_weighted_normals():
    """A fan of two triangles at vertex 0: a big one in z=0 (area 8) and a small one in x=0
    (area 0.5). The area-weighted normal is (8*(0,0,1) + 0.5*(1,0,0)) normalised."""
    mesh = types.SimpleNamespace(
        vertices=[[0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, -1], [0, 1, 0]],
        faces=[[0, 1, 2], [0, 3, 4]],
    )
    o = S.Object.from_trimesh(mesh, smooth=True)
    expected = np.array([0.5, 0.0, 8.0]) / math.hypot(0.5, 8.0)
    np.testing.assert_allclose(o.normals[0], expected, atol=1e-12)
    assert not S.Object.from_trimesh(mesh, smooth=False).smooth


def test_from_trimesh_with_a_trimesh():
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=3)
    o = S.Object.from_trimesh(mesh, S.Material(model="phong"), name="ball")
    assert o.name == "ball" and o.material.model == "phong"
    cos = np.einsum(
        "ij,ij->i", o.normals, mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    )
    assert cos.min() > 0.999  # the averaged face normals are close to the true sphere normals


# ---------------------------------------------------------------------------------------------
# scene files
# ---------------------------------------------------------------------------------------------


def load_text(tmp_path: Path, text: str, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return SF.load(path)


def test_minimal_file_uses_defaults(tmp_path):
    spec = load_text(tmp_path, '[[objects]]\nmesh = "icosphere"\n')
    scene = spec.scene
    assert (spec.samples, spec.shading, spec.title, spec.caption) == (1, "pixel", "", "")
    assert scene.camera == S.Camera(eye=(0, 0, 3), target=(0, 0, 0))
    assert scene.lights == (S.DirectionalLight((-1, -1, -1)),)
    assert scene.objects[0].material == S.Material()
    assert scene.objects[0] == S.icosphere()
    assert scene.background.tolist() == [0, 0, 0]
    assert load_text(tmp_path, "lights = []\n").scene.lights == ()


def test_full_file(tmp_path):
    spec = load_text(
        tmp_path,
        """
title = "T"
caption = "C"
background = [0.1, 0.2, 0.3]
[render]
samples = 4
shading = "gouraud"
[camera]
eye = [1, 2, 3]
fov_y_deg = 40
width = 64
height = 32
[[lights]]
type = "spot"
position = [0, 3, 0]
direction = [0, -1, 0]
inner_deg = 10
outer_deg = 15
intensity = 2
[[lights]]
type = "point"
position = [1, 1, 1]
color = [1, 0.5, 0.25]
[[objects]]
name = "t"
mesh = "torus"
major_radius = 1.5
minor_radius = 0.5
center = [0, 1, 0]
rotate_deg = [90, 0, 0]
material = { model = "phong", shininess = 7, ks = 0.5, ambient = 0.1, albedo = [1, 0, 0] }
[[objects]]
vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
faces = [[0, 1, 2]]
""",
    )
    s = spec.scene
    assert (spec.samples, spec.shading, spec.title, spec.caption) == (4, "gouraud", "T", "C")
    assert s.camera == S.Camera(eye=(1, 2, 3), target=(0, 0, 0), fov_y_deg=40, width=64, height=32)
    assert s.lights == (
        S.SpotLight((0, 3, 0), (0, -1, 0), 10, 15, intensity=2),
        S.PointLight((1, 1, 1), color=(1, 0.5, 0.25)),
    )
    mat = S.Material(model="phong", shininess=7, ks=0.5, ambient=0.1, albedo=(1, 0, 0))
    assert s.objects[0] == S.torus(
        1.5,
        0.5,
        material=mat,
        name="t",
        transform=S.compose(center=(0, 1, 0), rotate_deg=(90, 0, 0)),
    )
    assert s.objects[1] == S.Object(**TRI)
    assert s.background.tolist() == [0.1, 0.2, 0.3]


def test_mesh_file_relative_to_scene(tmp_path):
    import trimesh

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=(1, 2, 3)).export(tmp_path / "meshes" / "b.stl")
    spec = load_text(tmp_path, '[[objects]]\nfile = "meshes/b.stl"\nsmooth = false\n')
    o = spec.scene.objects[0]
    assert o.normals is None and len(o.faces) == 12
    assert signed_volume(o.vertices, o.faces) == pytest.approx(6.0)


BAD_FILES = [
    ("[camera\n", "invalid TOML", "line 1"),
    ("tittle = 1\n", "tittle: unknown key; did you mean 'title'?", None),
    ("[camera]\nfov = 30\n", "camera.fov: unknown key; did you mean 'fov_y_deg'?", None),
    ("[camera]\nwidht = 30\n", "camera.widht: unknown key; did you mean 'width'?", None),
    (
        "[camera]\nfov_y_deg = 200\n",
        "camera.fov_y_deg: expected a number > 0 and < 180, got 200",
        None,
    ),
    ("[camera]\neye = [0, 0]\n", "camera.eye: expected 3 finite numbers, got [0, 0]", None),
    ("[render]\nsamples = 3\n", "render.samples: expected one of 1, 4, 16, got 3", None),
    ('[render]\nshading = "flat"\n', "render.shading: expected one of 'pixel', 'gouraud'", None),
    ('[[lights]]\ntype = "pont"\n', "lights[0].type: expected one of", "did you mean 'point'?"),
    ('[[lights]]\ntype = "point"\n', "lights[0].position: required key is missing", None),
    (
        '[[lights]]\ntype = "point"\nposition = [0, 0, 1]\ndirection = [0, 0, 1]\n',
        "lights[0].direction: unknown key",
        None,
    ),
    (
        "[[lights]]\ndirection = [0, 0, 0]\n",
        "lights[0].direction: expected 3 finite numbers, not all zero",
        None,
    ),
    (
        '[[objects]]\nmesh = "icosphere"\nmaterial = { shininess = -3 }\n',
        "objects[0].material.shininess: expected a number >= 0, got -3",
        None,
    ),
    (
        '[[objects]]\nmesh = "icosphere"\nmaterial = { model = "blin" }\n',
        "objects[0].material.model: expected one of",
        "did you mean 'blinn'?",
    ),
    (
        '[[objects]]\nmesh = "icosphere"\nmaterial = { shine = 3 }\n',
        "objects[0].material.shine: unknown key",
        "did you mean",
    ),
    (
        '[[objects]]\nmesh = "icosphere"\nsubdivision = 3\n',
        "objects[0].subdivision: unknown key; did you mean 'subdivisions'?",
        None,
    ),
    (
        '[[objects]]\nmesh = "icosphere"\nsubdivisions = -1\n',
        "objects[0].subdivisions: expected an integer >= 0, got -1",
        None,
    ),
    (
        '[[objects]]\nmesh = "icosphere"\nmajor_radius = 1\n',
        "objects[0].major_radius: unknown key",
        None,
    ),
    ('[[objects]]\nmesh = "sphere"\n', "objects[0].mesh: expected one of", None),
    ('[[objects]]\nname = "x"\n', "objects[0]: expected exactly one of mesh", "got none"),
    (
        '[[objects]]\nmesh = "box"\nfile = "a.obj"\n',
        "objects[0]: expected exactly one",
        "got mesh and file",
    ),
    (
        '[[objects]]\nfile = "missing.obj"\n',
        "objects[0].file: expected an existing mesh file",
        None,
    ),
    ('[[objects]]\nfile = "notes.txt"\n', "objects[0].file: expected a mesh file ending in", None),
    (
        "[[objects]]\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nfaces = [[0, 1, 5]]\n",
        "objects[0].faces: expected vertex indices in [0, 3), got 5",
        None,
    ),
    ("[[objects]]\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n", "objects[0].faces", None),
    ('[[objects]]\nmesh = "quad"\nsmooth = 1\n', "objects[0].smooth: expected true or false", None),
    ('[[objects]]\nmesh = "quad"\nscale = 0\n', "objects[0].scale: expected a number > 0", None),
    (
        '[[objects]]\nmesh = "quad"\nmaterial = { model = "cel" }\n'
        "[[lights]]\ndirection = [0, 0, -1]\n[[lights]]\ndirection = [0, 1, -1]\n",
        "lights: expected exactly 1 light",
        None,
    ),
    ("objects = 3\n", "objects: expected an array of tables", None),
    ("camera = 3\n", "camera: expected a table, got 3", None),
    ("background = [0, 0, -1]\n", "background: expected 3 finite numbers >= 0", None),
    ("title = 5\n", "title: expected a string, got 5", None),
]


@pytest.mark.parametrize("text, head, tail", BAD_FILES, ids=[b[1][:40] for b in BAD_FILES])
def test_bad_file_one_line_naming_file_and_key(tmp_path, text, head, tail):
    with pytest.raises(SceneFileError) as info:
        load_text(tmp_path, text, "bad.toml")
    message = str(info.value)
    assert "\n" not in message, message
    assert message.startswith(f"{tmp_path / 'bad.toml'}: {head}"), message
    if tail is not None:
        assert tail in message, message


SceneFileError = SF.SceneFileError


def test_missing_file_and_is_valueerror(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.toml: no such scene file$"):
        SF.load(tmp_path / "nope.toml")


@pytest.mark.parametrize(
    "path", sorted((EXAMPLES_DIR / "scenes").glob("*.toml")), ids=lambda p: p.stem
)
def test_example_scenes_load(path):
    spec = SF.load(path)
    assert spec.title and spec.caption and spec.scene.objects
    assert spec.scene.lights


def test_standard_scene_is_the_benchmark():
    s = SF.load_scene(EXAMPLES_DIR / "scenes" / "standard.toml")
    cam = s.camera
    assert (cam.width, cam.height, cam.fov_y_deg) == (512, 512, 60.0)
    assert np.linalg.norm(cam.eye - cam.target) == pytest.approx(3.0)
    (obj,) = s.objects
    assert obj.faces.shape == (20 * 4**5, 3) and obj.smooth
    assert [L.kind for L in s.lights] == ["directional"]
    assert (obj.material.model, obj.material.shininess) == ("blinn", 32.0)


# ---------------------------------------------------------------------------------------------
# checks as functions, and the mutants they must reject
# ---------------------------------------------------------------------------------------------


def check_material(ns):
    ns.Material(shininess=0.0)  # zero is allowed: a flat specular lobe
    for bad in (-3, -1e-9):
        try:
            ns.Material(shininess=bad)
        except ValueError as exc:
            assert str(exc).startswith("Material.shininess: expected"), exc
        else:
            raise AssertionError(f"Material accepted shininess={bad}")


def check_camera(ns):
    try:
        ns.Camera(eye=(0, 5, 0), target=(0, 0, 0), up=(0, 1, 0))
    except ValueError as exc:
        assert str(exc).startswith("Camera.up"), exc
    else:
        raise AssertionError("Camera accepted an up vector parallel to the view direction")


def check_object(ns):
    try:
        ns.Object(vertices=TRI["vertices"], faces=[[0, 1, 3]])
    except ValueError as exc:
        assert str(exc).startswith("Object.faces"), exc
    else:
        raise AssertionError("Object accepted a face index past the last vertex")


def check_area_weighting(ns):
    mesh = types.SimpleNamespace(
        vertices=[[0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, -1], [0, 1, 0]],
        faces=[[0, 1, 2], [0, 3, 4]],
    )
    n = ns.Object.from_trimesh(mesh, smooth=True).normals[0]
    expected = np.array([0.5, 0.0, 8.0]) / math.hypot(0.5, 8.0)
    assert np.allclose(n, expected, atol=1e-9), n


def check_unknown_keys(ns, tmp_path):
    (tmp_path / "u.toml").write_text("[camera]\nfov = 30\n")
    try:
        ns.load(tmp_path / "u.toml")
    except ns.SceneFileError as exc:
        assert "did you mean 'fov_y_deg'" in str(exc), exc
    else:
        raise AssertionError("an unknown key was ignored")


def check_error_names_key(ns, tmp_path):
    (tmp_path / "k.toml").write_text('[[objects]]\nmesh = "quad"\nmaterial = { ks = -1 }\n')
    try:
        ns.load(tmp_path / "k.toml")
    except ns.SceneFileError as exc:
        assert (
            str(exc) == f"{tmp_path / 'k.toml'}: objects[0].material.ks: expected a number "
            f">= 0, got -1"
        ), exc
    except Exception as exc:  # noqa: BLE001 - any other error is the failure we look for
        raise AssertionError(
            f"not a one-line SceneFileError: {type(exc).__name__}: {exc}"
        ) from exc
    else:
        raise AssertionError("ks = -1 was accepted")


SCENE_CHECKS = (check_material, check_camera, check_object, check_area_weighting)
FILE_CHECKS = (check_unknown_keys, check_error_names_key)


def scene_ns(**changes):
    return types.SimpleNamespace(
        **{**{n: getattr(S, n) for n in ("Material", "Camera", "Object")}, **changes}
    )


@dataclasses.dataclass(frozen=True, eq=False)
class _SignlessMaterial(S.Material):
    """Mutant: validates abs(shininess), so a negative exponent slips through."""

    def __post_init__(self):
        s = self.shininess
        object.__setattr__(self, "shininess", abs(s) if isinstance(s, (int, float)) else s)
        super().__post_init__()


@dataclasses.dataclass(frozen=True, eq=False)
class _NoParallelCheckCamera(S.Camera):
    """Mutant: forgets that up must not be parallel to the view direction."""

    def __post_init__(self):
        object.__setattr__(
            self, "up", (1e-3, 1.0, 0.0) if np.allclose(self.up, (0, 1, 0)) else self.up
        )
        super().__post_init__()
        object.__setattr__(self, "up", np.array([0.0, 1.0, 0.0]))


@dataclasses.dataclass(frozen=True, eq=False)
class _OffByOneObject(S.Object):
    """Mutant: allows an index equal to the vertex count (range check with <=)."""

    def __post_init__(self):
        v = np.asarray(self.vertices, dtype=float)
        object.__setattr__(self, "vertices", np.vstack([v, v[-1:]]))
        super().__post_init__()


class _UnweightedObject(S.Object):
    """Mutant: plain average of unit face normals (no area weights)."""

    @classmethod
    def from_trimesh(
        cls, mesh, material=None, *, smooth=True, transform=None, name="", normals=None
    ):
        v = np.asarray(mesh.vertices, dtype=float)
        f = np.asarray(mesh.faces)
        p = v[f]
        c = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        c /= np.linalg.norm(c, axis=1, keepdims=True)
        acc = np.zeros_like(v)
        for k in range(3):
            np.add.at(acc, f[:, k], c)
        acc /= np.maximum(np.linalg.norm(acc, axis=1, keepdims=True), 1e-300)
        return S.Object(v, f, acc if smooth else None, material or S.Material(), name)


SCENE_MUTANTS = {
    "signless_shininess": (scene_ns(Material=_SignlessMaterial), check_material),
    "up_parallel_ok": (scene_ns(Camera=_NoParallelCheckCamera), check_camera),
    "face_index_off_by_one": (scene_ns(Object=_OffByOneObject), check_object),
    "unweighted_normals": (scene_ns(Object=_UnweightedObject), check_area_weighting),
}


def test_scene_checks_pass_on_reference():
    for check in SCENE_CHECKS:
        check(scene_ns())


@pytest.mark.parametrize("name", sorted(SCENE_MUTANTS))
def test_scene_checks_reject_mutant(name):
    ns, check = SCENE_MUTANTS[name]
    with pytest.raises(AssertionError):
        check(ns)


def test_file_checks_pass_on_reference(tmp_path):
    for check in FILE_CHECKS:
        check(SF, tmp_path)


def _no_key_check(self, table, allowed, where):
    return None


def _raw_build(self, where, factory, kwargs):
    return factory(**kwargs)


@pytest.mark.parametrize(
    "method, replacement, check",
    [
        ("check_keys", _no_key_check, check_unknown_keys),
        ("build", _raw_build, check_error_names_key),
    ],
    ids=["forgets_unknown_keys", "errors_not_relabelled"],
)
def test_file_checks_reject_mutant(monkeypatch, tmp_path, method, replacement, check):
    monkeypatch.setattr(SF._Reader, method, replacement)
    with pytest.raises(AssertionError):
        check(SF, tmp_path)
