"""Writing results so that nothing is lost: atomic replacement and append-only JSON lines.

* :func:`atomic_write_text` — write a temporary file in the same directory, flush it to disk,
  then ``os.replace`` it over the target: a reader (or a run killed mid-write) sees either the
  old file or the new one, never half of one.
* :func:`append_jsonl` — append one JSON object per line and flush it to disk, so a run killed
  at any moment keeps every line it finished. A torn last line (the one being written when a
  process died) is first cut off, with a :class:`TornLineWarning` naming the file, so the new
  line never glues onto it.
* :func:`read_jsonl` — read such a file back, skipping a torn last line (with the same warning)
  and refusing corruption anywhere else.

Every journal of the toolkit (a run's legs, a sweep's runs, a study's seeds) is written and read
by these two functions only.
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

from setfusion.errors import ConfigError

__all__ = ["TornLineWarning", "append_jsonl", "atomic_write_text", "read_jsonl"]


class TornLineWarning(UserWarning):
    """A JSON-lines file ended in an unterminated line (a write cut by a kill)."""


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Replace ``path`` by ``text`` atomically (temporary file, fsync, ``os.replace``).

    Parameters
    ----------
    path : path-like
        The target; its folder must exist.
    text : str
        The new content (UTF-8).

    Returns
    -------
    Path
        The target.
    """
    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return p


def _cut_torn_tail(path: Path) -> int:
    """Truncate ``path`` after its last newline; return the number of bytes cut (0: none)."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        return 0
    if size == 0:
        return 0
    with open(path, "r+b") as fh:
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return 0
        fh.seek(0)
        end = fh.read().rfind(b"\n") + 1
        fh.truncate(end)
        fh.flush()
        os.fsync(fh.fileno())
    warnings.warn(f"{path}: cut a torn last line of {size - end} bytes (a write that never "
                  "finished) before appending", TornLineWarning, stacklevel=3)
    return size - end


def append_jsonl(path: str | os.PathLike[str], record: Any) -> None:
    """Append one JSON object as one line of ``path`` and flush it to disk.

    Parameters
    ----------
    path : path-like
        The JSON-lines file (created if absent). If it does not end in a newline (a process
        was killed while writing its last line), it is first truncated back to its last
        newline, with a :class:`TornLineWarning` naming the file.
    record : object
        JSON-ready data (the caller cleans numpy values).
    """
    p = Path(path)
    line = json.dumps(record, ensure_ascii=False, allow_nan=True, separators=(",", ":"))
    _cut_torn_tail(p)
    with open(p, "a", encoding="utf-8") as fh:
        fh.write(line + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def read_jsonl(path: str | os.PathLike[str]) -> list[Any]:
    """Read a JSON-lines file written by :func:`append_jsonl`.

    Parameters
    ----------
    path : path-like
        The file; a missing file reads as no records.

    Returns
    -------
    list
        The records in order. An unterminated last line (a write cut by a kill) is skipped with
        a :class:`TornLineWarning` naming the file (the next :func:`append_jsonl` cuts it off).

    Raises
    ------
    ConfigError
        A complete line that is not JSON (the file was altered): the line number is named.
    """
    p = Path(path)
    if not p.is_file():
        return []
    text = p.read_text(encoding="utf-8", errors="replace")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    elif lines:
        torn = lines.pop()  # its write never finished
        warnings.warn(f"{p}: skipped a torn last line of {len(torn)} characters (a write that "
                      "never finished)", TornLineWarning, stacklevel=2)
    out = []
    for i, line in enumerate(lines, start=1):
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{p}: line {i}: expected a JSON record, found {exc.msg}") from None
    return out
