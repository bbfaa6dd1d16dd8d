"""Saxena, Wong, Ng 2008: a full gripper configuration chosen by an image term and a point-cloud term (Eq. 2).

``P(y | α, R, I) ∝ P(y | α, R) · P(y | α, I)`` (Eq. 2, conditional independence of the cloud ``R`` and the image
``I`` given the grasp, uniform priors), and inference maximises its logarithm. As the paper does for efficiency:

1. **Image term** :class:`grasplib.saxena2008_image.GraspPointClassifier` — Saxena et al.'s grasping-point
   classifier on the 17-filter bank, trained on the centres of the frames' labelled grasps — gives the
   ``points`` most probable grid pixels with a depth reading, at least ``separation_px`` apart; their 3-D points
   fix the hand centre.
2. **Configurations** about each point, ``samples`` of them, drawn by
   :func:`grasplib.saxena2008_sampling.sample_configurations` (approach over the hemisphere above the table, roll,
   opening; only configurations whose fingertips stay above the table, :func:`~grasplib.saxena2008_sampling.
   table_plane`).
3. **Cloud term** ``P(y | α, R; θ)``, logistic in the features ψ(R, α) of :mod:`grasplib.features.saxena`
   (presence, symmetry, local planarity). The transcription prints it as ``1 / exp(1 + ψᵀθ)``, which is not a
   probability for every ψ; the evident intent, the logistic ``1 / (1 + exp(−ψᵀθ))``, is what is used. It is
   scikit-learn's ``LogisticRegression`` (balanced classes, ``C``) on the features standardised on the training
   rows, kept as arrays.
4. The score of a configuration is ``log P(y | α, R) + log P(y | α, I)`` of its point; the detections are every
   configuration, best first, each with its image rectangle (:func:`~grasplib.saxena2008_sampling.image_rectangle`,
   for the offline metrics) and its camera-frame :class:`~grasplib.camera.GripperPose` (executed as it is by a
   robot trial: the seed point on the seen surface is its position, the approach, roll and opening its own).

The cloud term's training configurations, per frame, from the first source it has:

* **physics**: the frame is a scene of the simulated dataset with a ``saxena-labels`` file for the hand
  (:mod:`grasplib.sim.saxena_labelling`): configurations executed by the free-floating hand, Good (grade ≥ 1)
  against Bad.
* **rectangles** (a real dataset, a scene not yet labelled): ``samples`` configurations about the centre of each
  labelled rectangle with depth, drawn as inference draws them, positive when the configuration's image rectangle
  matches a positive rectangle by the Cornell metric and its approach is within ``RECTANGLE_TILT`` of the optical
  axis (a labelled rectangle is a grasp seen from the camera, saying nothing of other approaches).

``saxena2008-three-finger`` is the same for the three-finger hand (:mod:`grasplib.sim.three_finger`): its
configurations also draw the spread, its cloud features are the hand's (45), its cloud term learns from that hand's
physics labels, and each detection carries its spread (``Detections.spreads``) for the robot to execute it.

``saxena2008-image-only`` is the paper's image-only baseline: the same image term, one configuration per point
with the approach straight down into the table and a drawn roll and opening, ranked by the image term alone.
``saxena2008-cloud-only`` is the other half of the ablation: the seed points drawn uniformly among the frame's
above-table grid pixels (:func:`~grasplib.saxena2008_image.uniform_points`, the same count and separation), the
configurations ranked by the cloud term alone.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import ClassVar

import numpy as np
from scipy.special import log_expit

from . import metrics
from . import rectangles as rect
from . import saxena2008_sampling as sampling
from .camera import deproject
from .detectors import Detections, Detector, register
from .features import saxena as cloud
from .features.le import depth_z
from .frame import Frame
from .saxena2008_image import GraspPointClassifier, ImageConfig, uniform_points

GRADE_SOURCES = ("physics", "rectangles")
RECTANGLE_TILT = np.radians(30.0)  # a rectangle label's approach: within this of the optical axis
CLOUD_PIXEL_STEP = 2  # the cloud term reads every second pixel in each direction (a quarter of the points)
MIN_HEIGHT = 0.01  # m: a hand centre's seed point this far above the table at least (a point on the table is no grasp)


def _take_points(frame: Frame, corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 3-D points ``(M, 3)`` under the centres of rectangles ``corners`` ``(N, 4, 2)`` with a depth reading,
    and the indices of those rectangles."""
    z = frame.depth_as("z")
    c = np.rint(rect.corners_to_centre(corners)[:, :2]).astype(int)
    h, w = z.shape
    inside = (c[:, 0] >= 0) & (c[:, 0] < w) & (c[:, 1] >= 0) & (c[:, 1] < h)
    idx = np.flatnonzero(inside)
    d = z[c[idx, 1], c[idx, 0]]
    ok = np.isfinite(d) & (d > 0)
    idx = idx[ok]
    return deproject(c[idx, 0], c[idx, 1], d[ok], frame.K), idx


