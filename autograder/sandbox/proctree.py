"""Process-tree accounting and kill helpers: the CPU time of a worker's processes read from
/proc, RLIMIT_NPROC headroom, and killing what a run left behind."""

from __future__ import annotations

import os
import signal
import subprocess

from autograder.sandbox import isolation as iso

#: How long teardown waits for killed processes to be reaped before escalating.
REAP_TIMEOUT_S = 5.0
#: Environment variable carrying a per-run token, used in the "rlimits" mode to find leftovers.
RUN_TOKEN_VAR = "LIGHTLAB_SANDBOX_RUN"
#: Kernel clock ticks per second, the unit of the times in /proc/<pid>/stat.
CLK_TCK = os.sysconf("SC_CLK_TCK")
#: At most this many processes are visited per CPU sample (RLIMIT_NPROC keeps a worker far
#: below it); a guard against pid reuse racing the walk.
MAX_TREE_PROCS = 4096


def _children(pid: int) -> list[int]:
    """Direct children of every thread of ``pid`` (a thread's children are listed per thread)."""
    found: list[int] = []
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return found
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/children", "rb") as handle:
                found += [int(v) for v in handle.read().split()]
        except (OSError, ValueError):
            continue
    return found


def _stat_fields(pid: int) -> list[bytes] | None:
    """The fields of /proc/<pid>/stat from field 3 (state) on, or None if it is gone.

    The kernel writes that file; only the command name in it (in parentheses, up to 16 bytes)
    is the process's own choice, so the fields are counted from the LAST ")".
    """
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            text = handle.read()
    except OSError:
        return None
    return text[text.rfind(b")") + 2:].split()


class TreeSampler:
    """CPU ticks of the process tree under ``root`` (the process the grader started: bwrap,
    unshare or the worker), remembering every process it ever saw.

    Each live process counts its own user + system time (all its threads) plus its reaped
    children's (``cutime``/``cstime``), so a waited-for child counts once, running or reaped;
    in a pid namespace orphans go to its init (which reaps them, or, where the worker is the
    init, keeps them as zombies, whose times stay readable), so they are counted too. But a
    child whose parent ignores SIGCHLD is reaped by the kernel and its time appears in
    nobody's ``cutime``: the live tree forgets it the moment it exits. Each sample therefore also
    keeps the largest own time (user + system, no children) seen for each process (keyed by
    pid and start time, so a reused pid is a new process); the tree's CPU is the larger of
    the live tree's total and the sum over every process ever seen. Both are lower bounds;
    what escapes is a child's time after its last sample (at most one poll,
    :data:`runner.CPU_POLL_S`), so many short-lived unwaited children can still hide CPU
    until the wall-clock stop, and in the "rlimits" mode an orphan leaves the tree.
    """

    def __init__(self, root: int) -> None:
        self.root = root
        self.own: dict[tuple[int, bytes], int] = {}

    def ticks(self) -> int:
        total = 0
        seen: set[int] = set()
        todo = [self.root]
        while todo and len(seen) < MAX_TREE_PROCS:
            pid = todo.pop()
            if pid in seen:
                continue
            seen.add(pid)
            fields = _stat_fields(pid)
            if fields is None or len(fields) < 20:
                continue
            try:
                own = int(fields[11]) + int(fields[12])
                total += own + int(fields[13]) + int(fields[14])
            except ValueError:
                continue
            key = (pid, fields[19])
            self.own[key] = max(self.own.get(key, 0), own)
            todo += _children(pid)
        return max(total, sum(self.own.values()))


def user_tasks(uid: int) -> int:
    """How many tasks (processes and threads) have real uid ``uid``: what RLIMIT_NPROC counts."""
    count = 0
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/status", "rb") as handle:
                fields = dict(line.split(b":", 1) for line in handle.read().splitlines()
                              if b":" in line)
            if int(fields[b"Uid"].split()[0]) == uid:
                count += int(fields[b"Threads"])
        except (OSError, KeyError, ValueError, IndexError):
            continue  # gone meanwhile, or a kernel thread without the fields
    return count


def nproc_limit(uid: int | None, max_procs: int) -> int:
    """The worker's RLIMIT_NPROC: ``max_procs`` for a private uid, else the grader user's task
    count now plus ``max_procs``.

    Limitations of the second case: the kernel counts every task of that user, so the student's
    headroom shrinks if the user's other processes grow meanwhile (and a fork bomb in one run
    eats into what parallel runs started later may fork); inside a user namespace (rootless
    bubblewrap) the kernel counts only the namespace's tasks, so the cap is looser by the user's
    task count. The kernel ignores the limit entirely for root and for CAP_SYS_RESOURCE or
    CAP_SYS_ADMIN holders, which is why root-started runs use a private uid.
    """
    if uid is not None:
        return max_procs
    return user_tasks(os.getuid()) + max_procs


def kill_uid(uid: int) -> None:
    """SIGKILL every process of ``uid`` at once: kill(-1) from a helper running as that uid."""
    code = "import os\ntry:\n    os.kill(-1, 9)\nexcept OSError:\n    pass\n"
    try:
        subprocess.run([iso.layout().python, "-I", "-S", "-c", code], user=uid, group=uid,
                       extra_groups=[], env={}, stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=REAP_TIMEOUT_S, cwd="/")
    except (OSError, subprocess.SubprocessError):
        pass


def _session_and_start(pid: str) -> tuple[int, int] | None:
    """(session id, start time in ticks) of a process, from ``/proc/PID/stat``."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            data = handle.read()
    except OSError:
        return None
    fields = data[data.rfind(b")") + 2:].split()  # after "pid (comm) "
    try:
        return int(fields[3]), int(fields[19])
    except (IndexError, ValueError):
        return None


def start_ticks(pid: int) -> int | None:
    """When process ``pid`` started (ticks since boot), or None once it is gone."""
    found = _session_and_start(str(pid))
    return found[1] if found else None


def _kill_matching(matches) -> None:
    """SIGKILL every other process for which ``matches(pid_text)`` holds, repeated until a
    pass finds none (at most three passes: what forks meanwhile is found by the next)."""
    me = os.getpid()
    for _ in range(3):
        found = False
        for entry in os.listdir("/proc"):
            if not entry.isdigit() or int(entry) == me:
                continue
            try:
                if matches(entry):
                    os.kill(int(entry), signal.SIGKILL)
                    found = True
            except OSError:
                continue
        if not found:
            return


def kill_session(sid: int, since: int) -> None:
    """SIGKILL every process of session ``sid`` started at or after ``since`` (ticks since
    boot: the session leader's own start, so a later session that reuses the number after
    the leader is gone is not it). Student code cannot leave its worker's session: the
    seccomp filter denies ``setsid``."""
    def matches(entry):
        info = _session_and_start(entry)
        return info is not None and info[0] == sid and info[1] >= since

    _kill_matching(matches)


def kill_token(token: str) -> None:
    """Best effort for the "rlimits" mode without a private uid: kill processes whose initial
    environment still carries the run's token (a child that rewrote it escapes this)."""
    needle = f"{RUN_TOKEN_VAR}={token}".encode()

    def matches(entry):
        with open(f"/proc/{entry}/environ", "rb") as handle:
            return needle in handle.read().split(b"\0")

    _kill_matching(matches)
