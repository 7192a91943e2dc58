"""Every point weight, tolerance and grading limit of the autograder, with the reason for each.

Nothing else in the grader holds a number that decides a grade. The numbers the checks need
live one room below, in :mod:`autograder.judging`, where the checks take them from: the points
and the seed of the inputs in :mod:`autograder.judging.scoring`, the tolerances (value
tolerances and the render comparison's thresholds) in :mod:`autograder.judging.tolerances`,
the time limits in :mod:`autograder.judging.budgets`; they are re-exported here under the same
names, beside what only the grading uses (output size, allowed imports, Gradescope
visibility). Changing the rubric is editing those modules; ``tests/grading/test_checks.py``
proves that the weights of every section add up to the section's column in ``grades.csv``
(:data:`SECTION_MAX`).

Scoring rules
-------------
* A check is worth :func:`points` and earns ``points * fraction`` with ``fraction`` in [0, 1].
* Unit checks (7.1-7.6) send a few *cases* (inputs generated from :data:`SEED`); a case passes
  when the returned array has the expected shape, dtype kind and values within the tolerances
  below. The check's fraction is the share of its cases that pass, so one failing extreme costs
  only its share; but each function of a check has a *principal* case (an ordinary,
  non-degenerate input), and its other cases (zeros, ``l = -v``, grazing light, background)
  count only when the principal case passes: an answer of zeros, ones or its own input earns
  nothing (``tests/grading/test_points.py``).
* Render-and-compare checks (7.3-7.5 and the 7.6 end-to-end image): both images are encoded to
  sRGB8 with the reference ``encode_srgb8`` and compared per pixel with CIEDE2000. A pixel
  *matches* when its difference is under :data:`DELTA_E_JND`. The check is full when at least
  :data:`RENDER_PASS_FRACTION` of the covered pixels match, zero at or below
  :data:`RENDER_PARTIAL_FLOOR`, and linear in between (partial credit for an image that is
  nearly right, e.g. wrong only along the terminator).
* A missing module, an import error, a missing function, an exception, a time-out or a value of
  the wrong shape scores zero for the cases that need it and nothing else.
"""

from __future__ import annotations

from autograder.judging.tolerances import (  # noqa: F401 - the rubric's tolerances, re-exported
    ATOL32,
    ATOL64,
    BARY_ATOL,
    CHAPTER_ANGLE_ATOL_DEG,
    CLIP_PLANE_ATOL,
    CLIP_VERTEX_ATOL,
    COND_SRGB,
    DELTA_E_JND,
    DEPTH_ATOL,
    DIAGNOSIS_MATCH_FRACTION,
    DIAGNOSIS_TOL,
    EDGE_ATOL,
    FACE_ID_MATCH_FRACTION,
    HEATMAP_MAX_DELTA_E,
    MATRIX_ATOL,
    NORMAL_ANGLE_TOL_RAD,
    PIXEL_ATOL,
    RENDER_PARTIAL_FLOOR,
    RENDER_PASS_FRACTION,
    ROUNDINGS,
    RTOL32,
    RTOL64,
    U32,
    budget,
    cond_power,
    cond_spot,
)
from autograder.judging.budgets import (  # noqa: F401 - the grading limits, re-exported
    CALL_CPU_S,
    CALL_TIMEOUT_S,
    GRADER_CPU_S,
    IMPORT_CPU_S,
    MODULE_TIMEOUT_S,
    RASTER_CALL_CPU_S,
    RASTER_CALL_TIMEOUT_S,
)
from autograder.judging.scoring import (  # noqa: F401 - the points and the seed, re-exported
    POINTS,
    SECTION_MAX,
    SEED,
    points,
)

#: Characters of a student's captured output kept in results.json and the HTML report.
OUTPUT_CHARS = 4000

#: The course setting of what student code may import besides the standard library and the
#: chapter's own modules (top-level package names). The grader, ``lightlab check`` and the
#: students' selfcheck.py all refuse a module importing anything else, up front and in one
#: line (autograder.checks.imports); add a package here only where the sandbox provides it.
ALLOWED_PACKAGES: tuple[str, ...] = ("numpy",)

# --------------------------------------------------------------------------------------------
# Gradescope visibility
# --------------------------------------------------------------------------------------------

#: Public checks (the ones ``lightlab check`` runs) are visible at once; hidden checks show
#: after the due date; the grader's own stdout is for the instructor only.
PUBLIC_VISIBILITY = "visible"
HIDDEN_VISIBILITY = "after_due_date"
RESULTS_VISIBILITY = "visible"
STDOUT_VISIBILITY = "hidden"
