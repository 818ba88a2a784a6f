"""PyBullet without its C-level banner ("pybullet build time: …") on the terminal.

The module's import prints the banner on standard error and `connect()` prints more on standard output, both
through C stdio, which buffers them and may flush only at exit. So the file descriptors are redirected around
the import and the connect, and libc's buffers are flushed before a redirect is undone.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
from types import ModuleType


@contextlib.contextmanager
def _fds_to_devnull(*fds: int) -> Iterator[None]:
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    libc.fflush(None)
    saved = [os.dup(fd) for fd in fds]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            os.dup2(devnull, fd)
        yield
    finally:
        libc.fflush(None)
        for fd, keep in zip(fds, saved, strict=True):
            os.dup2(keep, fd)
            os.close(keep)
        os.close(devnull)


def load_pybullet() -> ModuleType:
    """The pybullet module; its first import's banner (standard error) is kept off the terminal."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    with _fds_to_devnull(2):
        import pybullet
    return pybullet


def connect(gui: bool = False) -> int:
    """A PyBullet client id (DIRECT, or GUI when asked), its banner kept off standard output."""
    pb = load_pybullet()
    with _fds_to_devnull(1):
        return pb.connect(pb.GUI if gui else pb.DIRECT)
