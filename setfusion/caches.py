"""Where the toolkit's caches live, how big they are, and how to clear them.

Two caches, side by side under one root (``$SETFUSION_CACHE``, else
``$XDG_CACHE_HOME/setfusion``, else ``~/.cache/setfusion``):

* the planner's field cache (``.npz`` files named by a SHA-256 key, see :mod:`planning.cache`);
* numba's compiled kernels, in ``<root>/numba`` unless ``$NUMBA_CACHE_DIR`` names another
  directory, and there in a folder per version of the kernels' source,
  ``code-<digest>`` (:func:`kernel_code_tag`). The toolkit sets numba's cache directory when
  ``setfusion`` is imported (:mod:`setfusion._numba`), so compiled kernels never land in the
  source tree or in ``site-packages``. numba unpickles a cache index before it checks that the
  index is fresh, so an index that names a record type which the code no longer has crashes
  the import instead of missing; a folder per source version never shows one code another's
  index.

``python -m experiments cache`` prints both sizes; ``--clear`` deletes both.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "CACHE_ENV_VAR",
    "NUMBA_ENV_VAR",
    "CacheUsage",
    "cache_root",
    "cache_usage",
    "clear_caches",
    "kernel_code_tag",
    "numba_cache_dir",
]

CACHE_ENV_VAR = "SETFUSION_CACHE"
"""Environment variable naming the cache root (overrides the default)."""
NUMBA_ENV_VAR = "NUMBA_CACHE_DIR"
"""numba's own environment variable for its cache directory (honoured when set)."""


def cache_root() -> Path:
    """``$SETFUSION_CACHE``, else ``$XDG_CACHE_HOME/setfusion``, else ``~/.cache/setfusion``."""
    env = os.environ.get(CACHE_ENV_VAR)
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "setfusion"


def numba_cache_dir() -> Path:
    """The root of numba's cache: ``$NUMBA_CACHE_DIR`` if non-empty, else ``<root>/numba``.

    A ``$NUMBA_CACHE_DIR`` that is already a per-version folder (``code-…``, set by
    :func:`setfusion._numba.configure_numba_cache` for this process and its children) stands
    for its parent.
    """
    env = os.environ.get(NUMBA_ENV_VAR)
    if not env:
        return cache_root() / "numba"
    path = Path(env).expanduser()
    return path.parent if path.name.startswith(_CODE_PREFIX) else path


_CODE_PREFIX = "code-"
KERNEL_PACKAGES = ("setfusion", "planning")  # where the compiled kernels are defined


def kernel_code_tag() -> str:
    """``code-`` and 16 hex digits of SHA-256 over the source of :data:`KERNEL_PACKAGES`.

    The files (``*.py``, sorted by their path relative to the packages' parent, ``/``
    separated) are hashed as path ‖ 0 ‖ bytes ‖ 0; a package that is not installed beside
    ``setfusion`` is left out.
    """
    import hashlib

    parent = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for name in KERNEL_PACKAGES:
        root = parent / name
        if not root.is_dir():
            continue
        for path in sorted(root.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            h.update(path.relative_to(parent).as_posix().encode("utf-8") + b"\0")
            h.update(path.read_bytes() + b"\0")
    return _CODE_PREFIX + h.hexdigest()[:16]


@dataclass(frozen=True)
class CacheUsage:
    """Sizes of the two caches.

    Attributes
    ----------
    field_dir, numba_dir : Path
        Where they live.
    field_bytes, numba_bytes : int
        Bytes used (0 for a missing directory).
    field_files, numba_files : int
        Number of files.
    """

    field_dir: Path
    field_bytes: int
    field_files: int
    numba_dir: Path
    numba_bytes: int
    numba_files: int

    def lines(self) -> list[str]:
        """One human-readable line per cache."""
        return [
            f"field cache: {self.field_dir} ({_human(self.field_bytes)}, {self.field_files} files)",
            f"numba cache: {self.numba_dir} ({_human(self.numba_bytes)}, {self.numba_files} files)",
        ]


def _human(n: int) -> str:
    size = float(n)
    for unit in ("B", "KB", "MB", "GB"):
        if size < 1024 or unit == "GB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024
    return f"{n} B"  # pragma: no cover - the loop always returns


def _field_files(root: Path, numba_dir: Path) -> list[Path]:
    if not root.is_dir():
        return []
    files = []
    for p in root.rglob("*"):
        if p.is_file() and numba_dir not in p.parents:
            files.append(p)
    return files


def _numba_files(numba_dir: Path) -> list[Path]:
    return [p for p in numba_dir.rglob("*") if p.is_file()] if numba_dir.is_dir() else []


def cache_usage() -> CacheUsage:
    """Measure both caches (files under the root, numba's apart)."""
    root, nd = cache_root(), numba_cache_dir()
    field, numba = _field_files(root, nd), _numba_files(nd)
    return CacheUsage(
        root, sum(p.stat().st_size for p in field), len(field),
        nd, sum(p.stat().st_size for p in numba), len(numba),
    )


def clear_caches() -> CacheUsage:
    """Delete both caches' files; return what was there before.

    Only the field cache's ``.npz`` files and numba's index/data files (``*.nbi``, ``*.nbc``)
    are removed, so a cache root pointed at a shared folder loses nothing else.
    """
    before = cache_usage()
    for p in _field_files(before.field_dir, before.numba_dir):
        if p.suffix == ".npz":
            p.unlink(missing_ok=True)
    for p in _numba_files(before.numba_dir):
        if p.suffix in (".nbi", ".nbc"):
            p.unlink(missing_ok=True)
    return before
