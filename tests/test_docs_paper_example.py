"""The example of docs/paper.md, "Changing the study", runs as printed and prints what the page
says it prints."""

import re
from pathlib import Path

PAGE = Path(__file__).resolve().parents[1] / "docs" / "paper.md"


def _section() -> str:
    return PAGE.read_text().split("### Changing the study", 1)[1].split("\n### ", 1)[0]


def test_the_study_example_prints_the_figures_the_page_shows(capsys):
    """GIVEN the page's python block, unchanged (public names only) WHEN run THEN it prints the
    page's output block line for line: the paper's FxT run (1.108 s, bound 6.16 s), the one with
    other gains and observer, the run from another start under a step force the observer
    estimates (0.800 m/s^2), and the section-16 table."""
    section = _section()
    code = re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]
    shown = re.findall(r"```\n(.*?)```", section.split("It prints", 1)[1], flags=re.S)[0]
    assert "._" not in code
    exec(compile(code, str(PAGE), "exec"), {"__name__": "__docs__"})  # noqa: S102 - the page's code
    assert capsys.readouterr().out.splitlines() == shown.strip().splitlines()
