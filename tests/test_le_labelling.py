"""Physics labels of Le 2010's contact candidates (grasplib.sim.le_labelling): written, reloaded, graded, resumed,
deterministic, corrupt files named, the stratified subset, the command."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from grasplib import cli
from grasplib.sim import dataset as ds
from grasplib.sim import le_labelling as lel

SCENE = "single_0002"
TINY = lel.LabelPlan(pairs=3, triples=2, max_tries=1)


@pytest.fixture(scope="module")
def record():
    return ds.decode(ds.DEFAULT_OUT / "scenes" / f"{SCENE}.json.gz")


@pytest.fixture()
def out(tmp_path, monkeypatch):
    monkeypatch.setattr(lel, "OUT", tmp_path / "labels")
    return tmp_path / "labels"


def test_labels_are_written_reloaded_graded_and_resumed(record, out):
    first = lel.run_labels([record], TINY)
    assert first["written"] == 1 and (out / f"{SCENE}.json.gz").is_file()
    (scene,) = lel.load_labels(kind="single")
    assert (scene.name, scene.kind, scene.split) == (SCENE, "single", record["split"])
    pairs, triples = scene.hands["parallel"], scene.hands["three-finger"]
    assert pairs.contacts.shape == (3, 2, 2) and triples.contacts.shape == (2, 3, 2)
    for h in (pairs, triples):
        assert set(h.grades.tolist()) <= {0, 1, 2}
        assert np.all(h.tries <= 1) and np.all(h.successes <= h.tries)
        assert all(r == "ok" or r for r in h.reasons)
    assert lel.load_labels(kind="clutter") == []
    mtime = (out / f"{SCENE}.json.gz").stat().st_mtime_ns
    again = lel.run_labels([record], TINY)
    assert again["written"] == 0 and again["already_done"] == 1
    assert (out / f"{SCENE}.json.gz").stat().st_mtime_ns == mtime


def test_the_same_plan_gives_the_same_labels_and_a_hand_is_added_to_a_file(record, out):
    a = lel.label_scene(record, TINY, ("three-finger",))
    b = lel.label_scene(record, TINY, ("three-finger",))
    assert ds.encode(a) == ds.encode(b)
    lel.run_labels([record], TINY, hands=("three-finger",))
    lel.run_labels([record], TINY)  # adds the parallel hand, keeps the three-finger labels
    data = lel.decode(out / f"{SCENE}.json.gz")
    assert set(data["hands"]) == set(lel.HANDS)
    assert data["hands"]["three-finger"] == a["hands"]["three-finger"]


def test_labels_of_a_changed_hand_are_made_again_and_the_other_hand_kept(record, out):
    lel.run_labels([record], TINY)
    path = out / f"{SCENE}.json.gz"
    data = lel.decode(path)
    assert data["hands"]["three-finger"]["hand"]["friction_anchor"] is True
    assert "hand" not in data["hands"]["parallel"]  # its settings are the record's trial settings
    stale = {**data, "hands": {**data["hands"], "three-finger": {**data["hands"]["three-finger"], "labels": [],
                                                                  "hand": {"friction_anchor": False}}}}
    path.write_bytes(ds.encode(stale))
    again = lel.run_labels([record], TINY)
    assert again["written"] == 1
    assert lel.decode(path) == data


def test_a_corrupt_file_is_named_and_another_plan_is_refused(record, out):
    out.mkdir(parents=True)
    bad = out / f"{SCENE}.json.gz"
    bad.write_bytes(b"not gzip")
    with pytest.raises(ValueError, match=f"{SCENE}.json.gz"):
        lel.load_labels()
    with pytest.raises(cli.UserError, match=f"{SCENE}.json.gz"):
        lel.run_labels([record], TINY)
    bad.write_bytes(gzip.compress(b'{"format": 1, "hands": {}}')[:-6])  # a write cut short: a truncated stream
    with pytest.raises(ValueError, match=f"{SCENE}.json.gz: not a readable Le 2010 labels file"):
        lel.load_labels()
    bad.write_bytes(gzip.compress(b'{"format": 1, "hands": {}, "plan": {}}'))
    with pytest.raises(cli.UserError, match="was labelled with"):
        lel.run_labels([record], TINY)


def test_the_subset_spans_the_candidates_and_is_seeded():
    rng = np.random.default_rng(0)
    centres = np.column_stack([np.linspace(0, 100, 500), rng.normal(0, 1, 500)])
    pick = lel.stratified(centres, 10, np.random.default_rng(1))
    assert len(pick) == 10 and np.all(np.diff(pick) > 0)
    # one in each tenth along the long axis
    assert np.array_equal(np.sort(centres[pick, 0] // 10.02), np.arange(10))
    assert np.array_equal(pick, lel.stratified(centres, 10, np.random.default_rng(1)))
    assert np.array_equal(lel.stratified(centres[:4], 10, rng), np.arange(4))


def test_the_command_labels_the_first_scene(out, capsys):
    code = cli.main(["le-labels", "--scenes", "1", "--pairs", "1", "--triples", "1", "--hand", "parallel",
                     "--out", str(out), "--no-progress"])
    assert code == 0 and '"written": 1' in capsys.readouterr().out
    (scene,) = lel.load_labels()
    assert set(scene.hands) == {"parallel"} and len(scene.hands["parallel"].grades) == 1


def _tip_height(g) -> float:
    """The world height of a planned grasp's fingertip centres at its flexion (a straight-down approach)."""
    from grasplib.sim import three_finger as tf

    return float(g.pose.position[2] - tf.ThreeFingerHand().tip_path(g.flexion)[1])


def test_the_hand_goes_halfway_down_below_rim_contacts_but_stays_above_the_table():
    from grasplib.sim import three_finger as tf
    from grasplib.sim import three_finger_plan as tp
    from grasplib.sim.labelling import GripperTrialConfig

    trial, hand = GripperTrialConfig(), tf.ThreeFingerHand()
    down = np.array([0.0, 0.0, -1.0])

    def hand_grasp(points):
        return tp.hand_grasp(points, down, trial.grasp_depth, trial.table_clearance, 0.0)

    rim = np.array([[0.02, 0.015, 0.0], [0.02, -0.015, 0.0], [-0.025, 0.0, 0.0]])
    tall = hand_grasp(rim + [0, 0, 0.10])  # halfway down a 10 cm object
    assert _tip_height(tall) == pytest.approx(0.05, abs=1e-6)
    low = hand_grasp(rim + [0, 0, 0.039])  # grasp_depth past the rim is deeper than halfway
    assert _tip_height(low) == pytest.approx(0.039 - trial.grasp_depth, abs=1e-6)
    # a 20 cm object: halfway down would take the palm past the rim, so it stops 1 cm short of it
    towering = hand_grasp(rim + [0, 0, 0.20])
    assert towering.pose.position[2] == pytest.approx(0.21, abs=1e-6)
    # a flat one: the table stops the open (straight) fingers' tip spheres table_clearance above it, which leaves
    # the fingertips, lifted by closing, higher than that when they reach the contacts
    flat = hand_grasp(rim + [0, 0, 0.006])
    tips = flat.pose.position + hand.straight_tips(flat.spread) @ flat.pose.rotation.T
    assert np.min(tips[:, 2]) - hand.finger_radius == pytest.approx(trial.table_clearance, abs=1e-6)
    assert _tip_height(flat) > trial.table_clearance + hand.finger_radius
