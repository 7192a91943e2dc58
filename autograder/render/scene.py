"""The scene model: camera, lights, materials, objects and the scene that holds them.

Pure data, no file I/O (the TOML loader lives in :mod:`autograder.render.scenefile`). Every class is
a frozen dataclass validated at construction: a wrong value raises ``ValueError`` / ``TypeError``
whose message names the field, what was expected and what came, e.g. ``Material.shininess: expected
a number >= 0, got -3``.

Conventions
-----------
- Points and directions are stored as read-only ``(3,)`` float64 arrays, world coordinates,
  right-handed, y up.
- Colours (``albedo``, light ``color``, ``line_color``, ``background``) are **linear** RGB floats.
- Meshes are ``vertices (V, 3) float64`` and ``faces (F, 3) int64`` with counter-clockwise
  winding seen from outside; ``normals (V, 3) float64`` are per-vertex unit normals for smooth
  shading, or ``None`` for flat shading with the face normals.
- Lights do not fall off with distance (the chapter has no attenuation): a light contributes
  ``color * intensity`` (times the cone factor for a spot light).

The renderer (``solutions.pipeline``) reads these objects by duck typing and never imports
this module. :attr:`Scene.needs_view_vectors` and :attr:`Scene.needs_specular` tell it which
buffers the materials of a scene actually use.

Mesh helpers (:func:`icosphere`, :func:`uv_sphere`, :func:`quad`, :func:`torus`, :func:`box`)
build :class:`Object` instances from trimesh's primitives; :meth:`Object.from_trimesh` wraps any
``trimesh.Trimesh`` (e.g. one loaded from an OBJ/PLY/STL file by the scene-file loader).
"""

from __future__ import annotations

import difflib
import math
import numbers
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Union

import numpy as np

#: Shading models a material may name (see course-api 7.3-7.5).
MODELS = ("lambert", "phong", "blinn", "cel")

#: Models whose shading uses the view vector ``v``.
_VIEW_MODELS = frozenset({"phong", "blinn", "cel"})

#: Models with a specular term.
_SPECULAR_MODELS = frozenset({"phong", "blinn"})

#: Relative tolerance for "this vector has zero length" / "these vectors are parallel"; a
#: camera ``up`` closer than this (as |sin| of the angle) to the view direction has no
#: well-defined right vector.
_PARALLEL_TOL = 1e-9


# --------------------------------------------------------------------------------------------
# validation helpers (all raise with "Class.field: expected ..., got ...")
# --------------------------------------------------------------------------------------------


def _fail(where: str, expected: str, got: Any, exc: type[Exception] = ValueError):
    raise exc(f"{where}: expected {expected}, got {_show(got)}")


def _show(value: Any) -> str:
    if isinstance(value, np.ndarray):
        if value.size <= 6:
            return np.array2string(value, separator=", ")
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    if isinstance(value, str):
        return repr(value)
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _number(where: str, value: Any, *, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False, hi_open: bool = False) -> float:
    """A finite real number within [lo, hi] (open ends where asked), returned as float."""
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    expected = "a number" + (" " + " and ".join(parts) if parts else "")
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if not _is_real(value):
        _fail(where, expected, value, TypeError)
    x = float(value)
    if not math.isfinite(x):
        _fail(where, expected, value)
    if lo is not None and (x < lo or (lo_open and x == lo)):
        _fail(where, expected, value)
    if hi is not None and (x > hi or (hi_open and x == hi)):
        _fail(where, expected, value)
    return x


def _integer(where: str, value: Any, *, lo: int) -> int:
    expected = f"an integer >= {lo}"
    if isinstance(value, np.integer):
        value = int(value)
    if not isinstance(value, int) or isinstance(value, bool):
        _fail(where, expected, value, TypeError)
    if value < lo:
        _fail(where, expected, value)
    return int(value)


def _real_dtype(dtype: np.dtype) -> bool:
    """Integer or floating dtype, not bool."""
    return not np.issubdtype(dtype, np.bool_) and (np.issubdtype(dtype, np.integer)
                              or np.issubdtype(dtype, np.floating))


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


