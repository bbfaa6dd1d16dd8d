"""Saxena 2008 Table 3's dish rack (grasplib.sim.rack): the seeded load, the dishes held by the tines, a layout
physics will not hold refused, the rack as furniture in the trial's empty-scene image."""

from __future__ import annotations

import numpy as np
import pytest

from grasplib.sim import rack, trial_scene, trial_sets
from grasplib.sim.world import create_world


def test_a_load_is_seeded_and_puts_plates_and_the_bowl_in_distinct_slots_and_the_mug_at_the_open_end():
    a, b = rack.rack_layout(3), rack.rack_layout(3)
    assert a == b and a != rack.rack_layout(4)
    assert [d.kind for d in a] == list(rack.LOAD)
    cfg = rack.DEFAULT
    slots = {round(cfg.slot_x(k), 6): k for k in range(cfg.slots)}
    on_edge = [d for d in a if d.kind != "mug"]
    taken = [min(slots, key=lambda x: abs(x - d.position[0])) for d in on_edge]
    assert len(set(taken)) == len(on_edge)
    assert all(abs(d.position[0] - x) <= cfg.jitter + 1e-9 for d, x in zip(on_edge, taken, strict=True))
    (mug,) = [d for d in a if d.kind == "mug"]
    lo, hi = cfg.open_x
    assert lo < mug.position[0] < hi and mug.object_id in rack.DISHES["mug"]


def test_the_tines_hold_the_dishes_and_one_out_of_the_rack_is_refused():
    world = create_world()
    try:
        rack.spawn_rack(world.client)
        layout = rack.rack_layout(1)
        bodies = rack.place_dishes(world, layout)
        for d, body in zip(layout, bodies, strict=True):
            pos, _ = world.client.getBasePositionAndOrientation(body)
            assert abs(pos[0] - d.position[0]) < 0.03 and abs(pos[1] - d.position[1]) < 0.02  # leaning, in place
    finally:
        world.close()
    # a mug put down beside the rack is not in it
    mug = next(d for d in rack.rack_layout(1) if d.kind == "mug")
    cx = rack.DEFAULT.centre[0]
    out = rack.Placement(mug.object_id, "mug", (cx, rack.DEFAULT.width / 2 + 0.08, mug.position[2]), mug.orientation)
    world = create_world()
    try:
        rack.spawn_rack(world.client)
        with pytest.raises(RuntimeError, match="did not stay in its place"):
            rack.place_dishes(world, [out])
    finally:
        world.close()


def test_rack_scenes_build_with_the_rack_in_the_empty_scene_image():
    (spec,) = trial_sets.rack_specs(1, seed=0)
    assert spec == trial_sets.rack_specs(1, seed=0)[0]
    scene = trial_scene.Scene.build(spec)
    try:
        names = [o.name for o in scene.objects]
        assert len(names) == len(rack.LOAD) and {o.category for o in scene.objects} == {"plate", "bowl", "mug"}
        assert not scene.frame.meta["labelled"]
        # the rack is furniture: in the background image, nearer the camera than the bare table around it
        bg = np.asarray(scene.background.depth, float)
        raised = np.isfinite(bg) & (bg < np.nanpercentile(bg, 99) - 0.03)
        assert raised.sum() > 200
    finally:
        scene.close()
