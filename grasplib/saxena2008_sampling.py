"""Saxena, Wong, Ng 2008, §"Probabilistic Model", *Inference*: the configurations α sampled about a hand centre.

The paper fixes the hand centre at one of the image classifier's 3-D points and finds the rest of α (``n − 3``
dimensions) "by sampling randomly from this space of 'likely' configurations". The space is left open; the choices
here, the fields of :class:`SamplingConfig` (camera frame, metres and radians, :mod:`grasplib.features.saxena`'s
:class:`~grasplib.features.saxena.Configuration`):

* **Approach**: uniform over the spherical cap of directions within ``max_tilt`` of straight down into the table
  (``down``), i.e. ``cos(tilt)`` uniform on ``[cos(max_tilt), 1]`` and the azimuth uniform on ``[0, 2π)``; the
  default ``max_tilt = π/2`` is the whole hemisphere above the table, side approaches included.
* **Roll** about the approach, uniform on ``parallel_roll = [0, π)`` (the parallel jaw is unchanged by a half turn)
  or ``three_finger_roll = [0, 2π)``. Roll 0 puts the closing direction horizontal: along ``down × h`` for the
  approach tilted towards the horizontal direction ``h``.
* **Spread** (the three-finger hand only) uniform on ``spread = [0, π/2]``, the hand's whole range; 0 for the
  parallel jaw.
* **Opening** uniform on ``parallel_opening = [0.01, 0.08]`` m (the Panda's widest) or ``three_finger_opening =
  [0.03, 0.12]`` m, capped at spread ``θ`` by the widest the hand opens there, ``max_opening − spread_arm ·
  (1 − cos θ)`` (:func:`max_opening_at`: the F1/F2 knuckles, on their spread arms, come closer to F3 as they
  spread).
* **Grasp depth**: the hand centre (at the fingertips) is the seen surface point pushed ``grasp_depth`` along the
  approach, uniform on ``[0.005, 0.03]`` m: the fingertips end half a centimetre to three centimetres past the
  surface, the enclosed volume running back from there to the palm.

The paper's further restriction — "the gap between the finger and the object is unlikely to be larger than a
certain value" — is left to the learner: openings are drawn without looking at the cloud, and the features
(:func:`grasplib.features.saxena.features`) see what they enclose.

**Feasibility** (:func:`feasible`, the one rule): with the table plane known — ``down`` and the table's offset
along it from the camera, the plane ``down · p = offset`` — a configuration is feasible when its hand centre and
every fingertip (:meth:`~grasplib.features.saxena.Configuration.fingertips`) are at least ``table_clearance``
(5 mm) above the table, a point's height being ``offset − down · p``. A configuration that fails it would drive a
finger into the table: a physics label would grade it Bad untried and inference would spend a feature vector on
it.

Draws, for ``M`` points and ``n`` configurations a point, in point-major order (configuration ``i · n + j`` is
the ``j``-th about point ``i``): ``cos(tilt)``, azimuth, roll, spread (the three-finger hand only), opening
fraction and depth, each ``(M · n,)`` from the caller's generator in that order — the same generator state gives
the same configurations. Given the table's offset, the sampler keeps only feasible configurations and draws in
rounds: each round draws ``n`` about every point still short of ``n`` feasible ones (one batch, in the order
above), keeping the first feasible ones in draw order, for at most ``feasible_rounds`` rounds (100). Round 0 is
the unconstrained draw, so a configuration feasible there is the one drawn without the table. A point that has
fewer than ``n`` after the last round keeps what it has (a point under the table, none); :class:`Sampled`
counts them.

The table's direction (:func:`table_down`) and plane (:func:`table_plane`) come from the frame's camera pose when
it carries one (the simulator's rendered frames: ``meta["camera"].T_world_cam``; the simulated dataset's exported
frames, :func:`grasplib.evaluate.sim_frames`: ``meta["T_world_cam"]``; world ``+z`` up, the table top at world
``z = meta["table_top"]``, default :data:`WORLD_TABLE_TOP`) and otherwise from the support plane of the point
cloud (:func:`support_plane`, RANSAC with an inlier threshold of ``RANSAC_THRESHOLD`` = 5 mm, then a
least-squares refit on the inliers).

For the rectangle metrics a parallel-jaw configuration is also a :class:`~grasplib.camera.GripperPose`
(:func:`to_gripper_pose`) and an image rectangle (:func:`image_rectangle`, centre form of
:mod:`grasplib.rectangles`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rectangles as rect
from .camera import GripperPose, Intrinsics, deproject, rigid_transform
from .features import saxena
from .features.le import depth_z
from .frame import Frame, FrameError

RANSAC_THRESHOLD = 0.005  # m, a point's distance from a hypothesised plane to count as on it
RANSAC_ITERATIONS = 200
RANSAC_POINTS = 20_000  # points the hypotheses are scored on (a random subset of a larger cloud)
RANSAC_SEED = 0  # the plane fit's generator when table_down is given none
_WORLD_DOWN = np.array([0.0, 0.0, -1.0])  # the simulator's world: +z up, the table below
WORLD_TABLE_TOP = 0.0  # m, the world z of the simulator's table top (grasplib.sim.world.WorldConfig.table_top)


@dataclass(frozen=True)
class SamplingConfig:
    """The space of configurations sampled about a hand centre (radians, metres; module docstring)."""

    max_tilt: float = np.pi / 2
    grasp_depth: tuple[float, float] = (0.005, 0.03)
    parallel_roll: tuple[float, float] = (0.0, np.pi)
    three_finger_roll: tuple[float, float] = (0.0, 2 * np.pi)
    parallel_opening: tuple[float, float] = (0.01, 0.08)
    three_finger_opening: tuple[float, float] = (0.03, 0.12)
    spread: tuple[float, float] = (0.0, np.pi / 2)
    table_clearance: float = 0.005
    feasible_rounds: int = 100

    def __post_init__(self) -> None:
        if not np.isfinite(self.table_clearance):
            raise ValueError(f"SamplingConfig.table_clearance must be finite (m), got {self.table_clearance!r}")
        if int(self.feasible_rounds) != self.feasible_rounds or self.feasible_rounds < 1:
            raise ValueError(f"SamplingConfig.feasible_rounds must be a positive integer, got "
                             f"{self.feasible_rounds!r}")
        if not 0.0 <= self.max_tilt <= np.pi / 2:
            raise ValueError(f"SamplingConfig.max_tilt must lie in [0, π/2] (the hemisphere above the table), got "
                             f"{self.max_tilt!r}")
        for k in ("grasp_depth", "parallel_roll", "three_finger_roll", "parallel_opening", "three_finger_opening",
                  "spread"):
            v = getattr(self, k)
            if len(v) != 2 or not np.all(np.isfinite(v)) or v[0] > v[1]:
                raise ValueError(f"SamplingConfig.{k} must be a finite range (low, high) with low ≤ high, got {v!r}")
        for hand in saxena.HANDS:
            vol, (_, opening, spread) = saxena.DEFAULT.volume(hand), self.ranges(hand)
            if opening[0] <= 0 or opening[1] > vol.max_opening + 1e-12:
                raise ValueError(f"SamplingConfig: the {hand} opening range {opening} must lie in "
                                 f"(0, {vol.max_opening:g}] m, the hand's max_opening")
            if spread[0] < 0 or spread[1] > vol.max_spread + 1e-12:
                raise ValueError(f"SamplingConfig.spread {spread} must lie in [0, {vol.max_spread:.4g}] rad, the "
                                 f"{hand} hand's spread")
            widest = float(max_opening_at(vol, spread[1]))
            if opening[0] > widest:
                raise ValueError(f"SamplingConfig: the {hand} opening range {opening} starts above the widest the "
                                 f"hand opens at spread {spread[1]:.4g} rad ({widest:g} m)")

    def ranges(self, hand: str) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """``(roll, opening, spread)`` ranges of ``hand`` (the parallel jaw's spread is ``(0, 0)``)."""
        if hand == "parallel":
            return self.parallel_roll, self.parallel_opening, (0.0, 0.0)
        if hand == "three-finger":
            return self.three_finger_roll, self.three_finger_opening, self.spread
        raise ValueError(f"hand must be one of {saxena.HANDS}, got {hand!r}")


def max_opening_at(volume: saxena.HandVolume, spread) -> np.ndarray:
    """The widest opening (m) of a hand at ``spread`` rad: ``max_opening − spread_arm · (1 − cos spread)``."""
    return volume.max_opening - volume.spread_arm * (1.0 - np.cos(np.asarray(spread, float)))


def _unit(v, what: str) -> np.ndarray:
    a = np.asarray(v, float)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
        raise ValueError(f"{what} must be a finite non-zero 3-vector, got {v!r}")
    return a / np.linalg.norm(a)


def _basis(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``e1``, ``e2 = d × e1`` completing ``d`` to a right-handed frame (a fixed choice)."""
    ref = np.eye(3)[int(np.argmin(np.abs(d)))]
    e1 = np.cross(d, ref)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(d, e1)


@dataclass(frozen=True)
class Sampled:
    """What :func:`sample_configurations` drew: ``configurations`` (point-major), ``point`` ``(N,)`` int64 the
    index of each one's seed point, ``wanted`` the configurations asked per point and ``draws`` ``(M,)`` int64
    the configurations drawn about each point (``wanted`` without the table; feasible or not with it)."""

    configurations: saxena.Configuration
    point: np.ndarray
    wanted: int
    draws: np.ndarray

    def __len__(self) -> int:
        return len(self.configurations)

    @property
    def counts(self) -> np.ndarray:
        """``(M,)`` int64: the configurations kept about each point."""
        return np.bincount(self.point, minlength=len(self.draws)).astype(np.int64)

    @property
    def short(self) -> int:
        """The points with fewer than ``wanted`` configurations (no feasible draw left for them)."""
        return int(np.count_nonzero(self.counts < self.wanted))


def feasible(configs: saxena.Configuration, down, table_offset: float,
             clearance: float = SamplingConfig().table_clearance, volume: saxena.HandVolume | None = None
             ) -> np.ndarray:
    """``(N,)`` bool: the hand centre and every fingertip of ``configs`` (camera frame; ``volume`` default the
    hand's :data:`grasplib.features.saxena.DEFAULT` volume) at least ``clearance`` m above the table plane
    ``down · p = table_offset`` (``down`` the unit direction into the table, :func:`table_plane`), a point's
    height being ``table_offset − down · p`` (module docstring)."""
    d = _unit(down, "down")
    if not np.isfinite(table_offset):
        raise ValueError(f"table_offset must be finite (m), got {table_offset!r}")
    pts = np.concatenate([configs.centre[:, None, :], configs.fingertips(volume)], axis=1)  # (N, 1 + F, 3)
    return np.all(float(table_offset) - pts @ d >= clearance, axis=1)


def _take(configs: saxena.Configuration, rows: np.ndarray) -> saxena.Configuration:
    return saxena.Configuration(configs.centre[rows], configs.approach[rows], configs.closing[rows],
                                configs.opening[rows], configs.spread[rows], configs.hand)


def _draw(centres: np.ndarray, d: np.ndarray, hand: str, rng: np.random.Generator, config: SamplingConfig,
          volume: saxena.HandVolume) -> saxena.Configuration:
    """One configuration about each seen surface point of ``centres`` ``(N, 3)``, the draws in the module
    docstring's order."""
    roll_r, open_r, spread_r = config.ranges(hand)
    e1, e2 = _basis(d)
    N = len(centres)
    cos_t = rng.uniform(np.cos(config.max_tilt), 1.0, N)
    phi = rng.uniform(0.0, 2 * np.pi, N)
    roll = rng.uniform(*roll_r, N)
    spread = rng.uniform(*spread_r, N) if hand == "three-finger" else np.zeros(N)
    frac = rng.uniform(0.0, 1.0, N)
    depth = rng.uniform(*config.grasp_depth, N)
    sin_t = np.sqrt(np.clip(1.0 - cos_t ** 2, 0.0, 1.0))
    h = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2  # the horizontal direction of the tilt
    approach = cos_t[:, None] * d + sin_t[:, None] * h
    g = np.cross(d, h)  # horizontal and normal to the approach: the closing direction at roll 0
    closing = np.cos(roll)[:, None] * g + np.sin(roll)[:, None] * np.cross(approach, g)
    approach /= np.linalg.norm(approach, axis=1, keepdims=True)
    closing -= approach * (approach * closing).sum(axis=1, keepdims=True)
    closing /= np.linalg.norm(closing, axis=1, keepdims=True)
    top = np.minimum(open_r[1], max_opening_at(volume, spread))
    opening = open_r[0] + frac * np.maximum(top - open_r[0], 0.0)
    return saxena.Configuration(centres + depth[:, None] * approach, approach, closing, opening, spread, hand)


def sample_configurations(points, down, n: int, hand: str, rng: np.random.Generator,
                          config: SamplingConfig = SamplingConfig(), volume: saxena.HandVolume | None = None,
                          table_offset: float | None = None) -> Sampled:
    """Configurations of ``hand``, ``n`` about each seen surface point of ``points`` ``(M, 3)`` (camera frame,
    metres), point-major, drawn by ``rng`` (module docstring). ``down`` ``(3,)``: the direction into the table in
    the camera frame (:func:`table_down`). ``volume`` (default the hand's :data:`grasplib.features.saxena.DEFAULT`
    volume) caps the opening at each spread and places the fingertips. Without ``table_offset`` every point gets
    ``n`` (``M · n`` in all, configuration ``i · n + j`` the ``j``-th about point ``i``); with it (m, the table
    plane ``down · p = table_offset`` of :func:`table_plane`) only :func:`feasible` configurations are kept, drawn
    in rounds until each point has ``n`` or ``config.feasible_rounds`` rounds have run — fewer for a point where
    none is feasible, counted by :attr:`Sampled.short`."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
        raise ValueError(f"points must be a finite (M, 3) array, got shape {pts.shape}")
    if int(n) != n or n < 0:
        raise ValueError(f"n (configurations per point) must be a non-negative integer, got {n!r}")
    n = int(n)
    config.ranges(hand)  # names a hand that is not one
    volume = saxena.DEFAULT.volume(hand) if volume is None else volume
    d = _unit(down, "down")
    every = np.repeat(np.arange(len(pts), dtype=np.int64), n)
    if table_offset is None:
        return Sampled(_draw(pts[every], d, hand, rng, config, volume), every, n, np.full(len(pts), n, np.int64))
    if not np.isfinite(table_offset):
        raise ValueError(f"table_offset must be finite (m), got {table_offset!r}")
    need, draws = np.full(len(pts), n, np.int64), np.zeros(len(pts), np.int64)
    kept: list[tuple[saxena.Configuration, np.ndarray]] = []
    for _ in range(int(config.feasible_rounds)):
        active = np.flatnonzero(need > 0)
        if not len(active):
            break
        about = np.repeat(active, n)
        drawn = _draw(pts[about], d, hand, rng, config, volume)
        ok = feasible(drawn, d, table_offset, config.table_clearance, volume).reshape(len(active), n)
        keep = ok & (np.cumsum(ok, axis=1) <= need[active, None])  # the first feasible ones a point still needs
        rows = np.flatnonzero(keep.ravel())
        kept.append((_take(drawn, rows), about[rows]))
        need[active] -= keep.sum(axis=1)
        draws[active] += n
    point = np.concatenate([p for _, p in kept]) if kept else np.zeros(0, np.int64)
    order = np.argsort(point, kind="stable")  # point-major; about a point, in draw order
    parts = [c for c, _ in kept] or [_draw(pts[:0], d, hand, rng, config, volume)]
    joined = saxena.Configuration(*(np.concatenate([getattr(c, k) for c in parts])[order]
                                    for k in ("centre", "approach", "closing", "opening", "spread")), hand)
    return Sampled(joined, point[order], n, draws)


# ------------------------------------------------------------------------------------------------ the table
def support_plane(points, rng: np.random.Generator, threshold: float = RANSAC_THRESHOLD,
                  iterations: int = RANSAC_ITERATIONS, max_points: int = RANSAC_POINTS
                  ) -> tuple[np.ndarray, float, np.ndarray]:
    """The plane with the most points of ``points`` ``(M, 3)`` (camera frame, metres) within ``threshold``:
    ``iterations`` planes through three points drawn by ``rng``, scored on at most ``max_points`` of the points
    (drawn by ``rng``), the best refitted by least squares to its inliers among all the points. Returns the unit
    normal ``n`` ``(3,)`` pointing away from the camera (the plane is ``n · p = offset``, ``offset > 0``), the
    offset (m) and the inlier mask ``(M,)``. ``ValueError`` for fewer than 3 points."""
    P = np.asarray(points, float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 3:
        raise ValueError(f"support_plane needs an (M, 3) cloud of at least 3 points, got shape {P.shape}")
    S = P[rng.choice(len(P), max_points, replace=False)] if len(P) > max_points else P
    best, best_count = None, -1
    for _ in range(int(iterations)):
        a, b, c = S[rng.choice(len(S), 3, replace=False)]
        nrm = np.cross(b - a, c - a)
        if np.linalg.norm(nrm) < 1e-12:
            continue
        nrm /= np.linalg.norm(nrm)
        count = int(np.count_nonzero(np.abs((S - a) @ nrm) <= threshold))
        if count > best_count:
            best, best_count = (nrm, float(nrm @ a)), count
    if best is None:
        raise ValueError(f"support_plane: every sampled triple of the {len(P)} points is collinear")
    nrm, off = best
    for _ in range(2):  # least squares on the inliers, then once more on the refitted plane's inliers
        inl = np.abs(P @ nrm - off) <= threshold
        Q = P[inl]
        mu = Q.mean(axis=0)
        nrm = np.linalg.svd(Q - mu, full_matrices=False)[2][-1]
        off = float(nrm @ mu)
    if off < 0:  # away from the camera at the origin
        nrm, off = -nrm, -off
    return nrm, off, np.abs(P @ nrm - off) <= threshold


def _camera_pose(meta: dict):
    """The frame's ``T_world_cam`` when its ``meta`` carries one (``T_world_cam``, or a ``camera`` with it)."""
    if meta.get("T_world_cam") is not None:
        return meta["T_world_cam"]
    cam = meta.get("camera")
    if isinstance(cam, dict):
        return cam.get("T_world_cam")
    return getattr(cam, "T_world_cam", None)


def pose_table_plane(T_world_cam, table_top: float = WORLD_TABLE_TOP, where: str = "T_world_cam"
                     ) -> tuple[np.ndarray, float]:
    """The table plane in the camera frame of a camera at pose ``T_world_cam`` (``4×4``, world ``+z`` up, the
    table top at world ``z = table_top``): ``down`` ``(3,)`` world ``−z`` in the camera frame and the offset
    (m), the camera's height above the table top (the plane ``down · p = offset``). ``where`` names the pose in a
    ``ValueError`` for a transform that is not rigid."""
    T = rigid_transform(T_world_cam, where)
    return T[:3, :3].T @ _WORLD_DOWN, float(T[2, 3] - table_top)


def table_plane(frame: Frame, rng: np.random.Generator | None = None, threshold: float = RANSAC_THRESHOLD
                ) -> tuple[np.ndarray, float]:
    """The table plane ``down · p = offset`` in ``frame``'s camera frame: ``down`` ``(3,)`` the unit direction
    into the table and ``offset`` (m) the table's distance along it from the camera. From the frame's camera pose
    when ``meta`` carries it (:func:`pose_table_plane`, the table top at ``meta["table_top"]``, default
    :data:`WORLD_TABLE_TOP`), else the cloud's :func:`support_plane` (``threshold`` m; drawn by ``rng``, default
    ``default_rng(RANSAC_SEED)``), its normal pointing away from the camera. Raises
    :class:`~grasplib.frame.FrameError` naming a frame without (valid) depth when the pose is not given."""
    T = _camera_pose(frame.meta)
    if T is not None:
        return pose_table_plane(T, float(frame.meta.get("table_top", WORLD_TABLE_TOP)),
                                f"frame {frame.name!r}: its camera pose T_world_cam")
    z = depth_z(frame, "the table-plane estimates")
    rows, cols = np.nonzero(np.isfinite(z) & (z > 0))
    if len(rows) < 3:
        raise FrameError(f"frame {frame.name!r}: {len(rows)} valid depth readings; the support plane needs 3")
    pts = deproject(cols, rows, z[rows, cols], frame.K)
    rng = np.random.default_rng(RANSAC_SEED) if rng is None else rng
    normal, offset, _ = support_plane(pts, rng, threshold)
    return normal, offset


def table_down(frame: Frame, rng: np.random.Generator | None = None, threshold: float = RANSAC_THRESHOLD
               ) -> np.ndarray:
    """The unit direction ``(3,)`` into the table in ``frame``'s camera frame: the ``down`` of
    :func:`table_plane` (world ``−z`` through the frame's camera pose, else the support plane's normal)."""
    return table_plane(frame, rng, threshold)[0]


# ------------------------------------------------------------------------------------------------ rectangles
def to_gripper_pose(configs: saxena.Configuration, k: int) -> GripperPose:
    """Configuration ``k`` as a :class:`~grasplib.camera.GripperPose` (camera frame): position the hand centre,
    rotation columns closing / plate / approach, width the opening, jaw the hand's finger width. For the
    three-finger hand the closing runs from F3 towards the pair and the spread is not in the pose
    (``Detections.spreads`` carries it)."""
    return GripperPose(position=configs.centre[k].copy(), rotation=configs.rotation[k],
                       width=float(configs.opening[k]), jaw=saxena.DEFAULT.volume(configs.hand).finger_width)


def contact_pair_configurations(a, b, approach, grasp_depth: float = 0.015, margin: float = 0.005
                                ) -> saxena.Configuration:
    """Parallel-jaw configurations that close on contact pairs ``a``, ``b`` ``(N, 3)`` (camera frame, metres):
    the closing line through the contacts, the approach the direction ``approach`` ``(3,)`` made orthogonal to it
    (the optical axis for a grasp seen from the camera), the hand centre the contacts' midpoint pushed
    ``grasp_depth`` along the approach (the middle of :class:`SamplingConfig`'s range: the fingertips past the
    seen edge), the opening the contacts' distance and ``margin`` each side, capped at the hand's. Scores
    another method's contact pairs with the cloud term. ``ValueError`` for coincident contacts or a closing line
    along the approach."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    dist = np.linalg.norm(d, axis=1)
    if np.any(dist < 1e-9):
        raise ValueError(f"contact_pair_configurations: pair {int(np.argmax(dist < 1e-9))} has coincident contacts")
    closing = d / dist[:, None]
    u = _unit(approach, "approach")
    app = u[None, :] - (closing @ u)[:, None] * closing
    norm = np.linalg.norm(app, axis=1)
    if np.any(norm < 1e-6):
        raise ValueError(f"contact_pair_configurations: pair {int(np.argmax(norm < 1e-6))} closes along the "
                         "approach")
    app /= norm[:, None]
    vol = saxena.DEFAULT.volume("parallel")
    opening = np.clip(dist + 2 * margin, 1e-3, vol.max_opening)
    return saxena.Configuration((a + b) / 2 + grasp_depth * app, app, closing, opening)


def image_rectangle(configs: saxena.Configuration, K: Intrinsics) -> np.ndarray:
    """Centre-form rectangles ``(N, 5)`` ``(x, y, theta, w, h)`` (pixels, radians; :mod:`grasplib.rectangles`):
    the projected hand centre, the image angle of the closing direction there (the projection's derivative),
    the opening and the finger width at the centre's depth (``fx · length / z``) — the inverse of
    :func:`grasplib.camera.rectangle_to_pose` for an approach along the optical axis. ``ValueError`` for a centre
    not in front of the camera."""
    c = configs.centre
    z = c[:, 2]
    if np.any(z <= 0):
        i = int(np.argmax(z <= 0))
        raise ValueError(f"image_rectangle: configuration {i}'s centre {c[i].tolist()} is not in front of the camera")
    d = configs.closing
    du = K.fx * (d[:, 0] - c[:, 0] / z * d[:, 2]) / z
    dv = K.fy * (d[:, 1] - c[:, 1] / z * d[:, 2]) / z
    theta = rect.wrap_angle(np.arctan2(dv, du))
    jaw = saxena.DEFAULT.volume(configs.hand).finger_width
    return np.column_stack([K.fx * c[:, 0] / z + K.cx, K.fy * c[:, 1] / z + K.cy, theta,
                            K.fx * configs.opening / z, np.full(len(c), K.fx * jaw) / z])
