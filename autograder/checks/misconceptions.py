"""The catalogue of misconceptions: well-known mistakes of the six sections, each named, with
a one-sentence explanation a student understands and a hint that points at the concept.

Each entry is a wrong version of the reference (:mod:`autograder.checks.wrong`: the function
with one ``flag`` set). It stays inside the grader: nothing here is shipped to students.
"""

from __future__ import annotations

from dataclasses import dataclass

from autograder.checks.wrong import VARIANTS


@dataclass(frozen=True)
class Misconception:
    """One named mistake in one function."""

    section: str
    function: str
    #: the wrong version's flag in :data:`autograder.checks.wrong.VARIANTS`
    flag: str
    title: str
    explanation: str
    hint: str

    @property
    def id(self) -> str:
        return f"{self.section}.{self.function}.{self.flag}"

    def record(self) -> dict:
        """The ``misconception`` object of results.json."""
        return {"id": self.id, "title": self.title, "explanation": self.explanation,
                "hint": self.hint}


_ROWS = [
    # ---- 7.1 colour ----
    ("color", "scale_rgb", "bankers",
     "round half to even instead of half up",
     "Your scale_rgb rounds 0.5 and 2.5 down to 0 and 2 (NumPy's round goes to the even "
     "neighbour), but the chapter rounds halves up.",
     "Rounding half up is floor(x + 0.5)."),
    ("color", "scale_rgb", "truncate",
     "truncation instead of rounding",
     "Your scale_rgb drops the fraction (2.7 becomes 2) where it should round to the nearest "
     "code.",
     "Converting a float to an integer type truncates; round before converting."),
    ("color", "scale_rgb", "no_clip",
     "no clipping to 0..255",
     "Your scale_rgb lets codes go above 255, which no 8-bit channel can hold.",
     "An srgb8 channel saturates at 255: clip after scaling."),
    ("color", "srgb_to_linear", "gamma22",
     "x ** 2.2 instead of the sRGB curve",
     "Your srgb_to_linear uses a pure power 2.2, which is wrong near black where the sRGB "
     "curve is a straight line.",
     "The sRGB decoding curve has a linear segment below a knee and an offset power above."),
    ("color", "srgb_to_linear", "wrong_knee",
     "the encoding knee used for decoding",
     "Your srgb_to_linear switches segments at 0.0031308, the knee of the other direction.",
     "Decoding takes sRGB values, whose knee is 0.04045; 0.0031308 is the same point in "
     "linear light."),
    ("color", "linear_to_srgb", "gamma22",
     "x ** (1/2.2) instead of the sRGB curve",
     "Your linear_to_srgb uses a pure power 1/2.2, which is wrong near black where the sRGB "
     "curve is a straight line.",
     "The sRGB encoding curve has a linear segment below a knee and an offset power above."),
    ("color", "linear_to_srgb", "wrong_knee",
     "the decoding knee used for encoding",
     "Your linear_to_srgb switches segments at 0.04045, the knee of the other direction.",
     "Encoding takes linear values, whose knee is 0.0031308."),
    ("color", "linear_to_srgb", "no_clip",
     "no clipping before encoding",
     "Your linear_to_srgb does not clip its input to [0, 1], so values above 1 or below 0 "
     "come out of range or as NaN.",
     "Linear light may exceed 1; the encoding is defined on [0, 1] only."),
    ("color", "encode_srgb8", "truncate",
     "truncation instead of rounding",
     "Your encode_srgb8 drops the fraction of 255 * x instead of rounding it, so most codes "
     "are one too low.",
     "Rounding to the nearest code is floor(255 * x + 0.5)."),
    ("color", "encode_srgb8", "no_curve",
     "linear light written out without the sRGB curve",
     "Your encode_srgb8 turns linear values straight into codes, skipping the sRGB encoding, "
     "so mid tones come out far too dark.",
     "Images are stored sRGB-encoded: apply the transfer curve before quantising."),
    ("color", "encode_srgb8", "gamma22",
     "x ** (1/2.2) instead of the sRGB curve",
     "Your encode_srgb8 encodes with a pure power 1/2.2, so the darkest codes differ from "
     "sRGB's.",
     "The sRGB encoding curve has a linear segment below a knee and an offset power above."),
    ("color", "decode_srgb8", "no_curve",
     "codes divided by 255 without decoding",
     "Your decode_srgb8 returns code / 255, which is still sRGB-encoded, not linear light.",
     "Lighting needs linear light: undo the sRGB curve after scaling to [0, 1]."),
    ("color", "decode_srgb8", "gamma22",
     "x ** 2.2 instead of the sRGB curve",
     "Your decode_srgb8 decodes with a pure power 2.2, so the darkest codes differ from "
     "sRGB's.",
     "The sRGB decoding curve has a linear segment below a knee and an offset power above."),
    ("color", "luminance", "rec601",
     "Rec. 601 (NTSC) weights instead of sRGB's",
     "Your luminance uses 0.299, 0.587, 0.114, the weights of old television signals, not "
     "those of sRGB primaries.",
     "Relative luminance of sRGB uses the Rec. 709 weights 0.2126, 0.7152, 0.0722."),
    ("color", "luminance", "mean",
     "the mean of the channels instead of weights",
     "Your luminance averages R, G and B, but the eye finds green far brighter than blue.",
     "Luminance weights each primary by how bright it looks."),
    ("color", "brighten", "per_channel_clip",
     "each channel clipped on its own (the tint changes)",
     "Your brighten clips each channel at 1 separately, so a saturated colour changes hue.",
     "To keep the tint, scale all three channels by one factor so the largest reaches 1."),
    ("color", "brighten", "srgb_space",
     "brightening in sRGB space",
     "Your brighten scales the encoded values, not linear light, so the colour comes out "
     "too dark and its balance shifts.",
     "Light adds and scales in linear light: decode, scale, then encode."),
    # ---- 7.2 normals ----
    ("normals", "triangle_normal", "flipped",
     "flipped cross product",
     "Your triangle_normal points into the back of the triangle: the cross product's operands "
     "are swapped.",
     "Counter-clockwise corners seen from the front give cross(p1 - p0, p2 - p0) pointing at "
     "you (right-hand rule)."),
    ("normals", "triangle_normal", "unnormalised",
     "the cross product not normalised",
     "Your triangle_normal returns the cross product itself, whose length is twice the area, "
     "not 1.",
     "A normal for shading is a unit vector: divide by its length."),
    ("normals", "triangle_normal", "cancellation",
     "a cancellation-prone formula",
     "Your triangle_normal sums cross products of the corners themselves, which loses all "
     "accuracy far from the origin.",
     "Subtract corners first (edges are small) and take the cross product of the edges."),
    ("normals", "triangle_normal", "no_guard",
     "division by zero on degenerate triangles",
     "Your triangle_normal divides by a zero length for degenerate triangles and returns NaN.",
     "A zero-area triangle has the zero normal: guard the division."),
    ("normals", "face_normals", "flipped",
     "flipped face normals",
     "Your face_normals point inward: the cross product's operands are swapped.",
     "The right-hand rule: counter-clockwise corners give an outward normal."),
    ("normals", "face_normals", "unnormalised",
     "face normals not normalised",
     "Your face_normals return cross products whose lengths are twice the areas, not 1.",
     "Face normals are unit vectors."),
    ("normals", "vertex_normals", "flipped",
     "flipped smooth normals",
     "Your vertex_normals point inward: the faces' cross products are taken in the wrong "
     "order.",
     "The right-hand rule: counter-clockwise corners give an outward normal."),
    ("normals", "vertex_normals", "unweighted",
     "unweighted smooth normals",
     "Your vertex_normals average unit face normals, so a tiny face counts as much as a "
     "large one.",
     "Area weighting: sum the unnormalised cross products (their length is the area)."),
    ("normals", "vertex_normals", "not_renormalised",
     "smooth normals not renormalised",
     "Your vertex_normals return the sum of the face normals without normalising it.",
     "An average of unit vectors is shorter than 1: normalise the sum."),
    ("normals", "orient_outward", "centroid",
     "winding fixed by a centroid test",
     "Your orient_outward flips faces whose normal points towards the mesh's centroid, which "
     "is wrong on non-convex shapes such as a torus or a U.",
     "Make windings consistent across shared edges, then decide the outside once, from the "
     "signed volume."),
    ("normals", "orient_outward", "inward",
     "consistent but inward",
     "Your orient_outward makes the windings agree, but all normals point inward.",
     "A closed mesh wound outward has a positive signed volume."),
    # ---- 7.3 diffuse ----
    ("diffuse", "normalize", "no_guard",
     "division by zero for the zero vector",
     "Your normalize divides by a zero length and returns NaN for the zero vector.",
     "A zero vector has no direction: return zero there, without a warning."),
    ("diffuse", "normalize", "squared_length",
     "divided by the squared length",
     "Your normalize divides by the dot product of v with itself, which is the squared "
     "length, not the length.",
     "The length is the square root of v . v."),
    ("diffuse", "directional_light_vector", "not_negated",
     "directional light not negated",
     "Your directional_light_vector points the way the light travels, away from the light, "
     "instead of towards it.",
     "l points from the surface towards the light: the opposite of the light's direction."),
    ("diffuse", "directional_light_vector", "unnormalised",
     "light direction not normalised",
     "Your directional_light_vector is not a unit vector.",
     "Shading formulas assume unit vectors: normalise l."),
    ("diffuse", "point_light_vector", "reversed",
     "light vector from the light to the surface",
     "Your point_light_vector points from the light to the surface point; l must point from "
     "the surface towards the light.",
     "All shading vectors point away from the surface point."),
    ("diffuse", "point_light_vector", "unnormalised",
     "light vector not normalised",
     "Your point_light_vector returns light_position - point without normalising it.",
     "Lambert's cosine is a dot product of unit vectors."),
    ("diffuse", "lambert", "unclamped",
     "unclamped n . l",
     "Your lambert returns negative values where the light is behind the surface.",
     "A surface facing away from the light receives none: clamp n . l at zero."),
    ("diffuse", "lambert", "abs",
     "two-sided lighting (abs of n . l)",
     "Your lambert lights the back of the surface as if it faced the light.",
     "Light from behind the surface gives zero, not the mirror value."),
    ("diffuse", "spot_light_factor", "linear",
     "a linear ramp instead of the smoothstep",
     "Your spot_light_factor falls off linearly between the cones; the contract asks for a "
     "smoothstep.",
     "smoothstep(t) = t * t * (3 - 2 t) makes the cone's edge soft at both ends."),
    ("diffuse", "spot_light_factor", "l_not_negated",
     "the angle measured from l instead of -l",
     "Your spot_light_factor compares the spot's direction with l, which points back to the "
     "light, so the cone lights the wrong side.",
     "The spot shines along its direction; the light reaching a point travels along -l."),
    ("diffuse", "spot_light_factor", "radians",
     "cone angles taken as radians",
     "Your spot_light_factor passes the cone angles, given in degrees, to cos directly.",
     "math.cos expects radians: convert degrees first."),
    ("diffuse", "spot_light_factor", "axis_unnormalised",
     "spot direction not normalised",
     "Your spot_light_factor takes the dot product with a spot direction that is not a unit "
     "vector, so it is not the cosine of the angle.",
     "A dot product is a cosine only between unit vectors."),
    # ---- 7.4 specular ----
    ("specular", "reflect", "into_surface",
     "reflection sign wrong (into the surface)",
     "Your reflect returns l - 2 (n . l) n, the mirror direction pointing into the surface.",
     "The reflected vector points away from the surface, like l: 2 (n . l) n - l."),
    ("specular", "reflect", "no_factor2",
     "reflection factor wrong (missing 2)",
     "Your reflect returns (n . l) n - l, which is not a mirror image and not of unit length.",
     "Mirroring about n moves l twice its distance from the n axis: 2 (n . l) n - l."),
    ("specular", "half_vector", "unnormalised",
     "unnormalised half vector",
     "Your half_vector returns l + v without normalising it.",
     "The half vector is the unit vector halfway between l and v."),
    ("specular", "half_vector", "difference",
     "l - v instead of l + v",
     "Your half_vector uses the difference of l and v, which is not halfway between them.",
     "Halfway between two unit vectors is along their sum."),
    ("specular", "half_vector", "no_guard",
     "division by zero where l = -v",
     "Your half_vector divides by a zero length where l and v are opposite and returns NaN.",
     "Where l + v is zero there is no half vector: return zero, without a warning."),
    ("specular", "phong", "no_nl_test",
     "specular where n . l <= 0",
     "Your highlight appears on the unlit side: specular must be zero where n . l <= 0.",
     "A surface the light cannot reach cannot reflect it."),
    ("specular", "phong", "nl_strict",
     "specular at n . l = 0 (< instead of <=)",
     "Your phong still shines where the light grazes the surface exactly (n . l = 0).",
     "At n . l = 0 no light reaches the surface: the test is n . l <= 0."),
    ("specular", "phong", "reflect_sign",
     "reflection vector into the surface",
     "Your phong compares v with a reflection that points into the surface, so the highlight "
     "is missing where it belongs.",
     "The mirror direction of l points away from the surface: 2 (n . l) n - l."),
    ("specular", "phong", "no_clamp",
     "no clamp before the power",
     "Your phong raises a negative cosine to the power, which gives NaN or sign flips.",
     "Clamp the cosine at zero before raising it to the shininess."),
    ("specular", "blinn_phong", "no_nl_test",
     "specular where n . l <= 0",
     "Your highlight appears on the unlit side: specular must be zero where n . l <= 0.",
     "A surface the light cannot reach cannot reflect it."),
    ("specular", "blinn_phong", "nl_strict",
     "specular at n . l = 0 (< instead of <=)",
     "Your blinn_phong still shines where the light grazes the surface exactly (n . l = 0).",
     "At n . l = 0 no light reaches the surface: the test is n . l <= 0."),
    ("specular", "blinn_phong", "no_clamp",
     "no clamp before the power",
     "Your blinn_phong raises a negative cosine to the power, which gives NaN or sign flips.",
     "Clamp the cosine at zero before raising it to the shininess."),
    ("specular", "blinn_phong", "v_dot_h",
     "v . h instead of n . h",
     "Your blinn_phong measures the half vector against the view direction; Blinn-Phong "
     "compares it with the normal.",
     "The highlight is brightest where the normal lines up with the half vector."),
    ("specular", "blinn_phong", "unnormalised_half",
     "unnormalised half vector",
     "Your blinn_phong uses l + v without normalising it, so n . h is not a cosine.",
     "A dot product is a cosine only between unit vectors."),
    ("specular", "highlight_angle", "radians",
     "the angle in radians",
     "Your highlight_angle returns radians; the contract asks for degrees.",
     "np.degrees converts the arccos's radians."),
    ("specular", "highlight_angle", "inverse_power",
     "threshold ** s instead of threshold ** (1 / s)",
     "Your highlight_angle solves the wrong equation: cos(a) ** s = t gives cos(a) = "
     "t ** (1 / s).",
     "Undo a power s with the power 1 / s."),
    ("specular", "shade", "specular_tinted",
     "specular tinted by the albedo",
     "Your shade multiplies the highlight by the surface colour; a highlight has the light's "
     "colour.",
     "Specular reflection happens at the surface, before the light enters the material."),
    ("specular", "shade", "srgb_output",
     "lighting result encoded to sRGB",
     "Your shade returns sRGB-encoded values; shading stays in linear light until the output "
     "stage.",
     "Encode once, at the very end of the pipeline."),
    ("specular", "shade", "ambient_lit",
     "ambient multiplied by the light colour",
     "Your shade scales the ambient term by the light's colour; ambient light does not come "
     "from that light.",
     "ambient * albedo + light_color * (diffuse + specular)."),
    ("specular", "shade", "models_swapped",
     "Phong and Blinn-Phong swapped",
     "Your shade uses Blinn-Phong for model='phong' and Phong for model='blinn'.",
     "Phong compares v with the reflection of l; Blinn-Phong compares n with the half "
     "vector."),
    # ---- 7.5 cel ----
    ("cel", "outline_mask", "no_abs",
     "outline without abs",
     "Your outline_mask marks every pixel facing away from the eye, not just the silhouette.",
     "The silhouette is where n . v is near zero on either side: compare abs(n . v)."),
    ("cel", "outline_mask", "inclusive",
     "<= width instead of < width",
     "Your outline_mask also marks pixels where abs(n . v) equals the width exactly.",
     "The line is where abs(n . v) < width, strictly."),
    ("cel", "tone_index", "round",
     "tones from round instead of floor",
     "Your tone_index rounds intensity * n_tones, so every band starts half a band early.",
     "Band k covers [k / n, (k + 1) / n): floor, not round."),
    ("cel", "tone_index", "no_cap",
     "tone index not capped",
     "Your tone_index gives n_tones for full intensity, one past the last tone.",
     "Intensity 1 belongs to the brightest band, n_tones - 1."),
    ("cel", "tone_index", "no_clip",
     "intensity not clipped below zero",
     "Your tone_index gives negative tones for negative intensities.",
     "Clip the intensity to [0, 1] first."),
    ("cel", "cel_shade", "off_by_one",
     "tone levels off by one",
     "Your cel_shade uses tone / n_tones, so the darkest band is black.",
     "The tones are (index + 1) / n_tones: the darkest band still shows the albedo."),
    ("cel", "cel_shade", "line_inverted",
     "outline test inverted",
     "Your cel_shade draws the line colour everywhere except on the silhouette.",
     "The line goes where outline_mask is True."),
    ("cel", "cel_shade", "line_times_albedo",
     "line colour tinted by the albedo",
     "Your cel_shade multiplies the line colour by the surface colour.",
     "The outline is drawn in line_color itself, like ink."),
    # ---- 7.6 pipeline ----
    ("pipeline", "look_at", "no_translation",
     "look_at without the translation",
     "Your look_at rotates the world but does not move the eye to the origin.",
     "The view matrix is a rotation after moving the eye to 0: its last column is -R @ eye."),
    ("pipeline", "look_at", "forward_positive",
     "camera looking down +z",
     "Your look_at puts the viewing direction on +z; in OpenGL the camera looks down -z.",
     "The camera's z axis points backwards, from the target to the eye."),
    ("pipeline", "look_at", "transposed",
     "rotation transposed",
     "Your look_at puts the camera's axes in the columns: that is the camera-to-world "
     "rotation.",
     "World-to-camera has the camera's axes as rows (the inverse of a rotation is its "
     "transpose)."),
    ("pipeline", "perspective", "radians",
     "field of view in radians",
     "Your perspective passes the field of view, given in degrees, to tan directly.",
     "Convert degrees to radians before the tangent."),
    ("pipeline", "perspective", "full_angle",
     "tan of the whole field of view",
     "Your perspective uses tan(fov) where the frustum's half-angle is fov / 2.",
     "The image plane spans from -tan(fov / 2) to +tan(fov / 2)."),
    ("pipeline", "perspective", "directx",
     "depth mapped to [0, 1] (DirectX)",
     "Your perspective maps depth to [0, 1] in NDC; OpenGL's clip space uses [-1, 1].",
     "OpenGL: near maps to -1 and far to +1."),
    ("pipeline", "perspective", "aspect_inverted",
     "aspect ratio inverted",
     "Your perspective multiplies x by the aspect ratio instead of dividing, so the image is "
     "stretched.",
     "A wider image shows more horizontally: x is divided by width / height."),
    ("pipeline", "project", "no_yflip",
     "no y flip",
     "Your project puts NDC y = +1 at the bottom row; image rows count downwards.",
     "y_pixel = (1 - y_ndc) / 2 * height."),
    ("pipeline", "project", "corners",
     "pixel corners instead of centres",
     "Your project is off by half a pixel: pixel (i, j) is centred at (j + 0.5, i + 0.5).",
     "NDC -1..1 spans the whole image, 0..width, not the centres of the edge pixels."),
    ("pipeline", "project", "no_divide",
     "no perspective divide",
     "Your project uses clip-space x, y, z without dividing by w.",
     "Perspective comes from dividing by w."),
    ("pipeline", "project", "depth_ndc",
     "depth left in NDC [-1, 1]",
     "Your project returns NDC z; the contract's depth is mapped to [0, 1].",
     "depth = (z_ndc + 1) / 2."),
    ("pipeline", "edge_function", "flipped",
     "edge function sign flipped",
     "Your edge_function returns (p - a) x (b - a), the opposite sign of the contract's.",
     "(b - a) x (p - a) is positive when p is to the left of a -> b (y up)."),
    ("pipeline", "rasterize", "corners",
     "pixel corners instead of centres",
     "Your rasterize tests pixel corners (j, i) instead of centres (j + 0.5, i + 0.5).",
     "A pixel is covered when its centre is inside the triangle."),
    ("pipeline", "rasterize", "inclusive",
     "inclusive edges",
     "Your rasterize counts every centre on an edge as inside, so pixels on shared edges are "
     "drawn twice.",
     "The top-left rule gives a centre on a shared edge to exactly one triangle."),
    ("pipeline", "rasterize", "exclusive",
     "exclusive edges",
     "Your rasterize counts no centre on an edge as inside, so shared edges leave cracks.",
     "The top-left rule gives a centre on a shared edge to exactly one triangle."),
    ("pipeline", "rasterize", "reversed_depth",
     "reversed depth test",
     "Your rasterize keeps the farthest fragment; smaller depth is nearer.",
     "The z-test keeps a fragment when its depth is less than the stored one."),
    ("pipeline", "rasterize", "one_winding",
     "one winding only",
     "Your rasterize draws only counter-clockwise triangles; the contract draws both "
     "windings.",
     "Take the sign of the area into the inside test instead of skipping negative areas."),
    ("pipeline", "clip_near", "w_plane",
     "clipping against w = 0 instead of the near plane",
     "Your clip_near cuts at w = 0 (the eye), so geometry between the eye and the near plane "
     "survives.",
     "The near plane in clip space is z = -w: keep z + w >= 0."),
    ("pipeline", "clip_near", "none",
     "no near clipping",
     "Your clip_near returns the triangles unchanged, including those behind the camera.",
     "Triangles crossing the near plane must be cut, ones behind it dropped."),
    ("pipeline", "perspective_correct", "affine",
     "affine instead of perspective-correct interpolation",
     "Your perspective_correct returns the screen-space weights, which warp textures and "
     "normals on surfaces seen at an angle.",
     "Interpolate b / w and renormalise: screen-space is linear in 1 / w, not in depth."),
    ("pipeline", "perspective_correct", "not_renormalised",
     "weights not renormalised",
     "Your perspective_correct returns b / w without dividing by their sum.",
     "The corrected weights must sum to 1."),
    ("pipeline", "perspective_correct", "times_w",
     "b * w instead of b / w",
     "Your perspective_correct multiplies by w where it should divide.",
     "Screen-space interpolation is linear in 1 / w."),
]

#: function -> its misconceptions, in catalogue order
CATALOGUE: dict[str, tuple[Misconception, ...]] = {}
for _row in _ROWS:
    _m = Misconception(*_row)
    CATALOGUE[_m.function] = CATALOGUE.get(_m.function, ()) + (_m,)
del _row, _m

#: id -> misconception
BY_ID = {m.id: m for ms in CATALOGUE.values() for m in ms}

assert set(CATALOGUE) <= set(VARIANTS), set(CATALOGUE) - set(VARIANTS)


def all_misconceptions() -> tuple[Misconception, ...]:
    return tuple(m for ms in CATALOGUE.values() for m in ms)
