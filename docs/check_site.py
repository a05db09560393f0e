"""Check the built site: every internal link and anchor resolves, and pages load without errors.

1. The link check reads every HTML page of ``site/`` and follows each internal ``href`` and
   ``src`` (links to other sites are not followed): the file must exist and, for a link with a
   ``#fragment``, hold an element with that id.
2. The browser check serves ``site/`` on localhost and opens the home page, a user-guide page
   and the settings reference in headless Chromium (Debian's ``/usr/bin/chromium``, through
   Playwright); any console error, uncaught page error or failed request fails it. Without
   Chromium or Playwright it is skipped, saying so.

Run after ``mkdocs build``::

    python docs/check_site.py [--site site] [--no-browser]

Exit code 0 when every check that ran passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import posixpath
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
BROWSER_PAGES = ("index.html", "guide/scenarios/index.html", "reference/settings/index.html")
"""The home page, one user-guide page and the settings reference."""
LINK_ATTRIBUTES = {"a": "href", "link": "href", "img": "src", "script": "src", "source": "src"}


@dataclass
class PageLinks:
    """What one HTML page links to and which ids it holds."""

    links: list[str] = field(default_factory=list)
    ids: set[str] = field(default_factory=set)


class _LinkParser(HTMLParser):
    """Collects a page's links and element ids."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.page = PageLinks()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        for name in ("id", "name") if tag == "a" else ("id",):
            if values.get(name):
                self.page.ids.add(values[name])
        target = values.get(LINK_ATTRIBUTES.get(tag, ""))
        if target:
            self.page.links.append(target)


def read_page(path: Path) -> PageLinks:
    """The links and ids of one HTML file.

    Parameters
    ----------
    path : Path
        The page.

    Returns
    -------
    PageLinks
        Its links, in order, and its ids.
    """
    parser = _LinkParser()
    parser.feed(path.read_text(encoding="utf-8"))
    return parser.page


def _is_internal(link: str) -> bool:
    """A link into the site: no scheme, no host, not a mail or script link."""
    parts = urlsplit(link)
    return not parts.scheme and not parts.netloc and not link.startswith("//")


def _target(site: Path, page: Path, link: str) -> tuple[Path, str]:
    """The file and fragment an internal link of ``page`` points at."""
    parts = urlsplit(link)
    relative = page.parent.relative_to(site).as_posix()
    path = unquote(parts.path)
    joined = posixpath.normpath(posixpath.join("/" + relative, path)) if path else \
        "/" + page.relative_to(site).as_posix()
    if path.endswith("/") or (path and not posixpath.splitext(joined)[1]):
        joined = posixpath.join(joined, "index.html")
    return site / joined.lstrip("/"), unquote(parts.fragment)


def broken_links(site: Path) -> list[str]:
    """Every internal link of the site whose file or anchor does not exist.

    Parameters
    ----------
    site : Path
        The built site's folder.

    Returns
    -------
    list of str
        One line per broken link: the page, the link and what is missing.
    """
    pages = {path: read_page(path) for path in sorted(site.rglob("*.html"))}
    problems = []
    for page, found in pages.items():
        for link in found.links:
            if not _is_internal(link) or link.startswith(("mailto:", "javascript:")):
                continue
            target, fragment = _target(site, page, link)
            name = page.relative_to(site)
            if not target.is_file():
                problems.append(f"{name}: {link}: no file {target.relative_to(site)}")
            elif fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else read_page(target).ids
                if fragment not in ids:
                    problems.append(f"{name}: {link}: no anchor #{fragment} in "
                                    f"{target.relative_to(site)}")
    return problems


@contextmanager
def served(site: Path) -> Iterator[str]:
    """Serve a folder on localhost from a thread, for as long as the context lasts.

    Parameters
    ----------
    site : Path
        The folder to serve.

    Yields
    ------
    str
        The server's base URL, ``http://127.0.0.1:PORT/``.
    """
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    """A static file handler that does not log every request."""

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002
        pass


def browser_errors(site: Path, pages: tuple[str, ...] = BROWSER_PAGES) -> list[str] | None:
    """Open pages in headless Chromium and collect what went wrong in them.

    Parameters
    ----------
    site : Path
        The built site's folder.
    pages : tuple of str
        The pages to open, relative to the site.

    Returns
    -------
    list of str or None
        One line per console error, page error or failed request; None when the check cannot
        run (no Playwright, no Chromium), with the reason printed.
    """
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("check_site: browser check skipped: Playwright is not installed "
              "(pip install playwright)")
        return None
    if not CHROMIUM.is_file():
        print(f"check_site: browser check skipped: no Chromium at {CHROMIUM} "
              "(apt-get install chromium)")
        return None
    errors: list[str] = []
    with served(site) as base, sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            for name in pages:
                page = browser.new_page()
                page.on("console", lambda message, name=name: errors.append(
                    f"{name}: console {message.type}: {message.text}")
                    if message.type == "error" else None)
                page.on("pageerror", lambda error, name=name: errors.append(
                    f"{name}: page error: {error}"))
                page.on("requestfailed", lambda request, name=name: errors.append(
                    f"{name}: request failed: {request.url} ({request.failure})"))
                response = page.goto(base + name, wait_until="networkidle")
                if response is None or not response.ok:
                    errors.append(f"{name}: HTTP {response.status if response else 'none'}")
                page.close()
        finally:
            browser.close()
    return errors


def main(argv: list[str] | None = None) -> int:
    """Run the checks and print what they found.

    Parameters
    ----------
    argv : list of str, optional
        The command-line arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        0 when every check that ran passed, 1 otherwise.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--site", type=Path, default=Path("site"), help="the built site")
    parser.add_argument("--no-browser", action="store_true", help="links only")
    args = parser.parse_args(argv)
    site = args.site.resolve()
    if not (site / "index.html").is_file():
        print(f"check_site: no built site in {site} (run mkdocs build first)")
        return 1
    failed = False
    problems = broken_links(site)
    pages = len(list(site.rglob("*.html")))
    for line in problems:
        print(f"check_site: broken link: {line}")
    print(f"check_site: links: {pages} pages, {len(problems)} broken")
    failed |= bool(problems)
    if not args.no_browser:
        errors = browser_errors(site)
        if errors is not None:
            for line in errors:
                print(f"check_site: browser: {line}")
            print(f"check_site: browser: {len(BROWSER_PAGES)} pages, {len(errors)} errors")
            failed |= bool(errors)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
