"""MkDocs hook (mkdocs.yml, ``hooks:``): the command reference rendered from the parser.

``docs/cli.md`` holds the marker ``<!-- cli-reference -->``; at build time it is replaced
by every command of ``dltlab.cli.parser.build_parser()``: its usage, its arguments and
their help, as ``dltlab COMMAND -h`` prints them. The reference is never a file in the
tree, so it cannot drift from the parser: a new option appears on the next build, and
``tests/docs/test_site.py`` fails if the built page lacks one.
"""

import argparse
import functools
import html

from mkdocs.exceptions import PluginError

PAGE = "cli.md"
MARKER = "<!-- cli-reference -->"
# the usage lines are wrapped as argparse wraps them, at a fixed width rather than the
# terminal's, so that the built page is the same on every machine
USAGE_WIDTH = 100


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri != PAGE:
        return markdown
    if markdown.count(MARKER) != 1:
        raise PluginError(f"docs/{PAGE}: expected the marker {MARKER} exactly once, "
                          f"found it {markdown.count(MARKER)} times")
    from dltlab.cli.parser import build_parser  # imported here: only this page needs it

    return markdown.replace(MARKER, reference(build_parser()))


def commands(parser, path=("dltlab",), help=None):
    """(path, parser, help) for the parser and every subparser below it, depth first, in
    the order the parser declares them."""
    yield path, parser, help
    for action in parser._actions:
        # argparse keeps subcommands only in this private action; there is no public walk
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield from commands(sub, path + (name,), helps.get(name))


def reference(parser):
    return "\n".join(section(path, p, help) for path, p, help in commands(parser))


def section(path, parser, help):
    parser.formatter_class = functools.partial(argparse.HelpFormatter, width=USAGE_WIDTH)
    out = [f"## {' '.join(path)}", ""]
    text = help if help is not None else parser.description
    if text:
        out += [escape(text), ""]
    out += ["```text", parser.format_usage().strip(), "```", ""]
    rows, subs = [], []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue                      # every command has -h; the page says so once
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            subs += [(name, helps.get(name)) for name in action.choices]
            continue
        rows.append(f"| <code>{escape(argument(action))}</code> | {escape(default(action))} "
                    f"| {escape(expand_help(action, parser.prog))} |")
    if rows:
        out += ["| argument | default | help |", "|---|---|---|", *rows, ""]
    if subs:
        out += ["| command | help |", "|---|---|"]
        for name, h in subs:
            full = " ".join((*path, name))
            out.append(f"| [{full}](#{'-'.join((*path, name))}) | {escape(h or '')} |")
        out.append("")
    return "\n".join(out)


def argument(action):
    """The option strings and the value they take, as argparse's help shows them."""
    value = metavar(action)
    if not action.option_strings:
        return value
    return ", ".join(f"{o} {value}".strip() for o in action.option_strings)


def metavar(action):
    if action.nargs == 0:
        return ""                          # a flag
    if action.metavar is not None:
        m = action.metavar
    elif action.choices is not None:
        m = "{" + ",".join(str(c) for c in action.choices) + "}"
    else:
        m = action.dest.upper() if action.option_strings else action.dest
    n = action.nargs
    if isinstance(m, tuple):               # one name per value (--iop XP YP CX CY ALPHA)
        return " ".join(m)
    if n is None:
        return m
    if isinstance(n, int):
        # eleven L's in a row say less than their count
        return " ".join([m] * n) if n <= 3 else f"{m} (x{n})"
    return {"?": f"[{m}]", "*": f"[{m} ...]", "+": f"{m} [{m} ...]"}.get(n, m)


def default(action):
    d = action.default
    if action.nargs == 0 or d is None or d is argparse.SUPPRESS:
        return ""                          # a flag's default is only its absence
    if isinstance(d, list | tuple):
        return " ".join(str(x) for x in d)
    return "''" if d == "" else str(d)


def expand_help(action, prog):
    """The help text with its %(...)s filled in, the way argparse fills it for -h."""
    if not action.help:
        return ""
    params = {k: v for k, v in dict(vars(action), prog=prog).items() if v is not argparse.SUPPRESS}
    if params.get("choices") is not None:
        params["choices"] = ", ".join(str(c) for c in params["choices"])
    return action.help % params


def escape(text):
    """Text for a Markdown table cell: HTML-escaped, and the characters Markdown would
    read as markup (or a cell border) as character references."""
    text = html.escape(str(text), quote=False)
    for ch in "\\`*_[]|":
        text = text.replace(ch, f"&#{ord(ch)};")
    return text
