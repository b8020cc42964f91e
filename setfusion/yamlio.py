"""Reading YAML files as untrusted input: one loader for maps and configs.

:func:`load_yaml` and :func:`parse_yaml` parse with PyYAML's safe loader (no Python objects) and
add the limits a file from someone else needs:

* a duplicate key in a mapping is an error (plain ``yaml.safe_load`` keeps the last one and
  silently drops the first, e.g. a second ``obstacles:`` list replacing the first);
* anchors and aliases (``&a`` / ``*a``) are refused, so a few hundred bytes cannot expand into
  gigabytes (the "billion laughs" alias bomb); the toolkit's files never need them;
* the file size is bounded (:data:`MAX_YAML_BYTES`) and so is the nesting depth
  (:data:`MAX_YAML_DEPTH`);
* ``1e6`` is a number, as in YAML 1.2 (PyYAML's YAML 1.1 rules make it a string);
* a file that is not UTF-8 text, a syntax error or any of the above is one
  :class:`~setfusion.errors.ConfigError` whose one-line message names the file and the line.

Notes
-----
The formats read through this module: maps (:mod:`setfusion.world.maps`, module docstring) and
experiment configs (``python -m experiments schema`` prints their schema).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

__all__ = ["MAX_YAML_BYTES", "MAX_YAML_DEPTH", "load_yaml", "parse_yaml"]

MAX_YAML_BYTES: int = 4 * 1024 * 1024
"""Largest YAML file read (bytes). The shipped maps and configs are a few kilobytes."""

MAX_YAML_DEPTH: int = 32
"""Deepest nesting of mappings and sequences accepted."""

_MAX_SNIPPET = 80  # characters of user text quoted in an error message


def _snippet(value: object) -> str:
    text = repr(value)
    return text if len(text) <= _MAX_SNIPPET else text[: _MAX_SNIPPET - 3] + "..."


def _line(mark: yaml.Mark | None) -> str:
    return f" line {mark.line + 1}, column {mark.column + 1}:" if mark is not None else ""


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses aliases/anchors, duplicate keys and deep nesting."""

    def __init__(self, stream: str, source: str, max_depth: int) -> None:
        super().__init__(stream)
        self._source = source
        self._max_depth = max_depth
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102 - PyYAML API
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise ConfigError(
                f"{self._source}:{_line(event.start_mark)} expected no YAML aliases, found "
                f"*{_snippet(event.anchor)[1:-1]} (anchors and aliases are not supported)"
            )
        anchor = getattr(event, "anchor", None)
        if anchor is not None:
            raise ConfigError(
                f"{self._source}:{_line(event.start_mark)} expected no YAML anchors, found "
                f"&{_snippet(anchor)[1:-1]} (anchors and aliases are not supported)"
            )
        self._depth += 1
        try:
            if self._depth > self._max_depth:
                raise ConfigError(
                    f"{self._source}:{_line(event.start_mark)} expected nesting at most "
                    f"{self._max_depth} deep, found deeper"
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:  # noqa: D102
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    raise ConfigError(
                        f"{self._source}:{_line(key_node.start_mark)} expected a scalar "
                        f"mapping key, found {_snippet(key)}"
                    ) from None
                if key in seen:
                    first = seen[key]
                    raise ConfigError(
                        f"{self._source}:{_line(key_node.start_mark)} duplicate key "
                        f"{_snippet(key)} (first at line {first.line + 1})"
                    )
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


# YAML 1.2 reads 1e6 as a number; PyYAML's YAML 1.1 rules read it as the string "1e6", which a
# user who writes ``radius: 1e6`` does not mean. (add_implicit_resolver copies the resolver
# table into the subclass, so yaml.SafeLoader itself is unchanged.)
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def parse_yaml(text: str, source: str = "<string>", *, max_depth: int = MAX_YAML_DEPTH) -> Any:
    """Parse YAML text with the strict safe loader.

    Parameters
    ----------
    text : str
        The document (one document; an empty one is ``None``).
    source : str
        Name of the text in error messages (a file name).
    max_depth : int
        Deepest nesting accepted.

    Returns
    -------
    object
        Plain data: dicts, lists, str, int, float, bool, None (dates stay YAML's).

    Raises
    ------
    ConfigError
        Syntax error, duplicate key, anchor or alias, nesting deeper than ``max_depth``.
    """
    loader = _StrictLoader(text, source, max_depth)
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        problem = _snippet(exc.problem or str(exc).splitlines()[0])[1:-1]
        raise ConfigError(f"{source}:{_line(exc.problem_mark)} invalid YAML ({problem})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: invalid YAML ({_snippet(str(exc))[1:-1]})") from None
    except RecursionError:
        raise ConfigError(f"{source}: expected nesting at most {max_depth} deep") from None
    finally:
        loader.dispose()


def load_yaml(
    path: str | os.PathLike[str],
    *,
    max_bytes: int = MAX_YAML_BYTES,
    max_depth: int = MAX_YAML_DEPTH,
    label: str | None = None,
) -> Any:
    """Read and parse a YAML file as untrusted input.

    Parameters
    ----------
    path : path-like
        The file.
    max_bytes : int
        Largest file size accepted.
    max_depth : int
        Deepest nesting accepted.
    label : str, optional
        Name of the file in messages (default: the path).

    Returns
    -------
    object
        The parsed data (see :func:`parse_yaml`).

    Raises
    ------
    ConfigError
        Missing or unreadable file, file larger than ``max_bytes``, not UTF-8 text, or any
        error of :func:`parse_yaml`; always one line naming the file.
    """
    p = Path(path)
    name = label if label is not None else str(p)
    try:
        with p.open("rb") as fh:
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise ConfigError(f"{name}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{name}: expected a file, found a directory") from None
    except OSError as exc:
        raise ConfigError(f"{name}: cannot be read ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise ConfigError(f"{name}: expected a YAML file of at most {max_bytes} bytes, found more")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{name}: expected UTF-8 text, found byte 0x{raw[exc.start]:02x} at offset {exc.start}"
        ) from None
    return parse_yaml(text, name, max_depth=max_depth)
