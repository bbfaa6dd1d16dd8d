"""k-fold cross-validation over the shared Cornell images with the committed split, and its inner (development)
folds, which never test on a held-out image."""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import pytest

from grasplib import evaluate, paths
from grasplib.cli import UserError
from grasplib.datasets import splits

ROOT = paths.cornell_root()
SPLIT = paths.REPO / "data" / "splits" / "cornell_object_wise_5fold.txt"


def test_inner_folds_test_each_training_image_of_each_fold_once_and_never_a_held_out_one():
    folds, objects = splits.read_splits(SPLIT)
    res = evaluate.crossval("oracle", ROOT, SPLIT, inner=2)  # the oracle needs no training: only the bookkeeping
    assert res["inner"] == 2 and len(res["folds"]) == 2 * len(folds)
    tested = defaultdict(list)
    inner_of_object = defaultdict(set)
    for row in res["images"]:
        tested[row["fold"]].append(row["image_id"])
        inner_of_object[row["fold"], row["object_id"]].add(row["inner_fold"])
    labelled = {int(f.meta["image_id"]) for f in evaluate.labelled(evaluate.read_folder(ROOT))[0]}
    for k, (train_ids, test_ids) in enumerate(folds):
        assert sorted(tested[k]) == sorted(set(train_ids) & labelled)  # each once, and only training images
        assert not set(tested[k]) & set(test_ids)
    assert all(len(v) == 1 for v in inner_of_object.values())  # an object's images share one inner test fold
    plain = evaluate.crossval("oracle", ROOT, SPLIT)
    assert "inner" not in plain and sorted(r["image_id"] for r in plain["images"]) == sorted(labelled)


def test_inner_needs_a_split_and_two_folds():
    args = _parse("--method", "oracle", "--inner", "3")
    with pytest.raises(UserError, match="--inner needs --split"):
        evaluate.run(args)
    args.split, args.root, args.inner = str(SPLIT), str(ROOT), 1
    with pytest.raises(UserError, match="at least 2"):
        evaluate.run(args)


def _parse(*argv: str):
    parser = argparse.ArgumentParser()
    evaluate.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_repeats_run_the_protocol_with_successive_seeds_and_report_the_spread(capsys):
    args = _parse("--method", "oracle", "--root", str(ROOT), "--split", str(SPLIT), "--repeats", "2", "--seed", "3")
    assert evaluate.run(args) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["seeds"] == [3, 4] and [r["seed"] for r in res["runs"]] == [3, 4]
    n = res["images"]
    assert n == len(res["runs"][0]["images"]) > 0
    # the oracle does not sample: both runs agree and the spread is zero
    assert res["correct"]["rectangle"] == [n, n] and res["correct_sd"]["rectangle"] == 0


def test_repeated_gives_each_runs_count_their_mean_and_sample_deviation():
    def run(seed, hits):
        return {"method": "m", "seed": seed, "metrics": {}, "images": [
            {"point": h, "rectangle": h, "cornell": not h} for h in hits]}

    res = evaluate.repeated([run(0, [True, True, False]), run(1, [True, False, False])])
    assert res["correct"]["rectangle"] == [2, 1] and res["correct"]["cornell"] == [1, 2]
    assert res["correct_mean"]["rectangle"] == 1.5 and res["correct_sd"]["rectangle"] == 0.71
    with pytest.raises(ValueError, match="different numbers of images"):
        evaluate.repeated([run(0, [True]), run(1, [True, False])])


def test_repeats_need_a_split_and_one_run_at_least():
    with pytest.raises(UserError, match="--repeats needs --split"):
        evaluate.run(_parse("--method", "oracle", "--train", str(ROOT), "--test", str(ROOT), "--repeats", "2"))
    with pytest.raises(UserError, match="at least 1 run"):
        evaluate.run(_parse("--method", "oracle", "--root", str(ROOT), "--split", str(SPLIT), "--repeats", "0"))


def test_a_cornell_split_on_a_folder_of_jacquard_views_is_refused():
    with pytest.raises(UserError, match="lists Cornell image ids.*Jacquard"):
        evaluate.crossval("oracle", paths.jacquard_root(), SPLIT)
