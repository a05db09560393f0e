"""The command-line reference, generated from the argparse parsers of :func:`bldcsim.cli._parser`.

Each subcommand gets its usage, its description and a table of its arguments, as ``bldcsim
COMMAND --help`` gives them. The page is built by the documentation's hook (``docs/hooks.py``).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator
from contextlib import contextmanager

from bldcsim.cli import _parser

TITLE = "Command-line reference"
WIDTH = "96"
"""Columns the usage lines are wrapped at, whatever the terminal that builds the docs."""


@contextmanager
def _columns(width: str) -> Iterator[None]:
    """argparse wraps its help at ``$COLUMNS``: fix it while the page is made."""
    before = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = width
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = before


def subcommands(parser: argparse.ArgumentParser) -> dict[str, tuple[str, argparse.ArgumentParser]]:
    """The subcommands of a parser, each with its one-line help.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``bldcsim`` parser.

    Returns
    -------
    dict
        ``{name: (help, subparser)}`` in the order ``--help`` lists them.
    """
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {choice.dest: choice.help or "" for choice in action._choices_actions}
            return {name: (helps.get(name, ""), sub) for name, sub in action.choices.items()}
    return {}


def _cell(text: str) -> str:
    """Text made safe for a Markdown table cell."""
    return (" ".join(text.split()).replace("|", "\\|").replace("<", "&lt;")
            .replace(">", "&gt;").replace("[", "\\[").replace("]", "\\]"))


def _argument(action: argparse.Action) -> str:
    """How an argument is written: ``--out DIR``, ``scenario``, ``--quiet``."""
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    value = ""
    if action.nargs != 0:
        metavar = action.metavar or (
            "{" + ",".join(map(str, action.choices)) + "}" if action.choices
            else action.dest.upper())
        value = f" {metavar}"
    return ", ".join(f"`{option}{value}`" for option in action.option_strings)


def _default(action: argparse.Action) -> str:
    """An argument's default as the table shows it (blank where there is none to speak of)."""
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS, []):
        return ""
    return f"`{action.default}`"


def arguments_table(parser: argparse.ArgumentParser) -> list[str]:
    """A subcommand's arguments as Markdown table lines (``--help`` itself left out).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        One subcommand's parser.

    Returns
    -------
    list of str
        The table's lines.
    """
    formatter = parser._get_formatter()
    lines = ["| argument | default | what it does |", "|---|---|---|"]
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        repeat = " (repeatable)" if isinstance(action, argparse._AppendAction) else ""
        text = formatter._expand_help(action) if action.help else ""
        lines.append(f"| {_argument(action)} | {_default(action)} | {_cell(text)}{repeat} |")
    return lines


def render(parser: argparse.ArgumentParser | None = None) -> str:
    """The command-line reference as a Markdown page.

    Parameters
    ----------
    parser : argparse.ArgumentParser, optional
        The parser to document; :func:`bldcsim.cli._parser`'s by default.

    Returns
    -------
    str
        The page's Markdown.
    """
    with _columns(WIDTH):
        parser = _parser() if parser is None else parser
        lines = [f"# {TITLE}", "",
                 "Generated from the command's own parsers when the documentation is built: "
                 "what `bldcsim COMMAND --help` prints, arranged as tables.", "",
                 "```text", parser.format_usage().strip(), "```", "",
                 _cell(parser.description or ""), "", _cell(parser.epilog or ""), ""]
        for name, (summary, sub) in subcommands(parser).items():
            heading = _cell(summary[:1].upper() + summary[1:]) + "."
            lines += [f"## `bldcsim {name}` {{ #{name} }}", "", heading, "",
                      "```text", sub.format_usage().strip(), "```", ""]
            if sub.description:
                lines += [" ".join(sub.description.split()), ""]
            lines += arguments_table(sub) + [""]
    return "\n".join(lines)