class Saxena2008(Detector):
    """The paper's detector for one hand (module docstring)."""

    needs_depth = True
    hand: ClassVar[str] = "parallel"
    use_cloud: ClassVar[bool] = True
    use_image: ClassVar[bool] = True

    def __init__(self, seed: int = 0, points: int = 10, samples: int = 50, separation_px: float = 20.0,
                 C: float = 1.0, image_C: float = 1.0, labels_folder: str | None = None):
        super().__init__(seed)
        self.points, self.samples, self.separation_px = int(points), int(samples), float(separation_px)
        self.C, self.image_C, self.labels_folder = float(C), float(image_C), labels_folder
        self.image = GraspPointClassifier(ImageConfig(C=self.image_C))
        self.model: dict[str, np.ndarray] = {}

    @classmethod
    def quick_config(cls) -> dict:
        return {"points": 3, "samples": 8}

    # ------------------------------------------------------------ inference
    def sampling(self) -> sampling.SamplingConfig:
        return sampling.SamplingConfig() if self.use_cloud else sampling.SamplingConfig(max_tilt=0.0)

    def table(self, frame: Frame) -> tuple[np.ndarray, float]:
        """The frame's table plane ``(down, offset)`` (:func:`grasplib.saxena2008_sampling.table_plane`)."""
        return sampling.table_plane(frame, np.random.default_rng(self.seed))

    def above_table(self, frame: Frame, plane: tuple[np.ndarray, float]) -> np.ndarray:
        """``(H, W)`` bool: the pixels whose seen point is at least :data:`MIN_HEIGHT` above the table."""
        down, offset = plane
        z = depth_z(frame, "Saxena 2008's point-cloud term")
        h, w = z.shape
        v, u = np.mgrid[0:h, 0:w]
        P = deproject(u.ravel(), v.ravel(), z.ravel(), frame.K).reshape(h, w, 3)
        with np.errstate(invalid="ignore"):
            return np.nan_to_num(offset - P @ down, nan=-1.0) >= MIN_HEIGHT

    def configurations(self, frame: Frame, points: np.ndarray, n: int, rng: np.random.Generator,
                       plane: tuple[np.ndarray, float] | None = None) -> sampling.Sampled:
        down, offset = self.table(frame) if plane is None else plane
        return sampling.sample_configurations(points, down, n, self.hand, rng, self.sampling(), table_offset=offset)

    def cloud_log_probability(self, frame: Frame, configs: cloud.Configuration) -> np.ndarray:
        """``log P(y = 1 | α, R)`` ``(N,)`` of ``configs`` on ``frame``'s point cloud."""
        X = cloud.features(cloud.prepare(frame, pixel_step=CLOUD_PIXEL_STEP), configs)
        return log_expit(((X - self.model["mean"]) / self.model["scale"]) @ self.model["coef"]
                         + float(self.model["intercept"][0]))

    def image_log_probability(self, frame: Frame, pixels: np.ndarray) -> np.ndarray:
        """``log P(y = 1 | I)`` ``(N,)`` at the image term's grid pixels nearest ``pixels`` ``(N, 2)`` ``(x, y)``:
        the image term of configurations centred there (another method's candidates, labelled ones)."""
        logit, rows, cols = self.image.decision_map(frame)
        pixels = np.asarray(pixels, float).reshape(-1, 2)
        r = np.abs(rows[None, :] - pixels[:, 1:2]).argmin(axis=1)
        c = np.abs(cols[None, :] - pixels[:, 0:1]).argmin(axis=1)
        return log_expit(logit[r, c])

    def detect(self, frame: Frame) -> Detections:
        """Every sampled configuration of the frame, ranked by Eq. 2's log-probability, best first. ``meta``
        ``timing_ms`` splits the time: ``table`` (the plane and the above-table mask), ``image`` (the image term's
        points), ``samples`` (drawing the configurations), ``cloud`` (their features and the cloud term) and
        ``output`` (poses and image rectangles)."""
        self._require_fitted()
        clock, timing = time.perf_counter(), {}

        def lap(part: str) -> None:
            nonlocal clock
            now = time.perf_counter()
            timing[part] = round(1e3 * (now - clock), 3)
            clock = now

        plane = self.table(frame)
        allowed = self.above_table(frame, plane)  # a FrameError naming a frame without valid depth
        lap("table")
        if self.use_image:
            top = self.image.top_points(frame, self.points, self.separation_px, allowed)
        else:
            top = uniform_points(frame, self.points, self.separation_px, self.image.config.stride_px,
                                 np.random.default_rng([self.seed, 2]), allowed)
        lap("image")
        if len(top.points) == 0:
            det = Detections.empty()
            det.meta = {"points": 0, "configurations": 0, "timing_ms": timing}
            return det
        s = self.configurations(frame, top.points, self.samples if self.use_cloud else 1,
                                np.random.default_rng([self.seed, 1]), plane)
        configs = s.configurations
        lap("samples")
        log_image = np.log(np.clip(top.probability, 1e-300, 1.0))[s.point]
        score = log_image + (self.cloud_log_probability(frame, configs) if self.use_cloud and len(configs) else 0.0)
        lap("cloud")
        # a pose's position is its seed point on the seen surface: a robot trial goes its own depth past it
        poses = [replace(sampling.to_gripper_pose(configs, k), position=top.points[s.point[k]].copy())
                 for k in range(len(configs))]
        corners = rect.centre_to_corners(sampling.image_rectangle(configs, frame.K)) if len(configs) \
            else np.zeros((0, 4, 2))
        extra = {"spreads": configs.spread} if self.hand == "three-finger" else {}
        det = Detections.ranked(corners, score, poses=poses, **extra)
        lap("output")
        det.meta = {"points": len(top.points), "configurations": len(configs), "short_points": s.short,
                    "timing_ms": timing}
        return det

    # ------------------------------------------------------------ training
    def training_configurations(self, frame: Frame) -> tuple[cloud.Configuration, np.ndarray, str] | None:
        """One training frame's ``(configurations, good (N,) bool, source)``, or ``None`` without any (module
        docstring)."""
        from .sim import saxena_labelling

        scene = frame.meta.get("scene")
        labels = saxena_labelling.scene_labels(scene, self.hand, self.labels_folder) if scene else None
        if labels is not None:
            return labels.configurations, labels.grades >= 1, "physics"
        corners = np.concatenate([frame.positives, frame.negatives])
        pts, _ = _take_points(frame, corners)
        if not len(pts) or not len(frame.positives):
            return None
        rng = np.random.default_rng([self.seed, int(frame.meta.get("image_id") or 0)])
        configs = self.configurations(frame, pts, self.samples, rng).configurations
        if not len(configs):
            return None
        params = sampling.image_rectangle(configs, frame.K)
        good = np.array([metrics.cornell_matches(c, frame.positives).any()
                         for c in rect.centre_to_corners(params)], bool)
        good &= configs.approach[:, 2] >= np.cos(RECTANGLE_TILT)
        return configs, good, "rectangles"

    def fit(self, frames: list[Frame]) -> Saxena2008:
        rng = np.random.default_rng(self.seed)
        usable = [f for f in frames if f.has_depth]
        self.summary = {"frames_without_depth": len(frames) - len(usable)}
        if self.use_image:
            self.image.fit(usable, rng)
            self.summary["image"] = dict(self.image.summary)
        if self.use_cloud:
            Xs, ys, sources = [], [], dict.fromkeys(GRADE_SOURCES, 0)
            for f in usable:
                got = self.training_configurations(f)
                if got is None:
                    continue
                configs, good, source = got
                sources[source] += 1
                Xs.append(cloud.features(cloud.prepare(f, pixel_step=CLOUD_PIXEL_STEP), configs))
                ys.append(good)
            y = np.concatenate(ys) if ys else np.zeros(0, bool)
            if y.all() or not y.any():
                raise ValueError(f"{self.name}: the cloud term needs good and bad training configurations, got "
                                 f"{int(y.sum())} good of {len(y)} (sources {sources})")
            self.model = learn_cloud(np.concatenate(Xs), y, self.C, self.seed)
            self.summary["cloud"] = {"sources": sources, "configurations": int(len(y)), "good": int(y.sum())}
        self.fitted = True
        return self

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        arrays = {f"image_{k}": v for k, v in self.image.to_arrays().items()} if self.use_image else {}
        arrays.update({f"cloud_{k}": v for k, v in self.model.items()})
        return arrays, {"seed": self.seed, "points": self.points, "samples": self.samples,
                        "separation_px": self.separation_px, "C": self.C, "image_C": self.image_C,
                        "summary": self.summary}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict) -> Saxena2008:
        det = cls(seed=meta.get("seed", 0), points=meta["points"], samples=meta["samples"],
                  separation_px=meta["separation_px"], C=meta["C"], image_C=meta["image_C"])
        if cls.use_image:
            det.image = GraspPointClassifier.from_arrays({k[6:]: v for k, v in arrays.items()
                                                          if k.startswith("image_")})
        det.model = {k[6:]: np.asarray(v) for k, v in arrays.items() if k.startswith("cloud_")}
        det.summary = meta.get("summary", {})
        det.fitted = True
        return det


