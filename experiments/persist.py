"""Writing results so that nothing is lost: atomic replacement and append-only JSON lines.

* :func:`atomic_write_text` — write a temporary file in the same directory, flush it to disk,
  then ``os.replace`` it over the target: a reader (or a run killed mid-write) sees either the
  old file or the new one, never half of one.
* :func:`append_jsonl` — append one JSON object per line and flush it to disk, so a run killed
  at any moment keeps every line it finished.
* :func:`read_jsonl` — read such a file back, dropping a torn last line (the one being written
  when the process died) and refusing corruption anywhere else.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from setfusion.errors import ConfigError

__all__ = ["append_jsonl", "atomic_write_text", "read_jsonl"]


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


def append_jsonl(path: str | os.PathLike[str], record: Any) -> None:
    """Append one JSON object as one line of ``path`` and flush it to disk.

    Parameters
    ----------
    path : path-like
        The JSON-lines file (created if absent).
    record : object
        JSON-ready data (the caller cleans numpy values).
    """
    line = json.dumps(record, ensure_ascii=False, allow_nan=True, separators=(",", ":"))
    with open(path, "a", encoding="utf-8") as fh:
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
        The records in order; an unterminated last line (a write cut by a kill) is dropped.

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
        lines.pop()  # torn last line: its write never finished
    out = []
    for i, line in enumerate(lines, start=1):
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{p}: line {i}: expected a JSON record, found {exc.msg}") from None
    return out
