"""The command-line reference, written from the argument parser itself.

The documentation's CLI page is this module's :func:`reference_markdown`, put in at build
time (``docs/hooks.py``), so the page cannot drift from ``ocsuite --help``: every
subcommand with its usage, description, each argument (its option strings, value,
default and help) and the examples of its ``--help``.
"""

from __future__ import annotations

import argparse
import os

from ocsuite.benchmarks.cli import build_parser


def _cell(text: str) -> str:
    """Table-cell text: no line break, no unescaped ``|``."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def _summaries(parser: argparse.ArgumentParser) -> dict[str, str]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {choice.dest: choice.help or "" for choice in action._choices_actions}


def _argument(action: argparse.Action) -> str:
    """An argument's name as a user types it: ``--jobs N``, ``--suites``, ``base``."""
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    if action.nargs == 0:
        value = ""
    elif action.choices is not None:
        value = " {" + ",".join(str(c) for c in action.choices) + "}"
    else:
        value = f" {action.metavar or action.dest.upper()}"
    return ", ".join(f"`{option}{value}`" for option in action.option_strings)


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS) or action.default == []:
        return ""
    return f"`{action.default}`"


def _arguments_table(parser: argparse.ArgumentParser) -> list[str]:
    shown = [a for a in parser._actions if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))]
    lines = ["| argument | default | meaning |", "|---|---|---|"]
    for action in shown:
        repeatable = " (repeatable)" if isinstance(action, argparse._AppendAction) else ""
        required = " (required)" if action.required and action.option_strings else ""
        lines.append(f"| {_argument(action)} | {_default(action)} | {_cell((action.help or '') + repeatable + required)} |")
    return lines


def _examples(parser: argparse.ArgumentParser) -> list[str]:
    epilog = parser.epilog or ""
    if not epilog.startswith("examples:"):
        return []
    commands = [line.strip() for line in epilog.splitlines()[1:] if line.strip()]
    return ["Examples:", "", "```", *commands, "```", ""]


def reference_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The Markdown of the CLI reference: the top-level usage, then one section per
    subcommand (``## ocsuite run`` ...), in the parser's order."""
    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps usage lines at the terminal's width: the page's is fixed
    try:
        return _reference(parser or build_parser())
    finally:
        if saved is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = saved


def _reference(parser: argparse.ArgumentParser) -> str:
    out = ["```", parser.format_usage().strip(), "```", "", parser.description or "", ""]
    out += _arguments_table(parser) + [""]
    out += _examples(parser)
    summaries = _summaries(parser)
    for name, sub in _subcommands(parser).items():
        summary = summaries.get(name, "").rstrip(".")
        out += [f"## ocsuite {name}", "", summary[:1].upper() + summary[1:] + ".", ""]
        if sub.description:
            out += [" ".join(sub.description.split()), ""]
        out += ["```", sub.format_usage().strip(), "```", ""]
        out += _arguments_table(sub) + [""]
        out += _examples(sub)
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    print(reference_markdown(), end="")
