"""lightlab's grader, renderer glue and command line.

The core (scene model, rendering glue, comparison, rubric) is pure functions on arrays; files,
processes, notebooks and the command line sit at the edges and import the core, never the other
way round. Student code only ever runs inside :mod:`autograder.sandbox` workers.
"""

from pathlib import Path

#: The repository root when running from a checkout (``pip install -e .``).
ROOT = Path(__file__).resolve().parent.parent
SOLUTIONS_DIR = ROOT / "solutions"
CHAPTERS_DIR = ROOT / "chapters"
EXAMPLES_DIR = ROOT / "examples"

#: The six exercise modules, in the chapter's order (section number, module name).
SECTIONS = (
    ("7.1", "color"),
    ("7.2", "normals"),
    ("7.3", "diffuse"),
    ("7.4", "specular"),
    ("7.5", "cel"),
    ("7.6", "pipeline"),
)
MODULES = tuple(name for _, name in SECTIONS)