def _vec3(where: str, value: Any, *, nonzero: bool = False,
          nonnegative: bool = False) -> np.ndarray:
    """A finite 3-vector as a read-only float64 array."""
    expected = "3 finite numbers"
    if nonnegative:
        expected = "3 finite numbers >= 0"
    if nonzero:
        expected = "3 finite numbers, not all zero"
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        _fail(where, expected, value, TypeError)
    if not _real_dtype(a.dtype):
        _fail(where, expected, value, TypeError)
    if a.shape != (3,):
        _fail(where, expected, value)
    a = a.astype(np.float64)
    if not np.all(np.isfinite(a)):
        _fail(where, expected, value)
    if nonnegative and np.any(a < 0):
        _fail(where, expected, value)
    if nonzero and not np.any(a != 0):
        _fail(where, expected, value)
    return _readonly(a)


def _array(where: str, value: Any, *, cols: int, kind: str) -> np.ndarray:
    """An ``(N, cols)`` array: ``kind`` "float" (finite float64) or "int" (int64)."""
    expected = f"an (N, {cols}) array of {'finite floats' if kind == 'float' else 'integers'}"
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        _fail(where, expected, value, TypeError)
    if a.ndim != 2 or a.shape[1] != cols:
        _fail(where, expected, a if isinstance(value, np.ndarray) else value)
    if kind == "float":
        if not _real_dtype(a.dtype):
            _fail(where, expected, a, TypeError)
        a = a.astype(np.float64)
        if not np.all(np.isfinite(a)):
            _fail(where, expected + " (found NaN or inf)", a)
        return _readonly(a)
    if a.size == 0:
        a = a.astype(np.int64)
    if not np.issubdtype(a.dtype, np.integer):
        whole = np.issubdtype(a.dtype, np.floating) and np.all(np.isfinite(a))
        if whole and np.all(a == np.round(a)):
            a = a.astype(np.int64)
        else:
            _fail(where, expected, a, TypeError)
    return _readonly(a.astype(np.int64))


def suggest(word: str, options: Any) -> str | None:
    """The option ``word`` was most likely meant to be (a typo or a prefix), or None."""
    options = [str(o) for o in options]
    close = difflib.get_close_matches(str(word), options, n=1, cutoff=0.6)
    if close:
        return close[0]
    starts = [o for o in options if len(str(word)) >= 2 and o.startswith(str(word))]
    return starts[0] if len(starts) == 1 else None


def _choice(where: str, value: Any, options: tuple[str, ...]) -> str:
    listed = ", ".join(repr(o) for o in options)
    if not isinstance(value, str):
        _fail(where, f"one of {listed}", value, TypeError)
    if value not in options:
        close = suggest(value, options)
        hint = f" (did you mean {close!r}?)" if close else ""
        raise ValueError(f"{where}: expected one of {listed}, got {value!r}{hint}")
    return value


class _Validated:
    """Equality and hashing by value for frozen dataclasses that hold numpy arrays."""

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _key(self) -> tuple:
        out = []
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                out.append((v.shape, str(v.dtype), v.tobytes()))
            else:
                out.append(v)
        return tuple(out)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self._key() == other._key()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._key()))


