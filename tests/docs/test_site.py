"""The documentation site: it builds with --strict (no broken link, anchor or page), and its
command reference, rendered from the parser at build time, lists every command, option and
help text the parser has."""

import argparse
import html
import re
import subprocess
import sys
from pathlib import Path

import pytest

from dltlab.cli.parser import build_parser

ROOT = Path(__file__).resolve().parents[2]
# Options that had no help text when the reference became generated. The parser is not this
# test's to change, so they are named here; a new option without help fails below, and one
# of these given help must leave this set (the test asks for equality).
KNOWN_WITHOUT_HELP = {
    ("dltlab", "forward", "--iop"),
    ("dltlab", "estimate", "--method"),
    ("dltlab", "resect", "--iop"),
    ("dltlab", "decompose", "L"),
    ("dltlab", "dataset", "--poses"),
    ("dltlab", "dataset", "--seed"),
    ("dltlab", "dataset", "verify", "dir"),
}


def commands(parser, path=("dltlab",)):
    """(path, parser) for the parser and every subparser, walked here rather than with the
    hook's own walk, so that a bug there cannot hide a command."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from commands(sub, path + (name,))


def arguments(parser):
    return [a for a in parser._actions
            if not isinstance(a, argparse._HelpAction | argparse._SubParsersAction)]


def name(action):
    return action.option_strings[0] if action.option_strings else action.dest


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    p = subprocess.run([str(Path(sys.executable).with_name("mkdocs")), "build", "--strict", "--site-dir", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "WARNING" not in p.stderr, p.stderr
    return out


@pytest.fixture(scope="module")
def cli_sections(site):
    """{heading id: the section's text, tags removed} of the built command reference."""
    page = (site / "cli" / "index.html").read_text(encoding="utf-8")
    assert "cli-reference" not in page, "the hook left its marker in the page"
    parts = re.split(r'<h2 id="([^"]+)"', page)
    return {parts[k]: " ".join(html.unescape(re.sub(r"<[^>]+>", " ", parts[k + 1])).split())
            for k in range(1, len(parts), 2)}


def test_every_page_is_built(site):
    for md in (ROOT / "docs").rglob("*.md"):
        rel = md.relative_to(ROOT / "docs").with_suffix("")
        built = site / (rel.parent if rel.name == "index" else rel) / "index.html"
        assert built.is_file(), md


def test_the_reference_lists_every_command_option_and_help(cli_sections):
    for path, parser in commands(build_parser()):
        anchor = "-".join(path)
        assert anchor in cli_sections, f"no section for {' '.join(path)}"
        text = cli_sections[anchor]
        assert f"usage: {' '.join(path)}" in text, path
        for action in arguments(parser):
            for token in action.option_strings or [action.metavar or action.dest]:
                assert re.search(rf"(?<![\w-]){re.escape(token)}(?![\w-])", text), (path, token)
            if action.help:
                params = {k: v for k, v in vars(action).items() if v is not argparse.SUPPRESS}
                assert " ".join((action.help % params).split()) in text, (path, name(action))
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices:
                    assert " ".join((*path, sub)) in text, (path, sub)


def test_every_option_has_help():
    missing = {(*path, name(a)) for path, parser in commands(build_parser()) for a in arguments(parser)
               if not a.help}
    assert missing == KNOWN_WITHOUT_HELP, ("options without help text (give them help= in addon/cli/parser.py): "
                                           f"{sorted(missing - KNOWN_WITHOUT_HELP)}; given help since: "
                                           f"{sorted(KNOWN_WITHOUT_HELP - missing)}")


def test_the_readme_lists_every_command_and_stays_short():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    listed = set(re.findall(r"^\| `(dltlab(?: [a-z]+)+)` \|", readme, re.MULTILINE))
    # a command with options of its own; a bare group (dltlab camera) only holds subcommands
    real = {" ".join(path) for path, parser in commands(build_parser()) if len(path) > 1 and arguments(parser)}
    assert listed == real
    lines = readme.count("\n")
    assert lines < 200, f"README.md has {lines} lines: the reference belongs in docs/"
