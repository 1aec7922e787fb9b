"""Bounded reading of the configuration files users give: size, encoding and YAML alias expansion
are limited before anything validates the content.

A YAML file of a few hundred bytes can name an alias of an alias of a list nine levels deep, and
so stand for hundreds of millions of values: PyYAML builds it as shared references at once, and
the first traversal (validation, an error message that prints the value) then expands it without
end. :func:`load` counts the values a document stands for on its node graph (each node once) and
refuses it before it is built into data; :func:`read_text` refuses a file larger than the limit
before reading it, or one that is not UTF-8 text.

Used by the mission, vehicle and airframe readers of ``offboard_fxt`` and by the plant's airframe
reader (a parsing guard, no physics).
"""

from __future__ import annotations

import os
from typing import Any

import yaml

from offboard_fxt.errors import ConfigError

MAX_CONFIG_BYTES = 4_000_000
"""Largest mission, plan, vehicle or airframe file read [bytes] (the shipped ones are under 10 kB;
a QGroundControl plan of 1000 items is about 0.4 MB)."""

MAX_VALUES = 200_000
"""Largest number of values (mappings, lists and scalars, aliases expanded) one YAML document may
stand for; a mission of 1000 waypoints is about 5000."""


def read_text(path: str, what: str = "", max_bytes: int = MAX_CONFIG_BYTES) -> str:
    """UTF-8 text of a file no larger than ``max_bytes``.

    Parameters
    ----------
    path : str
        File to read.
    what : str
        What the file is (``"vehicle"``), for messages.
    max_bytes : int
        Size limit [bytes].

    Raises
    ------
    ConfigError
        Unreadable, too large, or not UTF-8 text (a binary file), naming the file.
    """
    label = f"the {what} file" if what else "the file"
    try:
        with open(path, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            if size > max_bytes:
                raise ConfigError(path, "", f"expected at most {max_bytes / 1e6:g} MB, found a "
                                  f"file of {size / 1e6:.3g} MB (not a configuration file?)")
            raw = fh.read(max_bytes + 1)
    except IsADirectoryError:
        raise ConfigError(path, "", f"cannot read {label}: it is a directory") from None
    except OSError as exc:
        raise ConfigError(path, "", f"cannot read {label} ({exc.strerror})") from None
    if len(raw) > max_bytes:  # a pipe or a special file reports no size
        raise ConfigError(path, "", f"expected at most {max_bytes / 1e6:g} MB, found more")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "", f"expected UTF-8 text, found undecodable byte at offset "
                          f"{exc.start} (a binary file?)") from None


def expanded_size(root: yaml.Node, limit: int = MAX_VALUES) -> int:
    """Number of values ``root`` stands for with every alias expanded, counted on the node graph
    (each node visited once, so a bomb costs no more than its text); stops counting past
    ``limit``."""
    memo: dict[int, int] = {}
    active: set[int] = set()

    def size(node) -> int:
        key = id(node)
        if key in memo:
            return memo[key]
        if key in active:  # a recursive alias: infinite
            return limit + 1
        active.add(key)
        n = 1
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                n += size(k) + size(v)
                if n > limit:
                    break
        elif isinstance(node, yaml.SequenceNode):
            for c in node.value:
                n += size(c)
                if n > limit:
                    break
        active.discard(key)
        memo[key] = n
        return n

    return size(root)


def check_expansion(root: yaml.Node | None, source: str) -> None:
    """Refuse a composed document that stands for more than :data:`MAX_VALUES` values.

    Raises
    ------
    ConfigError
        Naming the file and the limit.
    """
    if root is not None and expanded_size(root) > MAX_VALUES:
        raise ConfigError(source, "", f"expected at most {MAX_VALUES} values, found more once its "
                          "YAML aliases (*name) are expanded; write the values out or use fewer aliases")


def load(text: str, source: str) -> Any:
    """Plain data of one YAML document (safe types only), bounded by :data:`MAX_VALUES`.

    Raises
    ------
    ConfigError
        Invalid YAML (with its line), more than one document, or too many values.
    """
    loader = None
    try:
        loader = yaml.SafeLoader(text)  # it reads the text at once: a bad character raises here
        root = loader.get_single_node()
        check_expansion(root, source)
        return None if root is None else loader.construct_document(root)
    except yaml.reader.ReaderError as exc:
        raise ConfigError(source, "", f"invalid YAML: unacceptable character #x{exc.character:04x} "
                          f"at offset {exc.position}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ConfigError(source, where, f"invalid YAML ({problem})") from None
    except RecursionError:
        raise ConfigError(source, "", "invalid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def read(path: str, what: str = "") -> Any:
    """Plain data of a YAML file: :func:`read_text` then :func:`load`."""
    return load(read_text(path, what), path)
