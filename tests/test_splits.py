"""k-fold splits: partition invariants, determinism, grouping by object, the committed Cornell split files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasplib import paths
from grasplib.datasets import splits


def _check_partition(result, ids):
    tests = [t for _, t in result]
    assert sorted(i for t in tests for i in t) == sorted(ids)  # each id in exactly one test fold
    for train, test in result:
        assert not set(train) & set(test) and sorted(train + test) == sorted(ids)
        assert train == sorted(train) and test == sorted(test) and test


@settings(max_examples=60, deadline=None)
@given(
    ids=st.sets(st.integers(0, 9999), min_size=5, max_size=60), k=st.integers(2, 5), seed=st.integers(0, 99)
)
def test_image_wise_partition_and_determinism(ids, k, seed):
    ids = list(ids)
    result = splits.image_wise(ids, k, seed)
    assert len(result) == k
    _check_partition(result, ids)
    assert splits.image_wise(ids[::-1], k, seed) == result  # input order does not matter
    sizes = [len(t) for _, t in result]
    assert max(sizes) - min(sizes) <= 1


@settings(max_examples=60, deadline=None)
@given(
    groups=st.lists(st.integers(0, 12), min_size=6, max_size=60), k=st.integers(2, 4), seed=st.integers(0, 99)
)
def test_object_wise_keeps_objects_together(groups, k, seed):
    if len(set(groups)) < k:
        with pytest.raises(ValueError, match="objects"):
            splits.object_wise(range(len(groups)), groups, k, seed)
        return
    ids = list(range(100, 100 + len(groups)))
    obj = dict(zip(ids, groups, strict=True))
    result = splits.object_wise(ids, groups, k, seed)
    _check_partition(result, ids)
    for train, test in result:
        assert not {obj[i] for i in train} & {obj[i] for i in test}
    assert splits.object_wise(ids[::-1], groups[::-1], k, seed) == result


def test_object_wise_with_scene_names_round_trips(tmp_path):
    ids = list(range(12))
    objects = ["clutter_a", "clutter_a", 3, 3, 4, "clutter_b", 5, 5, 6, 7, 7, 8]
    result = splits.object_wise(ids, objects, 3, seed=0)
    obj = dict(zip(ids, objects, strict=True))
    _check_partition(result, ids)
    for train, test in result:
        assert not {str(obj[i]) for i in train} & {str(obj[i]) for i in test}
    got, got_obj = splits.read_splits(splits.write_splits(tmp_path / "s.txt", result, obj))
    assert got == result and got_obj == obj


def test_seed_changes_the_image_wise_folds():
    ids = list(range(40))
    assert splits.image_wise(ids, 5, 0) == splits.image_wise(ids, 5, 0)
    assert splits.image_wise(ids, 5, 0) != splits.image_wise(ids, 5, 1)


def test_bad_arguments():
    with pytest.raises(ValueError, match="unique"):
        splits.image_wise([1, 1, 2], 2)
    with pytest.raises(ValueError, match="k ≤ 3"):
        splits.image_wise([1, 2, 3], 4)
    with pytest.raises(ValueError, match="entries"):
        splits.object_wise([1, 2, 3], [1, 2], 2)


def test_write_read_round_trip(tmp_path):
    ids, objects = list(range(20)), [i // 3 for i in range(20)]
    s = splits.object_wise(ids, objects, 3, seed=4)
    p = splits.write_splits(
        tmp_path / "s.txt", s, dict(zip(ids, objects, strict=True)), header=["made in a test"]
    )
    assert p.read_text().startswith("# made in a test\n0000 0 ")
    got, obj = splits.read_splits(p)
    assert got == s and obj == dict(zip(ids, objects, strict=True))


@pytest.mark.parametrize(
    ("text", "what"),
    [("0001 2\n", "line 2"), ("0001 2 0\n0001 2 1\n", "twice"), ("0001 2 0\n0002 2 2\n", "folds")],
)
def test_malformed_split_file(tmp_path, text, what):
    p = tmp_path / "bad.txt"
    p.write_text("# header\n" + text)
    with pytest.raises(ValueError, match=what):
        splits.read_splits(p)


def test_committed_cornell_splits_regenerate_identically(tmp_path):
    written = splits.write_cornell_splits(paths.cornell_root(), tmp_path)
    assert [p.name for p in written] == ["cornell_image_wise_5fold.txt", "cornell_object_wise_5fold.txt"]
    for p in written:
        assert p.read_bytes() == (paths.DATA / "splits" / p.name).read_bytes(), p.name
    image, objects = splits.read_splits(paths.DATA / "splits" / "cornell_image_wise_5fold.txt")
    obj, _ = splits.read_splits(paths.DATA / "splits" / "cornell_object_wise_5fold.txt")
    assert len(objects) == 85 and len(set(objects.values())) == 28
    assert [len(t) for _, t in image] == [17] * 5
    for train, test in obj:
        assert not {objects[i] for i in train} & {objects[i] for i in test}
    assert np.sum([len(t) for _, t in obj]) == 85
