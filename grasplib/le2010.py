"""Le, Kamm, Kara, Ng 2010: contact-point candidates ranked by a linear model of their features, registered by name.

* ``le2010-ndcg``: contact pairs for the Panda's parallel jaw (:func:`grasplib.le2010_candidates.pairs`), their
  §IV features (:mod:`grasplib.features.le`), ranked by the linear structural SVM that optimises NDCG@10 (§V-B,
  :class:`grasplib.learn.ndcg_svm.NDCGStructSVM`): one query per training frame, its graded candidates; tied
  grades take the ideal ranking the model itself prefers as their ground truth (``ties="latent"``, chosen over
  the average of the ideal rankings on the training scenes' cross-validation, :mod:`grasplib.le2010_offline`).
* ``le2010-accuracy``: the same candidates and features, ranked by a linear SVM trained for classification accuracy
  (scikit-learn's ``LinearSVC``, squared hinge): Good and Very Good (grades 1, 2) against Bad (0), the paper's
  "optimize classification accuracy" column. It ranks by its decision function.
* ``le2010-ndcg-three-finger``, ``le2010-accuracy-three-finger``: the same for contact triples ``(a, b, lone)``
  (:func:`grasplib.le2010_candidates.triples`) and the three-finger hand of :mod:`grasplib.sim.three_finger`
  (``hand = "three-finger"``; a robot trial executes them with that hand on the Panda).

Both standardise the features on the training rows (mean and standard deviation; a constant column gets weight 0)
and learn on the same queries. ``C`` is each learner's (the structural SVM's weights the *mean* hinge over queries,
``LinearSVC``'s the *sum* over candidates, so their scales differ); the defaults are the values the
cross-validation over the simulated training objects of ``python -m grasplib le-ranking --hand H`` chose for each
hand's candidates (:mod:`grasplib.le2010_offline`; its result file records the curve): for pairs 10 (NDCG) and
0.01 (accuracy), for triples 0.1 and 10. The camera frame is the robot frame of the
distance features (a detector is not told where a robot stands: those columns then repeat the camera's).

Training grades, per frame, from the first source it has:

1. **physics**: the frame is a scene of the simulated dataset (``meta["scene"]``) with a labels file of
   ``python -m grasplib le-labels`` for the hand (:mod:`grasplib.sim.le_labelling`): the candidates that were
   executed there and their grades — what the paper's labels are.
2. **rectangles** (a real dataset, or a scene not yet labelled): ``label_pairs`` of the frame's own candidates,
   drawn as the labeller draws them (stratified along the object), each graded by the frame's labelled
   rectangles: the best grade (a positive of an ungraded dataset is 1, Good) of the positives its executed
   rectangle matches by the Cornell metric, 0 when it matches none.

``Detections`` carry each candidate's rectangle — a pair's as the gripper executes it
(:func:`~grasplib.le2010_candidates.executed_params`: opened by the dataset's margin beyond the contacts), a
triple's from the lone contact to the pair's midpoint — and its ``contacts`` ``(N, F, 2)``;
``summary["grade_sources"]`` counts the training frames of each source.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from . import le2010_candidates as le
from . import metrics
from . import rectangles as rect
from .detectors import Detections, Detector, register
from .features import le as le_features
from .frame import Frame, FrameError
from .learn.ndcg_svm import NDCGStructSVM

GRADE_SOURCES = ("physics", "rectangles")


def standardiser(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column mean and scale of ``X``: the standard deviation, 1 where a column is constant (its weight stays 0)."""
    mu, sd = X.mean(axis=0), X.std(axis=0)
    return mu, np.where(sd > 1e-12, sd, 1.0)


def physics_labels(frame: Frame, hand: str = "parallel", folder=None) -> tuple[np.ndarray, np.ndarray] | None:
    """``(contacts (N, F, 2), grades (N,))`` of the frame's scene from its ``le-labels`` file for ``hand``, or
    ``None`` when the frame is not a labelled scene (no ``meta["scene"]``, no file, or no labels for the hand).
    A corrupt file raises ``ValueError`` naming it."""
    from .sim import le_labelling

    scene = frame.meta.get("scene")
    labels = le_labelling.scene_labels(scene, hand, folder) if scene else None
    return None if labels is None else (labels.contacts.astype(float), labels.grades)


