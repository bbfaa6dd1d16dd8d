"""Physics labels of the novel-object trials' fresh drops (grasplib.sim.drop_labels): made in the trial camera's
frame, attached to the trial's scene, refused when stale or corrupt."""

import gzip
import json
from dataclasses import replace

import numpy as np
import pytest

from grasplib.cli import main
from grasplib.sim import dataset as ds
from grasplib.sim import drop_labelling, trial_scene, trial_sets, trial_specs
from grasplib.sim import drop_labels as D
from grasplib.sim.trial_config import RobotTrialConfig, Setup

FAST = replace(Setup(), trial=replace(RobotTrialConfig(), hold=2.0))
SMALL = replace(ds.BuildPlan(), antipodal=4, random=1, near=1, rounds=1)  # a few candidates: seconds, not minutes
DROP = trial_specs.CatalogueScene(("obj027",), seed=2)  # the first drop of the novel-object trials (a bowl)


@pytest.fixture
def labels(tmp_path, monkeypatch):
    monkeypatch.setattr(D, "OUT", tmp_path)
    return tmp_path


def _write(record: dict) -> None:
    D.path(DROP).write_bytes(gzip.compress(json.dumps(record).encode()))


def test_a_drop_is_labelled_in_the_trial_cameras_frame_deterministically_and_attached_to_its_trial(labels):
    assert DROP in trial_sets.novel_object_specs(10, 0)
    record = drop_labelling.label(DROP, plan=SMALL)
    assert ds.encode(drop_labelling.label(DROP, plan=SMALL)) == ds.encode(record)  # same spec, same bytes
    assert record["name"] == "drop_2_obj027" and record["objects"][0]["name"] == "bowl_03"
    assert record["trials"] >= len(record["candidates"]) == 6
    pos, _ = ds.positives_negatives(record)
    assert record["positives"] == len(pos) > 0
    D.path(DROP).write_bytes(ds.encode(record))
    scene = trial_scene.Scene.build(DROP, FAST)
    try:
        f = scene.frame
        assert f.meta["labelled"] and f.meta["drop_labels"] == "drop_2_obj027"
        assert len(f.positives) == len(pos) and list(f.grades) == [q["grade"] for q in pos]
        for q in pos:  # each positive is centred on the object as the trial camera sees it
            u, v = np.round(q["rect"][:2]).astype(int)
            assert f.object_ids[v, u] == 1
    finally:
        scene.close()


def test_a_drop_without_labels_is_unlabelled_and_stale_or_corrupt_labels_are_refused_naming_the_file(labels):
    scene = trial_scene.Scene.build(DROP, FAST)
    try:
        assert not scene.frame.meta["labelled"]  # no record made: the trial runs unlabelled
        state = D.scene_state(scene)
    finally:
        scene.close()
    cand = {"rect": [320.0, 240.0, 0.0, 40.0, 20.0], "grade": 2, "rate": 1.0, "outcomes": [1] * 5}
    record = {"format": D.FORMAT, "name": D.name(DROP), "scene": state, "candidates": [cand],
              "config": {"trial": {"max_tries": 5}}}
    _write(record)
    scene = trial_scene.Scene.build(DROP, FAST)
    try:
        assert scene.frame.meta["labelled"] and len(scene.frame.positives) == 1
    finally:
        scene.close()
    moved = json.loads(json.dumps(state))
    moved["objects"][0]["pos"][0] += 0.01
    _write(dict(record, scene=moved))
    with pytest.raises(ValueError, match=r"drop_2_obj027\.json\.gz: stale drop labels \(object\(s\) bowl_03"):
        trial_scene.Scene.build(DROP, FAST)
    _write(dict(record, format=D.FORMAT + 1))
    with pytest.raises(ValueError, match="drop_2_obj027.json.gz: not a format-1 label record"):
        trial_scene.Scene.build(DROP, FAST)
    _write({k: v for k, v in record.items() if k != "candidates"})
    with pytest.raises(ValueError, match="drop_2_obj027.json.gz: label record without candidates"):
        trial_scene.Scene.build(DROP, FAST)
    _write(dict(record, scene=dict(state, objects=state["objects"] * 2)))
    with pytest.raises(ValueError, match=r"drop_2_obj027\.json\.gz: stale drop labels \(made for 2 objects"):
        trial_scene.Scene.build(DROP, FAST)
    D.path(DROP).write_bytes(b"not gzip")
    with pytest.raises(ValueError, match="drop_2_obj027.json.gz: not a readable drop-label file"):
        trial_scene.Scene.build(DROP, FAST)


def test_the_oracle_on_every_novel_scene_asks_for_the_missing_drop_labels(labels, capsys):
    assert main(["trials", "--method", "oracle", "--objects", "test", "--trials", "10"]) == 2
    err = capsys.readouterr().err
    assert "87 drops have no physics labels" in err and "drop_2_obj027.json.gz" in err
    assert "python -m grasplib experiments" in err


def test_an_interrupted_labelling_pass_resumes_keeping_what_was_made(labels, capsys):
    (labels / f".{D.name(DROP)}.json.gz.123.tmp").write_bytes(b"half a record")  # a killed pass's unfinished write
    D.path(DROP).write_bytes(b"made before the interruption")
    other = trial_specs.DatasetScene("single_0000")  # not a drop: never labelled here
    assert drop_labelling.make_missing([DROP, other], workers=2) == {"drops": 1, "made": 0, "already_made": 1}
    assert sorted(p.name for p in labels.iterdir()) == ["drop_2_obj027.json.gz"]
    assert D.path(DROP).read_bytes() == b"made before the interruption"
