"""The embedding example of the docs (``docs/embedding.md``, once the README's section) runs as
printed and does what its text says."""

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "docs" / "embedding.md"


def _embedding_block() -> str:
    text = README.read_text()
    section = text.split("# Embedding", 1)[1].split("\n# ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert blocks, "docs/embedding.md has no python block"
    return blocks[0]


def test_readme_embedding_example_builds_the_recommended_set_up_from_public_names_in_two_lines():
    code = _embedding_block()
    assert "._" not in code
    setup = code[code.index("step = ControlStep.for_vehicle"):code.index("params, dt")]
    assert len(setup.strip().splitlines()) <= 2
    assert "gains" not in setup and "loop" not in setup  # derived from the vehicle's data


def test_readme_embedding_example_flies_rotorpys_sih_quad_verbatim_within_a_millimetre(capsys):
    """GIVEN the code block of the page "Embedding", unchanged
    WHEN it runs (15 s of rotorpy's PX4 SIH 1 kg quad on cmd_ctatt at 100 Hz along the paper's
    spiral, 3.6 m/s wind) THEN it tracks the spiral to under a millimetre at the end (measured
    0.43 mm), sends newtons within the vehicle's 20 N, and the observer's estimate is the wind's
    drag (about 0.13 N per 1 kg east, 0.07 north)."""
    pytest.importorskip("rotorpy", reason='rotorpy is not installed (pip install "offboard-fxt[rotorpy]")')
    ns: dict = {}
    exec(compile(_embedding_block(), str(README) + ":Embedding", "exec"), ns)
    err = np.linalg.norm(ns["s"]["x"] - ns["ref"](15.0).pos_enu_m)
    assert err < 1e-3
    out = ns["out"]
    assert out.valid and 0.0 < out.thrust_n <= 20.0
    assert np.allclose(out.diagnostics.dhat[:2], (0.13, 0.07), atol=0.04)
    assert "mm" in capsys.readouterr().out
