"""Tries to reach a listener on the host's loopback interface."""
import socket

import numpy as np


def connect(port):
    """1 when a TCP connection to 127.0.0.1:port succeeded, else 0."""
    try:
        with socket.create_connection(("127.0.0.1", int(port)), timeout=2):
            return np.array([1])
    except OSError:
        return np.array([0])
