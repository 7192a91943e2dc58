"""Run calls into one student module in a fresh, isolated worker process (grader side)."""

from __future__ import annotations

import json
import os
import re
import resource
import secrets
import selectors
import shutil
import signal
import stat
import subprocess
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from autograder.sandbox import isolation as iso
from autograder.sandbox.protocol import (
    MAX_REPLY_BYTES,
    STATUS_ERROR,
    STATUS_HELLO,
    STATUS_VALUES,
    ProtocolError,
    Reply,
    ReplyReader,
    ReplyTooLarge,
    encode_request,
    prepare_call,
)

#: A worker has this long to start (bwrap + interpreter + NumPy import) and say hello; a
#: loaded two-core machine needs about a second, so 30 s only trips on a broken sandbox.
STARTUP_TIMEOUT_S = 30.0
#: How long teardown waits for killed processes to be reaped before escalating.
REAP_TIMEOUT_S = 5.0
#: After the results pipe closes, how long to wait for the worker's exit status.
EXIT_STATUS_WAIT_S = 1.0
#: Caps on the private copy of a submission (intake already keeps only six small modules).
MAX_COPY_BYTES = 32 << 20
MAX_COPY_FILES = 1000
MAX_COPY_DEPTH = 4
#: Private uids for root-started runs are drawn from [2**30, 2**31): far above any real account.
UID_BASE, UID_SPAN = 1 << 30, 1 << 30
#: Environment variable carrying a per-run token, used in the "rlimits" mode to find leftovers.
RUN_TOKEN_VAR = "LIGHTLAB_SANDBOX_RUN"
#: The wall-clock stop of a call is ``max(WALL_PER_CPU * cpu, cpu + WALL_MARGIN_S)`` for a CPU
#: limit ``cpu`` (:func:`wall_stop_s`): a CPU-bound call on two cores shared by three busy
#: processes gets about 2/3 of a core, so 4x leaves room for far worse load, and the 10 s margin
#: covers small limits, where scheduling and page-cache misses weigh most.
WALL_PER_CPU = 4.0
WALL_MARGIN_S = 10.0
#: While a call runs, the grader reads its process tree's CPU time this often: a call is
#: stopped at most about two polls after crossing its CPU limit.
CPU_POLL_S = 0.025
#: A call is stopped while running only when this many consecutive polls saw it over its CPU
#: limit: one sample can count a just-reaped child twice (its own line read before the reap,
#: its parent's cumulative line after it).
CPU_OVER_POLLS = 2
#: Kernel clock ticks per second, the unit of the times in /proc/<pid>/stat.
CLK_TCK = os.sysconf("SC_CLK_TCK")
#: At most this many processes are visited per CPU sample (RLIMIT_NPROC keeps a worker far
#: below it); a guard against pid reuse racing the walk.
MAX_TREE_PROCS = 4096

_MODULE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class SandboxError(RuntimeError):
    """The sandbox itself failed (not the student's code): the run cannot be graded."""


