"""The rerun list of tests/conftest.py names real network tests, and nothing else gets a rerun.

A test renamed or moved without its entry would silently lose its rerun, and an entry left behind
would keep one for nothing; both are caught here, from the source (no test is collected or run).
"""

from __future__ import annotations

import ast
import importlib.util
import re
from pathlib import Path

import pytest

TESTS = Path(__file__).parent


def _conftest():
    spec = importlib.util.spec_from_file_location("_suite_conftest", TESTS / "conftest.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


CONF = _conftest()
ENTRIES = sorted((rel, name) for rel, names in CONF.LOAD_SENSITIVE.items() for name in names)


def _is_network_mark(node: ast.AST) -> bool:
    """``pytest.mark.network`` (also inside a list) anywhere in ``node``."""
    return any(isinstance(n, ast.Attribute) and n.attr == "network" and isinstance(n.value, ast.Attribute)
               and n.value.attr == "mark" for n in ast.walk(node))


def _network_functions(path: Path) -> dict[str, bool]:
    """Top-level test functions of ``path`` -> whether they carry the ``network`` marker."""
    tree = ast.parse(path.read_text(), str(path))
    module_marked = any(
        isinstance(st, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in st.targets)
        and _is_network_mark(st.value) for st in tree.body)
    return {st.name: module_marked or any(_is_network_mark(d) for d in st.decorator_list)
            for st in tree.body
            if isinstance(st, ast.FunctionDef | ast.AsyncFunctionDef) and st.name.startswith("test_")}


@pytest.mark.parametrize(("rel", "name"), ENTRIES, ids=[f"{r}::{n}" for r, n in ENTRIES])
def test_every_rerun_entry_names_an_existing_network_test_function(rel, name):
    # GIVEN an entry of LOAD_SENSITIVE THEN its file exists under tests/, defines that test
    # function, and the function is marked network (the only tests the rule looks at)
    path = TESTS / rel
    assert path.is_file(), f"{rel}: no such test file"
    funcs = _network_functions(path)
    assert name in funcs, f"{rel}: no test function {name}"
    assert funcs[name], f"{rel}::{name} is not marked network, so the entry gives it nothing"


def test_the_docstring_counts_are_the_list():
    # GIVEN the module docstring's counts THEN they are the list's: total and per directory
    doc = CONF.__doc__
    per_dir: dict[str, int] = {}
    for rel, names in CONF.LOAD_SENSITIVE.items():
        d = rel.split("/", 1)[0]
        per_dir[d] = per_dir.get(d, 0) + len(names)
    stated = {d: int(n) for d, n in re.findall(r"tests/(\w+) \((\d+)\)", doc)}
    assert stated == per_dir
    assert f"{sum(per_dir.values())} test functions" in doc


class _Item:
    """What the rule reads of a collected pytest item: path, name, markers."""

    def __init__(self, rel: str, name: str, marks: tuple[str, ...]):
        self.path, self.originalname, self.name = TESTS / rel, name, f"{name}[x]"
        self._marks = marks

    def get_closest_marker(self, mark: str):
        return object() if mark in self._marks else None


def test_only_listed_network_tests_get_a_rerun():
    rel, name = ENTRIES[0]
    # a listed network test (any of its parametrized cases) gets one
    assert CONF._rerun(_Item(rel, name, ("network",)))
    # the same name without the network marker does not
    assert not CONF._rerun(_Item(rel, name, ()))
    # an unlisted network test, in a listed file or elsewhere, does not (no blanket rule)
    assert not CONF._rerun(_Item(rel, "test_not_in_the_list", ("network",)))
    assert not CONF._rerun(_Item("plant/test_link.py", "test_bad_flag_or_file_is_one_line_and_exit_2",
                                 ("network",)))
    # a test with its own flaky marker keeps it and gets no second one
    assert not CONF._rerun(_Item(rel, name, ("network", "flaky")))
