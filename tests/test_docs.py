"""The documentation: the CLI reference is the parser's, every page is in the site's
navigation, and what the pages generate from the code is there."""

import argparse
import re

import pytest

from tests.conftest import REPO


def _sections(markdown: str) -> dict[str, str]:
    """``## ocsuite NAME`` sections of the CLI reference, by subcommand."""
    parts = re.split(r"^## ocsuite (\w+)$", markdown, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


def _options(parser: argparse.ArgumentParser) -> dict[str, list[str]]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: [o for a in p._actions if not isinstance(a, argparse._HelpAction)
                   for o in (a.option_strings or [a.metavar or a.dest])]
            for name, p in sub.choices.items()}


def test_the_cli_page_is_generated_from_the_parser():
    assert "<!-- ocsuite:cli -->" in (REPO / "docs" / "reference" / "cli.md").read_text()


def test_every_option_of_every_subcommand_is_in_the_cli_reference():
    from ocsuite.benchmarks.cli import build_parser
    from ocsuite.benchmarks.cli_reference import reference_markdown

    parser = build_parser()
    sections = _sections(reference_markdown(parser))
    options = _options(parser)
    assert set(sections) == set(options) == {"list", "run", "merge", "compare", "report", "history"}
    for name, wanted in options.items():
        missing = [o for o in wanted if f"`{o}" not in sections[name]]
        assert not missing, f"ocsuite {name}: {missing} missing from the CLI reference"


def test_an_option_added_to_the_parser_reaches_the_reference():
    from ocsuite.benchmarks.cli import build_parser
    from ocsuite.benchmarks.cli_reference import reference_markdown

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    sub.choices["merge"].add_argument("--brand-new", metavar="X", help="a new option, documented")
    section = _sections(reference_markdown(parser))["merge"]
    assert "| `--brand-new X` |  | a new option, documented |" in section


def test_every_page_is_in_the_navigation():
    yaml = pytest.importorskip("yaml")
    config = yaml.safe_load((REPO / "mkdocs.yml").read_text().replace("!!python", "#"))

    def pages(nav):
        for item in nav:
            value = next(iter(item.values())) if isinstance(item, dict) else item
            yield from pages(value) if isinstance(value, list) else [value]

    listed = set(pages(config["nav"]))
    present = {str(p.relative_to(REPO / "docs")) for p in (REPO / "docs").rglob("*.md")}
    assert listed == present


def test_markers_name_what_exists():
    from docs.hooks import MARKER, _expand

    for page in (REPO / "docs").rglob("*.md"):
        for match in MARKER.finditer(page.read_text()):
            assert _expand(match).strip(), f"{page}: {match.group(0)} expands to nothing"
