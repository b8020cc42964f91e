"""On-disk cache of computed fields (``.npz``, no pickle), keyed by a SHA-256 of the inputs.

The key is the SHA-256 of a canonical, lossless text encoding of everything the field depends
on (the map's geometry, the sensor's parameters, the prior, the grid, the measure and a code
version); floats are encoded by ``float.hex`` so two inputs share a key only if they are equal
bit for bit. Files are written atomically (temporary file, then ``os.replace``) and read with
``np.load(..., allow_pickle=False)``.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from setfusion.caches import CACHE_ENV_VAR as CACHE_ROOT_ENV_VAR
from setfusion.caches import cache_root
from setfusion.errors import ValidationError

CACHE_ENV_VAR: str = CACHE_ROOT_ENV_VAR
"""Environment variable naming the cache directory (overrides the default)."""

_KEY_LENGTH = 64  # hex digits of a SHA-256


def default_cache_dir() -> Path:
    """Return the cache directory (:func:`setfusion.caches.cache_root`).

    ``$SETFUSION_CACHE``, else ``$XDG_CACHE_HOME/setfusion``, else ``~/.cache/setfusion``.
    """
    return cache_root()


def _canonical(obj: Any) -> Any:
    """Return a JSON-serializable, lossless, order-independent image of ``obj``."""
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, enum.Enum):
        return {"__enum__": type(obj).__name__, "value": _canonical(obj.value)}
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        x = float(obj)
        return {"__float__": x.hex() if math.isfinite(x) else repr(x)}
    if isinstance(obj, np.ndarray):
        arr = np.ascontiguousarray(obj)
        if arr.dtype == object:
            return {"__objarray__": [_canonical(v) for v in arr.ravel().tolist()],
                    "shape": list(arr.shape)}
        return {
            "__ndarray__": hashlib.sha256(arr.tobytes()).hexdigest(),
            "dtype": arr.dtype.str,
            "shape": list(arr.shape),
        }
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {
            "__dataclass__": type(obj).__name__,
            "fields": {f.name: _canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj)},
        }
    if hasattr(obj, "wkb_hex") and hasattr(obj, "geom_type"):  # shapely geometry (exact WKB)
        return {"__geometry__": obj.geom_type, "wkb": obj.wkb_hex}
    if isinstance(obj, Mapping):
        return {"__mapping__": [[str(k), _canonical(obj[k])] for k in sorted(obj, key=str)]}
    if isinstance(obj, list | tuple):
        return [_canonical(v) for v in obj]
    raise ValidationError(
        f"cache key: expected numbers, strings, arrays, dataclasses, mappings, sequences or "
        f"shapely geometries, found an object of type {type(obj).__name__}"
    )


def cache_key(**parts: Any) -> str:
    """SHA-256 (hex) of the canonical encoding of the named parts.

    Parameters
    ----------
    **parts
        Everything the cached value depends on; names are part of the key.

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    text = json.dumps(_canonical(dict(parts)), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclasses.dataclass(frozen=True)
class FieldCache:
    """A directory of ``<key>.npz`` files.

    Parameters
    ----------
    directory : path-like, optional
        Where the files live; default :func:`default_cache_dir`.
    """

    directory: Path

    def __init__(self, directory: str | os.PathLike[str] | None = None) -> None:
        d = default_cache_dir() if directory is None else Path(directory).expanduser()
        object.__setattr__(self, "directory", d)

    def path(self, key: str) -> Path:
        """Return the file that holds ``key``."""
        if len(key) != _KEY_LENGTH or any(c not in "0123456789abcdef" for c in key):
            raise ValidationError(f"key: expected 64 lowercase hex digits, found {key!r}")
        return self.directory / f"{key}.npz"

    def load(self, key: str) -> dict[str, np.ndarray] | None:
        """Return the arrays stored under ``key``, or ``None`` if absent or unreadable."""
        p = self.path(key)
        if not p.is_file():
            return None
        try:
            with np.load(p, allow_pickle=False) as data:
                return {name: data[name] for name in data.files}
        except (OSError, ValueError, EOFError):
            return None  # a truncated or foreign file is a cache miss; it will be overwritten

    def save(self, key: str, arrays: Mapping[str, np.ndarray]) -> Path:
        """Store ``arrays`` under ``key`` atomically and return the file's path."""
        p = self.path(key)
        payload: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
        for name, value in payload.items():
            if value.dtype.hasobject:
                raise ValidationError(
                    f"arrays[{name!r}]: expected a numeric array (stored without pickle), "
                    f"found dtype {value.dtype}"
                )
        self.directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=f".{key[:16]}.", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as fh:
                # numeric arrays are stored raw (never pickled); the reader refuses pickles
                np.savez(fh, **payload)
            os.replace(tmp, p)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return p
