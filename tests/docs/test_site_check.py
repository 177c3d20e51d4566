""".ci/check_site.py, the check of the built docs site that CI runs after ``mkdocs build --strict``: a small site
written here, whole and then broken one way at a time (CI builds the real one; the dev venv has no mkdocs)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from paths import ROOT

SCRIPT = ROOT / ".ci" / "check_site.py"
TEXT = "The page says something a reader came for, at some length, as every page of the site does. " * 2


def _load():
    spec = importlib.util.spec_from_file_location("check_site", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


check = _load()


def page(title: str, body: str) -> str:
    head = f"<head><title>{title}</title></head>"
    return f"<html>{head}<body><article><h1 id='top'>{title}</h1>{body}</article></body></html>"


@pytest.fixture
def site(tmp_path: Path) -> Path:
    """A whole site: an index with a figure, a link to a page's anchor, and that page (linking back, relative and
    from the site's root, as the 404 page does)."""
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "a.png").write_bytes(b"\x89PNG")
    (tmp_path / "viewer").mkdir()
    index = f"<p>{TEXT}</p><img src='figures/a.png'><a href='viewer/#what-is-logged'>viewer</a><a href='#top'>up</a>"
    (tmp_path / "index.html").write_text(page("dmsnn", index))
    viewer = f"<h2 id='what-is-logged'>What is logged</h2><p>{TEXT}</p><a href='../'>home</a><a href='/'>root</a><a href='https://rerun.io'>x</a>"
    (tmp_path / "viewer" / "index.html").write_text(page("Viewer", viewer))
    return tmp_path


def test_a_whole_site_passes(site: Path, capsys) -> None:
    problems, counts = check.check_site(site)
    assert problems == [] and counts == {"pages": 2, "links": 3, "images": 1}  # the external link is not counted
    assert check.main([str(site)]) == 0
    assert "checked 2 pages, 3 internal links and 1 images" in capsys.readouterr().out


@pytest.mark.parametrize(
    "damage, problem",
    [
        (lambda s: (s / "figures" / "a.png").unlink(), "index.html: image figures/a.png is not in the site"),
        (lambda s: (s / "viewer" / "index.html").unlink(), "index.html: link viewer/#what-is-logged reaches no file"),
        (
            lambda s: (s / "viewer" / "index.html").write_text(page("Viewer", f"<p>{TEXT}</p>")),
            "index.html: link viewer/#what-is-logged: no anchor 'what-is-logged' on viewer/index.html",
        ),
        (lambda s: (s / "viewer" / "index.html").write_text(page("Viewer", "")), "viewer/index.html: renders 6"),
        (lambda s: (s / "viewer" / "index.html").write_text(page("", TEXT)), "viewer/index.html: no <title>"),
        (
            lambda s: (s / "viewer" / "index.html").write_text(f"<title>V</title><article><p>{TEXT}</p></article>"),
            "viewer/index.html: its article has no <h1> heading",
        ),
    ],
)
def test_each_kind_of_damage_is_named(site: Path, capsys, damage, problem: str) -> None:
    damage(site)
    problems, _ = check.check_site(site)
    assert any(p.startswith(problem) for p in problems), problems
    assert check.main([str(site)]) == 1
    assert f"site: {problem}" in capsys.readouterr().out


def test_an_unbuilt_site_is_a_problem(tmp_path: Path) -> None:
    problems, _ = check.check_site(tmp_path)
    assert problems == [f"{tmp_path.resolve()}: no HTML pages (was the site built?)"]
