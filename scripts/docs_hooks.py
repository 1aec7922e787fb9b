r"""MkDocs hooks of the docs site (``mkdocs.yml``: ``hooks``).

* The CLI reference, generated from the argparse definitions at build time: ``docs/cli.md``
  holds a ``<!-- cli-reference -->`` marker, replaced with every command of ``offboard-fxt``
  (sub-commands included) and of ``sitl-plant``: the usage line, the description and one row per
  option (flags, metavar, help with its default), as ``--help`` prints them. Nothing of it is
  written by hand, so it cannot drift from the code.
* Docstrings cite objects in reStructuredText roles (``:class:`~pkg.Name```), which the API
  reference would show as written; they become the code span alone (``~`` keeps the last name),
  and an rST literal-block ``::`` ends its sentence with ``:``.
* Table cells keep GitHub's ``\|`` inside code spans (GitHub needs it, the site's Markdown shows
  it as written); the site gets a plain ``|`` there, which its tables already leave alone.
"""

from __future__ import annotations

import argparse
import re

MARKER = "<!-- cli-reference -->"


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    meta = ""
    if action.nargs != 0:
        meta = " " + (action.metavar if isinstance(action.metavar, str) else
                      ("{" + ",".join(map(str, action.choices)) + "}" if action.choices else action.dest.upper()))
        if action.nargs == "?":
            meta = f" [{meta.strip()}]"
    return ", ".join(f"`{s}{meta}`" for s in action.option_strings)


def _help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    fmt = parser._get_formatter()
    text = fmt._expand_help(action) if action.help else ""
    return text.replace("``", "`").replace("|", "\\|").replace("\n", " ")


def _section(parser: argparse.ArgumentParser, title: str, level: int) -> list[str]:
    out = [f"{'#' * level} `{title}`", ""]
    usage = parser.format_usage().strip().removeprefix("usage: ")
    out += ["```text", usage, "```", ""]
    if parser.description:
        out += [parser.description.replace("``", "`"), ""]
    rows = []
    subs = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            subs = list(action.choices.items())
            continue
        if isinstance(action, argparse._HelpAction):
            continue
        rows.append(f"| {_flags(action)} | {_help(parser, action)} |")
    if rows:
        out += ["| argument | meaning |", "|---|---|", *rows, ""]
    for name, sub in subs:
        out += _section(sub, f"{title} {name}", min(level + 1, 4))
    return out


def cli_reference() -> str:
    """Markdown of every command of ``offboard-fxt`` and ``sitl-plant``."""
    from offboard_fxt.cli import build_parser
    from sitl_plant.cli import build_parser as plant_parser

    lines = _section(build_parser(), "offboard-fxt", 2) + _section(plant_parser(), "sitl-plant", 2)
    return "\n".join(lines) + "\n"


def unescape_table_code(markdown: str) -> str:
    """``\\|`` -> ``|`` inside the code spans of table rows."""
    def row(line: str) -> str:
        if not line.startswith("|") or "\\|" not in line:
            return line
        return re.sub(r"`[^`]*`", lambda m: m.group(0).replace("\\|", "|"), line)

    return "\n".join(row(line) for line in markdown.split("\n"))


_ROLE = re.compile(r":(?:mod|class|meth|func|attr|data|exc|obj|py:\w+):<code>(~?)([^<]+)</code>")


def strip_rst_roles(html: str) -> str:
    """``:class:<code>~a.B</code>`` -> ``<code>B</code>``; ``text::</p>`` -> ``text:</p>``."""
    html = _ROLE.sub(lambda m: f"<code>{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}</code>", html)
    return html.replace("::</p>", ":</p>")


def on_page_content(html: str, page, config, files) -> str:
    """Clean the docstrings' reStructuredText roles out of the rendered page."""
    return strip_rst_roles(html)


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Replace the marker of the CLI reference page with the generated reference; unescape the
    pipes of code spans in tables."""
    if MARKER in markdown:
        markdown = markdown.replace(MARKER, cli_reference())
    return unescape_table_code(markdown)
