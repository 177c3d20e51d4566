"""The docs site: docs/cli.md is the argparse parser rendered (dmsnn.cli.reference.cli_reference), every page is in
mkdocs.yml's nav and every nav entry is a page, and the getting-started page's arm loads as it is written."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from paths import ROOT

import dmsnn
from dmsnn.cli.parser import build_parser
from dmsnn.cli.reference import cli_reference
from dmsnn.config import load_config

DOCS = ROOT / "docs"


def _commands() -> list[str]:
    parser = build_parser()
    return list(next(a for a in parser._actions if hasattr(a, "choices") and a.choices).choices)


def test_docs_cli_md_is_the_parser_rendered() -> None:
    """Rewrite the page after changing an option:
    python -c "from dmsnn.cli.reference import cli_reference; print(cli_reference(), end='')" > docs/cli.md"""
    assert (DOCS / "cli.md").read_text() == cli_reference()


def test_the_cli_reference_names_every_command_and_option() -> None:
    page = cli_reference()
    parser = build_parser()
    sub = next(a for a in parser._actions if hasattr(a, "choices") and a.choices)
    for name, p in sub.choices.items():
        assert f"\n## {name}\n" in page
        for action in p._actions:
            for option in action.option_strings:
                if option not in ("-h", "--help"):
                    assert f"`{option}" in page or f", {option}" in page, f"{name} {option}"


def test_the_readme_has_a_line_for_every_command() -> None:
    readme = (ROOT / "README.md").read_text()
    for name in _commands():
        assert re.search(rf"^- `dmsnn {name}\b", readme, re.M), name


def test_every_docs_page_is_in_the_nav_and_every_nav_entry_is_a_page() -> None:
    nav = re.findall(r"^\s*- [^:\n]+:\s*(\S+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.M)
    pages = sorted(p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md"))
    assert sorted(nav) == pages


def test_the_getting_started_arm_loads(tmp_path: Path) -> None:
    """The page's TOML, beside a copy of the shipped ur5e.xml as the page makes it, is a valid 4-joint mjcf arm."""
    page = (DOCS / "getting-started.md").read_text()
    toml = re.search(r"```toml\n(.*?)```", page, re.S)[1]
    (tmp_path / "my_arm").mkdir()
    shutil.copy(Path(dmsnn.__file__).parent / "robots" / "assets" / "ur5e.xml", tmp_path / "my_arm" / "arm.xml")
    (tmp_path / "my_arm" / "arm.toml").write_text(toml)
    cfg = load_config(tmp_path / "my_arm" / "arm.toml")
    assert cfg["robot"]["kind"] == "mjcf" and cfg["network"]["layout"] == "conjunctive"
    assert len(cfg["robot"]["joints"]) == 4


def test_every_figure_a_page_shows_is_redrawn_by_the_figures_script() -> None:
    """scripts/redraw_figures.py's FIGURES names the command behind each figure in docs/figures: a page that shows a
    figure it does not list (or a listed one that is missing) fails here."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("redraw_figures", ROOT / "scripts" / "redraw_figures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    pages = [ROOT / "README.md", *DOCS.glob("*.md")]
    shown = {m for p in pages for m in re.findall(r"figures/([\w.-]+\.(?:png|gif))", p.read_text())}
    assert shown and shown <= set(module.FIGURES), sorted(shown - set(module.FIGURES))
    assert {f.name for f in (DOCS / "figures").iterdir()} == set(module.FIGURES)
    assert {source for source, _ in module.FIGURES.values()} == set(module.SOURCES)
