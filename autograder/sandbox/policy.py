"""Whether this machine isolates student code well enough to grade (the one policy decision)."""

from __future__ import annotations

import os

from autograder.sandbox import isolation as iso
from autograder.sandbox.runner import SandboxError

INSTALL_HINT = "install bubblewrap (Debian/Ubuntu: apt-get install bubblewrap)"


class WeakIsolationError(SandboxError):
    """Only weak isolation works here and weak isolation was not allowed (one-line message)."""


def weakness(level: str) -> str:
    """One clause: what student code could do under ``level`` on this machine, as this user."""
    if level == iso.BUBBLEWRAP:
        return "student code sees only NumPy, the interpreter and its own files, offline"
    network = ("; it has no network" if level == iso.UNSHARE
               else " and it can reach the network")
    if os.geteuid() != 0:
        who = (f"student code runs as your user (uid {os.getuid()}) and can READ AND WRITE your "
               "files, solutions/, the hidden checks and OUT/*/results.json included")
    elif iso.private_uid_possible():
        who = ("student code runs as a private uid and can read every world-readable file, "
               "solutions/ and the hidden checks included if their permissions allow")
    else:
        who = ("student code runs as root (the interpreter is not readable by other users, so "
               "no private uid is possible) and can READ AND WRITE every file on this machine, "
               "OUT/*/results.json included")
    return who + network


def require_strong_isolation(allow_weak: bool) -> str:
    """The isolation level to grade with; refuse anything weaker than bubblewrap unless
    ``allow_weak``.

    Returns
    -------
    str
        ``isolation_available()``: "bubblewrap", or with ``allow_weak`` also
        "rlimits+unshare" / "rlimits" (the caller should warn; :func:`weakness` says why).

    Raises
    ------
    WeakIsolationError
        Weak isolation without ``allow_weak``: one line naming the level, what student code
        could do in it, and how to install bubblewrap.
    """
    level = iso.isolation_available()
    if level == iso.BUBBLEWRAP or allow_weak:
        return level
    raise WeakIsolationError(
        f"refusing to grade with weak isolation {level!r} (bubblewrap is not usable here): "
        f"{weakness(level)}; {INSTALL_HINT}, or allow weak isolation explicitly "
        "(lightlab grade --allow-weak-isolation) to run anyway"
    )
