"""The plant is the controller's test oracle: it imports none of offboard_fxt's math.

An AST scan of every module of sitl_plant lists its imports of offboard_fxt; only the shared
vocabulary below is allowed (errors, argparse value types, the signing-key file format, bounded YAML reading), plus
the one optional entry point where the plant's command line takes the controller's attitude law
for ``--attitude-loop fxt``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import sitl_plant

# module of offboard_fxt -> why the plant may use it
VOCABULARY = {
    "offboard_fxt.errors": "UserError / ConfigError: one-line errors, no math",
    "offboard_fxt.cliargs": "argparse value types of both command lines (finite, port, ...)",
    "offboard_fxt.signing": "the signing-key file format both ends of the link must read alike",
    "offboard_fxt.safeyaml": "bounded reading of YAML files (size, UTF-8, alias expansion), no math",
    "offboard_fxt.ports": "exclusive binds and who holds a port (operating-system plumbing, no math)",
}
# (plant module, function) -> offboard_fxt modules it may import inside that function only
ENTRY_POINTS = {
    ("sitl_plant.cli", "fxt_attitude_law"): {
        "offboard_fxt.control.attitude", "offboard_fxt.control.config", "offboard_fxt.control.functions",
    },
}


def _imports(tree: ast.AST):
    """(enclosing function or None, imported module) for every import in ``tree``."""
    out = []

    def visit(node, func):
        for child in ast.iter_child_nodes(node):
            f = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) and func is None else func
            if isinstance(child, ast.Import):
                out.extend((func, a.name) for a in child.names)
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                out.append((func, child.module))
                # "from offboard_fxt import frames" names the submodule
                out.extend((func, f"{child.module}.{a.name}") for a in child.names
                           if child.module == "offboard_fxt")
            visit(child, f)

    visit(tree, None)
    return out


def _plant_offboard_imports():
    root = Path(sitl_plant.__file__).parent
    found = []
    for path in sorted(root.rglob("*.py")):
        mod = "sitl_plant." + ".".join(path.relative_to(root).with_suffix("").parts)
        for func, name in _imports(ast.parse(path.read_text(), str(path))):
            if name == "offboard_fxt" or name.startswith("offboard_fxt."):
                found.append((mod, func, name))
    return found


def test_plant_imports_only_the_shared_vocabulary_of_offboard_fxt():
    # GIVEN every import in sitl_plant THEN each offboard_fxt one is vocabulary, or the attitude
    # law's entry point inside its one function
    bad = [(m, f, n) for m, f, n in _plant_offboard_imports()
           if n not in VOCABULARY and n not in ENTRY_POINTS.get((m, f), ())]
    assert bad == []


def test_scan_sees_imports_at_any_depth():
    # GIVEN a module with a bare, a nested and a from-package import THEN the scan finds all three
    tree = ast.parse("import offboard_fxt.frames\ndef f():\n    if 1:\n        from offboard_fxt.control"
                     ".attitude import x\nfrom offboard_fxt import frames\n")
    names = {(f, n) for f, n in _imports(tree)}
    assert (None, "offboard_fxt.frames") in names
    assert ("f", "offboard_fxt.control.attitude") in names
    assert sum(n == "offboard_fxt.frames" for _, n in names) == 1
    assert (None, "offboard_fxt") in names
    # and the real scan finds the entry point's imports where they are
    assert any(m == "sitl_plant.cli" and f == "fxt_attitude_law" for m, f, _ in _plant_offboard_imports())