# --------------------------------------------------------------------------------------------
# camera and lights
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Camera(_Validated):
    """A pinhole camera looking from ``eye`` at ``target`` (OpenGL conventions).

    Attributes
    ----------
    eye, target : (3,) float64
        World positions of the eye and of the point it looks at (distinct).
    up : (3,) float64
        Approximate up direction; must not be parallel to ``target - eye``.
    fov_y_deg : float
        Vertical field of view in degrees, in (0, 180).
    near, far : float
        Clip distances, ``0 < near < far``.
    width, height : int
        Image size in pixels (>= 1).
    """

    eye: Any
    target: Any
    up: Any = (0.0, 1.0, 0.0)
    fov_y_deg: float = 60.0
    near: float = 0.1
    far: float = 100.0
    width: int = 256
    height: int = 256

    def __post_init__(self) -> None:
        self._set("eye", _vec3("Camera.eye", self.eye))
        self._set("target", _vec3("Camera.target", self.target))
        self._set("up", _vec3("Camera.up", self.up, nonzero=True))
        self._set("fov_y_deg", _number("Camera.fov_y_deg", self.fov_y_deg, lo=0, hi=180,
                                       lo_open=True, hi_open=True))
        self._set("near", _number("Camera.near", self.near, lo=0, lo_open=True))
        self._set("far", _number("Camera.far", self.far, lo=self.near, lo_open=True))
        self._set("width", _integer("Camera.width", self.width, lo=1))
        self._set("height", _integer("Camera.height", self.height, lo=1))
        forward = self.target - self.eye
        length = float(np.linalg.norm(forward))
        if length == 0.0:
            raise ValueError(f"Camera.target: expected a point different from Camera.eye, "
                             f"got {_show(self.target)} for both")
        sin = np.linalg.norm(np.cross(forward / length, self.up / np.linalg.norm(self.up)))
        if sin < _PARALLEL_TOL:
            raise ValueError(f"Camera.up: expected a direction not parallel to target - eye "
                             f"{_show(forward)}, got {_show(self.up)}")

    @property
    def aspect(self) -> float:
        """Width over height."""
        return self.width / self.height


def _light_common(cls: str, obj: Any) -> None:
    obj._set("color", _vec3(f"{cls}.color", obj.color, nonnegative=True))
    obj._set("intensity", _number(f"{cls}.intensity", obj.intensity, lo=0))


@dataclass(frozen=True, eq=False)
class DirectionalLight(_Validated):
    """Light from infinitely far away travelling along ``direction`` (``l = -direction``).

    Attributes
    ----------
    direction : (3,) float64
        The direction the light travels in (not normalised here; nonzero).
    color : (3,) float64, linear RGB >= 0
    intensity : float >= 0
    """

    direction: Any
    color: Any = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    kind: ClassVar[str] = "directional"

    def __post_init__(self) -> None:
        self._set("direction", _vec3("DirectionalLight.direction", self.direction, nonzero=True))
        _light_common("DirectionalLight", self)


@dataclass(frozen=True, eq=False)
class PointLight(_Validated):
    """A light at ``position`` shining equally in all directions, no distance fall-off.

    Attributes
    ----------
    position : (3,) float64
    color : (3,) float64, linear RGB >= 0
    intensity : float >= 0
    """

    position: Any
    color: Any = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    kind: ClassVar[str] = "point"

    def __post_init__(self) -> None:
        self._set("position", _vec3("PointLight.position", self.position))
        _light_common("PointLight", self)


@dataclass(frozen=True, eq=False)
class SpotLight(_Validated):
    """A point light restricted to a cone around ``direction``.

    Full intensity within ``inner_deg`` of the axis, none beyond ``outer_deg``, a smoothstep
    between (``solutions.diffuse.spot_light_factor``).

    Attributes
    ----------
    position, direction : (3,) float64
        Apex and axis of the cone (axis nonzero).
    inner_deg, outer_deg : float
        Cone half-angles in degrees, ``0 <= inner_deg <= outer_deg <= 180``.
    color : (3,) float64, linear RGB >= 0
    intensity : float >= 0
    """

    position: Any
    direction: Any
    inner_deg: float = 20.0
    outer_deg: float = 30.0
    color: Any = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    kind: ClassVar[str] = "spot"

    def __post_init__(self) -> None:
        self._set("position", _vec3("SpotLight.position", self.position))
        self._set("direction", _vec3("SpotLight.direction", self.direction, nonzero=True))
        self._set("inner_deg", _number("SpotLight.inner_deg", self.inner_deg, lo=0, hi=180))
        self._set("outer_deg", _number("SpotLight.outer_deg", self.outer_deg,
                                       lo=self.inner_deg, hi=180))
        _light_common("SpotLight", self)


