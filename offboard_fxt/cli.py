"""Command line: ``offboard-fxt <command> ...``.

Each command family registers itself from its own module (``register(subparsers)``), so the
dispatcher stays small. User errors are printed as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from offboard_fxt.errors import UserError

# module -> commands it registers; modules are imported only when present, so a command family
# can be developed without touching this file. A command line naming one of these commands
# imports only its module (``fly`` starts, and refuses a busy port, without the simulation's and
# the mission validator's imports); help and unknown commands import them all.
_COMMAND_MODULES = {
    "offboard_fxt.sim.cli": ("sim", "compare"),
    "offboard_fxt.mission.cli": ("mission",),
    "offboard_fxt.runtime.cli": ("fly", "demo", "plot"),
    "offboard_fxt.sim.campaign_cli": ("campaign",),
    "offboard_fxt.identify.cli": ("identify",),
    "offboard_fxt.study.cli": ("study",),
}


DESCRIPTION = ("Offboard flight controller for PX4 and ArduPilot quadrotors (fixed-time sliding mode "
               "with a disturbance observer), with a bundled SITL-like plant, the paper's study and "
               "mission tools. 'offboard-fxt COMMAND --help' describes each command.")


class _HelpFormatter(argparse.HelpFormatter):
    """Shows each option's accepted range and default (unless its help already states one) and
    drops the ``double backquotes`` of docstrings, which are markup for the documentation, not
    for a terminal."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (action.default is not None and action.default is not False
                and action.default != argparse.SUPPRESS and "default" not in text
                and action.option_strings and action.nargs != 0):
            text += " (default: %(default)s)"
        rng = getattr(action.type, "range_text", None)
        if callable(rng):  # every number option states exactly what it accepts
            text += f" (accepts {rng()})"
        return text

    def _format_text(self, text):
        return super()._format_text(text.replace("``", ""))

    def _format_action(self, action):
        return super()._format_action(action).replace("``", "")


LOG_LEVELS = ("debug", "info", "warning", "error")
"""Choices of ``--log-level`` (stdlib ``logging`` levels of the ``offboard_fxt.*`` loggers)."""


class _StderrHandler(logging.StreamHandler):
    """Writes to the *current* ``sys.stderr`` at each record, so lines land above a rich live
    status line (which redirects stderr while it is shown) instead of through it."""

    def emit(self, record: logging.LogRecord) -> None:
        self.stream = sys.stderr
        super().emit(record)


def setup_logging(level: str) -> logging.Handler:
    """Send the ``offboard_fxt.*`` loggers' records at ``level`` and above to stderr, one line
    each (``offboard-fxt: INFO: link.pymavlink_link: ...``); returns the handler installed."""
    logger = logging.getLogger("offboard_fxt")
    for h in list(logger.handlers):
        if isinstance(h, _StderrHandler):
            logger.removeHandler(h)
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("offboard-fxt: %(levelname)s: %(shortname)s: %(message)s"))
    handler.addFilter(_short_name)
    logger.addHandler(handler)
    logger.setLevel(getattr(logging, level.upper()))
    return handler


def _short_name(record: logging.LogRecord) -> bool:
    record.shortname = record.name.removeprefix("offboard_fxt.")
    return True


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # one line, exit 2 (argparse's own convention)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _command_of(argv: list[str]) -> str | None:
    """The command a command line names (the first word that is neither an option nor the value
    of ``--log-level``), None if none."""
    skip = False
    for a in argv:
        if skip:
            skip = False
        elif a == "--log-level":
            skip = True
        elif not a.startswith("-"):
            return a
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """Return the top-level parser with every available command registered (with ``command``:
    only the module registering it, when it is a known command)."""
    modules = [m for m, names in _COMMAND_MODULES.items() if command in names] or list(_COMMAND_MODULES)
    parser = _Parser(prog="offboard-fxt", description=DESCRIPTION)
    from offboard_fxt import __version__

    parser.add_argument("--version", action="version", version=f"offboard-fxt {__version__}")
    parser.add_argument("--log-level", choices=LOG_LEVELS, default="warning",
                        help="diagnostics of the link and mission modules on stderr at this level "
                             "and above (give it before COMMAND)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in modules:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``offboard-fxt``; returns the process exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command_of(argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    setup_logging(args.log_level)
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"offboard-fxt: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("offboard-fxt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
