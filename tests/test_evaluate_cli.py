"""``python -m grasplib evaluate`` / ``detect`` as subprocesses on tiny Cornell-layout folders: valid JSON out,
malformed training input → exit status 2 with the reader's message; an unreadable test image → skipped and named
(exit status 2 with ``--strict``)."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from grasplib import evaluate, paths
from grasplib.datasets import cornell
from grasplib.jiang2011 import load

ROOT = paths.cornell_root()
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def _link(dst: Path, ids: list[str]) -> Path:
    dst.mkdir()
    for i in ids:
        for src in sorted((ROOT / i[:2]).glob(f"pcd{i}*")):
            (dst / src.name).symlink_to(src)
    return dst


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "grasplib", *args], capture_output=True, text=True, env=ENV,
                          cwd=paths.REPO, timeout=600)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("cornell")
    test = _link(base / "test", ["0110", "1000"])
    (test / "z.txt").symlink_to(ROOT / "z.txt")  # names the objects
    return _link(base / "train", ["0100", "0102", "0106"]), test


def test_evaluate_prints_one_json_object_and_saves_a_model_for_detect(folders, tmp_path):
    train, test = folders
    model = tmp_path / "model.npz"
    out = _run("evaluate", "--method", "jiang2011-one-step-rgb", "--train", str(train), "--test", str(test),
               "--seed", "3", "--save-model", str(model))
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["method"] == "jiang2011-one-step-rgb" and res["seed"] == 3
    assert res["train_images"] == 3 and res["images_evaluated"] == 2 and res["images_skipped"] == {}
    assert set(res["accuracy"]) == {"point", "rectangle", "cornell"}
    assert all(0.0 <= v <= 1.0 for v in res["accuracy"].values())
    for k, (lo, hi) in res["accuracy_wilson95"].items():
        assert lo <= res["accuracy"][k] <= hi and hi - lo > 0.3  # two test images: a wide interval
    assert "20 px" in res["metrics"]["point"]
    by = res["by_object_name"]  # pcd0110 and pcd1000 are of two objects that z.txt names
    assert by["images"] == 2 and len(by["groups"]) == 2
    assert by["mean_over_groups"]["cornell"] == pytest.approx(np.mean([g["cornell"] for g in by["groups"].values()]))
    assert model.is_file()
    drawn = tmp_path / "drawn.png"
    det = _run("detect", "--model", str(model), "--rgb", str(test / "pcd0110r.png"), "--top", "3",
               "--draw", str(drawn))
    assert det.returncode == 0, det.stderr
    d = json.loads(det.stdout)
    assert len(d["rectangles"]) == 3 and [r["rank"] for r in d["rectangles"]] == [1, 2, 3]
    assert len(d["rectangles"][0]["corners"]) == 4 and set(d["rectangles"][0]["centre"]) == {
        "x", "y", "theta_deg", "w", "h"}
    assert d["rectangles"][0]["score"] >= d["rectangles"][1]["score"]
    assert drawn.is_file() and drawn.stat().st_size > 0


def test_malformed_label_file_is_a_user_error_naming_the_file(folders, tmp_path):
    train, _ = folders
    bad = tmp_path / "bad"
    bad.mkdir()
    for src in sorted(train.glob("pcd0100*")):
        if not src.name.endswith("cpos.txt"):
            (bad / src.name).symlink_to(src.resolve())
    (bad / "pcd0100cpos.txt").write_text("253 319.7\n309 324\n307 350\n")  # three vertices: not a rectangle
    out = _run("evaluate", "--method", "jiang2011-one-step-rgb", "--train", str(bad), "--test", str(bad))
    assert out.returncode == 2
    assert out.stderr.startswith("error:") and "pcd0100cpos.txt" in out.stderr
    out = _run("evaluate", "--method", "no-such-method", "--train", str(train), "--test", str(train))
    assert out.returncode == 2 and "unknown method" in out.stderr


def test_every_registered_baseline_runs_through_evaluate(folders, tmp_path):
    train, test = folders
    out = _run("evaluate", "--method", "oracle", "--train", str(train), "--test", str(test), "--seed", "1")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["accuracy"] == {"point": 1.0, "rectangle": 1.0, "cornell": 1.0}  # its answer is a label
    # the real images are segmented: pcd0110 by the support surface fitted to its depth; pcd1000 has no depth
    # and, in this folder, no background image either, so nothing can segment it
    out = _run("evaluate", "--method", "centroid-axis", "--train", str(train), "--test", str(test))
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["images_evaluated"] == 1 and res["no_detection"] == 0
    assert res["images_skipped"] == {"no object mask (needs depth, a background image or object ids)": 1}
    # with the release's background images both are evaluated (pcd1000 by colour background subtraction)
    with_bg = tmp_path / "with_backgrounds"
    with_bg.mkdir()
    for src in sorted(test.iterdir()):
        (with_bg / src.name).symlink_to(src.resolve())
    for name in ("backgroundMapping.txt", "backgrounds"):
        (with_bg / name).symlink_to(ROOT / name)
    for method in ("centroid-axis", "random-candidate"):
        out = _run("evaluate", "--method", method, "--train", str(train), "--test", str(with_bg))
        assert out.returncode == 0, out.stderr
        res = json.loads(out.stdout)
        assert res["images_evaluated"] == 2 and res["images_skipped"] == {} and res["no_detection"] == 0


def test_an_unreadable_test_image_is_skipped_and_named_while_the_others_are_evaluated(folders, tmp_path):
    train, test = folders
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    for src in sorted(test.glob("pcd*")):
        (mixed / src.name).symlink_to(src.resolve())
    for src in sorted(train.glob("pcd0102*")):  # a second good image, after the bad one in id order
        (mixed / src.name.replace("0102", "0111")).symlink_to(src.resolve())
    (mixed / "pcd0101r.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")  # a corrupt image
    for name in ("cpos", "cneg"):
        (mixed / f"pcd0101{name}.txt").write_text("1 2\n3 4\n5 6\n7 8\n")
    args = ("evaluate", "--method", "jiang2011-one-step-rgb", "--train", str(train), "--test", str(mixed))
    out = _run(*args)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["images_evaluated"] == 3  # pcd0110, pcd0111, pcd1000
    assert res["images_skipped"] == {"unreadable (see 'unreadable')": 1}
    [bad] = res["unreadable"]
    assert bad["image_id"] == 101 and "pcd0101r.png" in bad["error"]
    assert "pcd0101r.png" in out.stderr and "warning" in out.stderr
    strict = _run(*args, "--strict")
    assert strict.returncode == 2 and "pcd0101r.png" in strict.stderr and strict.stdout == ""


def test_a_test_image_the_detector_cannot_use_is_skipped_and_named_unless_strict():
    model = load(paths.DATA / "models" / "jiang2011-two-step-rgbd.npz")
    good = cornell.read_frame(ROOT, 100)
    blank = dataclasses.replace(cornell.read_frame(ROOT, 101), depth=np.full(good.shape, np.nan, np.float32))
    res = evaluate.evaluate_frames(model, [blank, good], strict=False)
    assert res["images_evaluated"] == 1 and res["images_skipped"] == {evaluate.UNREADABLE: 1}
    assert res["unreadable"][0]["image_id"] == 101 and "no valid pixel" in res["unreadable"][0]["error"]
    with pytest.raises(ValueError, match="'101'.*no valid pixel"):
        evaluate.evaluate_frames(model, [blank, good])


def _as_z(frame):
    return dataclasses.replace(frame, depth=frame.depth_as("z"), depth_kind="z")


def test_detect_reads_a_depth_tiff_of_either_kind_and_depth_kind_overrides_its_tag(tmp_path):
    model = paths.DATA / "models" / "jiang2011-two-step-rgbd.npz"  # trained on range
    frame = cornell.read_frame(ROOT, 110)
    cornell.write_frame(tmp_path, _as_z(frame), 110, point_cloud=False)  # a d.tiff tagged z
    rgb = str(ROOT / "01" / "pcd0110r.png")

    def top(depth: Path, *extra: str) -> tuple[list, float]:
        out = _run("detect", "--model", str(model), "--rgb", rgb, "--depth", str(depth), "--top", "1", *extra)
        assert out.returncode == 0, out.stderr
        best = json.loads(out.stdout)["rectangles"][0]
        return best["corners"], best["score"]

    as_range = top(ROOT / "01" / "pcd0110d.tiff")
    z_tiff = tmp_path / "01" / "pcd0110d.tiff"
    corners, score = top(z_tiff)  # read as z from its tag, converted back by the model
    assert corners == as_range[0] and score == pytest.approx(as_range[1], abs=1e-5)
    wrong = top(z_tiff, "--depth-kind", "range")  # z values taken for range: other depth features, another score
    assert abs(wrong[1] - as_range[1]) > 1e-3


def test_detect_reads_a_depth_cameras_16_bit_png_of_millimetres(tmp_path):
    import cv2

    model = paths.DATA / "models" / "jiang2011-two-step-rgbd.npz"  # trained on range d.tiff files
    frame = cornell.read_frame(ROOT, 110)
    png = tmp_path / "depth.png"  # as a depth camera writes it: z along the axis, uint16 millimetres, 0 = none
    cv2.imwrite(str(png), np.nan_to_num(np.round(frame.depth_as("z") * 1000), nan=0).astype(np.uint16))
    rgb = str(ROOT / "01" / "pcd0110r.png")

    def detect(depth: Path, *extra: str) -> dict:
        out = _run("detect", "--model", str(model), "--rgb", rgb, "--depth", str(depth), "--top", "1", *extra)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    tiff = detect(ROOT / "01" / "pcd0110d.tiff")
    camera = detect(png)
    assert camera["depth_read_as"] == "z, integer × 0.001 m"
    assert camera["rectangles"][0]["corners"] == tiff["rectangles"][0]["corners"]
    bad = _run("detect", "--model", str(model), "--rgb", rgb, "--depth", str(png), "--depth-unit", "0")
    assert bad.returncode == 2 and "depth.png" in bad.stderr and "positive number of metres" in bad.stderr
    alone = _run("detect", "--model", str(model), "--rgb", rgb, "--depth-unit", "0.001")
    assert alone.returncode == 2 and "--depth-unit" in alone.stderr


def test_a_nan_rectangle_in_a_test_label_file_is_left_out_and_listed_with_its_file_and_line(tmp_path):
    from grasplib.baselines import Oracle

    folder = tmp_path / "01"
    folder.mkdir()
    for src in sorted((ROOT / "01").glob("pcd0110*")):
        (folder / src.name).write_bytes(src.read_bytes())
    cpos = folder / "pcd0110cpos.txt"
    n_lines = len(cpos.read_bytes().splitlines())
    cpos.write_bytes(cpos.read_bytes() + b"NaN NaN\r\n" * 4)  # as the full release has them
    res = evaluate.evaluate_frames(Oracle(), evaluate.iter_folder(tmp_path))
    assert res["images_evaluated"] == 1 and res["correct"]["rectangle"] == 1  # the other labels are kept
    assert res["skipped_rectangles"]["count"] == 1
    [where] = res["skipped_rectangles"]["where"]
    assert where["file"] == "01/pcd0110cpos.txt" and where["line"] == n_lines + 1 and "NaN" in where["reason"]


def test_a_folder_of_jacquard_views_is_evaluated_and_a_bad_view_is_skipped_and_named(tmp_path):
    from grasplib.baselines import Oracle

    jacquard = paths.jacquard_root()
    res = evaluate.evaluate_frames(Oracle(), evaluate.iter_folder(jacquard))
    assert res["images_evaluated"] == 10 and res["correct"]["rectangle"] == 10  # the oracle answers with a label
    obj = sorted(p for p in jacquard.iterdir() if p.is_dir())[0]
    copy = tmp_path / obj.name
    copy.mkdir()
    for src in obj.iterdir():
        (copy / src.name).symlink_to(src)
    bad = sorted(copy.glob("*_grasps.txt"))[0]
    bad.unlink()
    bad.write_text("1;2;three;4;5\n")
    res = evaluate.evaluate_frames(Oracle(), evaluate.iter_folder(tmp_path, strict=False))
    assert res["images_evaluated"] == len(list(copy.glob("*_RGB.png"))) - 1
    assert bad.name in res["unreadable"][0]["error"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(evaluate.UserError, match="no Cornell image .* and no Jacquard view"):
        list(evaluate.iter_folder(empty))


def test_config_keywords_reach_the_method_and_are_recorded(folders):
    train, test = folders
    out = _run("evaluate", "--method", "random-candidate", "--train", str(train), "--test", str(test),
               "--config", "n=7")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["config"] == {"n": 7}
    bad = _run("evaluate", "--method", "random-candidate", "--train", str(train), "--test", str(test),
               "--config", "no_such_knob=1")
    assert bad.returncode != 0 and "--config" in bad.stderr and "no_such_knob" in bad.stderr
    malformed = _run("evaluate", "--method", "oracle", "--train", str(train), "--test", str(test), "--config", "n")
    assert malformed.returncode != 0 and "KEY=VALUE" in malformed.stderr
