"""``python -m grasplib inspect ROOT``: describe a Cornell-layout folder as one JSON object.

Reads every image of ``ROOT`` with :func:`grasplib.datasets.cornell.read_frame` (so every file is checked) and
prints, with sorted keys: ``images``, ``images_with_depth`` (and ``depth_sources``, ``depth_kinds``),
``positive_rectangles``, ``negative_rectangles``, ``skipped_rectangles`` (``count`` and ``where``: ``{file, line,
reason}`` with files relative to ``ROOT``), ``missing_label_files``, ``label_files_without_image``, ``objects``
(``count`` of distinct object ids among the images, ``names`` id → name from ``z.txt``, ``images_without_object``),
``backgrounds`` (``count`` of distinct background images found, ``images_with_background``, ``missing`` names that
``z.txt`` / ``backgroundMapping.txt`` give but whose image is absent). Malformed input exits with status 2 and the
reader's message (file, line, problem) on stderr.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from ..cli import UserError
from . import cornell


def _orphan_label_files(root: Path, ids: set[int]) -> list[str]:
    """Label files (``pcdNNNNcpos.txt`` / ``cneg.txt``) whose image ``pcdNNNNr.png`` is absent: not read,
    listed."""
    found = sorted(root.glob("pcd[0-9][0-9][0-9][0-9]c*.txt")) + sorted(
        root.glob("*/pcd[0-9][0-9][0-9][0-9]c*.txt")
    )
    return sorted(
        p.relative_to(root).as_posix()
        for p in found
        if p.name[-8:] in ("cpos.txt", "cneg.txt") and int(p.name[3:7]) not in ids
    )


def describe(root: Path | str) -> dict:
    """The summary of a Cornell-layout root as a JSON-ready dict (see the module docstring for its keys).

    Raises :class:`~grasplib.datasets.cornell.CornellFormatError` on malformed input.
    """
    root = Path(root)
    ids = cornell.scan(root)
    index = cornell.read_index(root)
    n_depth, n_pos, n_neg = 0, 0, 0
    depth_sources: Counter = Counter()
    depth_kinds: Counter = Counter()
    skipped, missing_labels = [], []
    names: dict[int, str | None] = {}
    without_object = 0
    backgrounds_found: set[str] = set()
    backgrounds_missing: set[str] = set()
    with_background = 0
    for image_id in ids:
        frame = cornell.read_frame(root, image_id, index=index)
        meta = frame.meta
        if frame.depth is not None:
            n_depth += 1
            depth_sources[meta["depth_source"]] += 1
            depth_kinds[frame.depth_kind] += 1
        n_pos += len(frame.positives)
        n_neg += len(frame.negatives)
        skipped += cornell.skipped_rectangles(frame)
        missing_labels += meta["missing"]
        if meta["object_id"] is None:
            without_object += 1
        else:
            names[meta["object_id"]] = meta["object_name"]
        if frame.background is not None:
            with_background += 1
            backgrounds_found.add(frame.background.meta["source"])
        elif meta["background"] is not None:
            backgrounds_missing.add(meta["background"])
    return {
        "root": root.name,
        "images": len(ids),
        "images_with_depth": n_depth,
        "depth_sources": dict(depth_sources),
        "depth_kinds": dict(depth_kinds),
        "positive_rectangles": n_pos,
        "negative_rectangles": n_neg,
        "skipped_rectangles": {"count": len(skipped), "where": skipped},
        "missing_label_files": sorted(missing_labels),
        "label_files_without_image": _orphan_label_files(root, set(ids)),
        "objects": {
            "count": len(names),
            "names": {str(k): v for k, v in sorted(names.items())},
            "images_without_object": without_object,
        },
        "backgrounds": {
            "count": len(backgrounds_found),
            "images_with_background": with_background,
            "missing": sorted(backgrounds_missing),
        },
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("root", type=Path, metavar="ROOT", help="a Cornell-layout folder (ROOT/NN/pcdNNNN*)")


def run(args: argparse.Namespace) -> int:
    try:
        summary = describe(args.root)
    except cornell.CornellFormatError as e:
        raise UserError(str(e)) from None
    if summary["images"] == 0:
        raise UserError(f"{args.root}: no Cornell images (pcdNNNNr.png in ROOT or ROOT/NN/) found")
    print(json.dumps(summary, sort_keys=True, indent=2, ensure_ascii=False))
    return 0
