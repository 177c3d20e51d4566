"""Check the built docs site (``mkdocs build --site-dir SITE``) page by page, as a reader would meet it.

``mkdocs build --strict`` checks the Markdown: links to missing pages or anchors, pages left out of the nav. This
reads the HTML it wrote, with the standard library only (it runs in the docs venv, which has no dmsnn): every page
has a title and a heading, renders some text (not an empty article: a page whose Markdown or docstrings produced
nothing), every image it shows is a file of the site, and every link inside the site reaches a page or file, and the
anchor it names is on that page. Links to other sites are not fetched (CI and the tests run offline).

Usage: ``python .ci/check_site.py SITE``; prints what it checked and each problem, exits 1 on a problem.
"""

from __future__ import annotations

import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

MIN_TEXT_CHARS = 80  # an article with less text than this (beside its heading) has rendered empty


class Page(HTMLParser):
    """What one HTML page holds: title, ids, links, images, and the text and headings of its article."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.title = ""
        self.ids: set[str] = set()
        self.links: list[str] = []
        self.images: list[str] = []
        self.headings = 0
        self.article_text: list[str] = []
        self._in_title = False
        self._article_depth = 0  # > 0 inside <article>

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and "name" in a:
            self.ids.add(a["name"])
        if tag == "title":
            self._in_title = True
        elif tag == "a" and a.get("href"):
            self.links.append(a["href"])
        elif tag == "img" and a.get("src"):
            self.images.append(a["src"])
        elif tag == "article":
            self._article_depth += 1
        elif tag == "h1" and self._article_depth:
            self.headings += 1

    def handle_endtag(self, tag: str) -> None:
        if tag == "title":
            self._in_title = False
        elif tag == "article" and self._article_depth:
            self._article_depth -= 1

    def handle_data(self, data: str) -> None:
        if self._in_title:
            self.title += data
        if self._article_depth:
            self.article_text.append(data)


def _internal(target: str) -> bool:
    """Whether a link or image source points inside the site (no scheme, no host, not a page-local '#')."""
    parts = urlsplit(target)
    return not parts.scheme and not parts.netloc and bool(parts.path)


def _resolve(site: Path, page: Path, target: str) -> tuple[Path, str]:
    """The file a site-internal ``target`` of ``page`` names (a directory: its index.html), and its anchor; an
    absolute path is from the site's root (as the 404 page, served at any depth, links)."""
    parts = urlsplit(target)
    base = site if parts.path.startswith("/") else page.parent
    path = (base / unquote(parts.path).lstrip("/")).resolve()
    if path.is_dir() or parts.path.endswith("/"):
        path = path / "index.html"
    return path, unquote(parts.fragment)


def check_site(site: Path) -> tuple[list[str], dict[str, int]]:
    """The problems of the site under ``site`` (empty: none) and the counts of what was checked."""
    site = site.resolve()
    pages = sorted(site.rglob("*.html"))
    parsed: dict[Path, Page] = {}
    for path in pages:
        parser = Page()
        parser.feed(path.read_text(encoding="utf-8"))
        parsed[path] = parser
    problems: list[str] = []
    counts = {"pages": len(pages), "links": 0, "images": 0}
    if not pages:
        return [f"{site}: no HTML pages (was the site built?)"], counts
    for path, page in parsed.items():
        name = path.relative_to(site).as_posix()
        if not page.title.strip():
            problems.append(f"{name}: no <title>")
        if name != "404.html" and not page.headings:
            problems.append(f"{name}: its article has no <h1> heading")
        text = " ".join("".join(page.article_text).split())
        if name not in ("404.html", "search.html") and len(text) < MIN_TEXT_CHARS:
            problems.append(f"{name}: renders {len(text)} characters of text (empty page?)")
        for src in page.images:
            if not _internal(src):
                continue
            counts["images"] += 1
            target, _ = _resolve(site, path, src)
            if not target.is_file():
                problems.append(f"{name}: image {src} is not in the site")
        for href in page.links:
            if href.startswith("#"):
                anchor = unquote(href[1:])
                if anchor and anchor not in page.ids:
                    problems.append(f"{name}: link {href}: no such anchor on the page")
                continue
            if not _internal(href):
                continue
            counts["links"] += 1
            target, anchor = _resolve(site, path, href)
            if not target.is_file():
                problems.append(f"{name}: link {href} reaches no file of the site")
            elif anchor and target.suffix == ".html":
                ids = parsed[target].ids if target in parsed else set()
                if anchor not in ids:
                    problems.append(f"{name}: link {href}: no anchor {anchor!r} on {target.relative_to(site)}")
    return problems, counts


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python .ci/check_site.py SITE", file=sys.stderr)
        return 2
    start = time.perf_counter()
    problems, counts = check_site(Path(argv[0]))
    for problem in problems:
        print(f"site: {problem}")
    print(
        f"site: checked {counts['pages']} pages, {counts['links']} internal links and {counts['images']} images in "
        f"{time.perf_counter() - start:.2f} s: {len(problems)} problems"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