Light = Union[DirectionalLight, PointLight, SpotLight]
_LIGHT_TYPES = (DirectionalLight, PointLight, SpotLight)


# --------------------------------------------------------------------------------------------
# materials and objects
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Material(_Validated):
    """How a surface reflects light (course-api 7.3-7.5).

    Attributes
    ----------
    albedo : (3,) float64
        Diffuse colour, linear RGB in [0, 1].
    ambient : float >= 0
        Ambient factor: ``ambient * albedo`` is added once (with the first light).
    ks : float >= 0
        Specular weight (ignored by "lambert" and "cel").
    shininess : float >= 0
        Specular exponent.
    model : str
        "lambert" (diffuse only), "phong" (reflection vector), "blinn" (half vector) or "cel".
    n_tones : int >= 1
        Number of tones of the "cel" model.
    outline_width : float in [0, 1]
        The "cel" line is where ``|n . v| < outline_width``.
    line_color : (3,) float64
        Colour of the "cel" line, linear RGB >= 0.
    """

    albedo: Any = (0.8, 0.8, 0.8)
    ambient: float = 0.0
    ks: float = 1.0
    shininess: float = 32.0
    model: str = "blinn"
    n_tones: int = 3
    outline_width: float = 0.2
    line_color: Any = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        albedo = _vec3("Material.albedo", self.albedo, nonnegative=True)
        if np.any(albedo > 1):
            _fail("Material.albedo", "3 numbers in [0, 1] (linear RGB)", albedo)
        self._set("albedo", albedo)
        self._set("ambient", _number("Material.ambient", self.ambient, lo=0))
        self._set("ks", _number("Material.ks", self.ks, lo=0))
        self._set("shininess", _number("Material.shininess", self.shininess, lo=0))
        self._set("model", _choice("Material.model", self.model, MODELS))
        self._set("n_tones", _integer("Material.n_tones", self.n_tones, lo=1))
        self._set("outline_width", _number("Material.outline_width", self.outline_width,
                                           lo=0, hi=1))
        self._set("line_color", _vec3("Material.line_color", self.line_color, nonnegative=True))

    @property
    def needs_view_vectors(self) -> bool:
        """True when shading uses ``v`` (specular models and the cel outline)."""
        return self.model in _VIEW_MODELS

    @property
    def needs_specular(self) -> bool:
        """True when the material has a specular term that can be nonzero."""
        return self.model in _SPECULAR_MODELS and self.ks > 0


