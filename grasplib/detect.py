"""``python -m grasplib detect``: run a saved detector of any method on one RGB(-D) image and print its ranked
grasps as JSON.

The model file comes from ``python -m grasplib evaluate … --save-model FILE``. Output: one JSON object with the
method, the image size and ``rectangles``, best first, each with ``rank``, ``score``, ``corners`` (four ``[x, y]``
in the order of :mod:`grasplib.rectangles`: ``v0→v1`` along the closing direction), ``centre``
``{x, y, theta_deg, w, h}`` and, with depth, ``pose_camera`` ``{position, approach, closing, width, jaw}`` (metres,
the camera frame of :mod:`grasplib.camera`; :mod:`grasplib.grasps`). ``--intrinsics K.json`` gives the camera
matrix (``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``); ``--camera-to-robot T.json`` a 4×4 rigid transform, which adds
``pose_robot``. ``--draw OUT.png`` also draws the rectangles (Jiang's colours) on the image.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from . import grasps, models, paths
from .camera import DEPTH_KINDS, KINECT_V1, Intrinsics, rigid_transform
from .cli import UserError
from .datasets.depth_files import DEFAULT_UNIT
from .frame import Frame, FrameError


def load_detector(path: Path | str):
    """The saved detector in ``path``, of whichever registered method the file names."""
    from . import detectors

    try:
        return detectors.load(path)
    except (FileNotFoundError, models.ModelFormatError) as e:
        raise UserError(str(e)) from None


def read_matrix(path: Path, what: str) -> np.ndarray:
    """A matrix from a JSON file (nested lists of numbers); errors name the file."""
    if not path.is_file():
        raise UserError(f"{path} does not exist")
    try:
        return np.asarray(json.loads(path.read_text()), dtype=float)
    except (ValueError, TypeError) as e:
        raise UserError(f"{path}: not a JSON matrix of numbers for {what} ({e})") from None


def read_image(rgb_path: Path, depth_path: Path | None, depth_kind: str | None = None,
               depth_unit: float | None = None, intrinsics: Path | None = None) -> Frame:
    """A Frame from an RGB image file and an optional depth file of any format
    :func:`grasplib.datasets.depth_files.read_depth_file` reads (a float TIFF of metres, a 16-bit PNG or TIFF
    of ``depth_unit`` m steps, a ``.npy``, a Cornell point cloud), of ``depth_kind`` (default: what the file
    says or its format's convention); errors name the file."""
    import cv2

    from .datasets import depth_files

    if not rgb_path.is_file():
        raise UserError(f"{rgb_path} does not exist")
    bgr = cv2.imread(str(rgb_path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise UserError(f"{rgb_path} is not a readable image")
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    h, w = rgb.shape[:2]
    K = KINECT_V1 if (w, h) == (KINECT_V1.width, KINECT_V1.height) else Intrinsics.from_fov(w, h, 43.0)
    depth, kind, meta = None, "z", {"image_id": rgb_path.stem}
    if depth_path is not None:
        try:
            d = depth_files.read_depth_file(depth_path, (h, w), depth_unit)
        except depth_files.DepthFileError as e:
            raise UserError(str(e)) from None
        depth, kind, K = d.depth, d.kind, d.K or K
        meta["depth_units"] = d.units
    if intrinsics is not None:
        try:
            K = Intrinsics.from_matrix(read_matrix(intrinsics, "the camera matrix"), w, h, str(intrinsics))
        except ValueError as e:
            raise UserError(str(e)) from None
    return Frame(rgb=rgb, depth=depth, K=K, meta=meta, depth_kind=depth_kind or kind)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", required=True, metavar="FILE", help="a model saved by `evaluate --save-model`")
    p.add_argument("--rgb", required=True, metavar="X.png", help="the RGB image")
    p.add_argument("--depth", metavar="FILE",
                   help="the depth map, same size as the image (RGB-D methods): a float TIFF of metres (as the "
                        "Cornell d.tiff files), a 16-bit PNG or TIFF of --depth-unit steps (as depth cameras "
                        "write them), a .npy (float metres or integer steps) or a Cornell point cloud pcdNNNN.txt")
    p.add_argument("--depth-unit", type=float, metavar="M",
                   help=f"metres per step of an integer depth image (default {DEFAULT_UNIT:g}: millimetres)")
    p.add_argument("--depth-kind", choices=DEPTH_KINDS,
                   help="what the depth values measure: z (along the optical axis) or range (from the camera "
                        "centre); default: a float TIFF's own tag, else range, as the Cornell d.tiff files; z "
                        "for a camera's integer image, a .npy or a point cloud")
    p.add_argument("--intrinsics", metavar="K.json",
                   help="the camera matrix as JSON [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (default: the point "
                        "cloud's, else a Kinect v1's at 640×480, else a 43° vertical field of view)")
    p.add_argument("--camera-to-robot", metavar="T.json",
                   help="a 4×4 rigid transform (JSON, metres) from the camera frame to the robot base: adds each "
                        "grasp's pose in the robot frame")
    p.add_argument("--top", type=int, default=5, help="how many rectangles to print (default 5)")
    p.add_argument("--draw", metavar="OUT.png", help="draw the printed rectangles on the image into this file")


def run(args: argparse.Namespace) -> int:
    if args.top < 1:
        raise UserError(f"--top must be at least 1, got {args.top}")
    for flag, given in (("--depth-kind", args.depth_kind), ("--depth-unit", args.depth_unit)):
        if given is not None and not args.depth:
            raise UserError(f"{flag} says how to read the --depth file: give --depth as well")
    T = None
    if args.camera_to_robot:
        try:
            T = rigid_transform(read_matrix(Path(args.camera_to_robot), "the camera-to-robot transform"),
                                args.camera_to_robot)
        except ValueError as e:
            raise UserError(str(e)) from None
    det = load_detector(Path(args.model))
    frame = read_image(Path(args.rgb), Path(args.depth) if args.depth else None, args.depth_kind, args.depth_unit,
                       Path(args.intrinsics) if args.intrinsics else None)
    if det.needs_depth and not frame.has_depth:
        raise UserError(f"method {det.name} needs depth: pass --depth (a depth TIFF, PNG, .npy or point cloud)")
    try:
        found = grasps.detect_grasps(det, frame, top=None, camera_to_robot=T)
    except FrameError as e:
        raise UserError(f"{args.rgb}: {e}") from None
    k = min(args.top, len(found))
    result = {"method": det.name, "image": paths.relative(args.rgb), "size": list(frame.shape),
              "depth": paths.relative(args.depth) if args.depth else None, "n_detected": len(found),
              "intrinsics": {k_: round(v, 4) if isinstance(v, float) else v for k_, v in frame.K.to_dict().items()},
              **({"depth_read_as": f"{frame.depth_kind}, {frame.meta['depth_units']}"} if args.depth else {}),
              **({"camera_to_robot": paths.relative(args.camera_to_robot)} if T is not None else {}),
              "rectangles": [g.to_dict() for g in found[:k]]}
    if args.draw:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from .figures import draw_rectangles

        h, w = frame.shape
        fig, ax = plt.subplots(figsize=(w / 100, h / 100), dpi=100)
        ax.imshow(frame.rgb)
        ax.set_axis_off()
        corners = np.array([g.rectangle for g in found[:k]]).reshape(-1, 4, 2)
        if k > 1:
            draw_rectangles(ax, corners[1:k], lw=1.0, alpha=0.5)
        if k:
            draw_rectangles(ax, corners[:1], lw=2.0)
        out = Path(args.draw)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=100, bbox_inches="tight", pad_inches=0, metadata={"Software": None})
        plt.close(fig)
        result["drawn"] = paths.relative(out)
    print(json.dumps(result, sort_keys=True))
    return 0
