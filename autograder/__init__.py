"""lightlab's grader, renderer glue and command line.

The core (scene model, rendering glue, comparison, rubric) is pure functions on arrays; files,
processes, notebooks and the command line sit at the edges and import the core, never the other
way round. Student code only ever runs inside :mod:`autograder.sandbox` workers.
"""

import importlib.util
from importlib import resources
from pathlib import Path

#: The package's data folder in an installed wheel: ``chapters/``, ``examples/``,
#: ``pyproject.toml`` and ``README.md`` of the checkout it was built from (``setup.py`` copies
#: them there; a checkout has no such folder).
DATA_PACKAGE_DIR = "_data"


def _materials() -> tuple[Path, bool]:
    """``(root, from_checkout)``: the folder holding ``chapters/`` and ``examples/``.

    In a checkout (``pip install -e .``, or ``PYTHONPATH`` pointing at it) that is the
    repository root, next to this package; in an installed wheel it is the package's data,
    found with :mod:`importlib.resources` (a wheel installs it as plain files).
    """
    checkout = Path(__file__).resolve().parent.parent
    if (checkout / "pyproject.toml").is_file() and (checkout / "chapters").is_dir():
        return checkout, True
    data = resources.files(__name__).joinpath(DATA_PACKAGE_DIR)
    return Path(str(data)), False


def _solutions_dir(root: Path, from_checkout: bool) -> Path:
    if from_checkout:
        return root / "solutions"
    spec = importlib.util.find_spec("solutions")  # a top-level package: nothing is executed
    if spec is None or not spec.submodule_search_locations:
        return root / "solutions"  # missing: the commands that need it say so
    return Path(list(spec.submodule_search_locations)[0])


#: The folder that holds ``chapters/`` and ``examples/``: the repository root in a checkout,
#: the package's ``_data`` folder when installed from a wheel. :data:`FROM_CHECKOUT` says which.
ROOT, FROM_CHECKOUT = _materials()
SOLUTIONS_DIR = _solutions_dir(ROOT, FROM_CHECKOUT)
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
