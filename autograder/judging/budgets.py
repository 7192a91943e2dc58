"""How much time student code may take while it is graded: per call, per import, per module
run, and the grader's own time per submission, each with the reason for its value.

The checks ask for a call budget of their own where a correct answer is slow (the
rasterizer); the engine (:mod:`autograder.grading.engine`) applies the others. The rubric
(:mod:`autograder.grading.rubric`) re-exports these under the same names.
"""

from __future__ import annotations

from autograder.sandbox.limits import wall_stop_s

#: Each call is judged by the CPU time (user + system) its sandbox worker's process tree spent
#: on it, read by the grader: unlike wall-clock time it does not grow when other jobs load the
#: machine, so the same class graded twice gets the same grades. The wall-clock stop
#: (``*_CALL_TIMEOUT_S``) only ends calls that sleep or block; it is the sandbox's
#: ``wall_stop_s`` of the CPU budget (``autograder.sandbox.limits.WALL_PER_CPU``, its one home).

#: CPU seconds one call may use. The reference needs milliseconds on the largest buffer (the
#: 192 x 128 Blinn-Phong render, 24,576 pixels, sent as (N, 3) arrays of its covered pixels);
#: a correct plain-Python loop over those rows needs well under a second, so 5 s is generous
#: without letting an endless loop cost a class minutes.
CALL_CPU_S = 5.0
#: Wall-clock stop of one call (20 s).
CALL_TIMEOUT_S = wall_stop_s(CALL_CPU_S)

#: CPU seconds a module's import may use (its top-level code; NumPy is already imported and
#: not counted). The six modules only define functions and constants: the reference's imports
#: take about a millisecond, a table of 2**16 values built at import well under 0.1 s. An
#: endless loop left at the top level, the commonest hang, is stopped after this instead of a
#: whole call's budget, which on a class of hundreds is minutes of the machine. Its wall-clock
#: stop is ``wall_stop_s`` of it (11 s). Where the fork server is not used, the import also
#: compiles the module's source: milliseconds at this size (the reference's 1 353-line
#: pipeline.py about 10 ms; intake refuses a file over 1 MiB).
IMPORT_CPU_S = 1.0

#: CPU seconds one ``rasterize`` call may use (the 7.6 rasterizer checks and the end-to-end
#: image, each in its own worker with this budget). A rasterizer is the one exercise where a
#: correct but naive implementation is orders of magnitude slower than the reference: a
#: per-triangle loop over ALL pixels (no bounding box), one pixel at a time through a NumPy
#: edge function (the correct variant in tests/test_checks.py), needs about 1.2 s on the
#: largest rasterize input (the 82-triangle sphere and floor at 64 x 48, ~250,000 pixel tests;
#: on the former 322-triangle 96 x 80 mesh: 12.6 s). 30 s of CPU keeps such code more than
#: ten times inside the limit, on a CPU slower than ours too, while an endless loop still
#: costs at most 30 s per call.
RASTER_CALL_CPU_S = 30.0
#: Wall-clock stop of one ``rasterize`` call (120 s; the run's MODULE_TIMEOUT_S still caps it).
#: The checks give their group this stop and the grader scales the CPU limit with it
#: (``Limits.with_call_timeout``), which yields RASTER_CALL_CPU_S.
RASTER_CALL_TIMEOUT_S = wall_stop_s(RASTER_CALL_CPU_S)

#: Wall-clock seconds one module's whole run (one worker group) may take: import plus
#: all its calls.
MODULE_TIMEOUT_S = 60.0

#: CPU seconds the grader itself (its thread, comparing the returned values) may spend on one
#: submission; checks still to be evaluated past it score zero with one line. Each check
#: bounds its own work by what its inputs allow (clip_near: at most two pieces per triangle),
#: so a correct submission needs a few seconds; this caps what any reply can make it cost.
GRADER_CPU_S = 120.0