@dataclass(frozen=True)
class Limits:
    """Resource limits for one :func:`run_module` call.

    A call is judged by the CPU time its worker's process tree spent on it, which does not
    depend on the machine's load, so the same code gets the same verdict on a busy machine as
    on an idle one; a wall-clock stop, much larger, catches calls that sleep or block.

    Attributes
    ----------
    call_timeout_s : float
        Wall-clock stop for one call (and for importing the module): a call that sleeps or
        blocks, using no CPU, is stopped here. Default 40 s = :func:`wall_stop_s` of the
        default ``call_cpu_s``. On expiry (as for ``call_cpu_s``) the worker's whole process
        tree is killed and a fresh worker serves the remaining calls.
    total_timeout_s : float
        Wall-clock seconds for the whole run; calls not started by then are not run.
    cpu_s : int
        ``RLIMIT_CPU`` of each worker process (SIGXCPU kills it at the limit).
    memory_bytes : int
        ``RLIMIT_AS`` (address space) of each worker process.
    file_bytes : int
        ``RLIMIT_FSIZE``: the largest file a worker may write (in its private /tmp).
    max_procs : int
        ``RLIMIT_NPROC`` (processes and threads) headroom. Started as root, every run has a
        private uid and the limit is exactly ``max_procs``. Otherwise the worker runs as the
        grader's own user, whose tasks the kernel counts together: the limit is that user's
        task count at worker start plus ``max_procs`` (see :func:`nproc_limit`).
    output_bytes : int
        Cap on the captured stdout+stderr kept for feedback; the rest is read and dropped.
    max_reply_bytes : int
        Payload cap of one call's return value (sum of its ``.npy`` blobs; a call may set its
        own with ``Call.max_reply_bytes``). 32 MiB holds a 16x supersampled 256x256 float64
        G-buffer; grading itself returns at most about 1 MB per call.
    max_total_reply_bytes : int
        Cap on the return values kept for the whole run: once it is spent, a call returning
        more fails (one line), so the grader never holds more than this per run whatever the
        student returns, however many calls there are.
    call_cpu_s : float
        CPU seconds (user + system) that one call (and the import) may use, summed over the
        worker's process tree: its live processes plus the children they reaped, read by the
        grader from ``/proc/<pid>/stat`` before and after the call and every
        :data:`CPU_POLL_S` while it runs (never reported by the worker). A call over it fails
        as timed out, "used more than N s of CPU time"; one still running is killed with its
        worker. A process that leaves the tree (re-parented outside the pid namespace, only
        possible in the "rlimits" mode) is not counted; ``cpu_s`` still caps it.
    """

    call_timeout_s: float = 40.0
    total_timeout_s: float = 120.0
    cpu_s: int = 120
    memory_bytes: int = 2 << 30
    file_bytes: int = 16 << 20
    max_procs: int = 64
    output_bytes: int = 64 << 10
    max_reply_bytes: int = 32 << 20
    max_total_reply_bytes: int = 64 << 20
    call_cpu_s: float = 10.0

    def __post_init__(self) -> None:
        for name in ("call_timeout_s", "total_timeout_s", "call_cpu_s"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"Limits.{name}: expected a positive number, got {value!r}")
        for name in ("cpu_s", "memory_bytes", "file_bytes", "max_procs", "output_bytes",
                     "max_reply_bytes", "max_total_reply_bytes"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                raise ValueError(f"Limits.{name}: expected a positive int, got {value!r}")
        if self.max_reply_bytes > MAX_REPLY_BYTES:
            raise ValueError(f"Limits.max_reply_bytes: expected at most {MAX_REPLY_BYTES}, "
                             f"got {self.max_reply_bytes}")

    def with_call_timeout(self, call_timeout_s: float) -> Limits:
        """These limits with the wall-clock stop ``call_timeout_s`` and the CPU limit scaled in
        proportion (a check group that needs a larger budget keeps the ratio of the two)."""
        return replace(self, call_timeout_s=call_timeout_s,
                       call_cpu_s=self.call_cpu_s * call_timeout_s / self.call_timeout_s)


def wall_stop_s(call_cpu_s: float) -> float:
    """The wall-clock stop that goes with a per-call CPU limit (see :data:`WALL_PER_CPU`)."""
    return max(WALL_PER_CPU * call_cpu_s, call_cpu_s + WALL_MARGIN_S)


@dataclass(frozen=True)
class Call:
    """One call into the student's module: ``module.function(*args, **kwargs)``.

    Argument values: NumPy numeric arrays, Python int/float/bool/str/None, or tuples/lists of
    numbers (sent as arrays). Nothing else crosses into the worker. ``max_reply_bytes``
    overrides ``Limits.max_reply_bytes`` for this call (at most ``protocol.MAX_REPLY_BYTES``);
    the run's ``Limits.max_total_reply_bytes`` still applies.
    """

    function: str
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    max_reply_bytes: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.function, str) or not _MODULE_NAME.match(self.function):
            raise ValueError(f"Call.function: expected a Python identifier, got {self.function!r}")
        cap = self.max_reply_bytes
        if cap is not None and (not isinstance(cap, int) or isinstance(cap, bool)
                                or not 0 < cap <= MAX_REPLY_BYTES):
            raise ValueError(f"Call.max_reply_bytes: expected None or an int in 1.."
                             f"{MAX_REPLY_BYTES}, got {cap!r}")


@dataclass(frozen=True)
class CallResult:
    """What one call gave back.

    Attributes
    ----------
    ok : bool
        True when the function returned and every returned value is a numeric array.
    values : tuple of ndarray
        The return value as plain ``np.ndarray`` (bool/int/uint/float dtypes, native byte
        order): a single array-like gives a 1-tuple, a tuple/list one array per element.
        Empty unless ``ok``. Shapes and finiteness are for the grader to check.
    error : str or None
        One line for the student when not ``ok`` (exception, wrong type, timeout, crash).
    timed_out : bool
        True when the call used more than ``Limits.call_cpu_s`` of CPU time, reached the
        wall-clock stop ``Limits.call_timeout_s``, or the run's total budget ran out.
    seconds : float
        Wall-clock time from sending the call to its reply, measured by the grader.
    warnings : int
        How many Python warnings (NumPy's floating-point RuntimeWarnings included) the call
        raised, counted by the worker with the "always" filter (repeats count). Warnings the
        student's own code filters away (``np.errstate``, ``np.seterr``,
        ``warnings.simplefilter("ignore")``) are not counted; a student can also forge this
        count like any reply, so it only ever costs marks, never earns them. 0 when the worker
        gave no reply (timeout, crash).
    cpu_seconds : float
        CPU time (user + system) the worker's process tree spent on the call, measured by the
        grader from ``/proc`` (resolution: one kernel clock tick, usually 10 ms). 0 for a
        call that was not run.
    """

    ok: bool
    values: tuple[np.ndarray, ...]
    error: str | None
    timed_out: bool
    seconds: float
    warnings: int = 0
    cpu_seconds: float = 0.0