def rectangle_grades(frame: Frame, params: np.ndarray) -> np.ndarray:
    """Each rectangle of ``params`` ``(N, 5)`` graded by the frame's positives (module docstring, source 2)."""
    pos = frame.positives
    grades = np.zeros(len(params), np.int64)
    if len(pos) == 0 or len(params) == 0:
        return grades
    label_grade = np.asarray(frame.grades, np.int64) if frame.grades is not None and len(frame.grades) == len(pos) \
        else np.ones(len(pos), np.int64)
    for i, c in enumerate(rect.centre_to_corners(params)):
        match = metrics.cornell_matches(c, pos)
        if match.any():
            grades[i] = int(label_grade[match].max())
    return grades


class Le2010(Detector):
    """The shared pipeline: candidates, features, a linear score (a subclass sets :meth:`learn` and may set
    :attr:`hand`)."""

    needs_depth = True
    hand: ClassVar[str] = "parallel"  # or "three-finger": its candidates are triples

    default_C: float = 1.0  # each learner's, chosen on the training scenes (module docstring)

    def __init__(self, seed: int = 0, C: float | None = None, label_pairs: int = 40,
                 labels_folder: str | None = None):
        super().__init__(seed)
        C = self.default_C if C is None else C
        self.C, self.label_pairs, self.labels_folder = float(C), int(label_pairs), labels_folder
        self.model: dict[str, np.ndarray] = {}

    @classmethod
    def quick_config(cls) -> dict:
        return {"label_pairs": 20}

    # ------------------------------------------------------------ the pipeline
    @property
    def fingers(self) -> int:
        return le.FINGERS[self.hand]

    def candidates(self, frame: Frame) -> le.Candidates:
        """The frame's contact pairs or triples (:mod:`grasplib.le2010_candidates`, default configuration)."""
        if frame.depth is None:
            raise FrameError(f"frame {frame.name!r}: no depth (Le 2010 needs depth)")
        return le.pairs(frame) if self.hand == "parallel" else le.triples(frame)

    def rectangles(self, frame: Frame, cands: le.Candidates) -> np.ndarray:
        """The candidates' image rectangles ``(N, 5)``: a pair's as the gripper executes it, a triple's own."""
        return le.executed_params(cands, frame.K.fx) if self.hand == "parallel" else cands.params

    def score(self, X: np.ndarray) -> np.ndarray:
        """The linear score of feature rows ``X``, higher is better."""
        return ((np.asarray(X, float) - self.model["mean"]) / self.model["scale"]) @ self.model["coef"] \
            + float(self.model["intercept"][0])

    def detect(self, frame: Frame) -> Detections:
        """The frame's contact pairs ranked by the learnt score, best first (module docstring)."""
        self._require_fitted()
        cands = self.candidates(frame)
        if len(cands) == 0:
            det = Detections.empty()
            det.meta = {"candidates": 0}
            return det
        X = le_features.frame_features(frame, cands.contacts)
        params = self.rectangles(frame, cands)
        det = Detections.ranked(rect.centre_to_corners(params), self.score(X), contacts=cands.contacts)
        det.meta = {"candidates": len(cands)}
        return det

    # ------------------------------------------------------------ training
    def query(self, frame: Frame) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        """One training frame's ``(features, grades, contacts, source)`` (module docstring)."""
        labels = physics_labels(frame, self.hand, self.labels_folder)
        if labels is not None:
            contacts, grades = labels
            source = "physics"
        else:
            cands = self.candidates(frame)
            chosen = le.stratified(le.centres(cands), self.label_pairs,
                                np.random.default_rng([self.seed, int(frame.meta.get("image_id") or 0)]))
            contacts = cands.contacts[chosen]
            grades = rectangle_grades(frame, self.rectangles(frame, cands)[chosen])
            source = "rectangles"
        X = le_features.frame_features(frame, contacts) if len(contacts) else np.zeros((0, self.n_features))
        return X.astype(float), np.asarray(grades, np.int64), np.asarray(contacts, float), source

    @property
    def n_features(self) -> int:
        return len(le_features.FEATURE_NAMES[self.fingers])

    def queries(self, frames: list[Frame]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every training frame with depth as a query ``(X, g)``; the counts go to :attr:`summary`."""
        out, sources, skipped = [], dict.fromkeys(GRADE_SOURCES, 0), 0
        for f in frames:
            if not f.has_depth:
                skipped += 1
                continue
            X, g, _, source = self.query(f)
            sources[source] += 1
            if len(g):
                out.append((X, g))
        grades = np.concatenate([g for _, g in out]) if out else np.zeros(0, int)
        self.summary.update(grade_sources=sources, frames_without_depth=skipped, queries=len(out),
                            candidates=int(len(grades)), grades=np.bincount(grades, minlength=3).tolist())
        return out

    def fit(self, frames: list[Frame]) -> Le2010:
        qs = self.queries(frames)
        if not qs:
            raise ValueError(f"{self.name}: no training frame with depth and candidates")
        mu, sd = standardiser(np.concatenate([X for X, _ in qs]))
        coef, intercept = self.learn([((X - mu) / sd, g) for X, g in qs])
        self.model = {"mean": mu, "scale": sd, "coef": np.asarray(coef, float),
                      "intercept": np.array([float(intercept)])}
        self.fitted = True
        return self

    def learn(self, queries: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, float]:
        """``(coef, intercept)`` of the linear score from standardised queries."""
        raise NotImplementedError

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        return dict(self.model), {"C": self.C, "label_pairs": self.label_pairs, "seed": self.seed,
                                  "summary": self.summary}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict) -> Le2010:
        det = cls(seed=meta.get("seed", 0), C=meta["C"], label_pairs=meta["label_pairs"])
        det.model = {k: np.asarray(v) for k, v in arrays.items()}
        det.summary = meta.get("summary", {})
        det.fitted = True
        return det


def learn_ndcg(queries: list[tuple[np.ndarray, np.ndarray]], C: float, ties: str = "latent"
               ) -> tuple[np.ndarray, float, dict]:
    """The NDCG@10 structural SVM on ``queries`` (``ties``: its ground truth of tied grades,
    :mod:`grasplib.learn.ndcg_svm`): ``(coef, 0, summary)`` (a ranking has no intercept)."""
    svm = NDCGStructSVM(C=C, k=10, ties=ties).fit(queries)
    return svm.coef_, 0.0, {"rounds": len(svm.outer_), "iterations": [r["iterations"] for r in svm.outer_],
                            "converged": bool(all(r["converged"] for r in svm.outer_)),
                            "queries_without_positive": svm.n_skipped_}


def learn_accuracy(queries: list[tuple[np.ndarray, np.ndarray]], C: float, seed: int = 0
                   ) -> tuple[np.ndarray, float, dict]:
    """A linear SVM for classification accuracy, Good or Very Good against Bad: ``(coef, intercept, summary)``."""
    from sklearn.svm import LinearSVC

    X = np.concatenate([X for X, _ in queries])
    y = np.concatenate([g for _, g in queries]) >= 1
    if y.all() or not y.any():
        raise ValueError(f"classification needs both Bad and Good candidates, got {int(y.sum())} of {len(y)} Good")
    # the squared hinge in the primal: liblinear converges on it, where the plain hinge's dual stalls
    svm = LinearSVC(C=C, loss="squared_hinge", dual=False, max_iter=5000, random_state=seed).fit(X, y)
    return svm.coef_[0], float(svm.intercept_[0]), {"iterations": int(svm.n_iter_)}


@register("le2010-ndcg")
class Le2010NDCG(Le2010):
    """Pairs ranked by the NDCG@10 structural SVM (Le 2010 §V-B)."""

    default_C = 10.0

    def learn(self, queries):
        coef, intercept, info = learn_ndcg(queries, self.C)
        self.summary["learner"] = info
        return coef, intercept


@register("le2010-accuracy")
class Le2010Accuracy(Le2010):
    """Pairs ranked by a linear SVM trained for classification accuracy (Le 2010 Table I's first column)."""

    default_C = 0.01

    def learn(self, queries):
        coef, intercept, info = learn_accuracy(queries, self.C, self.seed)
        self.summary["learner"] = info
        return coef, intercept


@register("le2010-ndcg-three-finger")
class Le2010NDCGThreeFinger(Le2010NDCG):
    """Contact triples for the three-finger hand, ranked by the NDCG@10 structural SVM."""

    hand = "three-finger"
    default_C = 0.1


@register("le2010-accuracy-three-finger")
class Le2010AccuracyThreeFinger(Le2010Accuracy):
    """Contact triples for the three-finger hand, ranked by a linear SVM trained for classification accuracy."""

    hand = "three-finger"
    default_C = 10.0
