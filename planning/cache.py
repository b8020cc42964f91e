"""On-disk cache of computed fields (``.npz``, no pickle), keyed by a SHA-256 of the inputs.

The key is the SHA-256 of a canonical, lossless text encoding of everything the field depends
on (the map's geometry, the sensor's parameters, the prior, the grid, the measure and a code
version); floats are encoded by ``float.hex`` so two inputs share a key only if they are equal
bit for bit. Files are written atomically (temporary file, then ``os.replace``) and read with
``np.load(..., allow_pickle=False)``.

A cache file is untrusted: each stores a SHA-256 digest of its arrays (names, dtypes, shapes
and bytes) that :meth:`FieldCache.load` checks, together with the dtypes (numeric or boolean
only) and, when the caller gives them, the expected shapes. A file that cannot be read or
fails any check (truncated, bit-flipped, foreign, string-typed) is a cache miss with a
:class:`CacheWarning`; the caller recomputes and :meth:`FieldCache.save` replaces it atomically.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
import os
import tempfile
import warnings
import zipfile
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
_DIGEST_NAME = "__sha256__"  # the entry of a cache file that holds its arrays' digest
_NUMERIC_KINDS = "biuf"  # bool, signed / unsigned integer, float: the only dtypes stored


class CacheWarning(UserWarning):
    """A cache file was unreadable or inconsistent and is treated as a miss."""


def arrays_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 (hex) of named arrays: each name, dtype, shape and raw bytes, in name order.

    Parameters
    ----------
    arrays : mapping of str to ndarray
        The arrays.

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    h = hashlib.sha256()
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        header = json.dumps([name, arr.dtype.str, list(arr.shape)])
        h.update(len(header).to_bytes(8, "little") + header.encode("utf-8"))
        h.update(arr.tobytes())
    return h.hexdigest()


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

    def load(
        self,
        key: str,
        shapes: Mapping[str, tuple[int, ...]] | None = None,
    ) -> dict[str, np.ndarray] | None:
        """Return the arrays stored under ``key``, or ``None`` for a miss.

        Parameters
        ----------
        key : str
            The cache key.
        shapes : mapping of str to tuple of int, optional
            Arrays that must be present, with their shapes.

        Returns
        -------
        dict of str to ndarray or None
            ``None`` if the file is absent, or (with a :class:`CacheWarning`) unreadable,
            without a digest or with a wrong one, with a non-numeric dtype or an unexpected
            shape.
        """
        p = self.path(key)
        if not p.is_file():
            return None
        try:
            with np.load(p, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
            return self._miss(p, f"unreadable ({type(exc).__name__}: {exc})")
        stored = arrays.pop(_DIGEST_NAME, None)
        if stored is None or stored.shape != () or stored.dtype.kind != "U":
            return self._miss(p, "no digest")
        for name, arr in arrays.items():
            if arr.dtype.kind not in _NUMERIC_KINDS:
                return self._miss(p, f"array {name!r} has non-numeric dtype {arr.dtype}")
        if str(stored) != arrays_digest(arrays):
            return self._miss(p, "digest mismatch (the file was altered or damaged)")
        for name, shape in (shapes or {}).items():
            if name not in arrays or arrays[name].shape != tuple(shape):
                found = arrays[name].shape if name in arrays else "absent"
                return self._miss(p, f"array {name!r}: expected shape {tuple(shape)}, "
                                     f"found {found}")
        return arrays

    @staticmethod
    def _miss(path: Path, why: str) -> None:
        warnings.warn(
            f"field cache {path}: {why}; treated as a miss, recomputing and replacing it",
            CacheWarning,
            stacklevel=3,
        )
        return None

    def save(self, key: str, arrays: Mapping[str, np.ndarray]) -> Path:
        """Store ``arrays`` under ``key`` atomically and return the file's path."""
        p = self.path(key)
        payload: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
        for name, value in payload.items():
            if value.dtype.kind not in _NUMERIC_KINDS or name == _DIGEST_NAME:
                raise ValidationError(
                    f"arrays[{name!r}]: expected a numeric or boolean array (stored without "
                    f"pickle, name other than {_DIGEST_NAME!r}), found dtype {value.dtype}"
                )
        payload[_DIGEST_NAME] = np.array(arrays_digest(payload))
        self.directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=f".{key[:16]}.", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as fh:
                # numeric arrays are stored raw (never pickled); the reader refuses pickles
                np.savez(fh, **payload)
            os.replace(tmp, p)  # atomic: a reader sees the old file or the new one
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return p
