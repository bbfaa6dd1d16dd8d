"""The simulated RGB-D camera: pinhole intrinsics ↔ OpenGL matrices, TinyRenderer images, and the sensor model.

Camera frame as in :mod:`grasplib.camera` (OpenCV: ``+x`` right, ``+y`` down, ``+z`` forward, metres). A
:class:`Camera` holds the intrinsics and the pose ``T_world_cam`` (4×4, camera-frame points → world). The OpenGL
projection is built from the intrinsics so that pixel centres land on integer coordinates (``cx = (W-1)/2`` means
the image centre), and the z-buffer is linearised into metric depth along the optical axis; both are pinned by
``tests/test_sim_render.py`` (a rendered point deprojects to its known 3-D position).

Sensor model (:class:`SensorModel`, a structured-light sensor like the Kinect v1 of the Cornell set): axial noise
``σ(z) = sigma_coeff · z²`` (Khoshelham & Elberink 2012 report ``≈1.4 mm`` at 1 m for the Kinect), disparity
quantisation with baseline ``b`` and sub-pixel step ``q`` (depth steps ``Δz = q · z² / (f · b)``), and missing
readings (NaN) at depth discontinuities (the projector's shadow), on dark surfaces (too little reflected IR) and
on grazing surfaces (angle between the surface normal and the viewing ray above ``grazing_deg``), plus a small
random dropout. The ideal depth is kept beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..camera import Intrinsics, normals
from ._pybullet import p

KINECT_FOCAL = 525.0  # px at 640×480 (the Kinect v1 RGB camera)


@dataclass(frozen=True)
class Camera:
    """Intrinsics ``K``, pose ``T_world_cam`` ``(4, 4)`` (OpenCV camera frame → world), clip planes (m)."""

    K: Intrinsics
    T_world_cam: np.ndarray
    near: float = 0.1
    far: float = 2.0

    def view_matrix(self) -> list[float]:
        """PyBullet's view matrix (column-major 16 floats): world → OpenGL camera (``y`` up, looking down ``-z``)."""
        T_world_gl = self.T_world_cam @ np.diag([1.0, -1.0, -1.0, 1.0])
        return np.linalg.inv(T_world_gl).flatten(order="F").tolist()

    def projection_matrix(self) -> list[float]:
        """OpenGL projection (column-major 16 floats) equivalent to the pinhole ``K`` with pixel centres at
        integers, as TinyRenderer rasterises it (measured: it samples at window-pixel corners, so the principal
        point is shifted by half a pixel here; ``tests/test_sim_render.py`` pins the result to < 0.3 px)."""
        K, n, f = self.K, self.near, self.far
        W, H = K.width, K.height
        P = np.zeros((4, 4))
        P[0, 0] = 2 * K.fx / W
        P[0, 2] = 1 - 2 * K.cx / W  # TinyRenderer samples at window-pixel corners: half a pixel folded in
        P[1, 1] = 2 * K.fy / H
        P[1, 2] = 2 * (K.cy + 1.0) / H - 1
        P[2, 2] = -(f + n) / (f - n)
        P[2, 3] = -2 * f * n / (f - n)
        P[3, 2] = -1.0
        return P.flatten(order="F").tolist()

    def linearise(self, zbuffer: np.ndarray) -> np.ndarray:
        """OpenGL depth-buffer values in ``[0, 1]`` → metric depth along the optical axis (float32 m)."""
        n, f = self.near, self.far
        return (f * n / (f - (f - n) * zbuffer)).astype(np.float32)

    def to_dict(self) -> dict:
        return {"K": self.K.to_dict(), "T_world_cam": np.round(self.T_world_cam, 9).tolist(), "near": self.near,
                "far": self.far}

    @classmethod
    def from_dict(cls, d: dict) -> Camera:
        return cls(Intrinsics(**d["K"]), np.array(d["T_world_cam"], dtype=float), d["near"], d["far"])


