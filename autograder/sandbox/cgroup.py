"""A cgroup per worker where the grader may create one: the CPU time of every process the worker
ever started, one kill for all of them, and caps on their memory and number together.

cgroup v2 (``cgroup2`` mounted at ``/sys/fs/cgroup`` or, on hybrid machines, at
``/sys/fs/cgroup/unified``) always gives ``cpu.stat`` and ``cgroup.kill``; ``memory.max`` and
``pids.max`` where those controllers are enabled for the new group. Where they are not, the v1
``memory`` and ``pids`` hierarchies are used if mounted and writable (``memory.limit_in_bytes``,
``pids.max``). Nothing here is required: :func:`create` returns None, or a group with fewer
parts, and the runner falls back to sampling the process tree from /proc.
"""

from __future__ import annotations

import functools
import os
import secrets
import signal
import time
from dataclasses import dataclass, field

#: Tests turn cgroups off to exercise the /proc fallback on a machine that has them.
ENABLED = True
#: How long teardown waits for a killed group to empty before giving up on removing it.
EMPTY_TIMEOUT_S = 5.0
PREFIX = "lightlab-"


def _mounts() -> list[tuple[str, str, set[str]]]:
    """(mount point, fs type, super options) of every cgroup mount, from /proc/self/mountinfo."""
    found = []
    try:
        with open("/proc/self/mountinfo", encoding="utf-8", errors="replace") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return found
    for line in lines:
        left, _, right = line.partition(" - ")
        parts, rparts = left.split(), right.split()
        if len(parts) < 5 or len(rparts) < 3 or rparts[0] not in ("cgroup", "cgroup2"):
            continue
        found.append((parts[4].replace("\\040", " "), rparts[0], set(rparts[2].split(","))))
    return found


def _own_paths() -> dict[str, str]:
    """This process's cgroup per hierarchy: "" for v2, else the controller names ("memory")."""
    paths: dict[str, str] = {}
    try:
        with open("/proc/self/cgroup", encoding="utf-8", errors="replace") as fh:
            for line in fh.read().splitlines():
                _, controllers, path = line.split(":", 2)
                for name in controllers.split(",") if controllers else [""]:
                    paths[name] = path
    except (OSError, ValueError):
        pass
    return paths


def _write(path: str, text: str) -> bool:
    try:
        with open(path, "w", encoding="ascii") as fh:
            fh.write(text)
        return True
    except OSError:
        return False


def _read(path: str) -> str | None:
    try:
        with open(path, encoding="ascii", errors="replace") as fh:
            return fh.read()
    except OSError:
        return None


def _make(parent: str, name: str) -> str | None:
    path = os.path.join(parent, name)
    try:
        os.mkdir(path, 0o755)
    except OSError:
        return None
    return path


@dataclass
class Group:
    """The cgroup(s) of one worker. ``v2``: the v2 directory (CPU, kill, maybe memory and
    pids); ``v1``: v1 directories by controller ("memory", "pids"). ``limited``: what is
    capped ("memory", "pids")."""

    v2: str | None = None
    v1: dict[str, str] = field(default_factory=dict)
    limited: set[str] = field(default_factory=set)
    #: ``(memory_bytes, max_procs)`` the group is capped at (where it caps them)
    caps: tuple | None = None
    #: ``cpu.stat`` kept open: a run samples it every few milliseconds (pread, no reopen)
    _cpu_fd: int | None = field(default=None, repr=False, compare=False)
    #: CPU seconds the group had counted when its current run began (:meth:`restart`)
    _cpu_base: float = field(default=0.0, repr=False, compare=False)

    def dirs(self) -> list[str]:
        return [d for d in (self.v2, *self.v1.values()) if d]

    def set_limits(self, memory_bytes: int, max_procs: int) -> None:
        """Cap the group at ``memory_bytes`` and ``max_procs`` (where it caps them at all)."""
        self.caps = (memory_bytes, max_procs)
        if "memory" in self.v1:
            directory = self.v1["memory"]
            _write(os.path.join(directory, "memory.limit_in_bytes"), str(memory_bytes))
            _write(os.path.join(directory, "memory.memsw.limit_in_bytes"), str(memory_bytes))
        elif "memory" in self.limited:
            _write(os.path.join(self.v2, "memory.max"), str(memory_bytes))
        if "pids" in self.limited:
            directory = self.v1.get("pids") or self.v2
            _write(os.path.join(directory, "pids.max"), str(max_procs))

    def enter(self) -> None:
        """Move the calling process into every part (run in the child before exec)."""
        pid = str(os.getpid())
        for directory in self.dirs():
            with open(os.path.join(directory, "cgroup.procs"), "w", encoding="ascii") as fh:
                fh.write(pid)

    @property
    def counts_cpu(self) -> bool:
        return self.v2 is not None

    def cpu_seconds(self) -> float:
        """CPU seconds (user + system) of every process that was ever in the group during
        its current run (since it was made, or since :meth:`restart`)."""
        return self._usage() - self._cpu_base

    def _usage(self) -> float:
        text = self._cpu_stat() if self.v2 else None
        for line in (text or "").splitlines():
            key, _, value = line.partition(" ")
            if key == "usage_usec":
                return int(value) / 1e6
        return 0.0

    def restart(self, memory_bytes: int, max_procs: int) -> bool:
        """Make an emptied group ready for another run of the same submission, capped at
        ``memory_bytes`` and ``max_procs`` as it is, its CPU counted from now; False (the
        group unchanged) where a process is still in it or its caps differ (a lower memory
        cap may not take while the last run's page cache is still charged to the group)."""
        if self.caps != (memory_bytes, max_procs) or self.pids():
            return False
        self._cpu_base = self._usage()
        return True

    def _cpu_stat(self) -> str | None:
        try:
            if self._cpu_fd is None:
                self._cpu_fd = os.open(os.path.join(self.v2, "cpu.stat"),
                                       os.O_RDONLY | os.O_CLOEXEC)
            return os.pread(self._cpu_fd, 1 << 16, 0).decode("ascii", "replace")
        except OSError:
            return None

    def pids(self) -> list[int]:
        found: set[int] = set()
        for directory in self.dirs():
            text = _read(os.path.join(directory, "cgroup.procs")) or ""
            found.update(int(v) for v in text.split() if v.isdigit())
        return sorted(found)

    def kill(self) -> None:
        """SIGKILL every process in the group (``cgroup.kill``, else one by one, repeated)."""
        if self.v2 and _write(os.path.join(self.v2, "cgroup.kill"), "1"):
            pass
        deadline = time.monotonic() + EMPTY_TIMEOUT_S
        while time.monotonic() < deadline:
            left = self.pids()
            if not left:
                return
            for pid in left:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
            time.sleep(0.005)

    def remove(self) -> None:
        """Kill what is left and remove the directories (nothing stays in the kernel)."""
        self.kill()
        if self._cpu_fd is not None:
            os.close(self._cpu_fd)
            self._cpu_fd = None
        for directory in self.dirs():
            deadline = time.monotonic() + EMPTY_TIMEOUT_S
            while True:
                try:
                    os.rmdir(directory)
                    break
                except FileNotFoundError:
                    break
                except OSError:
                    if time.monotonic() >= deadline:
                        break
                    time.sleep(0.01)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@functools.lru_cache(maxsize=1)
