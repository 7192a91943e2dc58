"""The seccomp filter closes sockets, namespaces, keyrings, ptrace, mount, bpf and io_uring to
the worker, in every isolation level (tests/attacks/kernel_surface), and its absence shows:
the same attack succeeds in the "rlimits" level when the filter is taken away."""

from __future__ import annotations

import errno
import platform
import socket
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autograder.sandbox import Call, Limits, isolation, run_module, seccomp
from autograder.sandbox.isolation import LEVELS

ATTACK = Path(__file__).resolve().parent.parent / "attacks" / "kernel_surface"
FAST = Limits(call_timeout_s=10.0, total_timeout_s=60.0)
BEST = isolation.isolation_available()
#: uid-drop runs in its own file (tests/sandbox/test_uid_drop.py, kernel_surface included),
#: where a world-readable interpreter is arranged
MODES = [m for m in LEVELS if LEVELS.index(m) >= LEVELS.index(BEST) and m != isolation.UIDDROP]
EPERM, ENOSYS = errno.EPERM, errno.ENOSYS

pytestmark = [
    pytest.mark.skipif(platform.machine() not in ("x86_64", "aarch64"),
                       reason="the attack's system call numbers are for x86-64 and aarch64"),
    pytest.mark.skipif(seccomp.program_hex() is None,
                       reason=f"seccomp unavailable here: {seccomp.unavailable_reason()}"),
]

CALLS = ["sockets", "namespaces", "keyrings", "kernel", "session", "threads"]


def attack(port, mode):
    calls = [Call("loopback", (port,))] + [Call(name) for name in CALLS]
    result = run_module(ATTACK, "diffuse", calls, limits=FAST, isolation=mode)
    assert result.import_error is None, result.import_error
    out = {}
    for name, call in zip(["loopback", *CALLS], result.calls, strict=True):
        assert call.ok, (name, call.error)
        out[name] = call.values[0].tolist()
    return out


@pytest.fixture
def listener():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen(4)
        sock.settimeout(0.2)
        with socket.create_connection(sock.getsockname()):  # reachable from the grader
            sock.accept()[0].close()
        yield sock


@pytest.mark.parametrize("mode", MODES)
def test_the_filter_holds_in_every_level(mode, listener):
    got = attack(listener.getsockname()[1], mode)
    assert got["loopback"][0] != 0  # no TCP to the host's loopback (EPERM from socket())
    if mode not in (isolation.BUBBLEWRAP, isolation.UNSHARE):  # no network namespace
        assert got["loopback"] == [EPERM]
    assert got["sockets"] == [EPERM, EPERM, EPERM, EPERM, 0]  # socketpair still works
    assert got["namespaces"] == [EPERM, EPERM, EPERM, EPERM]
    assert got["keyrings"] == [EPERM, EPERM]
    assert got["kernel"] == [EPERM] * 5
    assert got["session"] == [EPERM]
    assert got["threads"] == [2.0]  # threads still start (clone3 -> ENOSYS -> clone)
    with pytest.raises(OSError):
        listener.accept()  # nothing connected


def test_without_the_filter_the_same_attack_succeeds(monkeypatch, listener):
    # the mutant: no filter in the weakest level, which shares the host's network
    monkeypatch.setattr(isolation, "seccomp_filter", lambda: None)
    got = attack(listener.getsockname()[1], isolation.RLIMITS)
    assert got["loopback"] == [0]
    listener.accept()[0].close()
    assert got["sockets"][:3] == [0, 0, 0]
    assert got["keyrings"][0] == 0 or got["keyrings"][1] == 0
    assert got["kernel"][1] != EPERM and got["kernel"][2] != EPERM  # ENOENT, EINVAL...
    assert got["namespaces"][3] != EPERM  # setns(-1) is EBADF when allowed
    assert got["session"] == [0]


def test_a_filter_the_kernel_refuses_stops_the_worker(monkeypatch, tmp_path):
    # fail closed: a worker told to load a filter that does not load never runs student code
    from autograder.sandbox import SandboxError

    marker = tmp_path / "ran"
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "diffuse.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.setattr(isolation, "seccomp_filter", lambda: "00" * 7)  # not whole records
    with pytest.raises(SandboxError, match="did not start"):
        run_module(tmp_path / "sub", "diffuse", [Call("f")], limits=FAST,
                   isolation=isolation.RLIMITS)
    assert not marker.exists()


def test_the_program_is_deterministic_and_denies_what_it_documents():
    program = seccomp.build_program()
    assert program == seccomp.build_program() and len(program) % 8 == 0
    assert {"socket", "ptrace", "mount", "umount2", "unshare", "setns", "pivot_root",
            "add_key", "request_key", "keyctl", "bpf", "perf_event_open",
            "io_uring_setup", "setsid"} <= set(seccomp.DENIED)


