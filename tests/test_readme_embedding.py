"""The embedding example of the docs (``docs/embedding.md``, once the README's section) runs as
printed and does what its text says."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "docs" / "embedding.md"


def _embedding_block() -> str:
    text = README.read_text()
    section = text.split("# Embedding", 1)[1].split("\n# ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert blocks, "docs/embedding.md has no python block"
    return blocks[0]


def test_readme_embedding_example_runs_verbatim_and_holds_the_reference_against_the_wind(capsys):
    """GIVEN the code block of the page "Embedding", unchanged
    WHEN it runs (10 s of a 2 kg point mass at 100 Hz, 0.5 m/s^2 wind east)
    THEN it imports only public names, reaches (1, 0, 1.5) m within 1 cm and the observer's
    estimate is the wind within 0.02 m/s^2 (the step's own thrust limits and warm-up, no private
    call)."""
    code = _embedding_block()
    assert len(code.strip().splitlines()) <= 13
    assert "._" not in code
    ns: dict = {}
    exec(compile(code, str(README) + ":Embedding", "exec"), ns)
    assert np.allclose(ns["p"], (1.0, 0.0, 1.5), atol=0.01)
    assert np.allclose(ns["out"].diagnostics.dhat, (0.5, 0.0, 0.0), atol=0.02)
    assert ns["out"].valid and 0.12 <= ns["out"].thrust_norm <= 1.0
    assert capsys.readouterr().out.strip()
