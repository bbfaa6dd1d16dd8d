"""Deterministic k-fold splits: image-wise and object-wise (grouped by object id), as in Jiang 2011 §VI.

Jiang et al. report both: *image-wise* (a test image's object may appear, in another pose, in training) and
*object-wise* (all images of an object are in the same fold, so the test objects are unseen). Both use
scikit-learn's ``KFold`` / ``GroupKFold`` with ``shuffle=True`` and the given seed, applied to the ids in
sorted order, so the folds depend only on the set of ids, ``k`` and ``seed``.

Split files (``data/splits/*.txt``) are plain text: ``#`` comment lines (how the file was made), then one line
``image_id object_id fold`` per image, where ``fold`` is the fold whose *test* set holds the image. Regenerate
the committed Cornell splits with ``python -m grasplib.datasets.splits`` (``tests/test_splits.py`` checks they
match).
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from sklearn.model_selection import GroupKFold, KFold

from .. import paths
from ..files import atomic_write

Split = tuple[list[int], list[int]]  # (train ids, test ids), each sorted

DEFAULT_K = 5
DEFAULT_SEED = 0


def _unique_ints(ids: Sequence[int]) -> np.ndarray:
    a = np.asarray([int(i) for i in ids], dtype=np.int64)
    if len(np.unique(a)) != len(a):
        raise ValueError("split ids must be unique")
    return a


def image_wise(ids: Sequence[int], k: int = DEFAULT_K, seed: int = DEFAULT_SEED) -> list[Split]:
    """Image-wise k-fold: ``KFold(k, shuffle=True, random_state=seed)`` over the sorted ``ids``.

    Returns ``k`` pairs ``(train_ids, test_ids)`` (sorted lists of int); every id is in exactly one test set.
    """
    a = _unique_ints(ids)
    order = np.argsort(a, kind="stable")
    a = a[order]
    if not 2 <= k <= len(a):
        raise ValueError(f"image-wise k-fold needs 2 ≤ k ≤ {len(a)} images, got k={k}")
    folds = KFold(n_splits=k, shuffle=True, random_state=seed).split(a)
    return [(sorted(a[tr].tolist()), sorted(a[te].tolist())) for tr, te in folds]


def object_wise(
    ids: Sequence[int], object_ids: Sequence[int | str], k: int = DEFAULT_K, seed: int = DEFAULT_SEED
) -> list[Split]:
    """Object-wise k-fold: ``GroupKFold(k, shuffle=True, random_state=seed)`` grouped by ``object_ids``.

    ``object_ids[i]`` is the object of ``ids[i]`` (an int, or any hashable label such as a scene name). All
    images of one object fall in the same test fold. Returns ``k`` pairs ``(train_ids, test_ids)`` (sorted
    lists of int).
    """
    a = _unique_ints(ids)
    labels = list(object_ids)
    if len(labels) != len(a):
        raise ValueError(f"object_ids has {len(labels)} entries for {len(a)} image ids")
    order = np.argsort(a, kind="stable")
    a = a[order]
    if all(isinstance(o, int | np.integer) for o in labels):
        g = np.asarray(labels, dtype=np.int64)[order]
    else:  # names (e.g. simulated clutter scenes): grouped as strings
        g = np.asarray([str(o) for o in labels])[order]
    n_objects = len(np.unique(g))
    if not 2 <= k <= n_objects:
        raise ValueError(f"object-wise k-fold needs 2 ≤ k ≤ {n_objects} objects, got k={k}")
    folds = GroupKFold(n_splits=k, shuffle=True, random_state=seed).split(a, groups=g)
    return [(sorted(a[tr].tolist()), sorted(a[te].tolist())) for tr, te in folds]


def fold_of(splits: Sequence[Split]) -> dict[int, int]:
    """``{image_id: fold}``: the fold whose test set holds each image (each must be in exactly one)."""
    out: dict[int, int] = {}
    for f, (_, test) in enumerate(splits):
        for i in test:
            if i in out:
                raise ValueError(f"image {i} is in the test sets of folds {out[i]} and {f}")
            out[i] = f
    return out


def write_splits(
    path: Path | str, splits: Sequence[Split], object_ids: dict[int, int | str], header: Sequence[str] = ()
) -> Path:
    """Write ``splits`` as ``image_id object_id fold`` lines (sorted by id) after ``#`` comment ``header``
    lines.

    ``object_ids`` maps each image id to its object id (written for the reader's information and checks).
    The file is written atomically (:func:`grasplib.files.atomic_write`).
    """
    path = Path(path)
    folds = fold_of(splits)
    lines = [f"# {h}" for h in header]
    for i in sorted(folds):
        if not re.fullmatch(r"[!-~]+", str(object_ids[i])):
            raise ValueError(f"object id {object_ids[i]!r} of image {i} is not a printable token")
    lines += [f"{i:04d} {object_ids[i]} {folds[i]}" for i in sorted(folds)]
    return atomic_write(path, "\n".join(lines) + "\n")


def read_splits(path: Path | str) -> tuple[list[Split], dict[int, int | str]]:
    """Read a split file → ``(splits, object_ids)``: ``k`` pairs ``(train_ids, test_ids)`` and ``{id:
    object}``.

    Raises ValueError naming the file and line for anything but comments and ``image_id object_id fold``
    lines, a repeated image, or a fold number that leaves a fold empty.
    """
    path = Path(path)
    folds: dict[int, int] = {}
    objects: dict[int, int | str] = {}
    for no, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip() or line.startswith("#"):
            continue
        if not re.fullmatch(r"\d+ \S+ \d+", line.strip()):
            raise ValueError(f"{path} line {no}: expected 'image_id object_id fold', got {line!r}")
        i_, o_, f_ = line.split()
        i, f = int(i_), int(f_)
        o = int(o_) if re.fullmatch(r"-?\d+", o_) else o_
        if i in folds:
            raise ValueError(f"{path} line {no}: image {i} listed twice")
        folds[i], objects[i] = f, o
    k = max(folds.values(), default=-1) + 1
    if k < 2 or set(folds.values()) != set(range(k)):
        raise ValueError(f"{path}: folds {sorted(set(folds.values()))} are not 0..k-1 with k ≥ 2")
    ids = sorted(folds)
    splits = [([i for i in ids if folds[i] != f], [i for i in ids if folds[i] == f]) for f in range(k)]
    return splits, objects


def cornell_splits(root: Path | str, k: int = DEFAULT_K, seed: int = DEFAULT_SEED) -> dict[str, list[Split]]:
    """Image-wise and object-wise splits of the images of a Cornell-layout root (object ids from its
    ``z.txt``)."""
    from . import cornell

    ids = cornell.scan(root)
    index = cornell.read_index(root)
    missing = [i for i in ids if index.get(i) is None or index[i].object_id is None]
    if missing:
        raise cornell.CornellFormatError(f"{Path(root) / 'z.txt'}: no object id for images {missing[:10]}")
    objects = [index[i].object_id for i in ids]
    return {"image_wise": image_wise(ids, k, seed), "object_wise": object_wise(ids, objects, k, seed)}


def write_cornell_splits(
    root: Path | str, out_dir: Path | str, k: int = DEFAULT_K, seed: int = DEFAULT_SEED
) -> list[Path]:
    """Write ``cornell_image_wise_{k}fold.txt`` and ``cornell_object_wise_{k}fold.txt`` into ``out_dir``."""
    from . import cornell

    index = cornell.read_index(root)
    written = []
    for kind, splits in cornell_splits(root, k, seed).items():
        ids = sorted(fold_of(splits))
        header = [
            f"Cornell {kind.replace('_', '-')} {k}-fold split of {paths.relative(root)} "
            f"({len(ids)} images, {len({index[i].object_id for i in ids})} objects)",
            f"made by: python -m grasplib.datasets.splits --k {k} --seed {seed}  "
            f"(sklearn {'KFold' if kind == 'image_wise' else 'GroupKFold by object id'}, shuffle=True, "
            f"random_state={seed}, over the sorted image ids)",
            "columns: image_id object_id fold  (fold = the fold whose test set holds the image)",
        ]
        path = Path(out_dir) / f"cornell_{kind}_{k}fold.txt"
        written.append(write_splits(path, splits, {i: index[i].object_id for i in ids}, header))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m grasplib.datasets.splits",
        description="write the image-wise and object-wise k-fold splits of Cornell",
    )
    parser.add_argument(
        "--root", type=Path, default=None, help="Cornell-layout folder (default: paths.cornell_root())"
    )
    parser.add_argument(
        "--out", type=Path, default=paths.DATA / "splits", help="output folder (default data/splits)"
    )
    parser.add_argument("--k", type=int, default=DEFAULT_K)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    args = parser.parse_args(argv)
    for p in write_cornell_splits(args.root or paths.cornell_root(), args.out, args.k, args.seed):
        print(paths.relative(p))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
