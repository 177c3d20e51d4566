"""docs/cli.md written from the argument parser (:func:`cli_reference`), so that the page cannot drift from it."""

from __future__ import annotations

import argparse
import re

from .parser import build_parser

_MARKDOWN = re.compile(r"([\\`*_\[\]])")  # what Markdown would read as markup in a help text


_TAG = re.compile(r"<(?=[A-Za-z/!?])")  # a "<" that would open an HTML tag


def _md(text: str) -> str:
    return _TAG.sub("&lt;", _MARKDOWN.sub(r"\\\1", text))


def _option_line(parser: argparse.ArgumentParser, action: argparse.Action, exclusive: dict[int, list[str]]) -> str:
    """One Markdown bullet of docs/cli.md: the option as typed, its help, and its default, choices, repetition."""
    formatter = parser._get_formatter()
    if action.option_strings:
        metavar = "" if action.nargs == 0 else " " + formatter._format_args(action, action.dest.upper())
        name = ", ".join(f"{s}{metavar}" for s in action.option_strings)
    else:
        name = formatter._format_args(action, action.dest)
    notes = []
    if action.required and action.option_strings:
        notes.append("required")
    if action.choices is not None and not isinstance(action.choices, dict):
        notes.append("one of " + ", ".join(f"`{c}`" for c in action.choices))
    if isinstance(action, argparse._AppendAction) and "repeatable" not in (action.help or ""):
        notes.append("repeatable")
    if action.default not in (None, False, [], argparse.SUPPRESS) and "default" not in (action.help or ""):
        notes.append(f"default `{action.default}`")
    if exclusive.get(id(action)):
        notes.append("not with " + " or ".join(f"`{o}`" for o in exclusive[id(action)]))
    help_text = _md(formatter._expand_help(action)) if action.help else ""
    tail = f" ({'; '.join(notes)})" if notes else ""
    return f"- `{name}`" + (f": {help_text}" if help_text else "") + tail


def cli_reference() -> str:
    """docs/cli.md: every command of :func:`build_parser` with its usage and options, as Markdown.

    Written from the parser itself, so the page cannot drift from it: tests/test_docs_site.py compares the
    page with this text. Rewrite the page after changing an option:
    ``python -c "from dmsnn.cli.reference import cli_reference; print(cli_reference(), end='')" > docs/cli.md``."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {choice.dest: choice.help for choice in sub._choices_actions}
    lines = [
        "# Command line",
        "",
        "<!-- Written by dmsnn.cli.reference.cli_reference() from the argparse parser; do not edit by hand:",
        "     python -c \"from dmsnn.cli.reference import cli_reference; print(cli_reference(), end='')\" "
        "> docs/cli.md -->",
        "",
        f"`{parser.prog}`: {_md(parser.description or '')}. Every command exits with 2 and one line naming the field "
        "on bad input, 130 on Ctrl-C and 143 on SIGTERM (files already written stay whole).",
        "",
        "Options before the command:",
        "",
    ]
    lines += [_option_line(parser, a, {}) for a in parser._actions if a.option_strings and a.help != argparse.SUPPRESS]
    lines += ["", "Commands: " + ", ".join(f"[`{name}`](#{name})" for name in sub.choices) + "."]
    for name, p in sub.choices.items():
        usage = argparse.HelpFormatter(p.prog, width=10_000)
        usage.add_usage(p.usage, p._actions, p._mutually_exclusive_groups, prefix="")
        exclusive = {
            id(a): [b.option_strings[0] for b in g._group_actions if b is not a]
            for g in p._mutually_exclusive_groups
            for a in g._group_actions
        }
        positionals = [a for a in p._actions if not a.option_strings]
        options = [a for a in p._actions if a.option_strings and not isinstance(a, argparse._HelpAction)]
        lines += ["", f"## {name}", "", f"{_md(helps[name])}.", "", "```text", usage.format_help().strip(), "```"]
        if positionals:
            lines += ["", "Arguments:", ""] + [_option_line(p, a, exclusive) for a in positionals]
        if options:
            lines += ["", "Options:", ""] + [_option_line(p, a, exclusive) for a in options]
    return "\n".join(lines) + "\n"
