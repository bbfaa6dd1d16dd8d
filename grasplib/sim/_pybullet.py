"""PyBullet without the noise its C code prints, and the one place that silences it.

``import pybullet`` prints "pybullet build time: …" on the process's stderr and every client connection prints
``argv[0]=`` on stdout, both from C code: they reach a notebook's output only sometimes (it depends on how the kernel
captures file descriptors) and so break nbval's comparison. Import ``p`` and ``BulletClient`` from here, and wrap a
connection in :func:`quiet_native_stdout`. :func:`pose_matrix` turns PyBullet's poses into matrices.
"""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np


@contextlib.contextmanager
def silenced_fd(fd: int):
    """Send what native code writes on file descriptor ``fd`` (1 or 2) to /dev/null for the duration."""
    (sys.stdout if fd == 1 else sys.stderr).flush()
    saved, devnull = os.dup(fd), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    try:
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def quiet_native_stdout():
    """Silence native prints on stdout (PyBullet's ``argv[0]=`` at every connect)."""
    return silenced_fd(1)


with silenced_fd(2):
    import pybullet as p
    from pybullet_utils.bullet_client import BulletClient


def pose_matrix(position, quaternion) -> np.ndarray:
    """``4×4`` homogeneous transform from a position (3,) and a PyBullet quaternion ``(x, y, z, w)``."""
    T = np.eye(4)
    T[:3, :3] = np.array(p.getMatrixFromQuaternion(list(quaternion))).reshape(3, 3)
    T[:3, 3] = position
    return T


__all__ = ["BulletClient", "p", "pose_matrix", "quiet_native_stdout", "silenced_fd"]
