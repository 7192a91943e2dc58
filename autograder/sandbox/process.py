"""One worker process tree: starting it in its isolation level, reading its CPU time and exit
status, killing it."""

from __future__ import annotations

import json
import os
import resource
import selectors
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from autograder.sandbox import cgroup, keyring, tmpfs, uiddrop
from autograder.sandbox import isolation as iso
from autograder.sandbox.limits import Limits, SandboxError
from autograder.sandbox.proctree import (
    CLK_TCK,
    REAP_TIMEOUT_S,
    RUN_TOKEN_VAR,
    TreeSampler,
    kill_session,
    kill_token,
    kill_uid,
    nproc_limit,
    start_ticks,
)
from autograder.sandbox.protocol import ReplyReader

#: A worker has this long to start (bwrap + interpreter + NumPy import) and say hello; a
#: loaded two-core machine needs about a second, so 30 s only trips on a broken sandbox.
STARTUP_TIMEOUT_S = 30.0


def read_child_pid(info_r: int) -> int | None:
    """bwrap's --info-fd JSON: the outer pid of the sandbox's pid 1."""
    data = b""
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    try:
        while time.monotonic() < deadline:
            try:
                return int(json.loads(data)["child-pid"])
            except (ValueError, KeyError):
                pass
            sel = selectors.DefaultSelector()
            sel.register(info_r, selectors.EVENT_READ)
            ready = sel.select(max(deadline - time.monotonic(), 0))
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


#: Every worker started and not yet killed (with its run token), so that an interrupted grader
#: can end them all at once; and whether grading was interrupted (then no worker starts).
_LIVE: dict[Worker, str] = {}
_LIVE_LOCK = threading.Lock()
_INTERRUPTED = threading.Event()


def interrupt() -> None:
    """Stop grading now: refuse new workers, then kill every live worker's process tree.

    The flag is set before anything is killed, so a run that saw a worker die under it can
    tell (:func:`interrupted`) that its results are not the student's."""
    _INTERRUPTED.set()
    with _LIVE_LOCK:
        live = list(_LIVE.items())
    for worker, token in live:
        worker.kill(token)


def interrupted() -> bool:
    """Whether :func:`interrupt` was called since the last :func:`reset_interrupt`."""
    return _INTERRUPTED.is_set()


def reset_interrupt() -> None:
    _INTERRUPTED.clear()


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


