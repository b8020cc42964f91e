"""Which code produced a result: the git commit of the checkout and a digest of the source.

* :func:`code_digest` — SHA-256 over the sorted relative paths and the bytes of every ``.py``,
  ``.yaml`` and ``.json`` file of the installed ``setfusion``, ``planning`` and
  ``experiments`` packages (read from where they are imported, so it works from a wheel too);
* :func:`git_commit` — ``{"sha", "dirty"}`` of the git checkout the packages are imported from
  (``dirty``: a tracked file of the packages or ``pyproject.toml`` differs from the commit;
  results, docs and notebooks do not count, so a regeneration that rewrites ``docs/results``
  does not mark the results after it), or ``None`` outside a checkout;
* :func:`provenance` — both, as ``run.json``, every journal and every result record them
  under ``provenance``;
* :func:`check_code` — the refusal of ``--resume`` on a journal written by other code.

Both are computed once per process.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import subprocess
from pathlib import Path
from typing import Any

from setfusion.errors import ConfigError

__all__ = ["CODE_PACKAGES", "ResumeError", "check_code", "code_digest", "git_commit",
           "provenance"]

CODE_PACKAGES = ("setfusion", "planning", "experiments")
"""The packages whose source :func:`code_digest` covers."""

CODE_SUFFIXES = (".py", ".yaml", ".json")
"""The files of those packages it reads."""


class ResumeError(ConfigError):
    """``--resume`` on a journal that does not belong to this run (or was altered)."""


def _package_dir(name: str) -> Path:
    spec = importlib.util.find_spec(name)
    if spec is None or spec.origin is None:
        raise ConfigError(f"provenance: expected the package {name!r} installed, found none")
    return Path(spec.origin).resolve().parent


@functools.cache
def code_digest() -> str:
    """SHA-256 (hex) of the source of :data:`CODE_PACKAGES`.

    Notes
    -----
    h = SHA-256(Σ over files sorted by path: path ‖ 0 ‖ len(bytes) ‖ 0 ‖ bytes), the path
    relative to the packages' parent folder with ``/`` separators (``experiments/cli.py``).
    """
    files = sorted(
        (f"{name}/{p.relative_to(root).as_posix()}", p)
        for name in CODE_PACKAGES for root in [_package_dir(name)]
        for p in root.rglob("*") if p.suffix in CODE_SUFFIXES and p.is_file()
        and "__pycache__" not in p.parts)
    h = hashlib.sha256()
    for rel, path in files:
        data = path.read_bytes()
        h.update(rel.encode("utf-8") + b"\0" + str(len(data)).encode("ascii") + b"\0")
        h.update(data)
    return h.hexdigest()


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                             timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@functools.cache
def git_commit() -> dict[str, Any] | None:
    """``{"sha": commit, "dirty": bool}`` of the checkout holding the packages, else ``None``.

    ``None`` also when git is missing or the packages are not the checkout's own (an installed
    wheel inside some other repository).
    """
    root = _package_dir(CODE_PACKAGES[0]).parent
    top = _git(root, "rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != root:
        return None
    sha = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--untracked-files=no", "--",
                  *CODE_PACKAGES, "pyproject.toml")  # the code, not the results it wrote
    if sha is None or status is None:
        return None
    return {"sha": sha, "dirty": bool(status)}


def provenance() -> dict[str, Any]:
    """``{"commit": git_commit(), "code_digest": code_digest()}``."""
    return {"commit": git_commit(), "code_digest": code_digest()}


def check_code(found: Any, journal: Path | str, name: str = "") -> None:
    """Refuse to resume ``journal`` when its recorded code digest ``found`` is not this code's.

    Raises
    ------
    ResumeError
        One line naming the journal and both digests.
    """
    if found != code_digest():
        prefix = f"{name}: " if name else ""
        raise ResumeError(
            f"{prefix}--resume: {journal}: written by other code (code digest {found}, this "
            f"code is {code_digest()}); run without --resume, or with another --out")
