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
FIGURES = REPO / "figures"
NOTEBOOKS = REPO / "notebooks"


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
    """``path`` relative to the repository (or its parent) for printing: notebooks never print machine paths."""
    # absolute but not resolved: a shared folder reached through a symlink keeps the name it was given
    p = Path(os.path.abspath(path))
    for base, prefix in ((REPO, ""), (REPO.parent, "../")):
        if p.is_relative_to(base):
            return prefix + p.relative_to(base).as_posix()
    return p.name
