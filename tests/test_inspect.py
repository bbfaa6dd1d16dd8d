"""``python -m grasplib inspect``: the shared folder, a corrupted copy (exit 2, file named), a writer-made
folder."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from grasplib import paths
from grasplib.camera import KINECT_V1
from grasplib.datasets import cornell
from grasplib.frame import Frame

ROOT = paths.cornell_root()


def _inspect(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "grasplib", "inspect", str(root)],
        capture_output=True,
        text=True,
        cwd=paths.REPO,
        check=False,
    )


def _copy(dst: Path, pattern: str) -> None:
    for p in sorted(ROOT.glob(pattern)):
        target = dst / p.relative_to(ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(p, target)


def test_inspect_shared_folder():
    r = _inspect(ROOT)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert list(s) == sorted(s)
    counts = (s["images"], s["images_with_depth"], s["positive_rectangles"], s["negative_rectangles"])
    assert counts == (85, 49, 414, 263)
    assert s["depth_sources"] == {"d.tiff": 49} and s["depth_kinds"] == {"range": 49}
    assert s["skipped_rectangles"] == {"count": 0, "where": []}
    assert s["objects"]["count"] == 28 and s["objects"]["names"]["26"] == "Remote_Controller"
    assert s["backgrounds"]["images_with_background"] == 85 and s["backgrounds"]["missing"] == []


def test_inspect_reports_nan_rectangles_and_fails_on_a_corrupt_file(tmp_path):
    _copy(tmp_path, "01/pcd010[0-4]*")
    _copy(tmp_path, "z.txt")
    cpos = tmp_path / "01" / "pcd0102cpos.txt"
    cpos.write_bytes(cpos.read_bytes() + b"1 2\r\nNaN NaN\r\n3 4\r\n5 6\r\n")
    r = _inspect(tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    n = len(cpos.read_bytes().splitlines())
    assert s["images"] == 5 and s["images_with_depth"] == 5
    assert s["skipped_rectangles"]["count"] == 1
    where = s["skipped_rectangles"]["where"][0]
    assert (where["file"], where["line"]) == ("01/pcd0102cpos.txt", n - 3) and "NaN" in where["reason"]
    assert s["backgrounds"] == {"count": 0, "images_with_background": 0, "missing": ["pcdb_0013"]}

    cneg = tmp_path / "01" / "pcd0103cneg.txt"
    cneg.write_bytes(cneg.read_bytes() + b"12 oops\r\n")
    r = _inspect(tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert "pcd0103cneg.txt line" in r.stderr and "'12 oops'" in r.stderr

    cneg.unlink()
    (tmp_path / "01" / "pcd0103r.png").unlink()
    png = tmp_path / "01" / "pcd0104r.png"
    png.write_bytes(png.read_bytes()[:1000])
    r = _inspect(tmp_path)
    assert r.returncode == 2 and "pcd0104r.png: truncated PNG" in r.stderr
    png.unlink()
    s = json.loads(_inspect(tmp_path).stdout)
    assert s["images"] == 3 and s["label_files_without_image"] == [
        "01/pcd0103cpos.txt",
        "01/pcd0104cneg.txt",
        "01/pcd0104cpos.txt",
    ]
    assert s["missing_label_files"] == []


def test_inspect_writer_made_folder(tmp_path):
    rng = np.random.default_rng(5)
    for image_id, depth in ((3, True), (250, False)):
        d = (0.7 + 0.1 * rng.random((480, 640))).astype(np.float32) if depth else None
        f = Frame(
            rgb=rng.integers(0, 256, (480, 640, 3), dtype=np.uint8),
            depth=d,
            K=KINECT_V1,
            positives=rng.uniform(0, 400, (2, 4, 2)),
            negatives=rng.uniform(0, 400, (1, 4, 2)),
            background=Frame(rgb=np.zeros((480, 640, 3), np.uint8), depth=None, K=KINECT_V1),
            meta={"background": "pcdb_0001"},
        )
        cornell.write_frame(tmp_path, f, image_id, point_cloud=False)
    cornell.write_index(tmp_path, [(3, 7, "Cube", "pcdb_0001"), (250, 8, "Ball", "pcdb_0001")])
    r = _inspect(tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert (s["images"], s["images_with_depth"], s["positive_rectangles"], s["negative_rectangles"]) == (
        2,
        1,
        4,
        2,
    )
    assert s["objects"]["names"] == {"7": "Cube", "8": "Ball"}
    assert s["backgrounds"] == {"count": 1, "images_with_background": 2, "missing": []}


def test_inspect_empty_and_missing_folder(tmp_path):
    r = _inspect(tmp_path)
    assert r.returncode == 2 and "no Cornell images" in r.stderr
    r = _inspect(tmp_path / "absent")
    assert r.returncode == 2 and "absent: not a folder" in r.stderr
