"""MkDocs hook: the pages and tables generated from the code, made at build time.

``reference/settings.md`` comes from the settings' schema (:mod:`gen_settings`) and
``reference/cli.md`` from the command's parsers (:mod:`gen_cli`); neither is in the
repository, so neither can fall behind the code. Tables the code holds (the paper's criteria,
the departures from the paper) are put into hand-written pages at their markers
(:mod:`gen_markers`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files
from mkdocs.structure.pages import Page

sys.path.insert(0, str(Path(__file__).parent))

import gen_cli  # noqa: E402
import gen_markers  # noqa: E402
import gen_settings  # noqa: E402

GENERATED = {"reference/settings.md": gen_settings.render, "reference/cli.md": gen_cli.render}
"""Each generated page's path in the site's sources and the function that writes it."""


def on_files(files: Files, config: MkDocsConfig) -> Files:
    """Add the generated pages to the site's files.

    Parameters
    ----------
    files : mkdocs.structure.files.Files
        The files MkDocs found in ``docs/``.
    config : mkdocs.config.defaults.MkDocsConfig
        The site's configuration.

    Returns
    -------
    mkdocs.structure.files.Files
        The same files and the generated pages.
    """
    for path, render in GENERATED.items():
        files.append(File.generated(config, path, content=render()))
    return files


def on_page_markdown(markdown: str, page: Page, **kwargs: object) -> str:
    """Expand the ``<!-- bldcsim:NAME -->`` markers of a page.

    Parameters
    ----------
    markdown : str
        The page's Markdown.
    page : mkdocs.structure.pages.Page
        The page.
    **kwargs
        The rest of MkDocs' event arguments.

    Returns
    -------
    str
        The Markdown with its markers expanded.
    """
    return gen_markers.expand(markdown)
