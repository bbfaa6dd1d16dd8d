"""The detector contract and registry: one call shape for every paper's method and every baseline.

A detector turns a :class:`~grasplib.frame.Frame` into ranked :class:`Detections`. The offline tables, the command
line, the benchmark and the robot trials reach a method only by its registered name (``jiang2011-two-step-rgbd``,
``random-candidate`` …) and only through :class:`Detector`'s methods, so a new method plugs in by subclassing it
and registering — the harness never learns its name.

Register a class with ``@register("name")``; the modules that define detectors are listed in ``_MODULES`` and
imported on first lookup, so importing this module stays cheap (a module listed there that cannot be imported is an
error, not a silently missing method).
"""

from __future__ import annotations

import abc
import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from . import models
from .camera import GripperPose
from .frame import Frame

# Modules that register detectors when imported.
_MODULES = ("grasplib.jiang2011", "grasplib.baselines", "grasplib.zhang2019", "grasplib.le2010", "grasplib.saxena2008")
_REGISTRY: dict[str, type[Detector]] = {}
#: The datasets a method may want its own configuration for (:meth:`Detector.dataset_config`).
DATASETS = ("cornell", "sim", "jacquard", "camera")


@dataclass
class Detections:
    """Ranked grasp candidates, best first.

    ``corners`` ``(N, 4, 2)`` the image rectangle of each (what the offline metrics compare; the convention of
    :mod:`grasplib.rectangles`); ``scores`` ``(N,)`` non-increasing. Optional, per candidate:

    * ``poses`` — a full gripper pose in the camera frame (:class:`grasplib.camera.GripperPose`: position,
      closing / plate / approach directions, opening width, metres) for methods that choose their own approach; a
      robot trial executes it as it is. Without it a pose is derived from the rectangle and the depth map.
    * ``spreads`` ``(N,)`` with ``poses``: the three-finger hand's spread (rad) of each pose, for a method that
      chooses the hand's whole configuration (the pose's closing direction then runs from the lone finger
      towards the pair, its width the fingertips' opening).
    * ``contacts`` ``(N, F, 2)`` the ``F`` fingers' contact points in pixels ``(x, y)`` (contact-point methods).
    * ``grades`` ``(N,)`` the predicted grade (0 / 1 / 2: Bad / Good / Very Good) of graded-label learners.
    """

    corners: np.ndarray
    scores: np.ndarray
    poses: list[GripperPose] | None = None
    contacts: np.ndarray | None = None
    grades: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    spreads: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.corners = np.asarray(self.corners, float).reshape(-1, 4, 2)
        self.scores = np.asarray(self.scores, float).reshape(-1)
        n = len(self.corners)
        if len(self.scores) != n:
            raise ValueError(f"Detections: {n} rectangles but {len(self.scores)} scores")
        if n > 1 and np.any(np.diff(self.scores) > 1e-9 * max(1.0, float(np.abs(self.scores).max()))):
            raise ValueError("Detections: scores must be non-increasing (best first)")
        if self.poses is not None and len(self.poses) != n:
            raise ValueError(f"Detections: {n} rectangles but {len(self.poses)} poses")
        if self.contacts is not None:
            self.contacts = np.asarray(self.contacts, float)
            if self.contacts.ndim != 3 or self.contacts.shape[0] != n or self.contacts.shape[2] != 2:
                raise ValueError(f"Detections: contacts must be (N={n}, F, 2), got {self.contacts.shape}")
        if self.grades is not None:
            self.grades = np.asarray(self.grades, float).reshape(-1)
            if len(self.grades) != n:
                raise ValueError(f"Detections: {n} rectangles but {len(self.grades)} grades")
        if self.spreads is not None:
            self.spreads = np.asarray(self.spreads, float).reshape(-1)
            if self.poses is None or len(self.spreads) != n:
                raise ValueError(f"Detections: spreads go with poses, one each ({n} rectangles, "
                                 f"{len(self.spreads)} spreads, {'no' if self.poses is None else len(self.poses)} "
                                 "poses)")

    @classmethod
    def empty(cls) -> Detections:
        return cls(corners=np.zeros((0, 4, 2)), scores=np.zeros(0))

    @classmethod
    def ranked(cls, corners: np.ndarray, scores: np.ndarray, **per_candidate) -> Detections:
        """Candidates in any order, sorted best first (stable: ties keep their order); ``per_candidate`` holds
        ``poses`` / ``contacts`` / ``grades`` / ``spreads`` in the same order as ``corners``."""
        scores = np.asarray(scores, float).reshape(-1)
        order = np.argsort(-scores, kind="stable")
        return cls(np.asarray(corners, float).reshape(-1, 4, 2)[order], scores[order],
                   **{k: _take(v, order) for k, v in per_candidate.items()})

    def __len__(self) -> int:
        return len(self.scores)

    def __getitem__(self, index) -> Detections:
        """The candidates at ``index`` (a slice or an index array), keeping every per-candidate field."""
        idx = np.arange(len(self))[index]
        idx = np.atleast_1d(idx)
        return Detections(self.corners[idx], self.scores[idx], _take(self.poses, idx), _take(self.contacts, idx),
                          _take(self.grades, idx), dict(self.meta), _take(self.spreads, idx))

    @property
    def best(self) -> np.ndarray:
        """The top-1 rectangle ``(4, 2)``; raises when nothing was detected."""
        if len(self) == 0:
            raise ValueError("no rectangle was detected")
        return self.corners[0]


