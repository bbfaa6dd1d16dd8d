"""Root pytest configuration: where a test run writes its figures, and which notebooks nbval does not re-execute.

Every ``notebooks/NN_topic.ipynb`` is re-executed by nbval in ``make test`` unless it is listed here;
``tests/test_notebooks.py`` fails when a notebook is neither collected nor listed with a reason.

A test run must leave the working tree as it found it, and the notebooks nbval re-executes save their figures and
replays like any run does. So before any test or kernel starts, ``$GRASPLIB_FIGURES`` is pointed at a temporary
folder (removed at the end) unless it is already set; the kernels nbval starts inherit the environment, so the
notebooks need not know they are under test. Only ``make figures`` writes ``figures/``.
"""

from __future__ import annotations

import os
import shutil
import tempfile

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