def sweep_stale() -> int:
    """Remove groups left by graders that are gone (killed with ``kill -9``): their name
    carries the grader's pid. Only empty groups are removed (a grader in another pid
    namespace looks dead from here, but its groups hold live workers). Once per process;
    returns how many were removed."""
    removed = 0
    for mount, _, _ in _mounts():
        for current, dirs, _ in os.walk(mount):
            for name in [d for d in dirs if d.startswith(PREFIX)]:
                pid = name[len(PREFIX):].split("-", 1)[0]
                directory = os.path.join(current, name)
                if (pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid))
                        and not (_read(os.path.join(directory, "cgroup.procs")) or "").split()):
                    try:
                        os.rmdir(directory)
                        removed += 1
                    except OSError:
                        pass
            dirs[:] = [d for d in dirs if not d.startswith(PREFIX)]
    return removed


@functools.lru_cache(maxsize=1)
def _layout(pid: int) -> tuple[list[tuple[str, str, set[str]]], dict[str, str]]:
    """The cgroup mounts and this process's own groups, read once per process (``pid``: a
    forked child reads them again); :func:`create` makes a group per module run."""
    return _mounts(), _own_paths()


def create(memory_bytes: int, max_procs: int) -> Group | None:
    """A fresh group for one worker, capped at ``memory_bytes`` and ``max_procs`` where the
    controllers allow; None where no cgroup can be created here."""
    if not ENABLED:
        return None
    sweep_stale()
    group = _create(*_layout(os.getpid()), memory_bytes, max_procs)
    if group is None:  # moved or remounted since the layout was read: read it again
        _layout.cache_clear()
        group = _create(*_layout(os.getpid()), memory_bytes, max_procs)
    return group


def _create(mounts, own, memory_bytes: int, max_procs: int) -> Group | None:
    name = f"{PREFIX}{os.getpid()}-{secrets.token_hex(6)}"
    group = Group()
    for mount, kind, _ in mounts:
        if kind == "cgroup2" and group.v2 is None:
            here = own.get("", "/")
            for parent in dict.fromkeys([mount, mount + here.rstrip("/")]):
                group.v2 = _make(parent, name)
                if group.v2:
                    break
            if group.v2 is None:
                continue
            enabled = set((_read(os.path.join(group.v2, "cgroup.controllers")) or "").split())
            if "memory" in enabled and _write(os.path.join(group.v2, "memory.max"),
                                              str(memory_bytes)):
                _write(os.path.join(group.v2, "memory.swap.max"), "0")
                group.limited.add("memory")
            if "pids" in enabled and _write(os.path.join(group.v2, "pids.max"), str(max_procs)):
                group.limited.add("pids")
    for mount, kind, options in mounts:
        for controller in ("memory", "pids"):
            if kind != "cgroup" or controller not in options or controller in group.limited:
                continue
            parent = mount + own.get(controller, "/").rstrip("/")
            directory = _make(parent, name)
            if directory is None:
                continue
            if controller == "memory":
                ok = _write(os.path.join(directory, "memory.limit_in_bytes"), str(memory_bytes))
                _write(os.path.join(directory, "memory.memsw.limit_in_bytes"), str(memory_bytes))
            else:
                ok = _write(os.path.join(directory, "pids.max"), str(max_procs))
            if ok:
                group.v1[controller] = directory
                group.limited.add(controller)
            else:
                os.rmdir(directory)
    if not group.dirs():
        return None
    group.caps = (memory_bytes, max_procs)
    return group


def leftovers(pid: int | None = None) -> list[str]:
    """Groups that process ``pid`` (default: this one) created and that are still present
    under a cgroup mount (tests: none after a run)."""
    mine = f"{PREFIX}{os.getpid() if pid is None else pid}-"
    found = []
    for mount, _, _ in _mounts():
        for current, dirs, _ in os.walk(mount):
            found += [os.path.join(current, d) for d in dirs if d.startswith(mine)]
            dirs[:] = [d for d in dirs if not d.startswith(PREFIX)]
    return found
