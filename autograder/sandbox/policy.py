"""Whether this machine isolates student code well enough to grade (the one policy decision).

Two levels are strong enough to grade with (:data:`STRONG`), bubblewrap preferred where both
work (:func:`isolation.isolation_available` tries it first):

``bubblewrap``
    Guarantees: student code sees only ``/usr``, the interpreter, NumPy and its own read-only
    copy, plus a private 64 MiB ``/tmp``; no network (a network namespace); every process dies
    with the run (a pid namespace); a private uid where the grader is root; the seccomp
    filter. Does not guarantee: protection against a kernel exploit through an allowed call.
``uid-drop``
    Guarantees: a fresh unprivileged uid/gid per run, no-new-privileges, no supplementary
    groups; lightlab's code, the references, the submissions folder, the output folder (and on
    Gradescope ``/autograder``) unreadable to it; its copy readable only by it; no network
    (the seccomp filter denies every socket; the level exists only where the filter loads);
    every process of the uid killed and its files in the shared temporary folders removed
    after the run. Does not guarantee: that the host's *other* world-readable files are hidden
    (system files, another copy of the solutions elsewhere), that world-writable folders are
    closed while it runs, that a double-forked process is counted in the per-call CPU time
    (``RLIMIT_CPU`` still caps it), or protection against a kernel exploit.

``rlimits+unshare`` and ``rlimits`` are weak (the host's files are readable, and under
``rlimits`` without seccomp the network is open): grading refuses them unless weak isolation is
allowed explicitly.
"""

from __future__ import annotations

import os

from autograder.sandbox import isolation as iso
from autograder.sandbox.runner import SandboxError

INSTALL_HINT = ("install bubblewrap (Debian/Ubuntu: apt-get install bubblewrap), or grade as root "
                "with libseccomp2 installed and an interpreter other users can read (the "
                "uid-drop level)")
#: The levels good enough to grade with, best first.
STRONG = (iso.BUBBLEWRAP, iso.UIDDROP)


class WeakIsolationError(SandboxError):
    """Only weak isolation works here and weak isolation was not allowed (one-line message)."""


def weakness(level: str) -> str:
    """One clause: what student code could do under ``level`` on this machine, as this user."""
    if level == iso.BUBBLEWRAP:
        return "student code sees only NumPy, the interpreter and its own files, offline"
    if level == iso.UIDDROP:
        return ("student code runs as a fresh unprivileged uid with no network (seccomp); "
                "lightlab's code, the references, the submissions and the output folder are "
                "unreadable to it, the host's other world-readable files are not hidden")
    network = ("; it has no network" if level == iso.UNSHARE
               else " and it can reach the network")
    if os.geteuid() != 0:
        who = (f"student code runs as your user (uid {os.getuid()}) and can READ AND WRITE your "
               "files, solutions/, the hidden checks and OUT/students/*/results.json included")
    elif iso.private_uid_possible():
        who = ("student code runs as a private uid and can read every world-readable file, "
               "solutions/ and the hidden checks included if their permissions allow")
    else:
        who = ("student code runs as root (the interpreter is not readable by other users, so "
               "no private uid is possible) and can READ AND WRITE every file on this machine, "
               "OUT/students/*/results.json included")
    return who + network


def require_strong_isolation(allow_weak: bool) -> str:
    """The isolation level to grade with; refuse anything weaker than uid-drop unless
    ``allow_weak``.

    Returns
    -------
    str
        ``isolation_available()``: "bubblewrap" or "uid-drop", or with ``allow_weak`` also
        "rlimits+unshare" / "rlimits" (the caller should warn; :func:`weakness` says why).

    Raises
    ------
    WeakIsolationError
        Weak isolation without ``allow_weak``: one line naming the level, what student code
        could do in it, and how to install bubblewrap.
    """
    level = iso.isolation_available()
    if level in STRONG or allow_weak:
        return level
    raise WeakIsolationError(
        f"refusing to grade with weak isolation {level!r} (neither bubblewrap nor uid-drop "
        f"is usable here): "
        f"{weakness(level)}; {INSTALL_HINT}, or allow weak isolation explicitly "
        "(lightlab grade --allow-weak-isolation) to run anyway"
    )
