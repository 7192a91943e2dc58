"""Student sources read in the grader's process: a source nested past the parser's limits is
"does not parse", never an exception that fails the grader for that student."""

from __future__ import annotations

import pytest

from autograder.checks.imports import foreign_imports
from autograder.judging import callgraph, sources

DEEP = "x = " + "-" * 20000 + "1\nimport scipy\n"  # MemoryError or RecursionError in ast.parse


def test_a_source_nested_past_the_parsers_limits_does_not_parse():
    import ast

    with pytest.raises((MemoryError, RecursionError)):
        ast.parse(DEEP)  # what the grader met before: an exception, not a SyntaxError
    assert sources.parse(DEEP) is None
    assert foreign_imports(DEEP, ("numpy",)) == []
    assert callgraph.mentioned_names({"diffuse": DEEP}) is not None


def test_an_ordinary_source_parses_and_its_imports_are_read():
    tree = sources.parse("import numpy as np\nimport scipy\n")
    assert tree is not None and len(tree.body) == 2
    assert foreign_imports("import numpy as np\nimport scipy\n", ("numpy",)) == ["scipy"]
    assert sources.parse("def f(:\n") is None
