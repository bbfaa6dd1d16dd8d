"""Safe, versioned model files: numeric arrays in one ``.npz`` plus a JSON header, never a pickle.

A model file is a NumPy ``.npz`` archive holding the model's arrays and one extra entry, ``__header__``, the UTF-8
bytes of a JSON object ``{"format": "grasplib-model", "version": FORMAT_VERSION, "method": NAME, "meta": {...}}``.
It is read with ``allow_pickle=False``, so loading a file can never run code. :func:`load` checks the format name,
the version and (when asked) the method, and raises :class:`ModelFormatError` saying which file is wrong and why.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

FORMAT = "grasplib-model"
FORMAT_VERSION = 1
_HEADER = "__header__"


class ModelFormatError(ValueError):
    """A model file that is not a grasplib model, is of another format version, or holds another method."""


def save(path: Path | str, method: str, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write ``arrays`` (name → numeric ndarray) and JSON-serialisable ``meta`` to ``path`` (written as given).

    Raises ``ValueError`` for an object-dtype array or a reserved name.
    """
    path = Path(path)
    for name, a in arrays.items():
        if name == _HEADER:
            raise ValueError(f"array name {_HEADER!r} is reserved")
        if np.asarray(a).dtype == object:
            raise ValueError(f"array {name!r} has dtype object; only numeric arrays can be saved")
    header = {"format": FORMAT, "version": FORMAT_VERSION, "method": method, "meta": meta}
    blob = np.frombuffer(json.dumps(header, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez_compressed(buf, **{_HEADER: blob}, **{k: np.asarray(v) for k, v in arrays.items()})
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buf.getvalue())
    return path


def load(path: Path | str, method: str | None = None) -> tuple[dict, dict[str, np.ndarray]]:
    """Read a model file: ``(meta, arrays)``.

    Raises :class:`ModelFormatError` when ``path`` is not a grasplib model file, was written by another format
    version, or (if ``method`` is given) holds a model of another method; ``FileNotFoundError`` if it is absent.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            if _HEADER not in z.files:
                raise ModelFormatError(f"{path} is an .npz archive but not a grasplib model (no {_HEADER} entry)")
            header = json.loads(bytes(z[_HEADER]).decode("utf-8"))
            arrays = {k: z[k] for k in z.files if k != _HEADER}
    except (zipfile.BadZipFile, OSError, ValueError, UnicodeDecodeError) as e:
        if isinstance(e, ModelFormatError):
            raise
        raise ModelFormatError(f"{path} is not a readable grasplib model file: {e}") from e
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ModelFormatError(f"{path}: format {header.get('format')!r} is not {FORMAT!r}")
    if header.get("version") != FORMAT_VERSION:
        raise ModelFormatError(f"{path}: model format version {header.get('version')!r}, but this grasplib reads "
                               f"version {FORMAT_VERSION}; retrain or convert the model")
    if method is not None and header.get("method") != method:
        raise ModelFormatError(f"{path} holds a model of method {header.get('method')!r}, not {method!r}")
    return {"method": header["method"], **header.get("meta", {})}, arrays


def method_of(path: Path | str) -> str:
    """The method name recorded in a model file (after the same checks as :func:`load`)."""
    return load(path)[0]["method"]
