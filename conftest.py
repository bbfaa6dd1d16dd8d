"""Root pytest configuration: where a test run writes its figures, which notebooks nbval does not re-execute, and
the fixtures several test modules share.

Every ``notebooks/NN_topic.ipynb`` is re-executed by nbval in ``make test`` unless it is listed here;
``tests/test_notebooks.py`` fails when a notebook is neither collected nor listed with a reason.

A test run must leave the working tree as it found it, and the notebooks nbval re-executes save their figures and
replays like any run does. So before any test or kernel starts, ``$GRASPLIB_FIGURES`` is pointed at a temporary
folder (removed at the end) unless it is already set; the kernels nbval starts inherit the environment, so the
notebooks need not know they are under test. Only ``make figures`` writes ``figures/``.

The shared fixtures (a few real Cornell frames, and a small Jiang two-step RGB-D model trained on them once per
session, since training is the slow part) import grasplib only when first used.
"""

from __future__ import annotations

import os
import shutil
import tempfile

import pytest

NBVAL_EXCLUDED: dict[str, str] = {
    # "notebooks/NN_topic.ipynb": "why it cannot run in the test budget, and which command covers it instead",
}

collect_ignore = list(NBVAL_EXCLUDED)

_FIGURES_TMP: str | None = None


def pytest_configure(config) -> None:
    global _FIGURES_TMP
    if not os.environ.get("GRASPLIB_FIGURES"):
        _FIGURES_TMP = tempfile.mkdtemp(prefix="grasplib-figures-")
        os.environ["GRASPLIB_FIGURES"] = _FIGURES_TMP


def pytest_unconfigure(config) -> None:
    global _FIGURES_TMP
    if _FIGURES_TMP is not None:
        if os.environ.get("GRASPLIB_FIGURES") == _FIGURES_TMP:
            del os.environ["GRASPLIB_FIGURES"]
        shutil.rmtree(_FIGURES_TMP, ignore_errors=True)
        _FIGURES_TMP = None


CORNELL_TRAIN_IDS = (100, 102, 106, 110)  # four objects with depth
CORNELL_TEST_ID = 122  # test modules name it TEST_ID


@pytest.fixture(scope="session")
def cornell_frames():
    """``(training frames, test frame)`` of the shared real Cornell images."""
    from grasplib import paths
    from grasplib.datasets import cornell

    root = paths.cornell_root()
    return [cornell.read_frame(root, i) for i in CORNELL_TRAIN_IDS], cornell.read_frame(root, CORNELL_TEST_ID)


@pytest.fixture(scope="session")
def small_rgbd(cornell_frames):
    """Jiang two-step RGB-D trained with its ``quick_config`` (shape and behaviour, not accuracy) on the training
    frames."""
    from grasplib import detectors, jiang2011

    return detectors.create("jiang2011-two-step-rgbd", **jiang2011.Jiang2011.quick_config()).fit(cornell_frames[0])
