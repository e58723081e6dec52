"""The benchmarks' tables in docs/: ``benchmarks/_docs.write_table`` replaces exactly the block
between a table's markers, and every marker in docs/ has a benchmark that writes it (and
the other way round). The benchmarks themselves take minutes to hours and are not run."""

import argparse
import ast
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# a marker on a line of its own, as write_table reads it (prose may quote one in backticks)
MARKER = re.compile(r"^[ \t]*<!-- table:([\w-]+) -->[ \t]*$", re.MULTILINE)


def _docs():
    spec = importlib.util.spec_from_file_location("_docs", ROOT / "benchmarks" / "_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def page(tmp_path):
    before = "# A page\n\nσ and − survive, and so does the text around the table:\n\n"
    after = "\nThe text after the table.\n\n<!-- table:other -->\n\n| x |\n|---|\n| 1 |\n\n<!-- /table:other -->\n"
    old = "| a | b |\n|---|---|\n| 1 | 2 |\n"
    text = before + "<!-- table:t -->\n\n" + old + "\n<!-- /table:t -->\n" + after
    (tmp_path / "p.md").write_bytes(text.encode("utf-8"))
    return tmp_path, before, after


def test_write_table_replaces_exactly_the_block(page):
    docs, before, after = page
    new = "| a | b |\n|---|---|\n| 3 | 4 |\n| 5 | 6 |"
    _docs().write_table("p", "t", new, docs=docs)
    assert (docs / "p.md").read_bytes() == (before + "<!-- table:t -->\n\n" + new + "\n\n<!-- /table:t -->\n"
                                            + after).encode("utf-8")
    assert sorted(p.name for p in docs.iterdir()) == ["p.md"]      # no temporary left beside it


def test_write_table_keeps_the_markers_indentation(tmp_path):
    text = "* an item:\n\n    <!-- table:t -->\n\n    | a |\n    |---|\n\n    <!-- /table:t -->\n\n* the next\n"
    (tmp_path / "p.md").write_text(text, encoding="utf-8")
    _docs().write_table("p", "t", "| a |\n|---|\n| 7 |\n", docs=tmp_path)
    assert (tmp_path / "p.md").read_text(encoding="utf-8") == text.replace("    |---|\n", "    |---|\n    | 7 |\n")


@pytest.mark.parametrize("text", [
    "no markers at all\n",
    "<!-- table:t -->\n\n| a |\n",                                     # no end marker
    "| a |\n\n<!-- /table:t -->\n",                                     # no start marker
    "<!-- table:t -->\n| a |\n<!-- /table:t -->\n<!-- table:t -->\n<!-- /table:t -->\n",   # twice
    "see <!-- table:t --> here\n| a |\n<!-- /table:t -->\n",            # not on a line of its own
])
def test_write_table_refuses_missing_or_ambiguous_markers(tmp_path, text):
    (tmp_path / "p.md").write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match=r"<!-- table:t -->"):
        _docs().write_table("p", "t", "| b |\n|---|\n", docs=tmp_path)
    assert (tmp_path / "p.md").read_text(encoding="utf-8") == text


def test_write_table_refuses_a_missing_page(tmp_path):
    with pytest.raises(ValueError, match="no page"):
        _docs().write_table("nope", "t", "| b |\n|---|\n", docs=tmp_path)


def test_documented_run_is_the_defaults_only(capsys):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plot", default="x.png")
    d = _docs()
    assert d.documented_run(ap, ap.parse_args([]))
    assert d.documented_run(ap, ap.parse_args(["--plot", "y.png"]), ignore=("plot",))
    assert not d.documented_run(ap, ap.parse_args(["--quick"]))
    assert "--quick" in capsys.readouterr().err


def test_markdown_table():
    assert _docs().markdown_table(["a", "b"], [[1, "x"], ["", "y"]]) == "| a | b |\n|---|---|\n| 1 | x |\n| | y |"


def markers():
    """{(page, name)} of every table marker in docs/, each checked to have its end marker."""
    found = set()
    for md in (ROOT / "docs").rglob("*.md"):
        text = md.read_text(encoding="utf-8")
        page = md.relative_to(ROOT / "docs").with_suffix("").as_posix()
        for name in MARKER.findall(text):
            assert text.count(f"<!-- /table:{name} -->") == 1, (md, name)
            found.add((page, name))
    return found


def written():
    """{(page, name)} of every ``write_table(page, name, ...)`` call in benchmarks/, each
    with its page and name written out (so that this test can read them)."""
    found = set()
    for py in (ROOT / "benchmarks").glob("*.py"):
        for node in ast.walk(ast.parse(py.read_text(encoding="utf-8"))):
            called = getattr(node.func, "id", getattr(node.func, "attr", None)) if isinstance(node, ast.Call) else None
            if called == "write_table":
                page, name = node.args[:2]
                assert isinstance(page, ast.Constant) and isinstance(name, ast.Constant), \
                    f"{py.name}:{node.lineno}: write_table's page and name must be literal strings"
                found.add((page.value, name.value))
    return found


def test_every_table_marker_has_its_benchmark_and_back():
    m, w = markers(), written()
    assert m, "no table markers in docs/"
    assert m - w == set(), "markers in docs/ that no benchmark writes"
    assert w - m == set(), "tables benchmarks write that docs/ has no markers for"


def test_writing_each_docs_table_back_changes_nothing(tmp_path):
    """The pages' own markers are in the form write_table reads: writing a table's current
    content back leaves its page byte for byte as it was."""
    d = _docs()
    for page, name in sorted(markers()):
        src = ROOT / "docs" / f"{page}.md"
        dst = tmp_path / f"{page}.md"
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(src.read_bytes())
        text = src.read_text(encoding="utf-8")
        block = text.split(f"<!-- table:{name} -->\n", 1)[1].split(f"<!-- /table:{name} -->", 1)[0]
        table = "\n".join(line.strip() for line in block.strip("\n ").split("\n"))
        d.write_table(page, name, table, docs=tmp_path)
        assert dst.read_bytes() == src.read_bytes(), (page, name)
