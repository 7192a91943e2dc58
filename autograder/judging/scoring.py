"""What each check is worth, and the seed of the inputs the checks send.

The checks (:mod:`autograder.checks`) take their points and their draw from here; the rubric
(:mod:`autograder.grading.rubric`) re-exports these beside the limits and the visibility, and
describes the scoring rules. ``tests/grading/test_checks.py`` proves that the weights of every
section add up to the section's column in ``grades.csv`` (:data:`SECTION_MAX`).
"""

from __future__ import annotations

#: Seed of every generated input (``np.random.default_rng``): the same class graded twice gets
#: the same inputs and therefore identical grades.
SEED = 20240607

# --------------------------------------------------------------------------------------------
# Points
# --------------------------------------------------------------------------------------------

#: Maximum points per section: the columns of ``grades.csv`` (total 100). The weights follow the
#: effort each section asks for: 7.4 (two specular models, shade) and 7.6 (a whole rasterizer)
#: are the longest exercises.
SECTION_MAX: dict[str, float] = {
    "color": 15.0,
    "normals": 15.0,
    "diffuse": 15.0,
    "specular": 20.0,
    "cel": 15.0,
    "pipeline": 20.0,
}

#: Points of each check, by section. Render checks weigh more than a single unit check because
#: they are what a student's function is for; the unit checks keep the extremes that a render
#: cannot see (negative values clipped away by the encoder, NaN on degenerate input, dtypes).
POINTS: dict[str, dict[str, float]] = {
    "color": {
        "scale_rgb_chapter": 2.0,
        "scale_rgb_rounding": 2.0,
        "srgb_to_linear": 2.0,
        "linear_to_srgb": 2.0,
        "encode_srgb8": 2.0,
        "decode_srgb8": 1.0,
        "luminance": 1.0,
        "brighten": 3.0,
    },
    "normals": {
        "triangle_normal_basic": 2.0,
        "triangle_normal_degenerate": 2.0,
        "triangle_normal_precision": 2.0,
        "face_normals": 2.0,
        "vertex_normals": 3.0,
        "orient_outward_convex": 2.0,
        "orient_outward_nonconvex": 2.0,
    },
    "diffuse": {
        "normalize": 2.0,
        "light_vectors": 2.0,
        "lambert": 2.0,
        "spot_light_factor": 2.0,
        "render_lambert_directional": 2.0,
        "render_lambert_point": 2.0,
        "render_spot": 3.0,
    },
    "specular": {
        "reflect": 2.0,
        "half_vector": 2.0,
        "phong": 2.0,
        "blinn_phong": 2.0,
        "highlight_angle": 2.0,
        "shade": 2.0,
        "render_phong": 2.0,
        "render_blinn": 3.0,
        "render_shade": 3.0,
    },
    "cel": {
        "outline_mask": 2.0,
        "tone_index": 3.0,
        "cel_shade": 3.0,
        "render_cel": 4.0,
        "render_cel_two_tones": 3.0,
    },
    "pipeline": {
        "look_at": 2.0,
        "perspective": 2.0,
        "project": 2.0,
        "edge_function": 1.0,
        "clip_near": 2.0,
        "rasterize_coverage": 2.0,
        "rasterize_depth": 2.0,
        "rasterize_mesh": 2.0,
        "perspective_correct": 2.0,
        "render_pipeline": 3.0,
    },
}


def points(section: str, name: str) -> float:
    """Points of check ``name`` of ``section``; a KeyError names what is missing."""
    try:
        return POINTS[section][name]
    except KeyError:
        raise KeyError(f"rubric.POINTS has no entry for check {section}.{name}") from None
