"""What student code may import: the standard library, the course's allowed packages
(``autograder.grading.rubric.ALLOWED_PACKAGES``, NumPy by default) and the chapter's own six
modules.

The grader (``lightlab grade`` and ``lightlab check``, through the engine) scans each module
before running it and says up front what it imports that is not there; the students'
``selfcheck.py`` applies the very same rule, a copy of :func:`foreign_imports` that
``tests/grading/test_imports.py`` keeps identical. The sandbox's file-system views (under
bubblewrap) hold nothing else, so a dynamic import the scan cannot see fails there too.
"""

from __future__ import annotations

import sys


def foreign_imports(source, allowed, local=(), tree=None):
    """Top-level packages that ``source`` imports (``import x``, ``from x import y``,
    ``__import__("x")``, ``importlib.import_module("x")``) and that are neither the standard
    library nor in ``allowed`` nor one of ``local``, in order of appearance; [] for source that
    does not parse (the import itself reports that). ``tree``: ``ast.parse(source)``, where
    the caller has it already."""
    import ast

    if tree is None:
        try:
            tree = ast.parse(source)
        except (SyntaxError, ValueError, RecursionError, MemoryError):  # nested past the limits
            return []
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name.split(".")[0] for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module.split(".")[0])
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            func = node.func
            called = func.id if isinstance(func, ast.Name) else \
                func.attr if isinstance(func, ast.Attribute) else ""
            if called in ("__import__", "import_module"):
                names.append(node.args[0].value.split(".")[0])
    known = set(sys.stdlib_module_names) | set(allowed) | set(local)
    out = []
    for name in names:
        if name and name not in known and name not in out:
            out.append(name)
    return out


def import_message(module, names, allowed):
    """The one-line message: ``color.py imports colour, which the grader does not provide:
    only the standard library and numpy are available``."""
    return (f"{module}.py imports {', '.join(names)}, which the grader does not provide: only "
            f"the standard library and {', '.join(allowed)} are available")
