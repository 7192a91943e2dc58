"""Whether this machine isolates student code well enough to grade (the one policy decision).

Three levels are strong enough to grade with (:data:`STRONG`), best first
(:func:`isolation.isolation_available` tries them in this order). "Landlock" below means the
kernel offers it (:func:`isolation.landlock_abi`; Linux 5.13+, allowed by Docker's default
profile): the worker then closes its own file system before student code runs
(:mod:`autograder.sandbox.landlock`). Every level loads the seccomp filter
(:mod:`autograder.sandbox.seccomp`: no sockets, no SysV or POSIX IPC, no page-cache probes,
no namespaces, ptrace, keyrings, bpf ...).

``bubblewrap``
    Guarantees: student code sees only ``/usr``, the interpreter, NumPy and its own read-only
    copy (every other package folder and any installed copy of lightlab masked), plus a
    private size-capped ``/tmp``; no network (a network namespace); every process dies with
    the run (a pid namespace); private IPC and mount namespaces per module run; a private
    uid where the grader is root. With Landlock, in addition: inside that view it reads only
    the interpreter's standard library and libraries, NumPy and its copy (not the rest of
    ``/usr``), writes only its ``/tmp``, and signals nothing outside its run.
``uid-drop``
    Guarantees: a fresh unprivileged uid/gid per run, no-new-privileges, no supplementary
    groups; lightlab's code, the references, the submissions, the output folder, an nbgrader
    course (and on Gradescope ``/autograder``) unreadable to it; its copy readable only by
    it; no network and no IPC (seccomp); every process of the uid killed and what it left in
    the host's world-writable folders removed after the run, at any depth. With Landlock, in
    addition: it reads nothing but the interpreter, NumPy and its copy (the host's other
    world-readable files, another copy of the solutions among them, are closed) and writes
    nothing but a private size-capped tmpfs (nothing where the grader cannot mount one), and
    signals nothing outside its run. Without Landlock it does not guarantee: that the host's
    other world-readable files are hidden, that world-writable folders are closed while it
    runs (what is left is swept, but the host's ``/tmp`` can be filled while it runs), that
    a double-forked process is counted in the per-call CPU time (``RLIMIT_CPU`` still caps
    it).
``landlock``
    (no bubblewrap and no root: an instructor's own account, a CI runner; exists only with
    Landlock.) Guarantees: it reads nothing but the interpreter, NumPy and its copy: the
    user's own files, the references, the submissions and the output folder are closed even
    though it runs as the grader's user; it writes nothing at all; no network and no IPC
    (seccomp, and Landlock's TCP rules where the ABI has them); no signal to any process
    outside its run, the grader's included (Landlock's scope, ABI 6+); every process killed
    after the run (found by the run's token). Does not guarantee: a private uid (the
    processes count against the user's ``RLIMIT_NPROC``), that a double-forked process is
    counted in the per-call CPU time.

None of them guarantees protection against a kernel exploit through an allowed call, nor
closes the time a read takes as a channel (see docs/security.md).

``rlimits+unshare`` and ``rlimits`` are weak (no Landlock: the host's files are readable, and
under ``rlimits`` without seccomp the network is open), and so is ``uid-drop`` on a kernel
without Landlock (the host's world-readable files stay readable): grading refuses them unless
weak isolation is allowed explicitly (:func:`is_strong`).
"""

from __future__ import annotations

import os

from autograder.sandbox import isolation as iso
from autograder.sandbox.runner import SandboxError

INSTALL_HINT = ("install bubblewrap (Debian/Ubuntu: apt-get install bubblewrap), or grade as root "
                "with libseccomp2 installed and an interpreter other users can read (the "
                "uid-drop level), or on a kernel with Landlock (Linux 5.13+) with libseccomp2 "
                "(the landlock level)")
#: The levels good enough to grade with, best first (uid-drop only where Landlock closes the
#: host's files: :func:`is_strong`).
STRONG = (iso.BUBBLEWRAP, iso.UIDDROP, iso.LANDLOCK)


def is_strong(level: str) -> bool:
    """Whether ``level`` is good enough to grade with here: student code reads nothing but
    the interpreter, NumPy and its own copy. uid-drop is, only where Landlock closes the
    host's other world-readable files (without it, a stray copy of a reference anywhere on
    the host is readable)."""
    if level == iso.UIDDROP:
        return iso.landlock_abi() >= 1
    return level in STRONG


class WeakIsolationError(SandboxError):
    """Only weak isolation works here and weak isolation was not allowed (one-line message)."""


def weakness(level: str) -> str:
    """One clause: what student code could do under ``level`` on this machine, as this user."""
    if level == iso.BUBBLEWRAP:
        return "student code sees only NumPy, the interpreter and its own files, offline"
    closed = iso.landlock_abi() >= 1
    if level == iso.UIDDROP:
        return ("student code runs as a fresh unprivileged uid with no network (seccomp); "
                "lightlab's code, the references, the submissions and the output folder are "
                "unreadable to it" + (
                    "; Landlock closes every other file but the interpreter and NumPy"
                    if closed else ", the host's other world-readable files are not hidden "
                    "(this kernel has no Landlock)"))
    if level == iso.LANDLOCK:
        return ("student code runs as your user but Landlock lets it read only the "
                "interpreter, NumPy and its own copy, write nothing and signal nothing "
                "outside its run; no network (seccomp)")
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
    """The isolation level to grade with; refuse a level that is not :func:`is_strong` unless
    ``allow_weak``.

    Returns
    -------
    str
        ``isolation_available()``: "bubblewrap", "uid-drop" or "landlock", or with
        ``allow_weak`` also "rlimits+unshare" / "rlimits" (the caller should warn;
        :func:`weakness` says why).

    Raises
    ------
    WeakIsolationError
        Weak isolation without ``allow_weak``: one line naming the level, what student code
        could do in it, and how to install bubblewrap.
    """
    level = iso.isolation_available()
    if is_strong(level) or allow_weak:
        return level
    if level == iso.UIDDROP:
        raise WeakIsolationError(
            "refusing to grade with isolation 'uid-drop' on a kernel without Landlock: "
            f"{weakness(level)}; install bubblewrap (Debian/Ubuntu: apt-get install "
            "bubblewrap), or grade on a kernel with Landlock (Linux 5.13+, not blocked by the "
            "container's seccomp profile), or allow weak isolation explicitly "
            "(lightlab grade --allow-weak-isolation) to run anyway")
    raise WeakIsolationError(
        f"refusing to grade with weak isolation {level!r} (neither bubblewrap, uid-drop nor "
        f"Landlock is usable here): "
        f"{weakness(level)}; {INSTALL_HINT}, or allow weak isolation explicitly "
        "(lightlab grade --allow-weak-isolation) to run anyway"
    )