def _take(values, idx: np.ndarray):
    if values is None:
        return None
    if isinstance(values, list):
        return [values[int(i)] for i in idx]
    return np.asarray(values)[idx]


class Detector(abc.ABC):
    """What every registered method is: the only interface the evaluation, ``detect``, the benchmark and the robot
    trials use.

    A subclass implements :meth:`fit`, :meth:`detect`, :meth:`state` and :meth:`from_state`; it may override
    :meth:`skip_reason` (why a frame cannot be used) and :meth:`dataset_config` (the configuration it wants on a
    given dataset). Saving and loading always go through :mod:`grasplib.models` (safe, versioned files).
    ``seed`` is accepted by every detector so that callers create them alike.
    """

    name: ClassVar[str] = "detector"  # set by @register
    needs_depth: ClassVar[bool] = False

    def __init__(self, seed: int = 0) -> None:
        self.seed = int(seed)
        self.fitted = False
        #: what training did and skipped (JSON-ready); empty before fit
        self.summary: dict = {}

    # ---------------------------------------------------------------- what a method implements
    @abc.abstractmethod
    def fit(self, frames: list[Frame]) -> Detector:
        """Train on labelled frames (a method without training just returns ``self``); sets :attr:`fitted`."""

    @abc.abstractmethod
    def detect(self, frame: Frame) -> Detections:
        """Ranked candidates of one frame. Raises ``ValueError`` naming the frame for input it cannot use."""

    @abc.abstractmethod
    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """The trained model as ``(arrays, meta)``: numeric arrays and JSON-ready metadata (:func:`models.save`)."""

    @classmethod
    @abc.abstractmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict) -> Detector:
        """A trained detector from what :meth:`state` returned (``meta`` also holds ``"method"``)."""

    # ---------------------------------------------------------------- shared behaviour
    def skip_reason(self, frame: Frame) -> str | None:
        """Why ``frame`` cannot be used by this method (the evaluation skips and counts it by reason), or None."""
        if self.needs_depth and not frame.has_depth:
            return "no depth (method needs depth)"
        return None

    @classmethod
    def quick_config(cls) -> dict:
        """Constructor keywords for a small, fast training (the contract tests, smoke runs of the benchmark): the
        method's shape and behaviour, not its accuracy. None by default."""
        return {}

    @classmethod
    def dataset_config(cls, dataset: str) -> dict:
        """Constructor keywords this method wants on ``dataset`` (one of :data:`DATASETS`); none by default."""
        if dataset not in DATASETS:
            raise ValueError(f"unknown dataset {dataset!r}; known: {', '.join(DATASETS)}")
        return {}

    def save(self, path: Path | str) -> Path:
        """Write the trained model to ``path`` (:mod:`grasplib.models` format)."""
        if not self.fitted:
            raise RuntimeError(f"{self.name}: nothing to save, the detector is not trained")
        arrays, meta = self.state()
        return models.save(path, self.name, arrays, meta)

    @classmethod
    def load(cls, path: Path | str) -> Detector:
        """A trained detector of this class from ``path``; :class:`grasplib.models.ModelFormatError` if the file
        is not a model of this method or of this format version."""
        meta, arrays = models.load(path, cls.name)
        det = cls.from_state(arrays, meta)
        det.fitted = True
        return det

    def _require_fitted(self) -> None:
        if not self.fitted:
            raise RuntimeError(f"{self.name}: fit() or load() the detector before detect()")


def register(name: str):
    """Class decorator: make a :class:`Detector` subclass reachable as ``create(name)``."""

    def deco(cls):
        if not (isinstance(cls, type) and issubclass(cls, Detector)):
            raise TypeError(f"detector {name!r}: {cls!r} is not a subclass of grasplib.detectors.Detector")
        if name in _REGISTRY and _REGISTRY[name] is not cls:
            raise ValueError(f"detector {name!r} is registered twice")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return deco


def _load_all() -> None:
    for module in _MODULES:
        importlib.import_module(module)  # a misspelt or broken module fails here, loudly


def names() -> list[str]:
    """Every registered detector name, sorted."""
    _load_all()
    return sorted(_REGISTRY)


def get(name: str) -> type[Detector]:
    """The class registered as ``name``; ``KeyError`` listing the known names otherwise."""
    _load_all()
    if name not in _REGISTRY:
        raise KeyError(f"unknown detector {name!r}; known: {', '.join(sorted(_REGISTRY)) or 'none'}")
    return _REGISTRY[name]


def create(name: str, **kwargs) -> Detector:
    """A new, untrained detector of the method ``name``."""
    return get(name)(**kwargs)


def load(path: Path | str) -> Detector:
    """The trained detector saved in ``path``, of whichever registered method the file names.

    Raises ``FileNotFoundError`` or :class:`grasplib.models.ModelFormatError` (a file that is not a model, of
    another version, or of a method no registered detector provides).
    """
    method = models.method_of(path)
    _load_all()
    if method not in _REGISTRY:
        raise models.ModelFormatError(f"{path} holds a model of method {method!r}, which no registered detector "
                                      f"provides (known: {', '.join(sorted(_REGISTRY))})")
    return _REGISTRY[method].load(path)
