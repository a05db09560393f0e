"""The documentation against the code: generated references complete, citations inside the repo.

No simulation runs here: the settings reference is compared with a walk of the settings'
models, the command-line reference with the parsers, and the sources' citations with the
documentation's headings.
"""

import argparse
import ast
import importlib.util
import re
import sys
import typing
from pathlib import Path
from types import ModuleType

import pytest
from pydantic import BaseModel

from bldcsim import loads
from bldcsim.cli import _parser
from bldcsim.config import LoadSettings, Settings

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

OUTSIDE_DOCUMENTS = re.compile(
    r"methods\.md|methods §|paper-notes|am32-bench|architecture\.md|architecture guide"
    r"|\(architecture\b|\barchitecture[:,)]")
"""Citations of design documents that are not in the repository."""

CITATION = re.compile(r"\((Theory|User guide|Validation|Performance|Reference),\s*\"([^\"]+)\"\)")
"""A citation of the documentation: ``(Theory, "The DC link")``."""
SECTION_PAGES = {"Theory": ["theory/*.md"], "User guide": ["guide/*.md"],
                 "Validation": ["validation.md"], "Performance": ["performance.md"],
                 "Reference": ["reference/*.md"]}


def _load(name: str) -> ModuleType:
    """A generator module of ``docs/``, imported from its file."""
    spec = importlib.util.spec_from_file_location(name, DOCS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _submodels(annotation: object) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _submodels(arg)]


def _schema_paths(model: type[BaseModel], prefix: str = "") -> list[str]:
    """Every field's dotted path, by pydantic's own account of the models."""
    paths = []
    for name, info in model.model_fields.items():
        paths.append(prefix + name)
        is_list = "list[" in str(info.annotation)
        for sub in _submodels(info.annotation):
            paths += _schema_paths(sub, prefix + name + ("[]." if is_list else "."))
    if model is LoadSettings:  # the load kinds' own sections, by the registry's account
        for kind in loads.kinds():
            if kind.settings is not None:
                paths += [prefix + kind.name, *_schema_paths(kind.settings,
                                                             prefix + kind.name + ".")]
    return paths


def test_the_settings_reference_lists_every_field_of_the_schema():
    gen_settings = _load("gen_settings")
    page = gen_settings.render()
    paths = _schema_paths(Settings)
    assert len(paths) > 200
    listed = re.findall(r"^\| <span id=\"[^\"]*\"></span>\[?`([^`]+)`", page, re.MULTILINE)
    assert sorted(listed) == sorted(paths)
    for path in ("motor.ke", "control.comparator.filter_reads", "faults[].kind",
                 "load.speed_table.speed_rpm",
                 "motor.datasheet.terminal_resistance", "control.motor.inertia"):
        assert f"`{path}`" in page


def test_the_settings_reference_gives_units_defaults_and_bounds():
    gen_settings = _load("gen_settings")
    rows = {row.path: row for row in gen_settings.walk()}
    assert (rows["motor.resistance"].unit, rows["motor.resistance"].default,
            rows["motor.resistance"].bounds) == ("ohm", "0.4", "> 0")
    assert rows["motor.flat_top_deg"].bounds == "≥ 0, < 180"
    assert rows["control.motor.poles"].bounds == "≥ 2"  # the plant's bounds, made optional
    assert rows["motor.datasheet.pole_pairs"].default == "required"
    assert rows["faults[].time"].unit == "s"


def test_the_cli_reference_lists_every_subcommand_and_option():
    gen_cli = _load("gen_cli")
    page = gen_cli.render()
    subcommands = gen_cli.subcommands(_parser())
    assert {"run", "motor", "replay", "tune", "sweep", "robustness", "compare"} <= set(
        subcommands)
    for name, (_, sub) in subcommands.items():
        section = page.split(f"## `bldcsim {name}`")[1].split("\n## ")[0]
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            shown = action.option_strings[0] if action.option_strings else action.dest
            assert f"`{shown}" in section, (name, shown)


def _sources() -> list[Path]:
    files = [p for p in (ROOT / "src").rglob("*") if p.suffix in (".py", ".toml")]
    files += [p for p in (ROOT / "tests").rglob("*.py") if p.name != Path(__file__).name]
    return sorted(files)


def test_the_outside_documents_pattern_catches_their_citations():
    cited = ["(paper-" "notes §4)", "(methods" ".md §2)", "(architecture" ": the controller)",
             "Layout (architecture" ")", "am32-" "bench.md §4"]
    assert all(OUTSIDE_DOCUMENTS.search(text) for text in cited)
    assert not OUTSIDE_DOCUMENTS.search("tests/test_architecture.py: the import graph")


def test_no_source_cites_a_document_outside_the_repository():
    found = [f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
             for path in _sources()
             for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             if OUTSIDE_DOCUMENTS.search(line)]
    assert not found, "\n".join(found)


def _headings(section: str) -> set[str]:
    """The page titles and headings of a part of the documentation, as written."""
    names = set()
    for pattern in SECTION_PAGES[section]:
        for page in DOCS.glob(pattern):
            for line in page.read_text(encoding="utf-8").splitlines():
                if line.startswith("#"):
                    names.add(re.sub(r"\s*\{.*\}\s*$", "", line.lstrip("#").strip()))
    return names


def test_every_documentation_citation_names_a_heading():
    missing = []
    for path in _sources():
        text = re.sub(r"\n\s*#\s*", " ", path.read_text(encoding="utf-8"))
        for section, title in CITATION.findall(" ".join(text.split())):
            if title not in _headings(section):
                missing.append(f"{path.relative_to(ROOT)}: ({section}, \"{title}\")")
    assert not missing, "\n".join(missing)


@pytest.mark.parametrize("example", sorted((ROOT / "examples").glob("*.py")),
                         ids=lambda p: p.name)
def test_every_example_is_in_the_gallery_with_a_title(example):
    linked = DOCS / "gallery" / example.name
    assert linked.is_symlink() and linked.resolve() == example.resolve()
    docstring = ast.get_docstring(ast.parse(example.read_text(encoding="utf-8")))
    assert docstring and docstring.splitlines()[0].strip()
