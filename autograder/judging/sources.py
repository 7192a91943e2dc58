"""Reading a student's source in the grader's process, as a syntax tree.

The grader reads each submission's modules (which packages they import, which graded functions
they name) while other submissions are graded in other threads. CPython 3.11's ``ast.parse``
keeps the depth of the tree it is converting in state shared by the interpreter's threads, so
two conversions that interleave (a garbage collection in one can run Python code and let the
other thread in) fail with ``SystemError: AST constructor recursion depth mismatch``: one
correct student lost their grade this way in a class run. :func:`parse` converts one tree at a
time. And the source is hostile: a module that nests deeply enough makes the parser raise
``RecursionError`` or ``MemoryError`` instead of ``SyntaxError``; those too mean "does not parse
here", and the sandbox's own import reports what is wrong with it.
"""

from __future__ import annotations

import ast
import threading

#: held while the grader parses a student's source (:func:`parse`, and around
#: ``checks.imports.foreign_imports``, whose copy students run too); re-entrant, so that a
#: finalizer that parses, run by a collection inside, does not wait for itself
LOCK = threading.RLock()


def parse(source: str) -> ast.Module | None:
    """The syntax tree of ``source``, or None where it does not parse (a syntax error, a null
    byte, nesting past the parser's limits)."""
    with LOCK:
        try:
            return ast.parse(source)
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            return None
