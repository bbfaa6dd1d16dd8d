"""Where things live: the repository, its data and figures, and the shared real datasets.

Every path in the project comes from here, never from the current directory, so that a notebook, a test and the
command line agree whatever folder they are started from. The real datasets are read where they are (never copied
into the repository); each location can be overridden by an environment variable.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "data"
NOTEBOOKS = REPO / "notebooks"


def figures() -> Path:
    """The folder every figure and exported replay is written to: ``$GRASPLIB_FIGURES``, or ``figures/`` in the
    repository when it is unset or empty.

    Only ``make figures`` writes ``figures/``: the test run (``conftest.py``) points the variable at a temporary
    folder before any test or notebook kernel starts (kernels inherit it), so that running the tests leaves the
    committed figures as they are. It is read at every call, so a change of the variable takes effect at once.
    """
    return Path(os.environ.get("GRASPLIB_FIGURES") or REPO / "figures")


def shared_data() -> Path:
    """The folder of real datasets: ``$GRASPLIB_SHARED`` or ``../shared/data`` beside the repository."""
    return Path(os.environ.get("GRASPLIB_SHARED", REPO.parent / "shared" / "data"))


def cornell_root() -> Path:
    """A Cornell-layout folder (``ROOT/NN/pcdNNNN*``): ``$GRASPLIB_CORNELL`` or ``shared_data()/cornell``."""
    return Path(os.environ.get("GRASPLIB_CORNELL", shared_data() / "cornell"))


def jacquard_root() -> Path:
    """A folder of Jacquard objects: ``$GRASPLIB_JACQUARD`` or ``shared_data()/jacquard``."""
    return Path(os.environ.get("GRASPLIB_JACQUARD", shared_data() / "jacquard"))


def relative(path: Path | str) -> str:
    """``path`` relative to the repository (or its parent) for printing: notebooks never print machine paths.

    A path inside :func:`figures` prints as ``figures/…`` wherever ``$GRASPLIB_FIGURES`` puts that folder, so a
    notebook's text is the same when the tests re-execute it with its figures going to a temporary folder."""
    # absolute but not resolved: a shared folder reached through a symlink keeps the name it was given
    p = Path(os.path.abspath(path))
    for base, prefix in ((Path(os.path.abspath(figures())), "figures/"), (REPO, ""), (REPO.parent, "../")):
        if p.is_relative_to(base):
            rel = p.relative_to(base).as_posix()
            return prefix + rel if rel != "." else prefix.rstrip("/") or "."
    return p.name
