"""PyBullet without its C-level banner ("pybullet build time: …") on standard output.

The banner is printed by `connect()` through C stdio, which buffers it and flushes at exit, so a redirect of
file descriptor 1 has to flush libc's buffer before it is undone.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
from types import ModuleType


@contextlib.contextmanager
def _stdout_to_devnull() -> Iterator[None]:
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        libc.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def load_pybullet() -> ModuleType:
    import pybullet

    return pybullet


def connect(gui: bool = False) -> int:
    """A PyBullet client id (DIRECT, or GUI when asked), its banner kept off standard output."""
    pb = load_pybullet()
    with _stdout_to_devnull():
        return pb.connect(pb.GUI if gui else pb.DIRECT)
