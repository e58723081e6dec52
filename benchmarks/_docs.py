"""Where a benchmark puts its table: between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->``
in ``docs/PAGE.md``, so that the figures on the site are the ones the last documented run
printed, not a copy typed in by hand.

A benchmark calls ``write_table`` once per table, with the page and the name written out
(the test reads them from the call), at the end of a run with its documented settings
(``documented_run``): a ``--quick`` run or one on fewer fields would put figures
under a description they do not match. ``tests/docs/test_tables.py`` checks that every
marker in docs/ has a ``write_table`` call with the same page and name in benchmarks/, and
the other way round.
"""

import re
import sys
from pathlib import Path

from dltlab.atomic import write_with

DOCS = Path(__file__).resolve().parents[1] / "docs"


def write_table(page, name, markdown, docs=None):
    """Replace what lies between the markers of table ``name`` in ``docs/PAGE.md`` by
    ``markdown``; the rest of the page stays byte for byte as it was. ``docs``: another
    folder than the repository's docs/ (the tests). The table is
    indented as the opening marker is (a table inside a list item). Written atomically
    (a temporary name, then a rename), so a killed run leaves the old page whole.
    Returns the page's path; raises ValueError when the page or the markers are missing."""
    path = Path(DOCS if docs is None else docs) / f"{page}.md"
    if not path.is_file():
        raise ValueError(f"write_table: no page {path} for table {name!r}")
    text = path.read_bytes().decode("utf-8")
    start, end = f"<!-- table:{name} -->", f"<!-- /table:{name} -->"
    found = re.compile(rf"^([ \t]*){re.escape(start)}[ \t]*\n(.*?)^[ \t]*{re.escape(end)}[ \t]*$",
                       re.MULTILINE | re.DOTALL)
    blocks = list(found.finditer(text))
    if len(blocks) != 1:
        raise ValueError(f"write_table: {path} needs the markers {start} and {end}, each on a line of its "
                         f"own and once; found {len(blocks)} such blocks")
    block = blocks[0]
    indent = block.group(1)
    body = "\n".join(indent + line if line.strip() else "" for line in markdown.strip("\n").split("\n"))
    # blank lines around the table: Python-Markdown (MkDocs) reads a table only as a block of its own
    new = text[:block.start(2)] + "\n" + body + "\n\n" + text[block.end(2):]
    write_with(path, lambda tmp: Path(tmp).write_bytes(new.encode("utf-8")))
    # stderr: stdout is the benchmark's own, and its last line its result
    print(f"docs: table {name} written to {path}", file=sys.stderr)
    return path


def markdown_table(header, rows):
    """A Markdown table: the header's cells, then one line per row (an empty cell as ``| |``)."""
    def line(cells):
        return "|" + "".join(f" {c} |" if str(c) else " |" for c in cells)
    return "\n".join([line(header), "|" + "---|" * len(header), *(line(r) for r in rows)])


def documented_run(parser, args, ignore=()):
    """True when ``args`` are the parser's defaults (the run the page describes), the
    arguments in ``ignore`` (an output path, say) aside. Otherwise says on stderr which
    arguments differ, so that a run that leaves the page alone says why."""
    defaults = vars(parser.parse_args([]))
    differ = [k for k, v in vars(args).items() if k not in ignore and defaults.get(k) != v]
    if differ:
        names = ", ".join("--" + k.replace("_", "-") for k in differ)
        print(f"docs: tables not written, not the documented run ({names} not the defaults)", file=sys.stderr)
    return not differ

