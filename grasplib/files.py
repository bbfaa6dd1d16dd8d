"""Writing files so that a reader never sees half of one: the one atomic write every result file goes through.

A result (a scene record, a trial report, a catalogue, an export) is written to a temporary file beside its
destination and then renamed over it (``os.replace``, atomic on one file system), so a killed process leaves either
the old file or the new one, never a truncated one. The temporary name is ``.<name>.<pid>.<thread>.tmp``: hidden,
unique per writer, and matched by :data:`UNFINISHED`, so that a resumable command can delete what a killed run left.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

#: the glob of the temporary files :func:`atomic_write` leaves behind when it is killed mid-write
UNFINISHED = ".*.tmp"


def atomic_write(path: Path | str, data: bytes | str) -> Path:
    """Write ``data`` (bytes, or text encoded as UTF-8) to ``path`` atomically, creating its folder; returns the
    path. On any error the temporary file is removed and the destination is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        with open(tmp, "xb") as f:
            f.write(raw)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def remove_unfinished(folder: Path | str) -> int:
    """Delete the temporary files a killed :func:`atomic_write` left in ``folder``; returns how many."""
    stale = sorted(Path(folder).glob(UNFINISHED))
    for f in stale:
        f.unlink()
    return len(stale)
