"""The seccomp filter every sandbox level installs in the worker before student code runs.

The grader builds the filter with libseccomp (``libseccomp.so.2``, loaded with :mod:`ctypes`:
no Python binding is needed, so the same code works from a virtual environment, from Debian's
``/usr/bin/python3`` and from any Ubuntu image; Debian/Ubuntu install the library with apt,
``libseccomp2``, a dependency of apt itself) and exports it as a classic BPF program. The
worker receives the program's bytes in its configuration and loads it with
``prctl(PR_SET_SECCOMP, SECCOMP_MODE_FILTER)`` right after dropping its uid and setting
no-new-privileges, before NumPy is imported and while it is still single-threaded (the filter
binds the calling thread and everything it starts). A worker told to install a filter that the
kernel refuses exits before any student code runs: the level fails closed.

What the filter denies (each with ``EPERM`` unless said otherwise, so student code gets a
``PermissionError`` it can print, and the grader a clear message, never a silent kill):

* ``socket`` for every address family, AF_UNIX included: this is what closes the network
  when the level has no network namespace (uid-drop, rlimits); loopback TCP fails. AF_UNIX is
  denied too because without a network namespace abstract AF_UNIX sockets of the host's
  daemons are reachable whatever the file permissions. ``socketpair`` stays allowed (its two
  ends connect only to each other; ``multiprocessing`` uses it).
* io_uring (``io_uring_setup``/``enter``/``register``): it can open sockets without ``socket``.
* ``ptrace``, ``process_vm_readv``/``writev``, ``kcmp``: no reading or steering other processes.
* ``mount``, ``umount2``, ``pivot_root``, ``chroot``, the new mount API (``fsopen``,
  ``fsmount``, ``move_mount``, ``open_tree``, ...), ``unshare``, ``setns`` and ``clone`` with
  any ``CLONE_NEW*`` flag; ``clone3`` fails with ``ENOSYS`` (its flags sit in memory a filter
  cannot read), which makes the C library fall back to ``clone``: no new namespaces, so no
  user-namespace root and none of the kernel surface it opens.
* ``add_key``, ``request_key``, ``keyctl``: the kernel keyrings are not namespaced.
* ``bpf``, ``perf_event_open``, ``userfaultfd``: large kernel surfaces, classic for exploits.
* SysV IPC (shared memory, semaphores, message queues) and POSIX message queues: under the
  levels without an IPC namespace they outlive the run and reach the next one.
* the page cache as a channel between runs: ``mincore``, ``cachestat``, ``fadvise64``,
  ``readahead``, ``preadv2``/``pwritev2`` with ``RWF_NOWAIT``, ``madvise(MADV_COLD /
  MADV_PAGEOUT)``: no asking which pages of a shared file are resident, no evicting them.
  (What stays: the time a read takes; see the security notes.)
* ``setsid``: every process of a run stays in its worker's session, so the levels without a
  pid namespace or a private uid find and kill them all by session, whatever their
  environment.
* module loading, ``kexec``, ``reboot``, swap, clock setting, ``acct``, ``quotactl``,
  ``syslog``, ``open_by_handle_at``/``name_to_handle_at``, ``iopl``/``ioperm``,
  ``sethostname``/``setdomainname``, ``vhangup``, ``ioctl(TIOCSTI/TIOCLINUX)`` (typing into a
  terminal), and the obsolete calls Docker's default profile also denies.

A system call made through another architecture's calling convention (the 32-bit ``int 0x80``
ABI on x86-64, x32) kills the process: the filter only knows the native table.

What it does not do: it is a deny list, so a kernel bug in an allowed call (``read``, ``mmap``,
...) is out of scope; files are left to the level's file-system isolation.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import functools
import os
import subprocess
import sys
import tempfile

#: The shared library loaded with ctypes (Debian/Ubuntu package ``libseccomp2``).
LIBRARY = "libseccomp.so.2"
APT_PACKAGE = "libseccomp2"

SCMP_ACT_ALLOW = 0x7FFF0000
SCMP_ACT_KILL_PROCESS = 0x80000000
SCMP_FLTATR_ACT_BADARCH = 2
#: libseccomp's ``SCMP_FLTATR_CTL_OPTIMIZE`` (2.5 and later) and its value 2: the rules as a
#: binary tree sorted by system call number, not one comparison after another.
SCMP_FLTATR_CTL_OPTIMIZE = 8
SCMP_OPTIMIZE_BINARY_TREE = 2
SCMP_CMP_EQ = 4
SCMP_CMP_MASKED_EQ = 7


def SCMP_ACT_ERRNO(code: int) -> int:  # noqa: N802 - libseccomp's name
    return 0x00050000 | (code & 0xFFFF)


#: SysV IPC and POSIX message queues: objects that outlive the run (uid-drop and landlock have
#: no IPC namespace) and a way to reach another run's.
IPC_CALLS = ("shmget", "shmat", "shmctl", "semget", "semop", "semtimedop", "semctl", "msgget",
             "msgsnd", "msgrcv", "msgctl", "ipc", "mq_open", "mq_unlink", "mq_timedsend",
             "mq_timedreceive", "mq_notify", "mq_getsetattr")
#: Denied outright (names unknown to this architecture's table are skipped).
DENIED = (
    "socket", "io_uring_setup", "io_uring_enter", "io_uring_register",
    "ptrace", "process_vm_readv", "process_vm_writev", "kcmp",
    "mount", "umount", "umount2", "pivot_root", "chroot", "unshare", "setns",
    "fsopen", "fsconfig", "fsmount", "fspick", "move_mount", "open_tree", "mount_setattr",
    "add_key", "request_key", "keyctl",
    "bpf", "perf_event_open", "userfaultfd",
    "init_module", "finit_module", "delete_module", "create_module", "query_module",
    "get_kernel_syms", "kexec_load", "kexec_file_load", "reboot", "swapon", "swapoff",
    "settimeofday", "clock_settime", "clock_adjtime", "adjtimex", "stime",
    "acct", "quotactl", "quotactl_fd", "syslog", "lookup_dcookie", "nfsservctl",
    "open_by_handle_at", "name_to_handle_at", "fanotify_init",
    "iopl", "ioperm", "vm86", "vm86old", "uselib", "_sysctl", "sysfs", "ustat",
    "sethostname", "setdomainname", "vhangup",
    # a new session: every process of a run stays in its worker's (how a run without a pid
    # namespace or a uid of its own is found and killed, whatever its environment)
    "setsid",
    # the page cache's state of a shared file: what pages are resident, or evicting them
    "mincore", "cachestat", "fadvise64", "fadvise64_64", "arm_fadvise64_64", "readahead",
    *IPC_CALLS,
)
#: ``preadv2``/``pwritev2`` flag that reports whether a page is cached (EAGAIN if not).
RWF_NOWAIT = 0x8
#: ``madvise`` advice that evicts or ages a shared file's pages (MADV_COLD, MADV_PAGEOUT).
MADV_EVICT = (20, 21)
#: ``clone`` flags that create a namespace: any one of them is denied.
CLONE_NEW_FLAGS = {
    "CLONE_NEWTIME": 0x00000080, "CLONE_NEWNS": 0x00020000, "CLONE_NEWCGROUP": 0x02000000,
    "CLONE_NEWUTS": 0x04000000, "CLONE_NEWIPC": 0x08000000, "CLONE_NEWUSER": 0x10000000,
    "CLONE_NEWPID": 0x20000000, "CLONE_NEWNET": 0x40000000,
}
#: ioctl requests that push characters into a terminal's input.
TIOCSTI, TIOCLINUX = 0x5412, 0x541C
#: s390 passes clone's flags second (AUDIT_ARCH_S390X, AUDIT_ARCH_S390).
S390_ARCHES = (0x80000016, 0x00000016)

#: The probe that loads the filter in a throwaway interpreter: exit 0 when it is in force.
PROBE_TIMEOUT_S = 30.0


class SeccompUnavailable(RuntimeError):
    """libseccomp is missing or the filter cannot be built (one line)."""


class _ArgCmp(ctypes.Structure):
    _fields_ = [("arg", ctypes.c_uint), ("op", ctypes.c_int),
                ("datum_a", ctypes.c_uint64), ("datum_b", ctypes.c_uint64)]


def _library() -> ctypes.CDLL:
    try:
        lib = ctypes.CDLL(LIBRARY, use_errno=True)
    except OSError:
        found = ctypes.util.find_library("seccomp")
        if not found:
            raise SeccompUnavailable(f"{LIBRARY} not found (Debian/Ubuntu: apt-get install "
                                     f"{APT_PACKAGE})") from None
        lib = ctypes.CDLL(found, use_errno=True)
    lib.seccomp_init.restype = ctypes.c_void_p
    lib.seccomp_init.argtypes = [ctypes.c_uint32]
    lib.seccomp_release.argtypes = [ctypes.c_void_p]
    lib.seccomp_attr_set.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint32]
    lib.seccomp_syscall_resolve_name.argtypes = [ctypes.c_char_p]
    lib.seccomp_rule_add_array.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int,
                                           ctypes.c_uint, ctypes.POINTER(_ArgCmp)]
    lib.seccomp_export_bpf.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.seccomp_arch_native.restype = ctypes.c_uint32
    return lib


def _add(lib, ctx, action: int, name: str, *conditions: tuple[int, int, int, int]) -> bool:
    """One rule; False when ``name`` is not a system call of this architecture."""
    number = lib.seccomp_syscall_resolve_name(name.encode())
    if number < 0:
        return False
    array = (_ArgCmp * max(len(conditions), 1))(*[_ArgCmp(*c) for c in conditions])
    rc = lib.seccomp_rule_add_array(ctx, action, number, len(conditions), array)
    if rc != 0:
        raise SeccompUnavailable(f"libseccomp refused the rule for {name}: "
                                 f"{os.strerror(-rc)}")
    return True


def build_program(*, tree: bool = True) -> bytes:
    """The filter as raw BPF (``struct sock_filter`` records, 8 bytes each); ``tree=False``:
    libseccomp's plain form, one comparison after another (the same verdicts, checked by the
    tests; the tree is what workers load).

    Raises
    ------
    SeccompUnavailable
        libseccomp is not installed or refused a rule.
    """
    lib = _library()
    ctx = lib.seccomp_init(SCMP_ACT_ALLOW)
    if not ctx:
        raise SeccompUnavailable("seccomp_init failed")
    try:
        lib.seccomp_attr_set(ctx, SCMP_FLTATR_ACT_BADARCH, SCMP_ACT_KILL_PROCESS)
        # The kernel runs a new filter once per system call number when it is loaded (to
        # find the calls it always allows), and every module run loads it: as a tree, a call
        # passes about 8 comparisons instead of up to 140, and the load takes 0.2 ms instead
        # of 0.6. An older libseccomp refuses the attribute and exports the plain list, which
        # denies the same calls.
        if tree:
            lib.seccomp_attr_set(ctx, SCMP_FLTATR_CTL_OPTIMIZE, SCMP_OPTIMIZE_BINARY_TREE)
        eperm = SCMP_ACT_ERRNO(errno.EPERM)
        for name in DENIED:
            _add(lib, ctx, eperm, name)
        _add(lib, ctx, SCMP_ACT_ERRNO(errno.ENOSYS), "clone3")
        flags_arg = 1 if lib.seccomp_arch_native() in S390_ARCHES else 0
        for flag in CLONE_NEW_FLAGS.values():
            _add(lib, ctx, eperm, "clone", (flags_arg, SCMP_CMP_MASKED_EQ, flag, flag))
        for name in ("preadv2", "pwritev2"):  # flags: the sixth argument
            _add(lib, ctx, eperm, name, (5, SCMP_CMP_MASKED_EQ, RWF_NOWAIT, RWF_NOWAIT))
        for advice in MADV_EVICT:
            _add(lib, ctx, eperm, "madvise", (2, SCMP_CMP_EQ, advice, 0))
        for request in (TIOCSTI, TIOCLINUX):
            _add(lib, ctx, eperm, "ioctl", (1, SCMP_CMP_MASKED_EQ, 0xFFFFFFFF, request))
        with tempfile.TemporaryFile() as handle:
            rc = lib.seccomp_export_bpf(ctx, handle.fileno())
            if rc != 0:
                raise SeccompUnavailable(f"seccomp_export_bpf failed: {os.strerror(-rc)}")
            handle.seek(0)
            program = handle.read()
    finally:
        lib.seccomp_release(ctx)
    if not program or len(program) % 8:
        raise SeccompUnavailable("libseccomp exported an empty or malformed program")
    return program


#: The probe: load the filter with the worker's own loader in a throwaway interpreter and see
#: ``socket`` denied (exit 0).
PROBE = """
import importlib.util, socket, sys
spec = importlib.util.spec_from_file_location("lightlab_probe_worker", sys.argv[2])
worker = importlib.util.module_from_spec(spec)
spec.loader.exec_module(worker)
worker._install_seccomp(bytes.fromhex(sys.argv[1]))
try:
    socket.socket(socket.AF_INET, socket.SOCK_STREAM)
