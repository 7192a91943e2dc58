"""The hidden (and public) checks of the six sections, one module per section.

``all_checks()`` imports the section modules (they import the reference ``solutions`` and
numpy, so this is done lazily, not when ``autograder`` is imported) and returns every check in
the chapter's order; ``public_checks()`` is the subset ``lightlab check`` runs on a student's
own machine. :func:`autograder.grading.engine.run_checks` grades one submission folder with
any list of checks.

Each check is a :class:`Check` (section, name, points from :mod:`autograder.judging.scoring`,
public, the Calls to send, an evaluate function); see :mod:`autograder.checks.base`.
"""

from __future__ import annotations

import importlib

from autograder import MODULES
from autograder.checks.base import REGISTRY, Check, Outcome, Plan

__all__ = ["Check", "Outcome", "Plan", "all_checks", "public_checks", "prepare"]


def all_checks(sections=None) -> tuple[Check, ...]:
    """Every check (of ``sections``, default all six), in the chapter's order."""
    wanted = MODULES if sections is None else tuple(sections)
    out = []
    for name in wanted:
        if name not in MODULES:
            raise ValueError(f"sections: expected names from {MODULES}, got {name!r}")
        importlib.import_module(f"{__name__}.{name}")
        out.extend(REGISTRY.get(name, ()))
    return tuple(out)


def public_checks(sections=None) -> tuple[Check, ...]:
    """The public subset (what ``lightlab check`` runs)."""
    return tuple(c for c in all_checks(sections) if c.public)


def prepare(checks) -> None:
    """Build every check's plan now (inputs, reference values, reference renders), e.g. before
    grading in parallel threads, so the work is done once."""
    for c in checks:
        c.plan()