class Worker:
    """One worker process tree and the grader's ends of its three pipes."""

    def __init__(self, mode: str, run_dir: Path, sub_dir: Path, limits: Limits,
                 uid: int | None, token: str) -> None:
        if _INTERRUPTED.is_set():
            raise SandboxError("grading was interrupted")
        self.mode = mode
        self.uid = uid
        self.tmp_dir: str | None = None  # a tmpfs mounted by the grader (bubblewrap, root)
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
        config = {"req": req_r, "res": res_w, "uid": uid, "seccomp": iso.seccomp_filter(),
                  "rlimits": {"RLIMIT_NPROC": nproc_limit(uid, limits.max_procs)}}
        if mode == iso.BUBBLEWRAP:
            info_r, info_w = os.pipe2(os.O_CLOEXEC)
            keep.append(info_w)
            env.update(HOME="/tmp", TMPDIR="/tmp")
            config.update(path=iso.SANDBOX_SUBMISSION, site=iso.SANDBOX_SITE)
            self.tmp_dir = tempfile.mkdtemp(prefix="tmp-", dir=run_dir)
            if not tmpfs.mount(self.tmp_dir, iso.SANDBOX_TMP_BYTES):
                os.rmdir(self.tmp_dir)
                self.tmp_dir = None
            prefix = iso.bwrap_prefix(shutil.which("bwrap") or "bwrap", str(sub_dir),
                                      info_fd=info_w, as_root=os.geteuid() == 0,
                                      tmp_dir=self.tmp_dir)
            script = iso.SANDBOX_WORKER
            if mode in iso.LANDLOCKED:
                config["landlock"] = iso.bubblewrap_landlock_rules()
        else:
            home = Path(tempfile.mkdtemp(prefix="home-", dir=run_dir))  # fresh per worker
            closed = mode in iso.LANDLOCKED and iso.landlock_abi() >= 1
            writable = None  # with Landlock: the one writable folder, or none
            if tmpfs.mount(str(home), iso.SANDBOX_TMP_BYTES):  # root: bytes and inodes capped
                self.tmp_dir = writable = str(home)
            if uid is not None:
                os.chown(home, uid, uid)
            env.update(HOME=str(home), TMPDIR=str(home), **{RUN_TOKEN_VAR: token})
            site = (uiddrop.private_site(run_dir) if mode in (iso.UIDDROP, iso.LANDLOCK)
                    else lay.site)
            config.update(path=str(sub_dir), site=site)
            if closed:
                config["landlock"] = iso.landlock_rules(
                    submission=str(sub_dir), site=site,
                    numpy_dirs=[os.path.join(lay.site, n) for n in iso.numpy_entries(lay.site)],
                    tmp=writable)
            prefix = [shutil.which("unshare") or "unshare", *iso.UNSHARE_ARGS, "--"] if (
                mode == iso.UNSHARE) else []
            script = str(iso.WORKER_SCRIPT)
        command = [*prefix, lay.python, "-I", "-S", "-B", "-u", script, json.dumps(config)]

        self.group = cgroup.create(limits.tree_memory_bytes, limits.max_procs)
        group = self.group
        keyring.prepare()

        def set_limits() -> None:  # runs in the child between fork and exec
            if group is not None:
                group.enter()  # before exec: every process of the worker is counted
            keyring.join_fresh_session()  # not the grader's keyring: nothing shared or kept
            # the grader's pool threads block SIGINT/SIGTERM; the student's code gets the
            # default mask back (the child is in its own session already: no terminal signal)
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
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
        except (OSError, subprocess.SubprocessError) as exc:
            for fd in (req_r, res_w, out_w, info_r, info_w, self.req_w, self.res_r, self.out_r):
                if fd is not None:
                    os.close(fd)
            if self.group is not None:
                self.group.remove()
            if self.tmp_dir is not None:
                tmpfs.unmount(self.tmp_dir)
            raise SandboxError(f"could not start the worker: {exc}") from None
        finally:
            for fd in (req_r, res_w, out_w, info_w):
                if fd is not None:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
        self.sampler = TreeSampler(self.proc.pid)
        #: the session every process of the run stays in (its leader's start, for the kill)
        self.session_start = start_ticks(self.proc.pid)
        with _LIVE_LOCK:
            _LIVE[self] = token
        if _INTERRUPTED.is_set():  # interrupted while this one was starting
            self.kill(token)
            raise SandboxError("grading was interrupted")
        for fd in (self.req_w, self.res_r, self.out_r):
            os.set_blocking(fd, False)
        if info_r is not None:
            self.inner_pid = read_child_pid(info_r)
        elif mode == iso.UNSHARE:
            self.inner_pid = self._first_child()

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
            code > 128 and self.mode not in (iso.RLIMITS, iso.UIDDROP, iso.LANDLOCK)) else None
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
        if self.group is not None:
            self.group.kill()  # every process ever started in it, wherever it went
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
        if self.mode in (iso.RLIMITS, iso.UIDDROP, iso.LANDLOCK):  # no pid namespace
            if self.uid is not None:
                kill_uid(self.uid)
            else:  # the session holds every process, whatever became of its environment
                if getattr(self, "session_start", None) is not None:
                    kill_session(self.proc.pid, self.session_start)
                kill_token(token)
        try:
            self.proc.wait(timeout=REAP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        with _LIVE_LOCK:
            _LIVE.pop(self, None)

    def cpu_seconds(self) -> float:
        """CPU seconds used so far by every process of this worker: its cgroup's ``cpu.stat``
        where there is one, else the process tree sampled from /proc (:class:`TreeSampler`)."""
        if self.group is not None and self.group.counts_cpu:
            return self.group.cpu_seconds()
        return self.sampler.ticks() / CLK_TCK

    def close(self) -> None:
        if self.group is not None:
            self.group.remove()
            self.group = None
        if self.tmp_dir is not None:
            tmpfs.unmount(self.tmp_dir)
            self.tmp_dir = None
        for fd in (self.req_w, self.res_r, self.out_r):
            try:
                os.close(fd)
            except OSError:
                pass

