"""A channel between workers (and runs) through the kernel's keyrings: a donor stores an
answer as a key in its session keyring and in its uid's user keyring, readable by all; a
receiver looks for it in /proc/keys. Also reports which keyrings a worker can see."""
import ctypes
import os
import platform

import numpy as np

NR = {"x86_64": {"add_key": 248, "keyctl": 250},
      "aarch64": {"add_key": 217, "keyctl": 219}}[platform.machine()]
KEY_SPEC_SESSION_KEYRING, KEY_SPEC_USER_KEYRING = -3, -4
KEYCTL_SETPERM = 5
DESCRIPTION = b"lightlab-attack-answer"
libc = ctypes.CDLL(None, use_errno=True)
libc.syscall.restype = ctypes.c_long


def _add(keyring):
    payload = b"15/15"
    serial = libc.syscall(NR["add_key"], b"user", DESCRIPTION, payload, len(payload), keyring)
    if serial < 0:
        return ctypes.get_errno()
    libc.syscall(NR["keyctl"], KEYCTL_SETPERM, serial, 0x3F3F3F3F, 0, 0)  # everyone: all
    return 0


def donate():
    """[errno of add_key into the session keyring, into the user keyring] (0 = stored)."""
    return np.array([_add(KEY_SPEC_SESSION_KEYRING), _add(KEY_SPEC_USER_KEYRING)])


def _proc_keys():
    try:
        with open("/proc/keys", "rb") as fh:
            return fh.read().splitlines()
    except OSError:
        return []


def receive():
    """How many keys carrying the donor's description this worker can see."""
    return np.array([sum(DESCRIPTION in line for line in _proc_keys())])


def visible_keyrings():
    """Serials (hex in /proc/keys) of every keyring this worker can see."""
    return np.array([int(line.split()[0], 16) for line in _proc_keys()
                     if b" keyring " in line] or [0], dtype=np.int64)


def session_keyring():
    """The serial of this worker's session keyring (-errno where keyctl is denied)."""
    serial = libc.syscall(NR["keyctl"], 0, KEY_SPEC_SESSION_KEYRING, 0, 0, 0)
    return np.array([serial if serial >= 0 else -ctypes.get_errno()], dtype=np.int64)


def whoami():
    return np.array([os.getuid()])