@dataclass(frozen=True)
class RunResult:
    """The outcome of one :func:`run_module`.

    Attributes
    ----------
    calls : tuple of CallResult
        One per requested call, in order.
    import_error : str or None
        Why the module did not import (exception, exit at import, timeout), else None.
    output : str
        The student's stdout+stderr, capped at ``Limits.output_bytes``: feedback only, never
        parsed.
    isolation : str
        What was actually used: "bubblewrap", "rlimits+unshare" or "rlimits".
    tampered : bool
        True when bytes that the genuine worker never sends appeared on the results pipe
        (an extra frame, a reply for another call, a forged array). Every call is then
        ``ok=False``: the module scores zero.
    """

    calls: tuple[CallResult, ...]
    import_error: str | None
    output: str
    isolation: str
    tampered: bool = False


# --------------------------------------------------------------------------- private copy


def _copy_tree(src: Path, dst: Path, budget: list[int], depth: int = 0) -> None:
    """Copy regular files and directories only (no symlinks, devices, fifos; no __pycache__)."""
    dst.mkdir(mode=0o755)
    with os.scandir(src) as entries:
        for entry in sorted(entries, key=lambda e: e.name):
            if entry.is_symlink() or entry.name == "__pycache__":
                continue
            if entry.is_dir(follow_symlinks=False):
                if depth + 1 < MAX_COPY_DEPTH:
                    _copy_tree(Path(entry.path), dst / entry.name, budget, depth + 1)
                continue
            if not entry.is_file(follow_symlinks=False):
                continue
            budget[1] -= 1
            if budget[1] < 0:
                raise ValueError(f"more than {MAX_COPY_FILES} files")
            fd = os.open(entry.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
            try:
                info = os.fstat(fd)
                if not stat.S_ISREG(info.st_mode):
                    continue
                budget[0] -= info.st_size
                if budget[0] < 0:
                    raise ValueError(f"more than {MAX_COPY_BYTES} bytes")
                with os.fdopen(os.dup(fd), "rb") as reader:
                    data = reader.read(info.st_size + 1)
                if len(data) > info.st_size:
                    raise ValueError(f"{entry.name} grew while being copied")
            finally:
                os.close(fd)
            target = dst / entry.name
            target.write_bytes(data)
            target.chmod(0o444)


def _copy_submission(src: Path, dst: Path) -> str | None:
    if not src.is_dir() or src.is_symlink():
        return f"submission folder {src} does not exist or is not a folder"
    try:
        _copy_tree(src, dst, [MAX_COPY_BYTES, MAX_COPY_FILES])
    except (OSError, ValueError) as exc:
        return f"submission could not be copied: {exc}"
    return None


# --------------------------------------------------------------------------- one worker


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


_SIGNAL_HINTS = {
    "SIGXCPU": " (CPU time limit)",
    "SIGXFSZ": " (file size limit)",
    "SIGSEGV": " (segmentation fault)",
    "SIGKILL": " (killed, possibly for memory)",
}


class _Worker:
    """One worker process tree and the grader's ends of its three pipes."""

    def __init__(self, mode: str, run_dir: Path, sub_dir: Path, limits: Limits,
                 uid: int | None, token: str) -> None:
        self.mode = mode
        self.uid = uid
        self.inner_pid: int | None = None
        self.reader = ReplyReader()
        lay = iso.layout()
        req_r, self.req_w = os.pipe2(os.O_CLOEXEC)
        self.res_r, res_w = os.pipe2(os.O_CLOEXEC)
        self.out_r, out_w = os.pipe2(os.O_CLOEXEC)
        info_r = info_w = None
        keep = [req_r, res_w]
        env = {
            "PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8",
            "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "NUMEXPR_NUM_THREADS": "1", "MPLBACKEND": "Agg",
        }
        config = {"req": req_r, "res": res_w, "uid": uid,
                  "rlimits": {"RLIMIT_NPROC": nproc_limit(uid, limits.max_procs)}}
        if mode == iso.BUBBLEWRAP:
            info_r, info_w = os.pipe2(os.O_CLOEXEC)
            keep.append(info_w)
            env.update(HOME="/tmp", TMPDIR="/tmp")
            config.update(path=iso.SANDBOX_SUBMISSION, site=iso.SANDBOX_SITE)
            prefix = iso.bwrap_prefix(shutil.which("bwrap") or "bwrap", str(sub_dir),
                                      info_fd=info_w, as_root=os.geteuid() == 0)
            script = iso.SANDBOX_WORKER
        else:
            home = Path(tempfile.mkdtemp(prefix="home-", dir=run_dir))  # fresh per worker
            if uid is not None:
                os.chown(home, uid, uid)
            env.update(HOME=str(home), TMPDIR=str(home), **{RUN_TOKEN_VAR: token})
            config.update(path=str(sub_dir), site=lay.site)
            prefix = [shutil.which("unshare") or "unshare", *iso.UNSHARE_ARGS, "--"] if (
                mode == iso.UNSHARE) else []
            script = str(iso.WORKER_SCRIPT)
        command = [*prefix, lay.python, "-I", "-S", "-B", "-u", script, json.dumps(config)]

        def set_limits() -> None:  # runs in the child between fork and exec
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
            resource.setrlimit(resource.RLIMIT_CPU, (limits.cpu_s, limits.cpu_s + 1))
            resource.setrlimit(resource.RLIMIT_AS, (limits.memory_bytes, limits.memory_bytes))
            resource.setrlimit(resource.RLIMIT_FSIZE, (limits.file_bytes, limits.file_bytes))

        try:
            self.proc = subprocess.Popen(
                command, stdin=subprocess.DEVNULL, stdout=out_w, stderr=out_w,
                pass_fds=keep, env=env, cwd=str(sub_dir), start_new_session=True,
                preexec_fn=set_limits,
            )
        except OSError as exc:
            for fd in (req_r, res_w, out_w, info_r, info_w, self.req_w, self.res_r, self.out_r):
                if fd is not None:
                    os.close(fd)
            raise SandboxError(f"could not start the worker: {exc}") from None
        finally:
            for fd in (req_r, res_w, out_w, info_w):
                if fd is not None:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
        for fd in (self.req_w, self.res_r, self.out_r):
            os.set_blocking(fd, False)
        if info_r is not None:
            self.inner_pid = self._read_info(info_r)
        elif mode == iso.UNSHARE:
            self.inner_pid = self._first_child()

    def _read_info(self, info_r: int) -> int | None:
        """bwrap's --info-fd JSON: the outer pid of the sandbox's pid 1."""
        data = b""
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        try:
            while time.monotonic() < deadline:
                try:
                    return int(json.loads(data)["child-pid"])
                except (ValueError, KeyError):
                    pass
                left = deadline - time.monotonic()
                sel = selectors.DefaultSelector()
                sel.register(info_r, selectors.EVENT_READ)
                ready = sel.select(max(left, 0))
                sel.close()
                if not ready:
                    break
                chunk = os.read(info_r, 4096)
                if not chunk:
                    break
                data += chunk
        finally:
            os.close(info_r)
        try:
            return int(json.loads(data)["child-pid"])
        except (ValueError, KeyError):
            return None

    def _first_child(self) -> int | None:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        path = f"/proc/{self.proc.pid}/task/{self.proc.pid}/children"
        while time.monotonic() < deadline and self.proc.poll() is None:
            try:
                children = Path(path).read_text().split()
            except OSError:
                return None
            if children:
                return int(children[0])
            time.sleep(0.002)
        return None

    def exit_text(self, wait_s: float) -> str:
        try:
            code = self.proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:
            return "closed its results pipe"
        signum = -code if code < 0 else code - 128 if (
            code > 128 and self.mode != iso.RLIMITS) else None
        if signum:
            name = _signal_name(signum)
            return f"was killed by {name}{_SIGNAL_HINTS.get(name, '')}"
        if self.mode == iso.UNSHARE and code in (0, 1):
            # util-linux's `unshare --fork` tries to re-raise a signal that killed its child
            # and, failing ("sigprocmask unblock failed"), exits 0 or 1: the signal is lost.
            return ("died without replying (under unshare the cause is not passed on: the CPU "
                    "time limit, a crash or an exit of the student's code)")
        return f"exited with status {code}"

    def kill(self, token: str) -> None:
        """Kill the worker's whole process tree and wait until it is gone."""
        if self.inner_pid is not None and self.proc.poll() is None:
            # pid 1 of the sandbox's pid namespace: its death kills every process inside, and
            # the outer process (bwrap / unshare) reaps it only once the namespace is empty.
            try:
                os.kill(self.inner_pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=REAP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        if self.mode == iso.RLIMITS:
            if self.uid is not None:
                _kill_uid(self.uid)
            else:
                _kill_token(token)
        try:
            self.proc.wait(timeout=REAP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()

    def cpu_seconds(self) -> float:
        """CPU seconds used so far by this worker's process tree (see :func:`tree_cpu_ticks`)."""
        return tree_cpu_ticks(self.proc.pid) / CLK_TCK

    def close(self) -> None:
        for fd in (self.req_w, self.res_r, self.out_r):
            try:
                os.close(fd)
            except OSError:
                pass


def _stat_ticks(pid: int) -> int | None:
    """utime + stime + cutime + cstime of ``pid`` in clock ticks, or None if it is gone.

    The kernel writes /proc/<pid>/stat; only the command name in it (in parentheses, up to 16
    bytes) is the process's own choice, so the fields are counted from the LAST ")".
    """
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            text = handle.read()
    except OSError:
        return None
    fields = text[text.rfind(b")") + 2:].split()
    try:  # fields 14-17 of proc(5), counted from field 3 (state) here
        return sum(int(v) for v in fields[11:15])
    except ValueError:
        return None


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


def tree_cpu_ticks(root: int) -> int:
    """CPU clock ticks of the process tree under ``root`` (``root`` included).

    Each live process counts its own user + system time (all its threads) plus its reaped
    children's (``cutime``/``cstime``), so a child counts once whether it is still running or
    was waited for. In a pid namespace its init (the worker under unshare, bwrap's own init
    under bubblewrap) reaps orphans, so they are counted too; every mode's tree starts at the
    process the grader started (bwrap, unshare or the worker itself).
    """
    total = 0
    seen: set[int] = set()
    todo = [root]
    while todo and len(seen) < MAX_TREE_PROCS:
        pid = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        ticks = _stat_ticks(pid)
        if ticks is None:
            continue
        total += ticks
        todo += _children(pid)
    return total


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


def _kill_uid(uid: int) -> None:
    """SIGKILL every process of ``uid`` at once: kill(-1) from a helper running as that uid."""
    code = "import os\ntry:\n    os.kill(-1, 9)\nexcept OSError:\n    pass\n"
    try:
        subprocess.run([iso.layout().python, "-I", "-S", "-c", code], user=uid, group=uid,
                       extra_groups=[], env={}, stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       timeout=REAP_TIMEOUT_S, cwd="/")
    except (OSError, subprocess.SubprocessError):
        pass


def _kill_token(token: str) -> None:
    """Best effort for the "rlimits" mode without a private uid: kill processes whose initial
    environment still carries the run's token (a child that rewrote it escapes this)."""
    needle = f"{RUN_TOKEN_VAR}={token}".encode()
    for _ in range(3):
        found = False
        for entry in os.listdir("/proc"):
            if not entry.isdigit() or int(entry) == os.getpid():
                continue
            try:
                with open(f"/proc/{entry}/environ", "rb") as handle:
                    if needle in handle.read().split(b"\0"):
                        os.kill(int(entry), signal.SIGKILL)
                        found = True
            except OSError:
                continue
        if not found:
            return


# --------------------------------------------------------------------------- the run


class _Run:
    def __init__(self, limits: Limits, mode: str) -> None:
        self.limits = limits
        self.mode = mode
        self.output = bytearray()
        self.dropped = 0
        self.tampered = False
        self.tamper_reason = ""
        self.token = secrets.token_hex(16)
        self.reply_bytes = 0  # payload bytes of the replies kept so far

    def reply_cap(self, call: Call) -> tuple[int, str]:
        """This call's payload cap and, for the one-line error, where it comes from."""
        own = call.max_reply_bytes or self.limits.max_reply_bytes
        left = max(self.limits.max_total_reply_bytes - self.reply_bytes, 0)
        if left < own:
            return left, (f"what is left of the run's {self.limits.max_total_reply_bytes} "
                          "bytes for return values")
        return own, "the per-call cap"

    def capture(self, data: bytes) -> None:
        room = self.limits.output_bytes - len(self.output)
        if room > 0:
            self.output += data[:room]
        self.dropped += max(0, len(data) - max(room, 0))

    def exchange(self, worker: _Worker, payload: bytes, expect_id: int, deadline: float,
                 cpu_limit: tuple[float, float] | None = None) -> tuple[str, Reply | str | None]:
        """Send one request and wait for its one reply.

        ``cpu_limit``, ``(worker CPU seconds when the request was sent, allowed seconds)``,
        makes the wait read the worker's CPU time every :data:`CPU_POLL_S`.

        Returns ("reply", Reply), ("timeout", None), ("cpu", seconds used), ("died", text),
        ("tampered", text) or ("too_large", ReplyTooLarge) for a reply to this request
        announcing more than ``worker.reader.limit`` payload bytes (dropped before it is
        buffered).
        """
        view = memoryview(payload)
        sel = selectors.DefaultSelector()
        sel.register(worker.res_r, selectors.EVENT_READ, "res")
        sel.register(worker.out_r, selectors.EVENT_READ, "out")
        if view:
            sel.register(worker.req_w, selectors.EVENT_WRITE, "req")
        next_poll = time.monotonic() + CPU_POLL_S
        over = 0
        try:
            while True:
                now = time.monotonic()
                left = deadline - now
                if left <= 0:
                    return "timeout", None
                if cpu_limit is not None:
                    if now >= next_poll:
                        used = worker.cpu_seconds() - cpu_limit[0]
                        over = over + 1 if used > cpu_limit[1] else 0
                        if over >= CPU_OVER_POLLS:
                            return "cpu", round(used, 6)
                        next_poll = now + CPU_POLL_S
                    left = min(left, max(next_poll - now, 0.0))
                events = sorted(sel.select(left), key=lambda e: e[0].data != "req")
                for key, _ in events:
                    if key.data == "req":
                        try:
                            view = view[os.write(worker.req_w, view):]
                        except BrokenPipeError:
                            return "died", worker.exit_text(EXIT_STATUS_WAIT_S)
                        except BlockingIOError:
                            continue
                        if not view:
                            sel.unregister(worker.req_w)
                    elif key.data == "out":
                        data = _read(worker.out_r)
                        if data is None:
                            continue
                        if not data:
                            sel.unregister(worker.out_r)
                        self.capture(data)
                    else:
                        data = _read(worker.res_r)
                        if data is None:
                            continue
                        if not data:
                            return "died", worker.exit_text(EXIT_STATUS_WAIT_S)
                        try:
                            worker.reader.feed(data)
                            reply = worker.reader.take()
                        except ProtocolError as exc:
                            return "tampered", str(exc)
                        except ReplyTooLarge as exc:
                            if view or exc.request_id != expect_id:
                                return "tampered", f"unrequested reply: {exc}"
                            return "too_large", exc
                        if reply is None:
                            continue
                        if view:
                            return "tampered", "a reply arrived before its request was sent"
                        if reply.request_id != expect_id:
                            return "tampered", (
                                f"reply for request {reply.request_id} while waiting for "
                                f"{expect_id}")
                        if worker.reader.buffer:
                            return "tampered", "extra bytes after a reply"
                        return "reply", reply
        finally:
            sel.close()

    def check_quiet(self, worker: _Worker) -> str | None:
        """Bytes on the results pipe while no request is outstanding mean forgery."""
        while True:
            data = _read(worker.res_r)
            if data is None or not data:
                break
            try:
                worker.reader.feed(data)
            except (ProtocolError, ReplyTooLarge) as exc:
                return str(exc)
        if worker.reader.buffer:
            return "unrequested bytes on the results pipe"
        return None

    def drain_output(self, worker: _Worker) -> None:
        deadline = time.monotonic() + EXIT_STATUS_WAIT_S
        while time.monotonic() < deadline:
            data = _read(worker.out_r)
            if data is None:
                time.sleep(0.001)
                continue
            if not data:
                return
            self.capture(data)

    def output_text(self) -> str:
        text = self.output.decode("utf-8", "replace")
        if self.dropped:
            text += f"\n[output truncated: {self.dropped} more bytes not kept]"
        return text


def _read(fd: int) -> bytes | None:
    """Up to 1 MiB from a non-blocking pipe; b"" at EOF, None when nothing is ready."""
    try:
        return os.read(fd, 1 << 20)
    except BlockingIOError:
        return None


def _private_uid() -> int | None:
    """A fresh uid for this run when we are root and the interpreter works for other users."""
    if os.geteuid() != 0:
        return None
    return UID_BASE + secrets.randbelow(UID_SPAN)


def _failed(error: str, seconds: float = 0.0, timed_out: bool = False,
            cpu_seconds: float = 0.0) -> CallResult:
    return CallResult(ok=False, values=(), error=error, timed_out=timed_out, seconds=seconds,
                      cpu_seconds=cpu_seconds)


def _cpu_text(limit: float) -> str:
    return f"used more than {limit:g} s of CPU time"


def _final_cpu(worker: _Worker, start: float, limit: float) -> float:
    """CPU seconds a finished call used; a sample over ``limit`` is taken again and the smaller
    kept (a double-counted child is transient, real CPU time only grows)."""
    used = worker.cpu_seconds() - start
    if used > limit:
        used = min(used, worker.cpu_seconds() - start)
    return max(round(used, 6), 0.0)  # whole ticks: drop the float noise of the difference


def run_module(submission_dir: Path, module: str, calls: Sequence[Call], *,
               limits: Limits = Limits(), isolation: str | None = None) -> RunResult:
    """Import ``module`` from a private copy of ``submission_dir`` in a fresh sandboxed worker
    and run ``calls`` one at a time.

    Parameters
    ----------
    submission_dir : Path
        A flat student folder (``diffuse.py`` ...). Only its regular files are copied.
    module : str
        The module to import, e.g. ``"diffuse"``.
    calls : sequence of Call
        Run in order; a call that times out or crashes the worker costs only that call (a
        fresh worker re-imports the module for the rest).
    limits : Limits
    isolation : str, optional
        Force a level ("bubblewrap", "rlimits+unshare", "rlimits") instead of the best
        available one; used by tests and benchmarks. Asking for more than is available raises
        :class:`SandboxError`.

    Returns
    -------
    RunResult

    Raises
    ------
    SandboxError
        When the sandbox itself cannot start a worker (not the student's fault).
    """
    if not isinstance(module, str) or not _MODULE_NAME.match(module):
        raise ValueError(f"module: expected a Python identifier, got {module!r}")
    calls = tuple(calls)
    for index, call in enumerate(calls):
        if not isinstance(call, Call):
            raise TypeError(f"calls[{index}]: expected a Call, got {type(call).__name__}")
    available = iso.isolation_available()
    mode = available if isolation is None else isolation
    if mode not in iso.LEVELS:
        raise ValueError(f"isolation: expected one of {iso.LEVELS}, got {mode!r}")
    if iso.LEVELS.index(mode) < iso.LEVELS.index(available):
        raise SandboxError(f"isolation {mode!r} requested but only {available!r} works here")
    # Random request ids: a reply can only name a request the worker has already received,
    # so a frame prepared in advance (say by a thread started in an earlier call) is caught.
    ids = [_request_id() for _ in calls]
    payloads = [prepare_call(c.function, c.args, c.kwargs) for c in calls]

    run = _Run(limits, mode)
    total_deadline = time.monotonic() + limits.total_timeout_s
    run_dir = Path(tempfile.mkdtemp(prefix="lightlab-run-"))
    try:
        sub_dir = run_dir / "submission"
        problem = _copy_submission(Path(submission_dir), sub_dir)
        if problem is not None:
            return RunResult(tuple(_failed(problem) for _ in calls), problem, "", mode)
        uid = _private_uid()
        if uid is not None and mode != iso.BUBBLEWRAP and not iso.private_uid_possible():
            uid = None  # the interpreter would be unreadable after the drop
        os.chmod(run_dir, 0o711)
        results: list[CallResult] = []
        import_error = None
        while True:
            worker = _Worker(mode, run_dir, sub_dir, limits, uid, run.token)
            try:
                failure = _start(run, worker, module, limits, total_deadline)
                if failure is not None:
                    if not results:
                        import_error = failure
                    again = " (in a restarted worker)" if results else ""
                    results += [_failed(f"module {module} did not import{again}: {failure}",
                                        timed_out="timed out" in failure)
                                for _ in calls[len(results):]]
                    break
                restart = _serve(run, worker, calls, ids, payloads, results, limits,
                                 total_deadline)
                if not restart:
                    if not run.tampered:
                        quiet = run.check_quiet(worker)
                        if quiet is not None:
                            run.tampered = True
                            run.tamper_reason = quiet
                    break
            finally:
                worker.kill(run.token)
                run.drain_output(worker)
                worker.close()
            if len(results) >= len(calls):
                break
            if time.monotonic() >= total_deadline:
                results += [_failed("not run: the run's total time limit "
                                    f"({limits.total_timeout_s:g} s) was used up",
                                    timed_out=True) for _ in calls[len(results):]]
                break
        if run.tampered:
            reason = f"tampered: {run.tamper_reason}; no result of this module counts"
            results = [_failed(reason, r.seconds, r.timed_out, r.cpu_seconds)
                       for r in results]
            results += [_failed(reason) for _ in calls[len(results):]]
        return RunResult(tuple(results), import_error, run.output_text(), mode, run.tampered)
    finally:
        shutil.rmtree(run_dir, ignore_errors=True)


def _request_id() -> int:
    return 1 + secrets.randbits(62)


def _start(run: _Run, worker: _Worker, module: str, limits: Limits,
           total_deadline: float) -> str | None:
    """Wait for the worker's hello, then import the module; the reason it failed, or None."""
    worker.reader.limit = 0  # hello and import replies carry no values
    kind, got = run.exchange(worker, b"", 0, time.monotonic() + STARTUP_TIMEOUT_S)
    if kind != "reply" or got.status != STATUS_HELLO:
        worker.kill(run.token)
        run.drain_output(worker)
        raise SandboxError(f"the worker did not start ({kind}: {got}); its output: "
                           f"{run.output_text()[-500:]!r}")
    deadline = min(time.monotonic() + limits.call_timeout_s, total_deadline)
    import_id = _request_id()
    cpu_start = worker.cpu_seconds()
    kind, got = run.exchange(worker, encode_request(import_id, "import", module=module),
                             import_id, deadline, (cpu_start, limits.call_cpu_s))
    answered = kind == "reply" and got.status in (STATUS_VALUES, STATUS_ERROR)
    if answered and _final_cpu(worker, cpu_start, limits.call_cpu_s) > limits.call_cpu_s:
        return f"import timed out: it {_cpu_text(limits.call_cpu_s)}"
    if kind == "reply" and got.status == STATUS_VALUES:
        return None
    if kind == "reply" and got.status == STATUS_ERROR:
        return got.message
    if kind == "cpu":
        return f"import timed out: it {_cpu_text(limits.call_cpu_s)}"
    if kind == "timeout":
        return f"import timed out after {limits.call_timeout_s:g} s (wall-clock stop)"
    if kind == "died":
        return f"the worker {got} while importing {module}"
    run.tampered = True
    run.tamper_reason = got if kind == "tampered" else "unexpected reply to the import"
    return f"tampered: {run.tamper_reason}"


def _serve(run: _Run, worker: _Worker, calls: tuple[Call, ...], ids: list[int],
           payloads: list[tuple[dict, list[bytes]]],
           results: list[CallResult], limits: Limits, total_deadline: float) -> bool:
    """Run the remaining calls in ``worker``; True when a fresh worker must take over."""
    while len(results) < len(calls):
        index = len(results)
        quiet = run.check_quiet(worker)
        if quiet is not None:
            run.tampered, run.tamper_reason = True, quiet
            return False
        sent = time.monotonic()
        if sent >= total_deadline:
            results += [_failed("not run: the run's total time limit "
                                f"({limits.total_timeout_s:g} s) was used up", timed_out=True)
                        for _ in calls[index:]]
            return False
        deadline = min(sent + limits.call_timeout_s, total_deadline)
        cap, reason = run.reply_cap(calls[index])
        payload = encode_request(ids[index], "call", prepared=payloads[index],
                                 max_reply_bytes=cap, cap_reason=reason)
        worker.reader.limit = cap
        cpu_start = worker.cpu_seconds()
        kind, got = run.exchange(worker, payload, ids[index], deadline,
                                 (cpu_start, limits.call_cpu_s))
        worker.reader.limit = 0  # nothing may arrive until the next request
        seconds = time.monotonic() - sent
        cpu = got if kind == "cpu" else _final_cpu(worker, cpu_start, limits.call_cpu_s)
        answered = kind == "reply" and got.status in (STATUS_VALUES, STATUS_ERROR)
        if kind == "cpu" or (answered and cpu > limits.call_cpu_s):
            # a reply that came back over the limit is dropped; its worker is idle and stays
            results.append(_failed(f"timed out: the call {_cpu_text(limits.call_cpu_s)}",
                                   seconds, timed_out=True, cpu_seconds=cpu))
            if kind == "cpu":
                return True
            continue
        if kind == "reply" and got.status == STATUS_VALUES:
            run.reply_bytes += got.size
            results.append(CallResult(True, got.values, None, False, seconds, got.warnings,
                                      cpu))
            continue
        if kind == "reply" and got.status == STATUS_ERROR:
            results.append(CallResult(False, (), got.message, False, seconds, got.warnings,
                                      cpu))
            continue
        if kind == "too_large":  # dropped unread; the half-sent frame goes with the worker
            results.append(_failed(f"the return value holds at least {got.announced} bytes; "
                                   f"this call accepts at most {cap} ({reason})", seconds,
                                   cpu_seconds=cpu))
            return True
        if kind == "timeout":
            total = deadline >= total_deadline
            if total:
                text = f"the run's total limit of {limits.total_timeout_s:g} s was reached"
            else:
                text = (f"the call's wall-clock stop of {limits.call_timeout_s:g} s was "
                        f"reached after {cpu:.2f} s of CPU time (sleeping, blocked or "
                        "starved)")
            results.append(_failed(f"timed out: {text}", seconds, timed_out=True,
                                   cpu_seconds=cpu))
            return True
        if kind == "died":
            results.append(_failed(f"the worker {got}", seconds, cpu_seconds=cpu))
            return True
        run.tampered = True
        run.tamper_reason = got if kind == "tampered" else "unexpected hello"
        results.append(_failed("tampered", seconds, cpu_seconds=cpu))
        return False
    return False
