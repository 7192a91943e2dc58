"""A fork server: one bubblewrap sandbox whose worker has imported NumPy once and forks a
fresh process tree for every module run; one per submission, or one per grading thread for
a whole class (:class:`ServerPool`, :meth:`ForkServer.load`).

Starting a worker costs bubblewrap, an interpreter and the NumPy import (about 85 ms of CPU);
grading one submission starts eleven or more. A :class:`ForkServer` starts one sandbox for the
submission (the same bubblewrap command line as a worker's, the submission's private copy at
``/submission``) running :mod:`autograder.sandbox.worker` as a *zygote* that imports NumPy and
then waits for requests. :meth:`ForkServer.run_module` is :func:`~autograder.sandbox.run_module`
with that sandbox: every worker it would have started is instead forked from the zygote, and
the exchange loop, the per-call CPU accounting, the limits and every verdict are the runner's
own, unchanged.

What every module run still gets, as with a sandbox of its own (see the zygote's notes at the
end of ``worker.py``):

* its own process tree: the zygote forks the module's worker as pid 1 of a new pid
  namespace. Still trusted code, it makes new mount and IPC namespaces and a fresh 64 MiB
  ``/tmp``, and waits for its run. Then it sets its own session,
  ``RLIMIT_CORE``/``CPU``/``AS``/``FSIZE`` (from the run's :class:`Limits`), joins a fresh
  session keyring (:mod:`autograder.sandbox.keyring`), drops to the run's private uid, sets
  no-new-privileges, loads the seccomp filter and ``RLIMIT_NPROC``, as a worker started by
  bubblewrap does. One process per run, not an init and a worker: a fork and an exit of the
  zygote's 15 MB image fewer (a trivial run 14 % less CPU). As its namespace's init the worker
  reaps nothing it did not start itself, and ignores the signals it sends itself (see
  ``worker._module_process``; the CPU limit is the hard one);
* its own cgroup (:mod:`autograder.sandbox.cgroup`, where one can be made): the grader moves
  the worker into it before it runs the module, so ``cpu.stat``, the memory and pids caps
  and ``cgroup.kill`` cover every process of the run, as for a worker of its own (a group
  emptied by a finished run of the same submission serves a later one with the same caps, its
  CPU counted from zero; none serves another submission); elsewhere the CPU time is sampled
  from ``/proc`` over the tree under the worker, to which every orphan of the namespace goes;
* a kill that ends everything at once: the zygote SIGKILLs the worker, the kernel kills its
  whole pid namespace, and the zygote's ``waitpid`` returns only when it is empty, before the
  next module run starts. A worker that ends by itself is reaped as it ends (SIGCHLD wakes the
  zygote), and its wait status goes to the grader. Nothing of one module run (a process, a
  file in ``/tmp``, a SysV or POSIX IPC object) is there for the next, so the check groups
  that keep one check's inputs away from another's worker stay apart.

The zygote runs as root inside the sandbox with ``CAP_SETUID``, ``CAP_SETGID``, (to make
the namespaces) ``CAP_SYS_ADMIN`` and (to kill a worker under its run's uid) ``CAP_KILL``, in
bubblewrap's own pid, network and IPC namespaces, where it sees no process of the host; it
never imports or runs student code, and the module workers, under another uid with no
capabilities and the seccomp filter, cannot signal, trace or see it. It is used only where
that holds: bubblewrap, started as root (:func:`usable`); elsewhere
:func:`~autograder.sandbox.run_module` starts a worker per run as before.
"""

from __future__ import annotations

import array
import contextlib
import itertools
import json
import os
import platform
import resource
import selectors
import shutil
import signal
import socket
import struct
import subprocess
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from autograder.sandbox import cgroup, keyring, process, tmpfs
from autograder.sandbox import isolation as iso
from autograder.sandbox.limits import Call, Limits, RunResult, SandboxError
from autograder.sandbox.process import (
    _SIGNAL_HINTS,
    STARTUP_TIMEOUT_S,
    Worker,
    _signal_name,
    read_child_pid,
)
from autograder.sandbox.proctree import CLK_TCK, REAP_TIMEOUT_S, TreeSampler, nproc_limit
from autograder.sandbox.protocol import ReplyReader
from autograder.sandbox.runner import DEFAULT_LIMITS
from autograder.sandbox.runner import run_module as _run_module
from autograder.sandbox.staging import (
    CompileServer,
    copy_submission,
    empty_folder,
    start_precompile,
)

