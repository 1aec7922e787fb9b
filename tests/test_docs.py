"""The README is a front page and the docs hold the rest: headings, links, the site build.

The link check is offline: every relative link of the README and of ``docs/`` must name a file
that exists and, with an anchor, a heading of that page (anchors as the site generates them).
The strict site build (``mkdocs build --strict``) fails on a broken link or a missing API
reference too; here it is built once and its pages are checked for what a reader looks up.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"

OLD_README_HEADINGS = [
    "offboard-fxt", "Quick start", "Commands", "Checking a mission", "Flying a vehicle",
    "Flying your own vehicle", "Identifying a vehicle", "Results (measured on a 2-core machine)",
    "The paper's study", "Monte Carlo, case 2, 100 seeds", "Flying over MAVLink",
    "Robustness across airframes", "Reliability", "Embedding", "Method", "Pieces and where they live",
    "Two timing modes", "Reproduction (measured, continuous mode, RK4 1 ms, 20 s)",
    "Continuous vs discrete timing (measured)", "Deviations from `control-law.md`, and why", "Speed",
    "Dependencies, and why each is here", "Project layout",
]
"""Every heading of the README before its content moved into the docs."""

_SNIPPET = re.compile(r'^--8<-- "([^"]+)"\s*$', re.M)
_LINK = re.compile(r"(?<!!)\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")


def _expand(path: Path) -> str:
    """A page's Markdown with its ``--8<--`` snippets inlined (as the site renders it)."""
    text = path.read_text()

    def include(m):
        name, _, section = m.group(1).partition(":")
        body = (ROOT / name).read_text()
        if section:
            body = body.split(f"[start:{section}]", 1)[1].split("\n", 1)[1].split(f"[end:{section}]", 1)[0]
        return body

    return _SNIPPET.sub(include, text)


def _prose(text: str) -> str:
    """The text outside fenced code blocks and inline code."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    return re.sub(r"`[^`\n]*`", "", text)


def _headings(text: str) -> list[str]:
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    return [m.group(1).strip() for m in re.finditer(r"^#{1,6} (.+)$", text, re.M)]


def _slug(heading: str) -> str:
    """The anchor of a heading (Python-Markdown's ``toc`` slugify, which the site uses)."""
    value = heading.replace("`", "")
    value = unicodedata.normalize("NFKD", value).encode("ascii", "ignore").decode()
    value = re.sub(r"[^\w\s-]", "", value).strip().lower()
    return re.sub(r"[-\s]+", "-", value)


def _anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for h in _headings(_expand(path)):
        s = _slug(h)
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}_{n}")
    return out


def _pages() -> list[Path]:
    return sorted(DOCS.rglob("*.md"))


def _links(path: Path) -> list[str]:
    return [a or b for a, b in _LINK.findall(_prose(_expand(path)))]


def test_readme_is_a_front_page_with_the_figure_and_the_two_commands():
    text = README.read_text()
    # at most 200 lines; the set-up and test commands as a new user types them
    assert len(text.splitlines()) <= 200
    assert "pip install . && offboard-fxt demo" in text
    assert 'pip install ".[test]" && python -m pytest -q' in text
    # one figure of a real flight, committed beside the docs
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert figures == ["docs/figures/demo-flight.png"]
    assert (ROOT / figures[0]).stat().st_size > 50_000
    # the five-row table of what it does
    table = text.split("## What it does", 1)[1].split("\n## ", 1)[0]
    assert len([line for line in table.splitlines() if line.startswith("| **")]) == 5


@pytest.mark.parametrize("heading", OLD_README_HEADINGS)
def test_every_section_that_left_the_readme_has_a_home_in_the_docs(heading):
    # GIVEN a heading of the README before the move THEN a page of docs/ has it as a heading
    homes = [p.relative_to(ROOT).as_posix() for p in _pages() if heading in _headings(_expand(p))]
    assert homes, f"no page of docs/ has the heading {heading!r}"


def test_every_relative_link_of_the_readme_and_the_docs_resolves_with_its_anchor():
    broken = []
    for page in [README, *_pages()]:
        for target in _links(page):
            if re.match(r"^[a-z]+:", target):
                continue  # http(s), mailto: not checked offline
            file, _, anchor = target.partition("#")
            dest = (page.parent / file).resolve() if file else page
            if not dest.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                broken.append(f"{page.relative_to(ROOT)}: {target} (no heading #{anchor})")
    assert not broken, "\n".join(broken)


