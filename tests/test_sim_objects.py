"""The object catalogue: size, categories, object-wise split, and every object resting on the table."""

from __future__ import annotations

import collections

import numpy as np
import pytest

from grasplib.sim import objects as objs
from grasplib.sim.world import SettleConfig, create_world

# categories whose objects fit between the open fingers across their narrow side lying down (the others —
# bowl, plate, tape roll, lid, martini glass, mug — are wider and are grasped by a wall, knob, stem or handle)
FITS_ACROSS = ("box", "tube", "marker", "screwdriver", "spoon", "brush", "container", "pencil_bag", "dumbbell")


@pytest.fixture(scope="module")
def catalogue():
    return objs.load_catalogue()


def test_committed_catalogue_is_what_the_generator_makes(catalogue):
    assert [s.to_dict() for s in objs.build_catalogue()] == [s.to_dict() for s in catalogue]


def test_size_categories_and_fields(catalogue):
    assert len(catalogue) >= 120
    cats = collections.Counter(s.category for s in catalogue)
    assert len(cats) >= 12
    assert all(n >= 4 for n in cats.values()), cats
    ids = [s.id for s in catalogue]
    assert ids == sorted(ids) and len(set(ids)) == len(ids)
    assert len({s.name for s in catalogue}) == len(catalogue)
    for s in catalogue:
        assert 0.01 < s.mass <= 0.6, s
        assert 0.3 <= s.friction <= 1.2, s
        assert s.source in ("procedural", "pybullet_data")
        assert (len(s.parts) > 0) == (s.source == "procedural")
        if s.source == "pybullet_data":  # scaled to fit the gripper across its narrow side lying down
            assert sorted(s.size)[1] < objs.MAX_OPENING, s.name
        else:  # some part (a wall, a stem, a handle, the body) is thinner than the gripper's opening
            assert min(2 * min(q.size) for q in s.parts) < objs.MAX_OPENING, s.name
        if s.category in FITS_ACROSS:
            assert sorted(s.size)[1] < objs.MAX_OPENING, s.name
    # visual variation: many distinct colours
    colours = {tuple(q.rgba) for s in catalogue for q in s.parts} | {s.rgba for s in catalogue if s.rgba}
    assert len(colours) > 80


def test_object_wise_split(catalogue):
    test = [s for s in catalogue if s.split == "test"]
    assert len(test) >= len(catalogue) / 4
    by_cat = collections.defaultdict(set)
    for s in catalogue:
        by_cat[s.category].add(s.split)
    whole = [c for c, splits in by_cat.items() if splits == {"test"}]
    assert sorted(whole) == sorted(objs.TEST_CATEGORIES) and len(whole) >= 2
    # every other category has objects on both sides (novel objects of seen categories)
    assert all(splits == {"train", "test"} for c, splits in by_cat.items() if c not in whole)


def test_every_object_loads_and_rests_on_the_table(catalogue):
    world = create_world()
    c = world.client
    failures = []
    try:
        for s in catalogue:
            body = objs.spawn(c, s, [0.0, 0.0, 0.0])
            lo, hi = (np.array(v) for v in c.getAABB(body))
            c.resetBasePositionAndOrientation(body, [0.0, 0.0, 0.005 - lo[2]], [0, 0, 0, 1])
            settled, _ = world.settle([body], SettleConfig(max_steps=1200))
            pos = np.array(c.getBasePositionAndOrientation(body)[0])
            contacts = c.getContactPoints(body, world.table)
            # resting on the table: touching it, not sunk into it (penetration < 3 mm), still on it
            penetration = -min((q[8] for q in contacts), default=0.0)
            on_table = abs(pos[0]) < 0.3 and abs(pos[1]) < 0.3 and len(contacts) > 0 and penetration < 0.003
            if not (settled and on_table):
                failures.append((s.name, settled, len(contacts), round(penetration, 4)))
            c.removeBody(body)
    finally:
        world.close()
    assert not failures, failures