#: Capabilities the zygote keeps inside the sandbox besides CAP_SETUID and CAP_SETGID: the
#: namespaces and mounts of each run, and the kill of a run's worker, which runs under the
#: run's uid.
ZYGOTE_CAPS = ("CAP_SYS_ADMIN", "CAP_KILL")
_UCRED = struct.Struct("3i")  # pid, uid, gid of SCM_CREDENTIALS
#: How long a run waits beyond the start timeout for a spare's cgroup set-up to finish.
SETUP_WAIT_S = 5.0


def usable() -> bool:
    """Whether module runs can be forked from a zygote here: bubblewrap works and the grader is
    root, so every run gets a private uid (the uid drop is what keeps student code away from
    the zygote), and no tree the sandbox binds lies below ``/tmp``."""
    if os.geteuid() != 0 or iso.isolation_available() != iso.BUBBLEWRAP:
        return False
    # every module run mounts a fresh /tmp, which would hide a tree bound below it
    return not any(iso._under(os.path.realpath(root), "/tmp")
                   for root in iso.layout().bound_roots())


class ForkServer:
    """One sandbox for one submission folder; use as a context manager.

    Parameters
    ----------
    submission_dir : Path
        The flat student folder; its private copy is made once, at start.

    Raises
    ------
    SandboxError
        When the sandbox cannot start (not the student's fault). A submission that cannot be
        copied raises ``ValueError`` with the reason (the caller grades it without the server,
        which reports the reason per call as always).
    """

    def __init__(self, submission_dir: Path) -> None:
        self.submission_dir: Path | None = Path(submission_dir)
        self.run_dir = Path(tempfile.mkdtemp(prefix="lightlab-forkserver-"))
        #: the private copy of the submission served now (bound at /submission)
        self.slot = self.run_dir / "submission"
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        #: the next module run's tree, forked ahead (see :meth:`_prefork`)
        self._spare: _Spare | None = None
        #: cgroups of this submission's finished runs, emptied, for its next runs
        #: (:meth:`_group_for`); removed when another submission is loaded
        self._groups: list = []
        self._groups_lock = threading.Lock()
        self._groups_open = True
        #: messages read while waiting for another id's: id -> (message, sender's pid)
        self._inbox: dict = {}
        #: guards the inbox; one waiting thread at a time reads the control socket
        self._rx = threading.Condition()
        self._reading = False
        self._rx_closed = False
        self.proc: subprocess.Popen | None = None
        self.ctl: socket.socket | None = None
        #: compiles each submission this server serves (one interpreter for all of them)
        self.compiler: CompileServer | None = None
        try:
            sub_dir = self.slot
            problem = copy_submission(self.submission_dir, sub_dir)
            if problem is not None:
                raise ValueError(problem)
            # compiled once here instead of in every module run (a pipeline run imports
            # four), while the sandbox starts
            self.compiler = CompileServer()
            compiling = start_precompile(sub_dir, iso.SANDBOX_SUBMISSION, self.compiler)
            try:
                os.chmod(self.run_dir, 0o711)
                if process.interrupted():
                    raise SandboxError("grading was interrupted")
                self._start(sub_dir)
            finally:
                compiling.wait()
            with process._LIVE_LOCK:  # an interrupted grader kills it with the workers
                process._LIVE[self] = ""
            if process.interrupted():
                raise SandboxError("grading was interrupted")
        except BaseException:
            self.close()
            raise

    def alive(self) -> bool:
        """Whether the sandbox and its zygote are still there to serve another submission."""
        return (self.proc is not None and self.proc.poll() is None and self.ctl is not None
                and not self._rx_closed)

    def load(self, submission_dir: Path) -> None:
        """Serve ``submission_dir`` from now on, in place of the submission served so far.

        The private copy's folder is emptied and filled with the new submission's copy and
        bytecode; the folder itself stays (the sandbox binds it at ``/submission``, read-only
        to every module run). No module run is in progress: each ends with its whole tree
        killed (:class:`ForkedWorker`), and the tree forked ahead for the next run (the
        spare) has not started a worker, so nothing that ran the previous submission's code
        is left, and the zygote, which never imports from the submission, holds none of it.
        The cgroups kept for the previous submission's runs are removed, and a spare put in
        one of them is killed: no group serves two submissions.

        Raises
        ------
        ValueError
            The submission cannot be copied (the server stays usable for the next).
        SandboxError
            The server cannot serve another submission (it is dead, or its copy cannot be
            removed): close it and start another.
        """
        with self._lock:
            self.submission_dir = None  # nothing is served until the copy is whole
            # no cgroup of one submission serves the next: the removed ones, and the one the
            # tree forked ahead was put in, if an earlier run of this submission had it
            spare = self._spare
            if spare is not None and spare.thread is not None:
                spare.thread.join(STARTUP_TIMEOUT_S)
            if spare is not None and spare.reused:
                self._spare = None
                answered = self._kill_tree(spare.id)  # reaped as at a run's end
                spare.close()
                if not answered:
                    self.close()
                    raise SandboxError("the fork server did not answer")
            self._drop_groups(reopen=True)
            if not self.alive():
                raise SandboxError("the fork server is not running")
            try:
                empty_folder(self.slot)
            except OSError as exc:
                raise SandboxError(f"the fork server's copy could not be removed: {exc}") \
                    from None
            problem = copy_submission(Path(submission_dir), self.slot, into=True)
            if problem is not None:
                raise ValueError(problem)
            start_precompile(self.slot, iso.SANDBOX_SUBMISSION, self.compiler).wait()
            if process.interrupted():
                raise SandboxError("grading was interrupted")
            self.submission_dir = Path(submission_dir)

    # -- the zygote ----------------------------------------------------------------------
    def _start(self, sub_dir: Path) -> None:
        lay = iso.layout()
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        ours.setsockopt(socket.SOL_SOCKET, socket.SO_PASSCRED, 1)
        self.ctl = ours
        info_r, info_w = os.pipe2(os.O_CLOEXEC)
        prefix = iso.bwrap_prefix(shutil.which("bwrap") or "bwrap", str(sub_dir),
                                  info_fd=info_w, as_root=True)
        at = prefix.index("--cap-drop") + 2
        prefix[at:at] = [a for cap in ZYGOTE_CAPS for a in ("--cap-add", cap)]
        config = {"zygote": True, "ctl": theirs.fileno(), "site": iso.SANDBOX_SITE,
                  "path": iso.SANDBOX_SUBMISSION, "tmp_bytes": iso.SANDBOX_TMP_BYTES,
                  "tmp_inodes": tmpfs.SANDBOX_TMP_INODES, "seccomp": iso.seccomp_filter(),
                  "landlock": iso.bubblewrap_landlock_rules(),
                  "keyctl": keyring.KEYCTL_NR.get(platform.machine())
                  if keyring.session_keyring_id() is not None else None}
        env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", "LC_ALL": "C.UTF-8",
               "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
               "NUMEXPR_NUM_THREADS": "1", "MPLBACKEND": "Agg", "HOME": "/tmp", "TMPDIR": "/tmp"}
        self.log = open(self.run_dir / "zygote.log", "wb")  # noqa: SIM115 - closed in close()
        command = [*prefix, lay.python, "-I", "-S", "-B", "-u", iso.SANDBOX_WORKER,
                   json.dumps(config)]
        try:
            self.proc = subprocess.Popen(
                command, stdin=subprocess.DEVNULL, stdout=self.log, stderr=self.log,
                pass_fds=[theirs.fileno(), info_w], env=env, cwd=str(sub_dir),
                start_new_session=True,
                preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_CORE, (0, 0)))
        except OSError as exc:
            raise SandboxError(f"could not start the fork server: {exc}") from None
        finally:
            theirs.close()
            os.close(info_w)
        self.inner_pid = read_child_pid(info_r)
        try:
            hello, _ = self._receive(STARTUP_TIMEOUT_S)
        except (EOFError, ValueError):
            hello = None
        if not isinstance(hello, dict) or "hello" not in hello:
            raise SandboxError(f"the fork server did not start; its output: {self._log()!r}")

    def _log(self) -> str:
        try:
            return (self.run_dir / "zygote.log").read_text(errors="replace")[-500:]
        except OSError:
            return ""

    def _receive(self, timeout: float) -> tuple[dict | None, int | None]:
        """One message from the zygote or a module worker, and the sender's host pid; (None,
        None) when none came in ``timeout``. Raises EOFError once the socket is closed."""
        sel = selectors.DefaultSelector()
        sel.register(self.ctl, selectors.EVENT_READ)
        try:
            if not sel.select(timeout):
                return None, None
        finally:
            sel.close()
        msg, ancdata, _, _ = self.ctl.recvmsg(1 << 16, socket.CMSG_SPACE(_UCRED.size))
        pid = None
        for level, kind, data in ancdata:
            if level == socket.SOL_SOCKET and kind == socket.SCM_CREDENTIALS:
                pid = _UCRED.unpack(data[:_UCRED.size])[0]
        if not msg:
            raise EOFError("the fork server's control socket is closed")
        return json.loads(msg), pid

    def _await(self, run_id: int, timeout: float) -> tuple[dict | None, int | None]:
        """The next message about module run ``run_id`` (its worker's ready, the zygote's
        error or kill confirmation); messages about other runs that arrive first are kept for
        their own wait. (None, None) on a timeout or a closed socket.

        Two threads may wait at once (the run being killed, the next run's tree being set up,
        see :class:`_Spare`): one reads the socket, the other waits for what it posts."""
        deadline = time.monotonic() + timeout
        while True:
            with self._rx:
                while True:
                    if run_id in self._inbox:
                        return self._inbox.pop(run_id)
                    left = deadline - time.monotonic()
                    if self._rx_closed or left <= 0:
                        return None, None
                    if not self._reading:
                        break
                    self._rx.wait(left)
                self._reading = True
            msg, pid, closed = None, None, True
            try:
                msg, pid = self._receive(left)  # (None, None): a timeout, seen above next
                closed = False
            except (EOFError, OSError, ValueError):
                pass  # shut down under us (close), or not a message of ours
            finally:
                with self._rx:
                    self._reading = False
                    if closed:
                        self._rx_closed = True
                    elif isinstance(msg, dict) and isinstance(msg.get("id"), int):
                        self._inbox[msg["id"]] = (msg, pid)
                    self._rx.notify_all()

    def _prefork(self, limits: Limits) -> None:
        """Ask the zygote for the next module run's tree now: it is forked (namespaces,
        ``/tmp``, its worker) and put in its cgroup while the current run works, and its worker
        waits until a run takes it (the run's limits and uid are given then, in
        :class:`ForkedWorker`)."""
        if self._spare is None:
            self._spare = _Spare(self, limits)

    def _take_spare(self, limits: Limits) -> _Spare:
        self._prefork(limits)
        spare, self._spare = self._spare, None
        return spare

    def _request(self, request: dict, fds: Sequence[int] = ()) -> None:
        ancdata = [(socket.SOL_SOCKET, socket.SCM_RIGHTS, array.array("i", fds))] if fds else []
        self.ctl.sendmsg([json.dumps(request).encode()], ancdata)

    def fork(self, limits: Limits, uid: int) -> ForkedWorker:
        """A fresh module process tree (the hook's ``start_worker``); one at a time."""
        if process.interrupted():
            raise SandboxError("grading was interrupted")
        if self.proc is None or self.proc.poll() is not None:
            raise SandboxError("the fork server is not running")
        return ForkedWorker(self, limits, uid)

    def _start_worker(self, mode, run_dir, sub_dir, limits, uid, token):
        """The runner's hook (``run_dir()`` makes the run's folder, which only a worker of its
        own sandbox needs)."""
        if mode != iso.BUBBLEWRAP or uid is None:  # no private uid: a sandbox of its own
            return Worker(mode, run_dir(), sub_dir, limits, uid, token)
        return self.fork(limits, uid)

    def run_module(self, submission_dir: Path, module: str, calls: Sequence[Call], *,
                   limits: Limits = DEFAULT_LIMITS) -> RunResult:
        """:func:`autograder.sandbox.run_module` for this server's submission, every worker
        forked from the zygote (``submission_dir`` must be the server's own folder)."""
        if self.submission_dir is None or Path(submission_dir) != self.submission_dir:
            raise ValueError(f"this fork server serves {self.submission_dir}, "
                             f"not {submission_dir}")
        with self._lock:
            # the server's slot is the submission's private copy already: no copy per run
            return _run_module(self.slot, module, calls, limits=limits,
                               isolation=iso.BUBBLEWRAP, start_worker=self._start_worker,
                               copied=True)

    def kill(self, token: str = "") -> None:
        """Kill the whole sandbox now: its pid 1, and with it the zygote and every module
        process (what :func:`autograder.sandbox.process.interrupt` calls)."""
        if self.proc is None or self.proc.poll() is not None:
            return
        try:
            if self.inner_pid:
                os.kill(self.inner_pid, signal.SIGKILL)
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass

    def _kill_tree(self, run_id: int) -> bool:
        """Have the zygote kill module run ``run_id``'s worker (its pid namespace dies with it)
        and reap it; whether the zygote said it did."""
        try:
            self._request({"op": "kill", "id": run_id})
            reply, _ = self._await(run_id, REAP_TIMEOUT_S)
        except OSError:
            return False
        return bool(reply and reply.get("killed"))

    def _group_for(self, memory_bytes: int, max_procs: int):
        """``(group, reused)``: a cgroup for the next run's tree, an emptied one of this
        submission's finished runs with the same caps, its CPU counted from zero, else a
        fresh one (None where none can be made). A run's group is made and removed once or
        twice per submission, not once per run (about 1 ms of the machine's CPU each)."""
        while True:
            with self._groups_lock:
                group = self._groups.pop() if self._groups else None
            if group is None:
                return cgroup.create(memory_bytes, max_procs), False
            if group.restart(memory_bytes, max_procs):
                return group, True
            group.remove()

    def _recycle(self, group) -> None:
        """Keep a finished run's cgroup for the submission's next run (:meth:`_group_for`
        takes it only once it is empty)."""
        with self._groups_lock:
            if self._groups_open and len(self._groups) < 4:
                self._groups.append(group)
                return
        group.remove()

    def _drop_groups(self, reopen: bool = False) -> None:
        with self._groups_lock:
            dropped, self._groups = self._groups, []
            self._groups_open = reopen
        for group in dropped:
            group.remove()

    def close(self) -> None:
        """Kill the whole sandbox (every module process with it) and remove its files."""
        with process._LIVE_LOCK:
            process._LIVE.pop(self, None)
        if getattr(self, "_groups_lock", None) is not None:
            self._drop_groups()
        if getattr(self, "ctl", None) is not None:  # wakes a spare's setup still waiting
            try:
                self.ctl.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        if getattr(self, "_spare", None) is not None:  # its tree dies with the sandbox
            self._spare.close()
            self._spare = None
        if self.proc is not None:
            if self.proc.poll() is None and getattr(self, "inner_pid", None):
                try:
                    os.kill(self.inner_pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            try:
                self.proc.wait(timeout=REAP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.ctl is not None:
            self.ctl.close()
        if getattr(self, "log", None) is not None:
            self.log.close()
        if getattr(self, "compiler", None) is not None:
            self.compiler.close()
            self.compiler = None
        shutil.rmtree(self.run_dir, ignore_errors=True)

    def __enter__(self) -> ForkServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Spare:
    """A module run's process tree asked of the zygote ahead of its run: the pipes of its
    worker, which waits on ``go_w`` for the run's limits and uid.

    A thread of its own waits for the worker's ready and moves it into a cgroup (an emptied
    one of the submission's finished runs with the same caps, else a fresh one) capped with
    the limits of the run that asked for it (the next run's are nearly always the same;
    :meth:`take` adjusts them where not). The move is what costs: the kernel's first cgroup
    migration after a quiet spell waits for an RCU grace period (about 7 ms here), so it is
    done while the current run works, not before the next one starts."""

    def __init__(self, server: ForkServer, limits: Limits) -> None:
        self.server = server
        self.id = next(server._ids)
        self.pid: int | None = None
        self.group = None
        #: the group served an earlier run of the submission (see ForkServer.load)
        self.reused = False
        self.error: str | None = None
        self._limits = (limits.tree_memory_bytes, limits.max_procs)
        self._taken = False
        self.thread: threading.Thread | None = None
        req_r, self.req_w = os.pipe2(os.O_CLOEXEC)
        self.res_r, res_w = os.pipe2(os.O_CLOEXEC)
        self.out_r, out_w = os.pipe2(os.O_CLOEXEC)
        self.status_r, status_w = os.pipe2(os.O_CLOEXEC)
        go_r, self.go_w = os.pipe2(os.O_CLOEXEC)
        try:
            server._request({"op": "fork", "id": self.id}, [req_r, res_w, out_w, status_w, go_r])
        except OSError as exc:
            self.close()
            raise SandboxError(f"the fork server is not running ({exc})") from None
        except BaseException:
            self.close()
            raise
        finally:
            for fd in (req_r, res_w, out_w, status_w, go_r):
                os.close(fd)
        self.thread = threading.Thread(target=self._setup, name=f"lightlab-spare-{self.id}",
                                       daemon=True)
        self.thread.start()

    def _setup(self) -> None:
        try:
            reply, pid = self.server._await(self.id, STARTUP_TIMEOUT_S)
            if reply is None or not reply.get("ready") or not pid:
                why = reply.get("error") if reply else "no answer"
                self.error = (f"the fork server could not start a module process: {why}; "
                              f"its output: {self.server._log()!r}")
                return
            self.pid = pid
            self.group, self.reused = self.server._group_for(*self._limits)
            if self.group is not None:  # the worker, before it runs the module
                for directory in self.group.dirs():
                    with open(os.path.join(directory, "cgroup.procs"), "w") as fh:
                        fh.write(str(pid))
        except BaseException as exc:  # noqa: BLE001 - reported to the run that takes it
            self.error = f"the fork server could not set up a module process: {exc}"

    def take(self, limits: Limits) -> tuple[int, object]:
        """The ready worker's pid and its cgroup (limits set to ``limits``), for one run."""
        self.thread.join(STARTUP_TIMEOUT_S + SETUP_WAIT_S)
        self._taken = True
        if self.thread.is_alive():
            raise SandboxError("the fork server did not start a module process in time; its "
                               f"output: {self.server._log()!r}")
        if self.error is not None:
            raise SandboxError(self.error)
        wanted = (limits.tree_memory_bytes, limits.max_procs)
        if self.group is not None and wanted != self._limits:
            self.group.set_limits(*wanted)
        return self.pid, self.group

    def close(self) -> None:
        """Close the pipes; a tree nobody took loses its cgroup (its worker dies with them)."""
        if self.thread is not None and self.thread.is_alive():
            self.thread.join(STARTUP_TIMEOUT_S)
        if not self._taken and self.group is not None:
            self.group.remove()
            self.group = None
        for fd in (self.req_w, self.res_r, self.out_r, self.status_r, self.go_w):
            try:
                os.close(fd)
            except OSError:
                pass


class ForkedWorker:
    """One module process tree forked by a :class:`ForkServer`; the interface of
    :class:`autograder.sandbox.process.Worker` that the runner uses."""

    def __init__(self, server: ForkServer, limits: Limits, uid: int) -> None:
        self.server = server
        self.uid = uid
        self.reader = ReplyReader()
        self.pid: int | None = None
        self._status: int | None = None
        self.group = None
        self.cpu_s = limits.cpu_s
        spare = server._take_spare(limits)
        self.id = spare.id
        self.req_w, self.res_r, self.out_r, self.status_r = (spare.req_w, spare.res_r,
                                                             spare.out_r, spare.status_r)
        go_w = spare.go_w
        self.sampler: TreeSampler | None = None
        go = {"limits": {"cpu_s": limits.cpu_s, "memory_bytes": limits.memory_bytes,
                         "file_bytes": limits.file_bytes},
              "config": {"uid": uid,
                         "rlimits": {"RLIMIT_NPROC": nproc_limit(uid, limits.max_procs)}}}
        try:
            try:
                pid, self.group = spare.take(limits)
            finally:
                self.pid = spare.pid  # killed below if the take failed after the ready
                if self.group is None:
                    self.group = spare.group
            self.sampler = TreeSampler(pid)
            try:
                os.write(go_w, json.dumps(go).encode())  # less than a pipe's atomic write
            except OSError as exc:  # its worker is gone (the sandbox died under it)
                raise SandboxError(f"the fork server's module process is gone ({exc}); its "
                                   f"output: {server._log()!r}") from None
            server._prefork(limits)  # the next run's tree, forked while this one works
        except BaseException:
            self.kill("")
            self.close()
            raise
        finally:
            os.close(go_w)
        for fd in (self.req_w, self.res_r, self.out_r):
            os.set_blocking(fd, False)

    def _wait_status(self, wait_s: float) -> int | None:
        if self._status is None:
            sel = selectors.DefaultSelector()
            sel.register(self.status_r, selectors.EVENT_READ)
            ready = sel.select(wait_s)
            sel.close()
            if ready:
                data = os.read(self.status_r, 4)
                if len(data) == 4:
                    self._status = struct.unpack("<i", data)[0]
        return self._status

    def exit_text(self, wait_s: float) -> str:
        status = self._wait_status(wait_s)
        if status is None:
            return "closed its results pipe"
        if os.WIFSIGNALED(status):
            name = _signal_name(os.WTERMSIG(status))
            if name == "SIGKILL" and self.cpu_seconds() >= self.cpu_s - 2 / CLK_TCK:
                # the worker is its namespace's init, which ignores SIGXCPU: its CPU limit is
                # the hard one, whose SIGKILL comes at the same second
                return "was killed at its CPU time limit (SIGKILL from RLIMIT_CPU)"
            return f"was killed by {name}{_SIGNAL_HINTS.get(name, '')}"
        return f"exited with status {os.waitstatus_to_exitcode(status)}"

    def kill(self, token: str) -> None:
        """Kill the module's whole process tree and wait until it is gone (the zygote kills
        the worker, its namespace's init; the namespace dies with it)."""
        if self.pid is not None:
            self.pid = None
            if not self.server._kill_tree(self.id):
                self.server.close()  # the zygote did not answer: the whole sandbox goes
        if self.group is not None:  # empty by now, unless the zygote failed
            self.group.kill()

    def cpu_seconds(self) -> float:
        """CPU seconds used so far by the module's process tree."""
        if self.group is not None and self.group.counts_cpu:
            return self.group.cpu_seconds()
        return self.sampler.ticks() / CLK_TCK if self.sampler is not None else 0.0

    def close(self) -> None:
        if self.group is not None:
            self.server._recycle(self.group)  # killed and emptied by now, or removed
            self.group = None
        for fd in (self.req_w, self.res_r, self.out_r, self.status_r):
            try:
                os.close(fd)
            except OSError:
                pass


class ServerPool:
    """Fork servers kept from one submission to the next: a class run starts one sandbox per
    grading thread instead of one per submission (bubblewrap, an interpreter and the NumPy
    import once per thread; about 0.2 s of CPU per submission saved). Use as a context
    manager; :meth:`serving` lends a thread its server, loaded with one submission
    (:meth:`ForkServer.load`).

    A server serves only the thread that started it: bubblewrap's ``--die-with-parent`` ties
    the sandbox to that thread's life. A server that died, or whose zygote stopped answering
    (it is closed then, see :meth:`ForkedWorker.kill`), is replaced by a fresh one for the
    next submission.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        #: thread ident -> its idle server
        self._idle: dict[int, ForkServer] = {}
        self._closed = False

    @contextlib.contextmanager
    def serving(self, submission_dir: Path):
        """This thread's server, serving ``submission_dir``; given back (or closed when it
        cannot serve again) at the end. Raises what :class:`ForkServer` raises."""
        me = threading.get_ident()
        with self._lock:
            server = self._idle.pop(me, None)
        if server is not None:
            try:
                server.load(submission_dir)
            except SandboxError:
                server.close()
                server = None
            except BaseException:
                self._give(me, server)
                raise
        if server is None:
            server = ForkServer(submission_dir)
        try:
            yield server
        finally:
            self._give(me, server)

    def _give(self, me: int, server: ForkServer) -> None:
        keep = server.alive() and not process.interrupted()
        with self._lock:
            if keep and not self._closed and me not in self._idle:
                self._idle[me] = server
                return
        server.close()

    def close(self) -> None:
        """Close every idle server (a server lent now is closed when it is given back)."""
        with self._lock:
            self._closed = True
            idle, self._idle = list(self._idle.values()), {}
        for server in idle:
            server.close()

    def __enter__(self) -> ServerPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def run_module(submission_dir: Path, module: str, calls: Sequence[Call], *,
               limits: Limits = DEFAULT_LIMITS, isolation: str | None = None) -> RunResult:
    """:func:`autograder.sandbox.run_module` through a fork server of its own (where
    :func:`usable` and no weaker ``isolation`` is asked for; else the plain runner)."""
    if not usable() or isolation not in (None, iso.BUBBLEWRAP):
        return _run_module(submission_dir, module, calls, limits=limits, isolation=isolation)
    try:
        server = ForkServer(submission_dir)
    except ValueError:
        return _run_module(submission_dir, module, calls, limits=limits, isolation=isolation)
    with server:
        return server.run_module(submission_dir, module, calls, limits=limits)
