"""Fixtures several test modules share: a few real Cornell frames and a small Jiang two-step RGB-D model trained on
them once per test session (training is the slow part)."""

from __future__ import annotations

import pytest

from grasplib import detectors, jiang2011, paths
from grasplib.datasets import cornell

CORNELL_TRAIN_IDS = (100, 102, 106, 110)  # four objects with depth
CORNELL_TEST_ID = 122  # test modules name it TEST_ID
#: a small, fast Jiang training: the method's shape and behaviour, not its accuracy
SMALL_JIANG = jiang2011.Jiang2011.quick_config()


@pytest.fixture(scope="session")
def cornell_frames():
    """``(training frames, test frame)`` of the shared real Cornell images."""
    root = paths.cornell_root()
    return [cornell.read_frame(root, i) for i in CORNELL_TRAIN_IDS], cornell.read_frame(root, CORNELL_TEST_ID)


@pytest.fixture(scope="session")
def small_rgbd(cornell_frames):
    """Jiang two-step RGB-D trained with :data:`SMALL_JIANG` on the training frames."""
    return detectors.create("jiang2011-two-step-rgbd", **SMALL_JIANG).fit(cornell_frames[0])
