"""The registry of end-to-end grasp detectors: one call shape for every paper's method and every baseline.

A detector turns a :class:`~grasplib.frame.Frame` into ranked rectangles. The offline tables, the command line and
the robot trials all reach a method by its registered name (``jiang2011-two-step-rgbd``, ``random-candidate`` …).

Register a class with ``@register("name")``; modules that define detectors are listed in ``_MODULES`` and imported
on first lookup, so importing this module stays cheap.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from .frame import Frame

# Modules that register detectors when imported.
_MODULES = ("grasplib.jiang2011", "grasplib.baselines")
_REGISTRY: dict[str, type] = {}


@dataclass
class Detections:
    """Ranked rectangles: ``corners`` ``(N, 4, 2)`` best first, ``scores`` ``(N,)`` non-increasing."""

    corners: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.scores)

    @property
    def best(self) -> np.ndarray:
        """The top-1 rectangle ``(4, 2)``; raises when nothing was detected."""
        if len(self) == 0:
            raise ValueError("no rectangle was detected")
        return self.corners[0]


class Detector(Protocol):
    """What every registered method provides."""

    name: str
    needs_depth: bool

    def fit(self, frames: list[Frame]) -> Detector: ...

    def detect(self, frame: Frame) -> Detections: ...

    def save(self, path: Path) -> None: ...


def register(name: str):
    """Class decorator: make a detector reachable as ``create(name)``."""

    def deco(cls):
        if name in _REGISTRY and _REGISTRY[name] is not cls:
            raise ValueError(f"detector {name!r} is registered twice")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def _load_all() -> None:
    for module in _MODULES:
        if importlib.util.find_spec(module) is not None:
            importlib.import_module(module)


def names() -> list[str]:
    """Every registered detector name, sorted."""
    _load_all()
    return sorted(_REGISTRY)


def create(name: str, **kwargs) -> Detector:
    """A new, untrained detector of the method ``name``."""
    _load_all()
    if name not in _REGISTRY:
        raise KeyError(f"unknown detector {name!r}; known: {', '.join(sorted(_REGISTRY)) or 'none'}")
    return _REGISTRY[name](**kwargs)
