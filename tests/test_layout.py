"""The layout: the project's own import graph is acyclic, library code never imports the CLI,
and ``lightlab --help`` imports no NumPy."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from autograder import ROOT

PACKAGES = ("autograder", "solutions")
#: Library rooms: none of them may import the command line.
LIBRARY = ("solutions", "autograder.render", "autograder.grading", "autograder.checks",
           "autograder.sandbox", "autograder.authoring", "autograder.judging")


def _module_name(path: Path, root: Path = ROOT) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """``module -> modules of this project it imports`` (at any depth: a function-level import
    counts the same as one at the top), resolved to the project's modules."""
    files = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            if "notebook_src" in path.parts or "__pycache__" in path.parts:
                continue
            files[_module_name(path, root)] = path
    graph: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        is_pkg = path.name == "__init__.py"
        package = mod if is_pkg else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")
                    up = up[: len(up) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                # ``from pkg import sub`` imports the submodule; ``from pkg import name``
                # the package itself
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in files else base
                           for a in node.names]
            for t in targets:
                # the longest project module that t names (a name may be a function)
                while t and t not in files:
                    t = t.rpartition(".")[0]
                if t and t != mod:
                    graph[mod].add(t)
    # importing a module runs its packages' __init__ first: those are edges too (this is how
    # ``checks/__init__`` re-exporting the engine, which imports ``checks.base``, is a cycle)
    for deps in graph.values():
        for dep in list(deps):
            parent = dep.rpartition(".")[0]
            while parent:
                if parent in files:
                    deps.add(parent)
                parent = parent.rpartition(".")[0]
    for mod in graph:
        graph[mod] -= {p for p in _parents(mod)}  # a package's own modules run inside it
    return graph


def _parents(mod: str) -> set[str]:
    parts = mod.split(".")
    return {".".join(parts[:i]) for i in range(1, len(parts))} | {mod}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(1000, 10 * len(graph)))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_planted_cycle(tmp_path):
    (tmp_path / "autograder" / "sub").mkdir(parents=True)
    (tmp_path / "solutions").mkdir()
    (tmp_path / "autograder" / "__init__.py").write_text("")
    (tmp_path / "solutions" / "__init__.py").write_text("")
    (tmp_path / "autograder" / "sub" / "__init__.py").write_text("")
    (tmp_path / "autograder" / "sub" / "a.py").write_text("def f():\n    from . import b\n")
    (tmp_path / "autograder" / "sub" / "b.py").write_text("from autograder.sub.a import f\n")
    (tmp_path / "autograder" / "c.py").write_text("import autograder.sub.a\n")
    assert cycles(import_graph(tmp_path)) == [["autograder.sub.a", "autograder.sub.b"]]


def test_the_cycle_finder_sees_a_package_that_re_exports_its_importer(tmp_path):
    """``pkg/__init__`` imports ``eng``, which imports ``pkg.base``: importing ``eng`` first
    runs ``pkg/__init__``, which needs ``eng`` half-imported: a cycle."""
    for d in ("autograder", "autograder/pkg", "solutions"):
        (tmp_path / d).mkdir(parents=True, exist_ok=True)
        (tmp_path / d / "__init__.py").write_text("")
    (tmp_path / "autograder" / "pkg" / "__init__.py").write_text(
        "from autograder.eng import run\n")
    (tmp_path / "autograder" / "pkg" / "base.py").write_text("X = 1\n")
    (tmp_path / "autograder" / "eng.py").write_text("from autograder.pkg.base import X\n")
    assert cycles(import_graph(tmp_path)) == [["autograder.eng", "autograder.pkg"]]


def test_judging_is_a_room_below_the_checks_and_the_grading():
    """Tolerances, comparisons and relations import neither the checks nor the grading, so the
    diagnosis can grow without a back-and-forth between those rooms."""
    graph = import_graph()
    judging = [m for m in graph if m == "autograder.judging" or
               m.startswith("autograder.judging.")]
    assert len(judging) >= 5, judging
    above = {m: sorted(d for d in graph[m] if d.startswith(("autograder.checks",
                                                            "autograder.grading")))
             for m in judging}
    assert not any(above.values()), above


def test_the_checks_import_nothing_from_the_grading():
    """The checks take their points, seed, tolerances, limits and comparisons from judging;
    the grading runs them, never the other way round."""
    graph = import_graph()
    checks = [m for m in graph if m == "autograder.checks" or
              m.startswith("autograder.checks.")]
    assert len(checks) >= 8, checks
    grading = {m: sorted(d for d in graph[m] if d == "autograder.grading" or
                         d.startswith("autograder.grading."))
               for m in checks}
    assert not any(grading.values()), grading


def test_the_cause_finders_pure_part_is_in_judging():
    """The reference's call graph and the root-cause order are read in one place, below the
    grading: the cause finder and the self-check pack both take them from there."""
    graph = import_graph()
    assert "autograder.judging.callgraph" in graph["autograder.grading.cause"]
    assert "autograder.judging.callgraph" in graph["autograder.authoring.selfcheck_data"]
    assert not {d for d in graph["autograder.judging.callgraph"]
                if d.startswith("autograder.") and not d.startswith("autograder.judging")
                and d != "autograder"}


def test_the_import_graph_is_acyclic():
    graph = import_graph()
    assert len(graph) > 40, sorted(graph)  # it really walked the project
    assert cycles(graph) == []


def test_no_library_module_imports_the_cli():
    graph = import_graph()
    offenders = sorted(m for m, deps in graph.items()
                       if m.startswith(LIBRARY) and "autograder.cli" in deps)
    assert offenders == []


def test_help_imports_no_numpy():
    code = ("import sys\nfrom autograder import cli\n"
            "try:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "for name in ('grade', 'render', 'check'):\n"
            "    try:\n        cli.main([name, '--help'])\n    except SystemExit:\n        pass\n"
            "heavy = sorted(m for m in ('numpy', 'matplotlib', 'PIL', 'trimesh', 'colour')"
            " if m in sys.modules)\nprint('HEAVY', heavy)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout
    assert "HEAVY []" in out, out


#: The student's stand-alone ``selfcheck.py`` and ``handin.py`` (shipped in the release, run
#: without lightlab) are programs of their own with their own command lines.
OWN_PROGRAMS = ("autograder.cli", "autograder.authoring.selfcheck_script",
                "autograder.authoring.handin_script")


def test_only_the_cli_parses_arguments():
    users = sorted(m for m, path in _files().items() if m not in OWN_PROGRAMS
                   and "argparse" in _imported_names(path))
    assert users == []


def _files():
    return {_module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
            if "notebook_src" not in p.parts}


def _imported_names(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module.split(".")[0])
    return names
