"""Which isolation this machine offers, and the command line that starts a worker in it.

Three levels, best first (:func:`isolation_available` probes once and caches the answer):

``"bubblewrap"``
    ``bwrap`` with new pid, net, ipc, uts (and cgroup) namespaces, ``--die-with-parent`` and
    ``--new-session``. The file system is an empty tmpfs holding only read-only binds of
    ``/usr`` (system libraries), the interpreter's prefix, NumPy's site-packages (at
    ``/sandbox/site-packages``, editable-install finders masked), the worker script and the
    private submission copy (``/submission``), plus a fresh 64 MiB ``/tmp`` and minimal
    ``/proc`` and ``/dev``. Started as root, bwrap creates no user namespace, so the worker can
    drop to the run's private uid (which makes ``RLIMIT_NPROC`` count only the run's processes).
``"rlimits+unshare"``
    No bwrap, but ``unshare --net --pid --fork --kill-child --mount-proc`` works: no network,
    and the run's processes die with the pid namespace. The file system is the host's.
``"rlimits"``
    Resource limits, a scrubbed environment and a private uid where the interpreter is readable
    by other users; nothing hides the host's files.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

BUBBLEWRAP = "bubblewrap"
UNSHARE = "rlimits+unshare"
RLIMITS = "rlimits"
LEVELS = (BUBBLEWRAP, UNSHARE, RLIMITS)

WORKER_SCRIPT = Path(__file__).with_name("worker.py")
#: Where things appear inside the bubblewrap sandbox.
SANDBOX_SUBMISSION = "/submission"
SANDBOX_SITE = "/sandbox/site-packages"
SANDBOX_WORKER = "/sandbox/worker.py"
#: Size of the sandbox's writable /tmp: plenty for a student's scratch files, small enough that
#: filling it costs the machine nothing.
SANDBOX_TMP_BYTES = 64 << 20
#: How long the one-off capability probes may take (a cold start of bwrap + Python).
PROBE_TIMEOUT_S = 30.0


@dataclass(frozen=True)
class Layout:
    """The host paths a worker needs: the real interpreter binary, its prefix, NumPy's site."""

    python: str
    prefix: str
    site: str


@functools.lru_cache(maxsize=1)
def layout() -> Layout:
    spec = importlib.util.find_spec("numpy")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("numpy is not installed; the sandbox worker needs it")
    site = str(Path(next(iter(spec.submodule_search_locations))).resolve().parent)
    return Layout(
        python=os.path.realpath(sys.executable),
        prefix=os.path.realpath(sys.base_prefix),
        site=site,
    )


def readable_by_others(path: str) -> bool:
    """Whether every directory from / down to ``path`` lets other users traverse it."""
    current = Path(path)
    for part in (current, *current.parents):
        try:
            mode = os.stat(part).st_mode
        except OSError:
            return False
        if stat.S_ISDIR(mode) and not mode & stat.S_IXOTH:
            return False
    return True


def _parents(path: str) -> list[str]:
    """Strict ancestors of ``path`` below /, outermost first."""
    return [str(p) for p in reversed(Path(path).parents) if str(p) != "/"]


def bwrap_prefix(
    bwrap: str, submission: str, *, info_fd: int | None, as_root: bool
) -> list[str]:
    """The ``bwrap ... --`` part of a worker's command line."""
    lay = layout()
    args = [bwrap]
    if as_root:
        # No user namespace: the worker is real root with only SETUID/SETGID, and drops to the
        # run's private uid before anything else.
        args += ["--unshare-ipc", "--unshare-pid", "--unshare-net", "--unshare-uts",
                 "--unshare-cgroup-try", "--cap-drop", "ALL",
                 "--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"]
    else:
        args += ["--unshare-all"]
    args += ["--die-with-parent", "--new-session", "--hostname", "sandbox"]
    args += ["--ro-bind", "/usr", "/usr"]
    for top in ("/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32"):
        if os.path.islink(top):
            args += ["--symlink", os.readlink(top), top]
        elif os.path.isdir(top):
            args += ["--ro-bind", top, top]
    made = {"/usr", "/sandbox"}
    args += ["--perms", "0755", "--dir", "/sandbox"]
    for parent in _parents(lay.prefix):
        if parent not in made:
            made.add(parent)
            args += ["--perms", "0755", "--dir", parent]
    if not lay.prefix.startswith("/usr/"):
        args += ["--ro-bind", lay.prefix, lay.prefix]
    args += ["--ro-bind", lay.site, SANDBOX_SITE]
    for name in sorted(os.listdir(lay.site)):
        if name.startswith("__editable__"):  # finders that point back into the lightlab repo
            args += ["--ro-bind", "/dev/null", f"{SANDBOX_SITE}/{name}"]
    args += ["--ro-bind", str(WORKER_SCRIPT), SANDBOX_WORKER]
    args += ["--ro-bind", submission, SANDBOX_SUBMISSION]
    args += ["--proc", "/proc", "--dev", "/dev"]
    args += ["--perms", "1777", "--size", str(SANDBOX_TMP_BYTES), "--tmpfs", "/tmp"]
    args += ["--chdir", SANDBOX_SUBMISSION]
    if info_fd is not None:
        args += ["--info-fd", str(info_fd)]
    return args + ["--"]


UNSHARE_ARGS = ["--net", "--pid", "--fork", "--kill-child", "--mount-proc"]


def _probe(command: list[str], cwd: str) -> bool:
    try:
        done = subprocess.run(
            command, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, timeout=PROBE_TIMEOUT_S, env={"PATH": "/usr/bin:/bin"},
        )
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


@functools.lru_cache(maxsize=1)
def isolation_available() -> str:
    """The best isolation level that works here: "bubblewrap", "rlimits+unshare" or "rlimits".

    Probed once per process by actually starting a sandboxed interpreter (an installed but
    unusable bwrap, e.g. inside a locked-down container, counts as absent).
    """
    lay = layout()
    check = [lay.python, "-I", "-S", "-c", "pass"]
    with tempfile.TemporaryDirectory(prefix="lightlab-probe-") as tmp:
        os.chmod(tmp, 0o755)
        bwrap = shutil.which("bwrap")
        if bwrap:
            prefix = bwrap_prefix(bwrap, tmp, info_fd=None, as_root=os.geteuid() == 0)
            if _probe(prefix + check, tmp):
                return BUBBLEWRAP
        unshare = shutil.which("unshare")
        if unshare and _probe([unshare, *UNSHARE_ARGS, "--", *check], tmp):
            return UNSHARE
    return RLIMITS