def _area_weighted_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per-vertex normals: the sum of the incident faces' unnormalised cross products, normalised.

    Zero for a vertex in no face (or whose faces cancel).
    """
    p0, p1, p2 = (vertices[faces[:, k]] for k in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    acc = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(acc, faces[:, k], cross)
    length = np.linalg.norm(acc, axis=-1, keepdims=True)
    return np.divide(acc, length, out=np.zeros_like(acc), where=length > 0)


def _transform_parts(where: str, transform: Any) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(transform, dtype=np.float64) if transform is not None else np.eye(4)
    if t.shape != (4, 4) or not np.all(np.isfinite(t)):
        _fail(where, "a (4, 4) finite affine matrix", transform)
    if not np.array_equal(t[3], [0.0, 0.0, 0.0, 1.0]):
        _fail(where, "an affine matrix with last row (0, 0, 0, 1)", t)
    linear = t[:3, :3]
    if abs(np.linalg.det(linear)) < 1e-12:
        _fail(where, "an invertible matrix", t)
    return linear, t[:3, 3]


@dataclass(frozen=True, eq=False)
class Object(_Validated):
    """A triangle mesh with a material.

    Attributes
    ----------
    vertices : (V, 3) float64
        World coordinates.
    faces : (F, 3) int64
        Vertex indices, counter-clockwise seen from the front; every index in ``[0, V)``.
    normals : (V, 3) float64 or None
        Per-vertex unit normals (smooth shading), or None for flat shading with face normals.
    material : Material
    name : str
    """

    vertices: Any
    faces: Any
    normals: Any = None
    material: Material = field(default_factory=Material)
    name: str = ""

    def __post_init__(self) -> None:
        v = _array("Object.vertices", self.vertices, cols=3, kind="float")
        f = _array("Object.faces", self.faces, cols=3, kind="int")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            bad = f[(f < 0) | (f >= len(v))][0]
            raise ValueError(f"Object.faces: expected vertex indices in [0, {len(v)}), got {bad}")
        self._set("vertices", v)
        self._set("faces", f)
        if self.normals is not None:
            n = _array("Object.normals", self.normals, cols=3, kind="float")
            if n.shape != v.shape:
                raise ValueError(f"Object.normals: expected shape {v.shape} (one per vertex), "
                                 f"got {n.shape}")
            self._set("normals", n)
        if not isinstance(self.material, Material):
            _fail("Object.material", "a Material", self.material, TypeError)
        if not isinstance(self.name, str):
            _fail("Object.name", "a string", self.name, TypeError)

    @property
    def smooth(self) -> bool:
        """True when the object carries per-vertex normals."""
        return self.normals is not None

    @classmethod
    def from_trimesh(cls, mesh: Any, material: Material | None = None, *, smooth: bool = True,
                     transform: Any = None, name: str = "",
                     normals: Any = None) -> "Object":
        """Build an object from a ``trimesh.Trimesh``.

        Parameters
        ----------
        mesh : trimesh.Trimesh
            Any object with ``vertices (V, 3)`` and ``faces (F, 3)``.
        material : Material, optional
        smooth : bool
            True: per-vertex normals (``normals`` if given, else the area-weighted average of
            the incident face normals, as in course-api 7.2); False: flat shading.
        transform : (4, 4) array-like, optional
            Affine model-to-world matrix applied to the vertices; normals are transformed by
            the inverse transpose of its linear part and renormalised.
        name : str
        normals : (V, 3) array-like, optional
            Exact model-space normals (e.g. analytic sphere normals) to use when smooth.
        """
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.faces, dtype=np.int64)
        linear, offset = _transform_parts("Object.from_trimesh: transform", transform)
        n = None
        if smooth:
            n = (np.asarray(normals, dtype=np.float64) if normals is not None
                 else _area_weighted_normals(vertices, faces))
            n = n @ np.linalg.inv(linear)  # row vectors: n' = n A^-1 is (A^-T n) transposed
            length = np.linalg.norm(n, axis=-1, keepdims=True)
            n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        if np.linalg.det(linear) < 0:
            faces = faces[:, ::-1]  # a mirroring transform flips the winding; keep it outward
        world = vertices @ linear.T + offset
        return cls(world, faces, n, material if material is not None else Material(), name)


# --------------------------------------------------------------------------------------------
# transforms and primitive meshes
# --------------------------------------------------------------------------------------------


def compose(*, center: Any = (0.0, 0.0, 0.0), scale: Any = 1.0,
            rotate_deg: Any = (0.0, 0.0, 0.0)) -> np.ndarray:
    """A ``(4, 4)`` model-to-world matrix: scale, then rotate about x, y, z (degrees), then move.

    ``scale`` is one positive number or three; ``rotate_deg`` three angles applied in the order
    x, y, z (right-handed, counter-clockwise looking down the axis).
    """
    c = _vec3("transform center", center)
    s = np.asarray(scale, dtype=np.float64)
    s = np.full(3, float(s)) if s.ndim == 0 else s
    if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        _fail("transform scale", "a number > 0 or 3 numbers > 0", scale)
    rx, ry, rz = np.radians(_vec3("transform rotate_deg", rotate_deg))

    def rot(axis: int, a: float) -> np.ndarray:
        i, j = ((1, 2), (2, 0), (0, 1))[axis]  # the other two axes in cyclic order
        m = np.eye(3)
        m[i, i] = m[j, j] = math.cos(a)
        m[j, i] = math.sin(a)
        m[i, j] = -math.sin(a)
        return m

    out = np.eye(4)
    out[:3, :3] = rot(2, rz) @ rot(1, ry) @ rot(0, rx) @ np.diag(s)
    out[:3, 3] = c
    return out


def _trimesh_creation():
    import trimesh.creation  # lazy: the core imports without trimesh

    return trimesh.creation


def icosphere(subdivisions: int = 3, radius: float = 1.0, *, material: Material | None = None,
              transform: Any = None, smooth: bool = True, name: str = "") -> Object:
    """A geodesic sphere (trimesh ``icosphere``), centred at the origin before ``transform``.

    Smooth normals are the exact sphere normals ``vertex / radius``. ``subdivisions`` in 0..7
    (20 * 4**subdivisions faces).
    """
    sub = _integer("icosphere subdivisions", subdivisions, lo=0)
    if sub > 7:
        _fail("icosphere subdivisions", "an integer in 0..7", subdivisions)
    r = _number("icosphere radius", radius, lo=0, lo_open=True)
    mesh = _trimesh_creation().icosphere(subdivisions=sub, radius=r)
    normals = np.asarray(mesh.vertices, dtype=np.float64) / r
    return Object.from_trimesh(mesh, material, smooth=smooth, transform=transform, name=name,
                               normals=normals)


def uv_sphere(radius: float = 1.0, count: Any = (32, 32), *, material: Material | None = None,
              transform: Any = None, smooth: bool = True, name: str = "") -> Object:
    """A latitude/longitude sphere (trimesh ``uv_sphere``) with exact normals; ``count`` is
    (latitude, longitude) segment counts, each >= 3."""
    r = _number("uv_sphere radius", radius, lo=0, lo_open=True)
    c = np.asarray(count)
    if c.shape != (2,) or not np.issubdtype(c.dtype, np.integer) or np.any(c < 3):
        _fail("uv_sphere count", "2 integers >= 3", count)
    mesh = _trimesh_creation().uv_sphere(radius=r, count=[int(c[0]), int(c[1])])
    v = np.asarray(mesh.vertices, dtype=np.float64)
    normals = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return Object.from_trimesh(mesh, material, smooth=smooth, transform=transform, name=name,
                               normals=normals)


def torus(major_radius: float = 1.0, minor_radius: float = 0.35, major_sections: int = 48,
          minor_sections: int = 24, *, material: Material | None = None, transform: Any = None,
          smooth: bool = True, name: str = "") -> Object:
    """A torus around the z axis (trimesh ``torus``); ``minor_radius < major_radius``."""
    big = _number("torus major_radius", major_radius, lo=0, lo_open=True)
    small = _number("torus minor_radius", minor_radius, lo=0, hi=big, lo_open=True, hi_open=True)
    ms = _integer("torus major_sections", major_sections, lo=3)
    ns = _integer("torus minor_sections", minor_sections, lo=3)
    mesh = _trimesh_creation().torus(major_radius=big, minor_radius=small, major_sections=ms,
                                     minor_sections=ns)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    ring = v.copy()
    ring[:, 2] = 0.0  # nearest point of the core circle: radial direction scaled to big
    ring *= big / np.linalg.norm(ring, axis=-1, keepdims=True)
    normals = (v - ring) / small
    return Object.from_trimesh(mesh, material, smooth=smooth, transform=transform, name=name,
                               normals=normals)


def box(extents: Any = (1.0, 1.0, 1.0), *, material: Material | None = None,
        transform: Any = None, smooth: bool = False, name: str = "") -> Object:
    """An axis-aligned box centred at the origin (trimesh ``box``); flat-shaded by default."""
    e = _vec3("box extents", extents)
    if np.any(e <= 0):
        _fail("box extents", "3 numbers > 0", extents)
    mesh = _trimesh_creation().box(extents=e)
    return Object.from_trimesh(mesh, material, smooth=smooth, transform=transform, name=name)


def quad(size: Any = (2.0, 2.0), *, material: Material | None = None, transform: Any = None,
         smooth: bool = False, name: str = "") -> Object:
    """The chapter's quad of two triangles in the z = 0 plane, facing +z.

    Corners ``P0 = (-w/2, -h/2)``, ``P1 = (w/2, -h/2)``, ``P2 = (w/2, h/2)``, ``P3 = (-w/2, h/2)``;
    triangles ``(P0, P1, P2)`` and ``(P0, P2, P3)``, both counter-clockwise seen from +z, so both
    normals are ``(0, 0, 1)``.
    """
    s = np.asarray(size, dtype=np.float64)
    s = np.full(2, float(s)) if s.ndim == 0 else s
    if s.shape != (2,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        _fail("quad size", "a number > 0 or 2 numbers > 0", size)
    w, h = s / 2
    vertices = np.array([[-w, -h, 0.0], [w, -h, 0.0], [w, h, 0.0], [-w, h, 0.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    mesh = _Mesh(vertices, faces)
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    return Object.from_trimesh(mesh, material, smooth=smooth, transform=transform, name=name,
                               normals=normals)


@dataclass(frozen=True)
class _Mesh:
    """The two attributes :meth:`Object.from_trimesh` reads, for meshes built here."""

    vertices: np.ndarray
    faces: np.ndarray


#: Mesh builders by the name a scene file uses (keyword arguments = the file's keys).
PRIMITIVES = {
    "icosphere": icosphere,
    "uv_sphere": uv_sphere,
    "torus": torus,
    "box": box,
    "quad": quad,
}


# --------------------------------------------------------------------------------------------
# the scene
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Scene(_Validated):
    """Everything the renderer needs: a camera, objects, lights and a background colour.

    Attributes
    ----------
    camera : Camera
    objects : tuple of Object
    lights : tuple of DirectionalLight | PointLight | SpotLight
        A scene with a "cel" material must have exactly one light (cel shading uses one).
    background : (3,) float64
        Linear RGB >= 0 of pixels no object covers.
    """

    camera: Camera
    objects: Any = ()
    lights: Any = ()
    background: Any = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not isinstance(self.camera, Camera):
            _fail("Scene.camera", "a Camera", self.camera, TypeError)
        objects = self._tuple("objects", self.objects, (Object,), "Object")
        lights = self._tuple("lights", self.lights, _LIGHT_TYPES,
                             "DirectionalLight, PointLight or SpotLight")
        self._set("objects", objects)
        self._set("lights", lights)
        self._set("background", _vec3("Scene.background", self.background, nonnegative=True))
        cel = [o.name or f"#{i}" for i, o in enumerate(objects) if o.material.model == "cel"]
        if cel and len(lights) != 1:
            raise ValueError(f"Scene.lights: expected exactly 1 light for the cel material of "
                             f"object {cel[0]}, got {len(lights)}")

    @staticmethod
    def _tuple(name: str, value: Any, types: tuple, expected: str) -> tuple:
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            _fail(f"Scene.{name}", f"a sequence of {expected}", value, TypeError)
        items = tuple(value)
        for i, item in enumerate(items):
            if not isinstance(item, types):
                _fail(f"Scene.{name}[{i}]", f"a {expected}", item, TypeError)
        return items

    @property
    def models(self) -> frozenset[str]:
        """The shading models the scene's materials use."""
        return frozenset(o.material.model for o in self.objects)

    @property
    def needs_view_vectors(self) -> bool:
        """True when some material uses the view vector (so a lambert-only scene skips ``v``)."""
        return any(o.material.needs_view_vectors for o in self.objects)

    @property
    def needs_specular(self) -> bool:
        """True when some material has a specular term (phong/blinn with ks > 0)."""
        return any(o.material.needs_specular for o in self.objects)

    def with_camera(self, **changes: Any) -> "Scene":
        """A copy with some camera fields replaced (e.g. ``width=64, height=64``)."""
        c = self.camera
        kw = {f.name: getattr(c, f.name) for f in fields(c)}
        kw.update(changes)
        return Scene(Camera(**kw), self.objects, self.lights, self.background)
