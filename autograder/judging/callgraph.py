"""The graded functions and how they call each other, read from the sources.

The reference's call graph (:data:`REFERENCE_CALLS`, read from ``solutions/``: which graded
functions each graded function is built from), the root-cause order (:data:`ORDER`: the
chapter's order, a function before those that call it) and the names a student's modules use
(:func:`mentioned_names`). Pure reading of source text: the cause finder
(:mod:`autograder.grading.cause`), the self-check pack (the order and the dependencies it
ships) and every surface that says "fix first" take them from here.
"""

from __future__ import annotations

import ast
import importlib
import inspect

from autograder import MODULES
from autograder.judging.sources import parse

#: Graded functions whose right answers are many (any orientation, split or fragment order
#: that has the properties): their results are never compared with the reference's to find
#: a cause (``selfcheck_data.NOT_HERE`` lists the same, a test holds them equal).
PROPERTY_JUDGED = frozenset({"orient_outward", "clip_near", "rasterize"})

def _contract() -> dict[str, tuple[str, ...]]:
    """module -> its graded functions (the reference's public functions), in source order."""
    out = {}
    for m in MODULES:
        mod = importlib.import_module(f"solutions.{m}")
        out[m] = tuple(n for n, obj in vars(mod).items()
                       if not n.startswith("_") and inspect.isfunction(obj)
                       and obj.__module__ == mod.__name__)
    return out


#: module -> graded function names, in the chapter's order (the root-cause order)
CONTRACT = _contract()
#: "module.function" -> its position in the root-cause order
ORDER = {f"{m}.{f}": i for i, (m, f) in
         enumerate((m, f) for m in MODULES for f in CONTRACT[m])}


def _reference_calls() -> dict[str, frozenset[str]]:
    """"module.function" -> the graded functions the reference of that function reaches
    (through its own module's helpers and tables and the modules it imports), read from the
    reference's sources. Only these are ever stood in for it: a stand-in answers what the
    function is built from, never a function that could compute the graded one itself (a
    ``shade`` with ``albedo = 0`` is a ``blinn_phong``; a ``point_light_vector`` from the
    origin is a ``normalize``)."""
    bodies: dict[tuple[str, str], set] = {}
    imports: dict[str, set] = {}
    for m in MODULES:
        tree = ast.parse(inspect.getsource(importlib.import_module(f"solutions.{m}")))
        found = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                module = node.module or ""
                if node.level == 0 and module.startswith("solutions."):
                    module = module.partition(".")[2]
                elif node.level == 0:
                    continue
                if module in MODULES:
                    found.add(module)
                found.update(a.name for a in node.names if a.name in MODULES)
        imports[m] = found
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                named, scope = node.name, node
            elif isinstance(node, ast.Assign) and len(node.targets) == 1 \
                    and isinstance(node.targets[0], ast.Name):
                named, scope = node.targets[0].id, node.value
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) \
                    and node.value is not None:
                named, scope = node.target.id, node.value
            else:
                continue
            bodies[(m, named)] = {n.id if isinstance(n, ast.Name) else n.attr
                                  for n in ast.walk(scope)
                                  if isinstance(n, (ast.Name, ast.Attribute))}

    def direct(m: str, name: str):
        for used in bodies.get((m, name), ()):
            if used != name and (m, used) in bodies:
                yield m, used
            for other in imports[m]:
                if used in CONTRACT[other]:
                    yield other, used

    out = {}
    for m in MODULES:
        for f in CONTRACT[m]:
            seen, todo = set(), [(m, f)]
            while todo:
                for nxt in direct(*todo.pop()):
                    if nxt not in seen:
                        seen.add(nxt)
                        todo.append(nxt)
            out[f"{m}.{f}"] = frozenset(f"{a}.{b}" for a, b in seen
                                        if b in CONTRACT[a] and (a, b) != (m, f))
    return out


#: "module.function" -> the graded functions its reference reaches (what may be stood in)
REFERENCE_CALLS = _reference_calls()


def reference(name: str):
    """The reference function of ``"module.function"``, or None where it is not graded."""
    module, _, function = name.rpartition(".")
    if module not in CONTRACT or function not in CONTRACT[module]:
        return None
    return getattr(importlib.import_module(f"solutions.{module}"), function)


def _names(source: str, tree: ast.Module | None = None) -> tuple[set, set]:
    """(identifiers a module's source uses, student modules it imports); ``tree``: the
    source parsed already, where the caller has it."""
    tree = parse(source) if tree is None else tree
    if tree is None:
        return set(), set()
    used, imports = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            used.add(node.id)
        elif isinstance(node, ast.Attribute):
            used.add(node.attr)
        elif isinstance(node, ast.ImportFrom) and node.module in MODULES and not node.level:
            imports.add(node.module)
            used.update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            imports.update(a.name for a in node.names if a.name in MODULES)
    return used, imports


def mentioned_names(sources: dict[str, str], trees: dict | None = None
                    ) -> dict[str, tuple[frozenset, frozenset]]:
    """module -> (names used by it and the student modules it imports, those modules);
    ``trees``: module -> its source's syntax tree, where the caller parsed it already."""
    trees = trees or {}
    parsed = {m: _names(s, trees.get(m)) for m, s in sources.items()}
    out = {}
    for m in parsed:
        seen, todo = {m}, [m]
        while todo:
            for other in parsed.get(todo.pop(), (set(), set()))[1]:
                if other not in seen:
                    seen.add(other)
                    todo.append(other)
        used = set().union(*(parsed[x][0] for x in seen if x in parsed))
        out[m] = (frozenset(used), frozenset(seen))
    return out


def first(names) -> str:
    """The first of ``names`` (``module.function``) in the root-cause order."""
    return min(names, key=lambda n: ORDER.get(n, len(ORDER)))


def ordered(names) -> list[str]:
    """``names`` (``module.function``) in the root-cause order, ties by name."""
    return sorted(names, key=lambda n: (ORDER.get(n, len(ORDER)), n))
