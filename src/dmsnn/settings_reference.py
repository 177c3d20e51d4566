"""docs/settings.md: every declared setting (:data:`dmsnn.settings.SECTIONS`) as Markdown tables, written by
``dmsnn config --reference`` (a test keeps the page current)."""

from __future__ import annotations

from .model.layouts import LAYOUTS
from .model.layouts.base import AUTO_KEYS
from .params import params_of, toml_value
from .settings import DEFAULT_ROBOT, SECTIONS


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _auto_note(key: str) -> str:
    """What "auto" stands for with each layout, for a key of :data:`AUTO_KEYS` (else nothing)."""
    if key not in AUTO_KEYS:
        return ""
    return (
        ' ("auto": ' + ", ".join(f"{toml_value(cls.auto_values()[key])} {name}" for name, cls in LAYOUTS.items()) + ")"
    )


def reference() -> str:
    """Every setting as Markdown tables, one per config table: default, allowed values, unit, meaning ([paper]:
    the paper's value). docs/settings.md is this text (tested), written by ``dmsnn config --reference``."""
    lines = [
        "# Settings",
        "",
        "Every key a config file, a preset or `--set` may give, with its default, the values it allows, its unit and",
        "what it means; **[paper]** marks a default that is the paper's value (the others are choices the paper",
        "leaves open, docs/model.md). Each is declared once, by the class that uses it (`dmsnn.params`); this page",
        "is written from those declarations by `dmsnn config --reference` (a test keeps it current).",
        "`dmsnn config CONFIG [--set ...]` prints the values a run gets and where each came from.",
        "",
        'A default of `"auto"` is resolved where the value is used; for the keys whose value depends on the network',
        "layout, each layout resolves it to its own (given in brackets). A value a config or `--set` gives is used by",
        "every layout; a config file may give one of these keys for one layout only, in a table `[with_layout.NAME]`",
        "(`network.stdp.s = 0.003` there), beneath `--set` (docs/layouts.md).",
        "",
        "## [robot]",
        "",
        "Described whole by a config's `[robot]` table (its keys depend on `kind`: docs/robots.md); the default is",
        f"the paper's 2-DOF arm: `{toml_value(DEFAULT_ROBOT)}`.",
    ]
    for name, cls in SECTIONS.items():
        summary = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split()).replace("``", "`")
        lines += ["", f"## [{name}]", "", f"{summary} Declared by `{cls.__module__}.{cls.__qualname__}`.", ""]
        lines += ["| key | default | allowed | unit | meaning |", "|---|---|---|---|---|"]
        for key, p in params_of(cls).items():
            doc = _cell(p.doc + _auto_note(f"{name}.{key}")) + (" **[paper]**" if p.paper else "")
            default = _cell(toml_value(p.default))
            lines.append(f"| `{key}` | `{default}` | {_cell(p.check.allowed)} | {p.unit} | {doc} |")
    return "\n".join(lines) + "\n"