def learn_cloud(X: np.ndarray, good: np.ndarray, C: float, seed: int = 0) -> dict[str, np.ndarray]:
    """The cloud term's logistic regression on feature rows ``X`` and labels ``good``: its standardiser and
    weights as arrays (``mean``, ``scale``, ``coef``, ``intercept``)."""
    from sklearn.linear_model import LogisticRegression

    mu, sd = X.mean(axis=0), X.std(axis=0)
    sd = np.where(sd > 1e-12, sd, 1.0)
    lr = LogisticRegression(C=C, class_weight="balanced", max_iter=2000, random_state=seed)
    lr.fit((X - mu) / sd, good)
    return {"mean": mu, "scale": sd, "coef": lr.coef_.ravel().astype(float), "intercept": lr.intercept_.astype(float)}


@register("saxena2008")
class Saxena2008Parallel(Saxena2008):
    """Configurations of the Panda's parallel jaw, ranked by the image and the cloud term (Eq. 2)."""


@register("saxena2008-three-finger")
class Saxena2008ThreeFinger(Saxena2008):
    """Configurations of the three-finger hand (approach, roll, opening and spread), ranked by both terms."""

    hand = "three-finger"


@register("saxena2008-image-only")
class Saxena2008ImageOnly(Saxena2008):
    """The image term alone, the approach straight down (the paper's image-only baseline)."""

    use_cloud = False


@register("saxena2008-cloud-only")
class Saxena2008CloudOnly(Saxena2008):
    """The cloud term alone, about seed points drawn without the image term (the feature-group ablation)."""

    use_image = False