def look_at(eye: np.ndarray, target: np.ndarray, roll: float = 0.0) -> np.ndarray:
    """``T_world_cam`` ``(4, 4)`` of an OpenCV camera at ``eye`` looking at ``target`` (metres), rotated by
    ``roll`` radians about its optical axis. The reference "up" is world ``+y`` unless the view is along it."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    ref = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    c, s = np.cos(roll), np.sin(roll)
    R = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, eye
    return T


@dataclass(frozen=True)
class Lighting:
    """TinyRenderer lighting: direction ``(3,)`` towards the light, colour, ambient / diffuse / specular
    coefficients, and whether shadows are cast."""

    direction: tuple[float, float, float] = (0.3, 0.2, 1.0)
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: float = 0.5
    diffuse: float = 0.5
    specular: float = 0.1
    shadow: bool = True

    def kwargs(self) -> dict:
        return dict(lightDirection=list(self.direction), lightColor=list(self.colour),
                    lightAmbientCoeff=self.ambient, lightDiffuseCoeff=self.diffuse,
                    lightSpecularCoeff=self.specular, shadow=int(self.shadow), lightDistance=2.0)


def render(client, camera: Camera, lighting: Lighting = Lighting()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Render with TinyRenderer (headless, deterministic).

    Returns ``rgb`` uint8 ``H×W×3``, ideal ``depth`` float32 ``H×W`` metres along the optical axis, and the
    segmentation ``H×W`` int32 of PyBullet body ids (``-1`` where nothing was hit).
    """
    K = camera.K
    _, _, rgba, zbuf, seg = client.getCameraImage(K.width, K.height, camera.view_matrix(),
                                                  camera.projection_matrix(), renderer=p.ER_TINY_RENDERER,
                                                  **lighting.kwargs())
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(K.height, K.width, 4)[..., :3].copy()
    depth = camera.linearise(np.asarray(zbuf, dtype=np.float64).reshape(K.height, K.width))
    seg = np.asarray(seg, dtype=np.int32).reshape(K.height, K.width)
    depth[seg < 0] = np.nan
    return rgb, depth, seg


@dataclass(frozen=True)
class SensorModel:
    """A Kinect-v1-like depth sensor (see the module docstring). Lengths in metres, angles in degrees.

    ``sigma_coeff`` σ(z) = sigma_coeff·z² (1/m); ``baseline`` projector–camera baseline; ``disparity_step``
    sub-pixel disparity step (px); ``edge_jump`` depth difference to a 4-neighbour that marks a discontinuity;
    ``edge_width`` pixels of NaN grown around discontinuities; ``edge_drop`` probability that a pixel in that band
    is missing; ``dark_level`` luminance (0–255) below which a surface returns nothing; ``grazing_deg``;
    ``dropout`` probability of a random missing pixel.
    """

    sigma_coeff: float = 1.5e-3
    baseline: float = 0.075
    disparity_step: float = 0.125
    edge_jump: float = 0.01
    edge_width: int = 2
    edge_drop: float = 0.7
    dark_level: float = 28.0
    grazing_deg: float = 78.0
    dropout: float = 0.002

    def apply(self, depth: np.ndarray, rgb: np.ndarray, K: Intrinsics, rng: np.random.Generator) -> np.ndarray:
        """Ideal depth ``H×W`` float32 m (NaN = no surface) → sensor depth ``H×W`` float32 m with NaN holes.

        Draws from ``rng`` in a fixed order (noise, edge drops, dropout), so one seed gives one array.
        """
        z = depth.astype(np.float64)
        valid = np.isfinite(z)
        zf = np.where(valid, z, 1.0)
        noisy = zf + rng.standard_normal(z.shape) * self.sigma_coeff * zf**2
        f = K.fx
        disparity = f * self.baseline / noisy
        disparity = np.round(disparity / self.disparity_step) * self.disparity_step
        out = f * self.baseline / disparity
        missing = ~valid
        # discontinuities: a jump to any 4-neighbour, grown into a band, each band pixel dropped with edge_drop
        jump = np.zeros_like(valid)
        for axis in (0, 1):
            d = np.abs(np.diff(zf, axis=axis)) > self.edge_jump
            d |= np.diff(valid.astype(np.int8), axis=axis) != 0
            if axis == 0:
                jump[1:] |= d
                jump[:-1] |= d
            else:
                jump[:, 1:] |= d
                jump[:, :-1] |= d
        if self.edge_width > 0:
            kernel = np.ones((2 * self.edge_width + 1,) * 2, np.uint8)
            band = cv2.dilate(jump.astype(np.uint8), kernel).astype(bool)
        else:
            band = jump
        missing |= band & (rng.random(z.shape) < self.edge_drop)
        lum = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
        missing |= lum < self.dark_level
        n = normals(np.where(valid, z, np.nan).astype(np.float32), K)
        rows, cols = np.indices(z.shape)
        ray = np.stack([(cols - K.cx) / K.fx, (rows - K.cy) / K.fy, np.ones_like(zf)], axis=-1)
        ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
        with np.errstate(invalid="ignore"):
            cos = np.abs(np.sum(n * ray, axis=-1))
            missing |= cos < np.cos(np.radians(self.grazing_deg))
        missing |= rng.random(z.shape) < self.dropout
        return np.where(missing, np.nan, out).astype(np.float32)