except PermissionError:
    sys.exit(0)
sys.exit(1)
"""
WORKER_SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "worker.py")


@functools.lru_cache(maxsize=1)
def program_hex() -> str | None:
    """The filter as hex for the worker's configuration, or None where it cannot work here
    (no libseccomp, or the kernel refuses to load it: checked once by loading it in a
    throwaway interpreter and seeing ``socket`` denied)."""
    return _probe()[0]


@functools.lru_cache(maxsize=1)
def _probe() -> tuple[str | None, str]:
    try:
        program = build_program().hex()
    except SeccompUnavailable as exc:
        return None, str(exc)
    try:
        done = subprocess.run([sys.executable, "-I", "-S", "-c", PROBE, program,
                               WORKER_SCRIPT],
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, timeout=PROBE_TIMEOUT_S, env={})
    except (OSError, subprocess.SubprocessError) as exc:
        return None, f"the seccomp probe did not run: {exc}"
    if done.returncode != 0:
        tail = done.stderr.decode("utf-8", "replace").strip().splitlines()[-1:] or [""]
        return None, f"the kernel did not apply the filter ({tail[0][:200]})"
    return program, "ok"


def unavailable_reason() -> str | None:
    """Why :func:`program_hex` is None (one line), or None when the filter works here."""
    program, reason = _probe()
    return None if program else reason
