"""Build hook: the course materials travel in the wheel as package data.

``pyproject.toml`` holds the whole build configuration; this file only extends setuptools'
``build_py`` so that a (non-editable) wheel carries ``chapters/`` (stubs, notebooks, helpers),
``examples/`` (the sample class and the scenes), ``pyproject.toml`` and ``README.md`` under
``autograder/_data/``, where :mod:`autograder` finds them with :mod:`importlib.resources` when
there is no checkout. An editable install reads them from the checkout instead.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
MATERIALS = ("chapters", "examples")
FILES = ("pyproject.toml", "README.md")
SKIP_PARTS = ("__pycache__", ".ipynb_checkpoints")
SKIP_SUFFIXES = (".pyc", ".pyo", ".nbi", ".nbc")


def material_files():
    """(source path, path under autograder/_data/) of every file that ships as data."""
    out = [(HERE / name, name) for name in FILES if (HERE / name).is_file()]
    for folder in MATERIALS:
        for path in sorted((HERE / folder).rglob("*")):
            rel = path.relative_to(HERE)
            if (path.is_file() and not path.is_symlink() and path.suffix not in SKIP_SUFFIXES
                    and not any(part in SKIP_PARTS for part in rel.parts)):
                out.append((path, rel.as_posix()))
    return out


class build_py_with_materials(build_py):  # noqa: N801 - setuptools' naming
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads the checkout itself
        for src, rel in material_files():
            dest = Path(self.build_lib) / "autograder" / "_data" / rel
            self.mkpath(str(dest.parent))
            self.copy_file(str(src), str(dest), preserve_mode=False)


setup(cmdclass={"build_py": build_py_with_materials})
