"""The rerun list of tests/conftest.py names real network tests (a renamed test must not silently
lose or keep its rerun)."""

import importlib
from pathlib import Path

import pytest

from tests.conftest import LOAD_SENSITIVE

TESTS = Path(__file__).parent.parent


@pytest.mark.parametrize("rel", sorted(LOAD_SENSITIVE))
def test_every_listed_rerun_is_an_existing_network_test(rel):
    """GIVEN a file of the rerun list WHEN its module is imported THEN each listed name is a test
    function there that carries the network marker (directly or through the module's pytestmark)."""
    mod = importlib.import_module("tests." + rel.removesuffix(".py").replace("/", "."))
    module_marks = getattr(mod, "pytestmark", [])
    module_marks = module_marks if isinstance(module_marks, list) else [module_marks]
    for name in LOAD_SENSITIVE[rel]:
        fn = getattr(mod, name, None)
        assert callable(fn), f"{rel}: no {name}"
        marks = [m.name for m in getattr(fn, "pytestmark", [])] + [m.name for m in module_marks]
        assert "network" in marks, f"{rel}::{name} is not a network test"
