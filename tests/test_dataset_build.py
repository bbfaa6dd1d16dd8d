"""The dataset build command: a tiny build, kill-and-resume equality, Dask LocalCluster equality, and
the Cornell export read back."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from grasplib import paths
from grasplib.datasets import cornell
from grasplib.sim import dataset as ds

PLAN = ds.BuildPlan(seed=5, single=1, clutter=1, antipodal=2, random=2, near=1, clutter_antipodal=1,
                    clutter_random=1, clutter_near=1, rounds=1)
CLI = ["--seed", "5", "--single", "1", "--clutter", "1", "--antipodal", "2", "--random", "2", "--near", "1",
       "--clutter-antipodal", "1", "--clutter-random", "1", "--clutter-near", "1", "--rounds", "1"]


def files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    result = ds.build(PLAN, out, workers=1, progress=False)
    assert result == {"scenes": 2, "written": 2, "already_done": 0}
    return out


def test_tiny_build_records(reference):
    got = files(reference)
    assert sorted(got) == ["plan.json", "scenes/clutter_0000.json.gz", "scenes/single_0000.json.gz"]
    assert ds.BuildPlan(**json.loads(got["plan.json"])) == PLAN
    for rec in ds.load_records(reference):
        assert ds.encode(rec) == got[f"scenes/{rec['name']}.json.gz"]  # canonical encoding
        assert rec["trials"] == sum(len(c["outcomes"]) for c in rec["candidates"])
        for c in rec["candidates"]:
            assert c["grade"] in (0, 1, 2) and len(c["rect"]) == 5
            assert c["rate"] == round(sum(c["outcomes"]) / len(c["outcomes"]), 4)
        assert len({o["id"] for o in rec["objects"]}) == len(rec["objects"])
        assert rec["kind"] == "single" or 2 <= len(rec["objects"]) <= 8
    # a finished build re-run writes nothing and changes nothing
    assert ds.build(PLAN, reference, workers=1, progress=False)["written"] == 0
    assert files(reference) == got


def test_killed_build_resumes_to_identical_files(reference, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "grasplib", "dataset", "build", "--out", str(out), "--workers", "1",
           "--no-progress", *CLI]
    proc = subprocess.Popen(cmd, cwd=paths.REPO, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while not list((out / "scenes").glob("*.json.gz")) and time.monotonic() < deadline:
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    before = sorted(p.name for p in (out / "scenes").glob("*.json.gz"))
    assert len(before) == 1, before  # killed midway
    result = ds.build(PLAN, out, workers=1, progress=False)
    assert result["already_done"] == 1 and result["written"] == 1
    assert files(out) == files(reference)


def test_dask_cluster_labels_equal_a_local_run(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        result = ds.build(PLAN, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert result["written"] == 2
    assert files(tmp_path / "dask") == files(reference)


def test_export_is_read_back_by_the_cornell_reader(reference, tmp_path):
    out = tmp_path / "cornell"
    result = ds.export(reference, out, progress=False, point_cloud=False, require_quota=False)
    assert result["exported"] == 2
    assert cornell.scan(out) == [0, 1]
    records = sorted(ds.load_records(reference), key=lambda r: (r["kind"] != "single", r["index"]))
    for image_id, rec in enumerate(records):
        frame = cornell.read_frame(out, image_id)
        pos, neg = ds.positives_negatives(rec)
        assert len(frame.positives) == len(pos) and len(frame.negatives) == len(neg)
        assert frame.depth is not None and frame.depth.shape == (480, 640)
        stem = out / f"{image_id // 100:02d}" / f"pcd{image_id:04d}"
        side = np.load(f"{stem}sim.npz")
        assert side["object_ids"].max() == len(rec["objects"]) or min(o["pixels"] for o in rec["objects"]) == 0
        meta = json.loads(Path(f"{stem}sim.json").read_text())
        assert meta["name"] == rec["name"] and meta["grades"] == [c["grade"] for c in pos]
    # exporting again writes the same bytes
    first = files(out)
    ds.export(reference, out, progress=False, point_cloud=False, require_quota=False)
    assert files(out) == first
    # regenerated on first use only: a stamp of the scene files decides
    lazy = tmp_path / "lazy"
    assert ds.ensure_exported(reference, lazy, progress=False, require_quota=False) == lazy
    stamp = (lazy / ".source.json").stat().st_mtime_ns
    ds.ensure_exported(reference, lazy, progress=False, require_quota=False)
    assert (lazy / ".source.json").stat().st_mtime_ns == stamp
    assert cornell.scan(lazy) == [0, 1]


def test_a_format_3_build_is_upgraded_to_the_files_of_a_fresh_build(reference, tmp_path):
    old = tmp_path / "old"
    (old / "scenes").mkdir(parents=True)
    (old / "plan.json").write_text(json.dumps({**asdict(PLAN), "format": 3}))
    for k, i in ds.jobs(PLAN):  # the records as a format-3 build left them: Good grades not yet confirmed
        (old / "scenes" / f"{ds.scene_name(k, i)}.json.gz").write_bytes(ds.encode(ds._label_provisional(PLAN, k, i)))
    result = ds.build(PLAN, old, workers=1, progress=False)
    assert result["written"] == 2
    assert files(old / "scenes") == files(reference / "scenes")
