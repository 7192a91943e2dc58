"""The exceptions library code raises for problems a person can fix; the CLI prints them."""

from __future__ import annotations


class LightlabError(Exception):
    """A problem with what the user asked for or handed in, said in one line.

    Library code raises it (or a subclass) with a message that says what was found and what
    was expected; :mod:`autograder.cli` prints ``lightlab COMMAND: error: MESSAGE`` and exits 2.
    """