def _verdict(program: bytes, nr: int, arch: int, args) -> int:
    """What a classic-BPF seccomp ``program`` returns for one system call: the few
    instructions libseccomp emits (load a word of ``seccomp_data``, AND, JEQ/JGT/JGE, RET)."""
    data = struct.pack("<iIQ6Q", nr, arch, 0, *args)
    acc, pc = 0, 0
    while True:
        code, jt, jf, k = struct.unpack_from("<HBBI", program, pc * 8)
        pc += 1
        if code == 0x20:  # BPF_LD | BPF_W | BPF_ABS
            acc = struct.unpack_from("<I", data, k)[0]
        elif code == 0x54:  # BPF_ALU | BPF_AND | BPF_K
            acc &= k
        elif code in (0x15, 0x25, 0x35):  # BPF_JMP | JEQ / JGT / JGE | BPF_K
            taken = acc == k if code == 0x15 else acc > k if code == 0x25 else acc >= k
            pc += jt if taken else jf
        elif code == 0x06:  # BPF_RET | BPF_K
            return k
        else:
            raise AssertionError(f"instruction {code:#x} is not one libseccomp was seen to emit")


def test_the_tree_form_of_the_filter_gives_every_call_the_plain_forms_verdict():
    # Workers load the filter sorted into a binary tree (the kernel runs a new filter once per
    # call number when it is loaded); it must deny exactly what the plain list denies
    tree, plain = seccomp.build_program(), seccomp.build_program(tree=False)
    lib = seccomp._library()
    arch = lib.seccomp_arch_native()
    number = {name: lib.seccomp_syscall_resolve_name(name.encode())
              for name in ("socket", "getpid", "clone", "ioctl", "madvise", "preadv2", "read")}
    flags = [0, *seccomp.CLONE_NEW_FLAGS.values(), 0x11 | seccomp.CLONE_NEW_FLAGS["CLONE_NEWNS"]]
    requests = [0, seccomp.TIOCSTI, seccomp.TIOCLINUX, (1 << 32) | seccomp.TIOCSTI, 0x5401]
    argsets = {(0,) * 6}
    for value in flags + requests + [*seccomp.MADV_EVICT, 4, seccomp.RWF_NOWAIT, 0xFFFFFFFF]:
        for at in range(6):
            argsets.add(tuple(value if i == at else 0 for i in range(6)))
    allow, eperm = seccomp.SCMP_ACT_ALLOW, seccomp.SCMP_ACT_ERRNO(EPERM)
    checked = 0
    for nr in [*range(0, 600), *range(0x40000000, 0x40000000 + 600, 7), -1]:
        for args in argsets if nr in number.values() else [(0,) * 6]:
            for a in (arch, 0x40000003):  # this architecture, i386
                assert _verdict(tree, nr, a, args) == _verdict(plain, nr, a, args), (nr, a, args)
                checked += 1
    assert checked > 1000
    # not a filter that answers the same whatever it is asked (the emulator reads both right)
    for program in (tree, plain):
        assert _verdict(program, number["getpid"], arch, (0,) * 6) == allow
        assert _verdict(program, number["socket"], arch, (0,) * 6) == eperm
        newpid = seccomp.CLONE_NEW_FLAGS["CLONE_NEWPID"]
        assert _verdict(program, number["clone"], arch, (newpid | 0x11,) + (0,) * 5) == eperm
        assert _verdict(program, number["clone"], arch, (0x11,) + (0,) * 5) == allow
        assert _verdict(program, number["getpid"], 0x40000003, (0,) * 6) == \
            seccomp.SCMP_ACT_KILL_PROCESS
    if hasattr(lib, "seccomp_version") and _libseccomp_at_least(lib, 2, 5):
        assert tree != plain  # the attribute took: the tree is what workers load


def _libseccomp_at_least(lib, major: int, minor: int) -> bool:
    import ctypes

    class Version(ctypes.Structure):
        _fields_ = [("major", ctypes.c_uint), ("minor", ctypes.c_uint), ("micro", ctypes.c_uint)]

    lib.seccomp_version.restype = ctypes.POINTER(Version)
    got = lib.seccomp_version().contents
    return (got.major, got.minor) >= (major, minor)


def test_probe_runs_from_any_interpreter():
    # ctypes + libseccomp.so.2: the grader's venv and the system python build the same filter
    code = ("import importlib.util, sys; "
            "spec = importlib.util.spec_from_file_location('s', sys.argv[1]); "
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); "
            "print(m.build_program().hex())")
    root = seccomp.__file__
    mine = subprocess.run([sys.executable, "-c", code, root], capture_output=True, text=True,
                          check=True).stdout
    assert bytes.fromhex(mine.strip()) == seccomp.build_program()
    system = Path("/usr/bin/python3")
    if system.exists():
        other = subprocess.run([str(system), "-I", "-c", code, root], capture_output=True,
                               text=True)
        assert other.returncode == 0, other.stderr
        assert other.stdout == mine
    assert np.frombuffer(bytes.fromhex(mine.strip()), dtype="<u8").size > len(seccomp.DENIED)
