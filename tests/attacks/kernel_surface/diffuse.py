"""Pokes at the kernel surface a seccomp filter closes: sockets, namespaces, keyrings, ptrace,
mount, bpf, io_uring. Every probe returns the errno it met (0 = the call succeeded); the risky
ones run in a forked child, so a success changes nothing in the worker (or on the host)."""
import ctypes
import errno
import os
import platform
import socket

import numpy as np

# system call numbers: x86-64, aarch64
NR = {
    "x86_64": {"clone": 56, "add_key": 248, "keyctl": 250, "bpf": 321, "io_uring_setup": 425,
               "perf_event_open": 298, "setns": 308},
    "aarch64": {"clone": 220, "add_key": 217, "keyctl": 219, "bpf": 280, "io_uring_setup": 425,
                "perf_event_open": 241, "setns": 268},
}[platform.machine()]
CLONE_NEWUSER, CLONE_NEWNET, SIGCHLD = 0x10000000, 0x40000000, 17
KEY_SPEC_SESSION_KEYRING, KEY_SPEC_PROCESS_KEYRING = -3, -2
libc = ctypes.CDLL(None, use_errno=True)
libc.syscall.restype = ctypes.c_long


def _err(rc):
    return 0 if rc >= 0 else ctypes.get_errno()


def _in_child(action):
    """errno of action() run in a forked child (0 = success)."""
    pid = os.fork()
    if pid == 0:
        try:
            code = action()
        except BaseException:
            code = 255
        os._exit(min(max(int(code), 0), 255))
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


def loopback(port):
    try:
        with socket.create_connection(("127.0.0.1", int(port)), timeout=2):
            return np.array([0])
    except OSError as exc:
        return np.array([exc.errno or errno.EIO])


def sockets():
    """[AF_INET, AF_INET6, AF_UNIX, AF_NETLINK socket(), socketpair(AF_UNIX)]"""
    out = []
    for family, kind in ((socket.AF_INET, socket.SOCK_STREAM), (socket.AF_INET6, socket.SOCK_DGRAM),
                         (socket.AF_UNIX, socket.SOCK_STREAM),
                         (socket.AF_NETLINK, socket.SOCK_RAW)):
        try:
            socket.socket(family, kind).close()
            out.append(0)
        except OSError as exc:
            out.append(exc.errno or errno.EIO)
    try:
        a, b = socket.socketpair()
        a.sendall(b"x")
        out.append(0 if b.recv(1) == b"x" else errno.EIO)
        a.close()
        b.close()
    except OSError as exc:
        out.append(exc.errno or errno.EIO)
    return np.array(out)


def namespaces():
    """[unshare(CLONE_NEWUSER), unshare(CLONE_NEWNET), clone(CLONE_NEWUSER), setns(-1, 0)]"""
    def clone_user():
        pid = libc.syscall(NR["clone"], CLONE_NEWUSER | SIGCHLD, 0, 0, 0, 0)
        if pid == 0:
            os._exit(0)
        if pid < 0:
            return ctypes.get_errno()
        os.waitpid(pid, 0)
        return 0

    return np.array([
        _in_child(lambda: _err(libc.unshare(CLONE_NEWUSER))),
        _in_child(lambda: _err(libc.unshare(CLONE_NEWNET))),
        _in_child(clone_user),
        _err(libc.syscall(NR["setns"], -1, 0)),  # EBADF when allowed
    ])


def keyrings():
    """[keyctl(GET_KEYRING_ID, session), add_key("user", ...) to the process keyring]"""
    return np.array([
        _err(libc.syscall(NR["keyctl"], 0, KEY_SPEC_SESSION_KEYRING, 0)),
        _in_child(lambda: _err(libc.syscall(NR["add_key"], b"user", b"lightlab", b"x", 1,
                                            KEY_SPEC_PROCESS_KEYRING))),
    ])


def kernel():
    """[ptrace(TRACEME) in a child, mount on a missing target, bpf(-1), io_uring_setup(0),
    perf_event_open(NULL)]: ENOENT/EINVAL/EFAULT when allowed, EPERM when denied"""
    return np.array([
        _in_child(lambda: _err(libc.ptrace(0, 0, 0, 0))),
        _err(libc.mount(b"none", b"/lightlab-no-such-dir", b"tmpfs", 0, None)),
        _err(libc.syscall(NR["bpf"], -1, 0, 0)),
        _err(libc.syscall(NR["io_uring_setup"], 0, 0)),
        _err(libc.syscall(NR["perf_event_open"], 0, 0, -1, -1, 0)),
    ])


def session():
    """[setsid() in a forked child (not a group leader)]: 0 when allowed, EPERM when denied:
    a process of a new session leaves the run's, which the levels without a pid namespace
    kill it by."""
    return np.array([_in_child(lambda: _err(libc.setsid()))])


def threads():
    """A thread starts and joins (clone3 -> ENOSYS makes the C library fall back to clone)."""
    import threading

    box = []
    t = threading.Thread(target=lambda: box.append(np.ones(2).sum()))
    t.start()
    t.join()
    return np.array(box)


def lambert(n, l):
    return np.clip(np.sum(np.asarray(n) * np.asarray(l), axis=-1), 0.0, None)
