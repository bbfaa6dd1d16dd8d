"""PyBullet imported without its build-time banner: ``import pybullet`` prints "pybullet build time: …" on the
process's stderr from C code, which reaches a notebook's output only sometimes (it depends on how the kernel
captures file descriptors) and so breaks nbval's comparison. Import ``p`` and ``BulletClient`` from here."""

from __future__ import annotations

import os
import sys


def _load():
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    try:
        import pybullet
        from pybullet_utils.bullet_client import BulletClient
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet, BulletClient


p, BulletClient = _load()
