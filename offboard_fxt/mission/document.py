"""A mission document: the plain data of a mission file plus where each value came from.

:func:`read_yaml_document` composes the YAML (PyYAML's ``yaml.compose`` node marks) into plain
data (dicts, lists, scalars) and a :class:`YamlLocations` map path -> line; a QGroundControl
import builds the same data with a :class:`AnchorLocations` map (segment -> plan item). The
validator and the builder see only data and a locations map, so every message names the line
(or item), the field and the value whatever the source format.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any, Protocol

import yaml

from offboard_fxt.errors import ConfigError, Location
from offboard_fxt.safeyaml import check_expansion

Path = tuple[str | int, ...]

# YAML 1.1 reads 1e3 (an exponent without a dot) as a string; it is the number it looks like
_EXP_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")
_MAX_DEPTH = 64


def dotted(path: Path) -> str:
    """``("segments", 2, "point_m", 1)`` -> ``segments[2].point_m[1]``."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def found(value: Any) -> str:
    """Short text of a bad value for messages: ``a mapping``, ``a list of 2 item(s)``, ``'x'``."""
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list | tuple):
        return f"a list of {len(value)} item(s)"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class Locations(Protocol):
    """Where a value of the document came from."""

    def at(self, path: Path, *, key: bool = False) -> Location:
        """Location of the value at ``path`` (``key=True``: of its key, for unknown fields)."""


class YamlLocations:
    """Path -> line of a composed YAML file (values, keys and containers)."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.value_line: dict[Path, int] = {}
        self.key_line: dict[Path, int] = {}

    def line(self, path: Path, *, key: bool = False) -> int | None:
        """Line of ``path`` (or of its nearest recorded parent)."""
        if key and path in self.key_line:
            return self.key_line[path]
        for n in range(len(path), -1, -1):
            if path[:n] in self.value_line:
                return self.value_line[path[:n]]
        return None

    def at(self, path: Path, *, key: bool = False) -> Location:
        return Location(self.file, self.line(path, key=key), dotted(path))


class AnchorLocations:
    """Locations of a converted document: each segment points at its source item.

    Parameters
    ----------
    file : str
        Source file.
    segment_where : sequence of str
        Per segment: its source anchor (``"mission.items[3]"`` or ``"line 7"``).
    """

    def __init__(self, file: str, segment_where: Sequence[str]) -> None:
        self.file, self.segment_where = file, list(segment_where)

    def at(self, path: Path, *, key: bool = False) -> Location:
        if len(path) >= 2 and path[0] == "segments" and isinstance(path[1], int) \
                and path[1] < len(self.segment_where):
            anchor = Location.parse(self.file, self.segment_where[path[1]])
            rest = dotted(path[2:])
            sub = ".".join(p for p in (anchor.path, rest) if p)
            return Location(self.file, anchor.line, sub)
        return Location(self.file, None, dotted(path))


def _scalar(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> Any:
    try:
        v = loader.construct_object(node, deep=True)
    except yaml.YAMLError:  # a bad tag or timestamp: the text as written
        return node.value
    if isinstance(v, str) and node.style is None and _EXP_FLOAT.match(v):
        return float(v)
    return v


def _to_data(loader, node, path: Path, locs: YamlLocations, depth: int = 0) -> Any:
    if depth > _MAX_DEPTH:
        raise RecursionError
    locs.value_line[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for k, v in node.value:
            key = _scalar(loader, k) if isinstance(k, yaml.ScalarNode) else None
            if not isinstance(key, str):
                shown = found(key) if isinstance(k, yaml.ScalarNode) else (
                    "a mapping" if isinstance(k, yaml.MappingNode)
                    else f"a list of {len(k.value)} item(s)")
                raise ConfigError(locs.file, Location(locs.file, k.start_mark.line + 1,
                                                      dotted(path) or "(top level)"),
                                  f"expected field names (strings), found {shown}")
            if key in out:
                raise ConfigError(locs.file, Location(locs.file, k.start_mark.line + 1,
                                                      dotted(path + (key,))),
                                  "duplicate field (given twice)")
            locs.key_line[path + (key,)] = k.start_mark.line + 1
            out[key] = _to_data(loader, v, path + (key,), locs, depth + 1)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_to_data(loader, c, path + (i,), locs, depth + 1) for i, c in enumerate(node.value)]
    return _scalar(loader, node)


def read_yaml_document(text: str, source: str) -> tuple[Any, YamlLocations]:
    """Plain data of YAML ``text`` and its line map.

    Raises
    ------
    ConfigError
        Invalid YAML (with its line), an empty document, a non-string or duplicate key.
    """
    loader = None
    try:
        loader = yaml.SafeLoader(text)
        root = loader.get_single_node()
        if root is None:
            raise ConfigError(source, "line 1", "expected a mission mapping, found an empty document")
        check_expansion(root, source)  # before any traversal: an alias bomb is refused at once
        locs = YamlLocations(source)
        return _to_data(loader, root, (), locs), locs
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}" if mark else ""
        problem = (exc.problem or exc.context or "syntax error").strip()
        raise ConfigError(source, where, f"invalid YAML: {problem}") from None
    except yaml.reader.ReaderError as exc:
        raise ConfigError(
            source,
            "",
            f"invalid YAML: unacceptable character #x{exc.character:04x} at offset {exc.position}",
        ) from None
    except yaml.YAMLError as exc:
        raise ConfigError(source, "", f"invalid YAML: {str(exc).splitlines()[0]}") from None
    except RecursionError:
        raise ConfigError(source, "", "invalid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()