def test_the_link_check_finds_a_broken_file_and_a_broken_anchor(tmp_path, monkeypatch):
    # GIVEN a page with a good link, a missing file and a missing anchor THEN the last two are found
    page = tmp_path / "p.md"
    (tmp_path / "q.md").write_text("# Q\n\n## A heading, with `code`\n")
    page.write_text("[ok](q.md#a-heading-with-code) [gone](nope.md) [bad](q.md#b) `[not](a-link.md)`\n")
    links = _links(page)
    assert links == ["q.md#a-heading-with-code", "nope.md", "q.md#b"]
    assert "a-heading-with-code" in _anchors(tmp_path / "q.md") and "b" not in _anchors(tmp_path / "q.md")


def test_every_page_of_the_docs_is_in_the_site_navigation():
    import yaml

    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]

    def walk(items):
        for item in items:
            for v in item.values():
                yield from (walk(v) if isinstance(v, list) else [v])

    assert set(walk(nav)) == {p.relative_to(DOCS).as_posix() for p in _pages()}


def test_the_cli_reference_is_generated_for_every_command():
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from docs_hooks import MARKER, cli_reference, on_page_markdown, strip_rst_roles
    finally:
        sys.path.pop(0)
    from offboard_fxt.cli import build_parser

    text = cli_reference()
    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for name in sub.choices:
        assert f"`offboard-fxt {name}`" in text
    for flag in ("`--foxglove [PORT]`", "`--mission MISSION`", "`offboard-fxt mission check`", "`sitl-plant`"):
        assert flag in text, flag
    assert MARKER in (DOCS / "cli.md").read_text()
    assert on_page_markdown(f"x\n{MARKER}\n", None, None, None).count("`offboard-fxt fly`") == 1
    # a docstring's rST role shows as the code span alone
    assert strip_rst_roles(":class:<code>~a.b.C</code> and :mod:<code>a.b</code>::</p>") == (
        "<code>C</code> and <code>a.b</code>:</p>")
    # GitHub's escaped pipe in a table's code span is a plain one on the site, elsewhere untouched
    assert on_page_markdown("| `a\\|b` | c\\|d |\n`e\\|f`", None, None, None) == "| `a|b` | c\\|d |\n`e\\|f`"


def test_the_shipped_foxglove_layout_is_the_one_built_from_the_channel_table():
    pytest.importorskip("foxglove")
    import json

    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        from foxglove_layout import OUT, layout_json
    finally:
        sys.path.pop(0)
    from offboard_fxt.runtime.channels import channel_table

    assert OUT.read_text() == layout_json()
    # every topic the layout shows is one a flight publishes
    text = json.dumps(json.loads(OUT.read_text()))
    shown = set(re.findall(r'"(/[a-z_]+/[a-z_]+)', text))
    assert shown and shown <= {t for t, _, _ in channel_table()}


@pytest.mark.timeout(300)
def test_the_docs_site_builds_strict_with_the_api_and_cli_reference(tmp_path):
    if shutil.which("mkdocs") is None and not (Path(sys.executable).parent / "mkdocs").exists():
        pytest.skip("mkdocs is not installed (pip install '.[docs]')")
    mkdocs = shutil.which("mkdocs") or str(Path(sys.executable).parent / "mkdocs")
    site = tmp_path / "site"
    r = subprocess.run([mkdocs, "build", "--strict", "--site-dir", str(site)], cwd=ROOT, capture_output=True,
                       text=True, timeout=280, env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, r.stderr[-3000:]
    api = (site / "api" / "index.html").read_text()
    for ident in ("offboard_fxt.control.step.ControlStep", "offboard_fxt.mission.model.Mission",
                  "offboard_fxt.mission.model.VehicleConfig", "offboard_fxt.cli.main"):
        assert f'id="{ident}"' in api, ident
    cli = (site / "cli" / "index.html").read_text()
    assert "offboard-fxt demo" in cli and "--foxglove" in cli and "--scheduler" in cli
    assert (site / "figures" / "demo-flight.png").exists()
    assert (site / "foxglove" / "offboard-fxt.json").exists()
