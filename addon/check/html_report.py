"""report.html: the check's report as one page for a browser (pure).

The page reads the report dict (``report``'s keys) and the figures written beside it, which
it references by their names in the same folder; it loads nothing else: no script, no
font, no style sheet from anywhere (the CSS is inline). Every string from the report is
escaped. A report of a check that failed before the estimate (no parameters, maybe a
``failure``) renders too: the sections it has no data for say so.
"""

import html
import math

from ..atomic import write_text
from . import projection, report

# The |error|/sigma bar spans this many times the pass limit (sigma_factor), so a failing
# parameter's bar visibly crosses the limit's mark before it is clipped.
BAR_SPAN = 1.5
STRONG_CORRELATION = 0.9   # off-diagonal |r| at or above this is listed under the matrix
STYLE = """
body { font-family: system-ui, "DejaVu Sans", "Liberation Sans", Arial, sans-serif; margin: 0 auto;
       padding: 0 1.5em 3em; max-width: 1560px; color: #1e1e1e; background: #fff; line-height: 1.4; }
h1 { font-size: 1.6em; margin: 0.8em 0 0.2em; }
h2 { font-size: 1.25em; margin: 1.6em 0 0.4em; border-bottom: 1px solid #ccc; padding-bottom: 0.15em; }
.meta { color: #555; margin: 0 0 0.6em; }
.verdict { display: inline-block; font-weight: bold; font-size: 1.2em; padding: 0.15em 0.7em; border-radius: 4px;
           color: #fff; }
.verdict.pass { background: #1b7a35; }
.verdict.fail { background: #b3261e; }
ul.failures { color: #b3261e; }
nav { margin: 0.8em 0; font-size: 0.95em; }
nav a { margin-right: 1em; }
table { border-collapse: collapse; margin: 0.4em 0 0.8em; font-size: 0.92em; }
th, td { border: 1px solid #d4d4d4; padding: 0.2em 0.55em; text-align: left; vertical-align: top; }
th { background: #f1f1f1; }
td.num { text-align: right; font-variant-numeric: tabular-nums; font-family: "DejaVu Sans Mono", monospace; }
tr.fail td { background: #fdecea; }
.bar { position: relative; width: 14em; height: 0.9em; background: #eee; margin-top: 0.2em; }
.bar span { position: absolute; left: 0; top: 0; bottom: 0; }
.bar span.ok { background: #3d8f5a; }
.bar span.over { background: #c8453c; }
.bar i { position: absolute; top: -0.2em; bottom: -0.2em; width: 2px; background: #1e1e1e; }
figure { margin: 0.5em 0 1em; }
figure img { max-width: 100%; height: auto; border: 1px solid #ccc; display: block; }
figcaption { color: #444; font-size: 0.92em; margin-top: 0.3em; }
table.corr td { text-align: center; min-width: 3.2em; font-family: "DejaVu Sans Mono", monospace; font-size: 0.85em; }
table.corr th { font-size: 0.8em; }
.note { color: #555; }
"""


def _e(x) -> str:
    return html.escape(str(x), quote=True)


def _f(x, fmt) -> str:
    """A number as ``fmt``; None as a dash, infinities spelt out."""
    if x is None:
        return "&ndash;"
    if isinstance(x, float) and not math.isfinite(x):
        return "&infin;" if x > 0 else ("&minus;&infin;" if x < 0 else "NaN")
    return _e(format(x, fmt))


def _img(name, files, alt, caption_html):
    if name not in files:
        return ""
    return (f'<figure><a href="{_e(name)}"><img src="{_e(name)}" alt="{_e(alt)}"></a>'
            f"<figcaption>{caption_html}</figcaption></figure>")


def _bar(ratio, limit):
    """The |error|/sigma bar (plain CSS): its length |ratio| on a scale to BAR_SPAN x the
    limit, the limit marked; red beyond it."""
    span = BAR_SPAN * limit
    r = abs(ratio) if math.isfinite(ratio) else math.inf
    width = 100.0 * min(r, span) / span
    cls = "ok" if r <= limit else "over"
    return (f'<div class="bar" title="|error|/sigma {_f(r, ".3g")}, limit {_f(limit, "g")}">'
            f'<span class="{cls}" style="width: {width:.1f}%"></span>'
            f'<i style="left: {100.0 / BAR_SPAN:.1f}%"></i></div>')


def _header(rep, files):
    verdict = "PASS" if rep.get("pass") else "FAIL"
    out = [f"<h1>dltlab check: {_e(rep.get('scene', '?'))}</h1>"]
    meta = [f"scene file {_e(rep['scene_file'])}" if rep.get("scene_file") else "the built-in scene"]
    if rep.get("camera_model"):
        meta.append(f"camera model in Blender: {_e(rep['camera_model'])}")
    if rep.get("observations"):
        meta.append(f"observations: {_e(rep['observations'])}")
    out.append(f'<p class="meta">{"; ".join(meta)}</p>')
    out.append(f'<p><span class="verdict {verdict.lower()}">{verdict}</span></p>')
    if rep.get("failures"):
        out.append('<ul class="failures">' + "".join(f"<li>{_e(f)}</li>" for f in rep["failures"]) + "</ul>")
    if rep.get("failure"):
        f = rep["failure"]
        tb = ' (the traceback is in <a href="failure.txt">failure.txt</a>)' if "failure.txt" in files else ""
        out.append(f"<p>Failed stage: <b>{_e(f.get('stage'))}</b>: {_e(f.get('error'))}: "
                   f"{_e(f.get('message'))}{tb}.</p>")
    return "\n".join(out)


def _parameters(rep):
    out = ['<h2 id="parameters">Parameters</h2>']
    params = rep.get("parameters") or {}
    if not params:
        out.append('<p class="note">No parameters: the check failed before the camera was estimated.</p>')
        return "\n".join(out)
    tol = rep.get("tolerances", {})
    limit = tol.get("sigma_factor", 1.0)
    out.append(f'<p class="note">truth: read back from the camera Blender rendered; recovered: the collinearity '
               f"refinement; the bar is |error|/&sigma; on a scale to {BAR_SPAN * limit:g}, the mark at the pass "
               f"limit {limit:g} &sigma;.</p>")
    rows = ["<tr><th>parameter</th><th>truth (Blender)</th><th>recovered</th><th>error</th><th>&sigma;</th>"
            "<th>error/&sigma;</th><th>|error|/&sigma;</th></tr>"]
    for k, r in params.items():
        cls = "" if r.get("pass", True) else ' class="fail"'
        rows.append(f"<tr{cls}><td>{_e(k)}</td><td class=num>{_f(r['truth'], '.9g')}</td>"
                    f"<td class=num>{_f(r['recovered'], '.9g')}</td><td class=num>{_f(r['error'], '+.3e')}</td>"
                    f"<td class=num>{_f(r['sigma'], '.3e')}</td><td class=num>{_f(r['error_over_sigma'], '+.2f')}"
                    f"</td><td>{_bar(r['error_over_sigma'], limit)}</td></tr>")
    out.append("<table>" + "".join(rows) + "</table>")
    facts = []
    if "detection_rms_px" in rep:
        facts.append(f"Detection residuals against the true projection: RMS {_f(rep['detection_rms_px'], '.4f')} px, "
                     f"max {_f(rep.get('detection_max_px'), '.4f')} px (tolerance "
                     f"{_f(tol.get('detection_rms_px'), 'g')} px); eccentricity correction up to "
                     f"{_f(rep.get('eccentricity_correction_max_px'), '.4f')} px.")
    if "dlt" in rep:
        d = rep["dlt"]
        facts.append(f"DLT ({_e(d.get('method'))}): &sigma;0 {_f(d.get('sigma0_px'), '.4f')} px, condition number "
                     f"{_f(d.get('condition_number'), '.4g')}"
                     + (f"; {_e(d['note'])}" if d.get("note") else "")
                     + "".join(f"; warning: {_e(w)}" for w in d.get("warnings", [])) + ".")
    if "refinement" in rep:
        r = rep["refinement"]
        facts.append(f"Refinement: &sigma;0 {_f(r.get('sigma0_px'), '.4f')} px, free "
                     f"{_e(', '.join(r.get('free', [])))}.")
    if "conditioning" in rep:
        c = rep["conditioning"]
        angles = ", ".join(f"{_e(k)}: {_f(v, '.2f')}&deg;" for k, v in c.get("normal_angles_deg", {}).items())
        facts.append(f"Conditioning: plane-normal angles {angles}; cond(D) {_f(c.get('cond_D'), '.4g')}, "
                     f"cond(D, unit rows) {_f(c.get('cond_D_unit_rows'), '.4g')}.")
    facts.append(f"Pass rule: every |error| &le; {_f(limit, 'g')} &sigma;, the detection RMS &le; "
                 f"{_f(tol.get('detection_rms_px'), 'g')} px, and the projection tests below.")
    out += [f"<p>{f}</p>" for f in facts]
    return "\n".join(out)


def _overlay(rep, files):
    out = ['<h2 id="overlay">Overlay</h2>']
    factor = rep.get("overlay_factor")
    residuals = (f"the residual vectors (detected &minus; true) magnified &times;{_f(factor, 'g')}; "
                 if "parameters" in rep and rep.get("parameters") else "")
    render = ' The render itself: <a href="render.png">render.png</a>.' if "render.png" in files else ""
    fig = _img("overlay.png", files, "overlay.png: the detections drawn on the render",
               f"overlay.png: {residuals}green: matched, yellow: gates, orange: excluded, red: missing, "
               f"ambiguous or duplicated, grey: bright components.{render}")
    if fig:
        out.append(fig)
    else:
        why = ("the observations are the true projections (noise-free): there is no render"
               if "render.png" not in files else "drawing it failed (see the failures above)")
        out.append(f'<p class="note">No overlay: {why}.{render}</p>')
    return "\n".join(out)


def _projection(rep, files):
    out = ['<h2 id="projection">Projection over the frame</h2>']
    block = rep.get("projection")
    if not block:
        out.append('<p class="note">No projection map: the check failed before the camera was estimated.</p>')
        return "\n".join(out)
    out.append(f"<p>{_e(projection.text(block))}.</p>")
    out.append(_img("projection.png", files, "projection.png: true error and predicted sigma over the frame",
                    "projection.png: the recovered camera's true projection error (left) and its predicted "
                    "&sigma; (right) over the frame, on one logarithmic colour scale; dots: the used targets, "
                    "line: their convex hull (the covered region)."))
    e, s = block.get("true_error_px", {}), block.get("predicted_sigma_px", {})
    grid = block.get("grid") or ["?", "?"]
    rows = [("depth along the true optical axis (ground units)", _f(block.get("depth"), ".6g")),
            ("grid (columns &times; rows)", f"{_e(grid[0])} &times; {_e(grid[1])}"),
            ("true error, max over the frame (px)", _f(e.get("max_frame"), ".4g")),
            ("true error, RMS over the frame (px)", _f(e.get("rms_frame"), ".4g")),
            ("true error, max inside the hull (px)", _f(e.get("max_covered"), ".4g")),
            ("predicted &sigma;, max over the frame (px)", _f(s.get("max_frame"), ".4g")),
            ("predicted &sigma;, max inside the hull (px)", _f(s.get("max_covered"), ".4g")),
            ("share of the grid within 3 &sigma;", _f(block.get("within_3sigma_fraction"), ".3f"))]
    out.append("<table>" + "".join(f"<tr><th>{k}</th><td class=num>{v}</td></tr>" for k, v in rows) + "</table>")
    return "\n".join(out)


def _corr_colour(r):
    """(background, text colour) of a correlation: red for +, blue for -, white at 0."""
    r = max(-1.0, min(1.0, r)) if math.isfinite(r) else 0.0
    end = (178, 24, 43) if r >= 0 else (33, 102, 172)
    rgb = tuple(round(255 + abs(r) * (c - 255)) for c in end)
    return f"rgb({rgb[0]}, {rgb[1]}, {rgb[2]})", "#fff" if abs(r) > 0.6 else "#1e1e1e"


def _correlation(rep):
    out = ['<h2 id="correlation">Correlations of the refined parameters</h2>']
    corr = (rep.get("refinement") or {}).get("correlation")
    if not corr or not corr.get("names"):
        out.append('<p class="note">No correlation matrix: the check failed before the refinement.</p>')
        return "\n".join(out)
    names, m = corr["names"], corr["matrix"]
    head = "<tr><th></th>" + "".join(f"<th>{_e(n)}</th>" for n in names) + "</tr>"
    rows = []
    for i, n in enumerate(names):
        cells = []
        for j in range(len(names)):
            if i == j:      # 1 by definition: grey, so the eye goes to the pairs
                cells.append('<td style="background: #e6e6e6; color: #777">1</td>')
                continue
            bg, fg = _corr_colour(m[i][j])
            # + 0.0 turns a rounded -0.0 into 0.0, so no cell reads "-0.00"
            cells.append(f'<td style="background: {bg}; color: {fg}" title="{_e(n)} / {_e(names[j])}: '
                         f'{_f(m[i][j], "+.4f")}">{_f(round(m[i][j], 2) + 0.0, "+.2f")}</td>')
        rows.append(f"<tr><th>{_e(n)}</th>{''.join(cells)}</tr>")
    out.append('<table class="corr">' + head + "".join(rows) + "</table>")
    strong = sorted(((abs(m[i][j]), names[i], names[j], m[i][j]) for i in range(len(names))
                     for j in range(i + 1, len(names)) if abs(m[i][j]) >= STRONG_CORRELATION), reverse=True)
    out.append('<p class="note">red: positive, blue: negative. '
               + (f"|r| &ge; {STRONG_CORRELATION:g}: " + ", ".join(f"{_e(a)} / {_e(b)} {_f(r, '+.3f')}"
                                                                 for _, a, b, r in strong)
                  if strong else f"No pair with |r| &ge; {STRONG_CORRELATION:g}.") + "</p>")
    return "\n".join(out)


def _render_and_timing(rep):
    out = ['<h2 id="render">Render settings and timings</h2>']
    rows = []
    r = rep.get("render")
    if r:
        rows += [("engine", _e(r.get("engine"))), ("sampling", _e(report.render_text(r))),
                 ("seed", _e(r.get("seed"))), ("rendered", _e(report.render_path_text(rep.get("render_path"))))]
    t = rep.get("timing_s")
    if t:
        rows += [("time in all", f"{_f(t.get('total'), '.2f')} s"),
                 ("the render call", f"{_f(t.get('render'), '.2f')} s"),
                 ("outside the render", f"{_f(t.get('outside_render'), '.2f')} s"),
                 ("by stage", _e(report.stages_text(t)))]
    if not rows:
        out.append('<p class="note">Not recorded.</p>')
    else:
        out.append("<table>" + "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows) + "</table>")
    return "\n".join(out)


def _targets(rep):
    out = ['<h2 id="targets">Targets</h2>']
    t = rep.get("targets")
    if not t:
        out.append('<p class="note">Not recorded.</p>')
        return "\n".join(out)

    def ids(x):
        return ", ".join(_e(i) for i in x) or "none"
    out.append(f"<p>declared {_e(t.get('declared'))}, detected {_e(t.get('detected'))}, used {_e(t.get('used'))}; "
               f"missing: {ids(t.get('missing', []))}; duplicated: {ids(t.get('duplicated', []))}; ambiguous: "
               f"{ids(t.get('ambiguous', []))}.</p>")
    unused = t.get("excluded", [])
    if unused:
        out.append(f"<p>Not used ({len(unused)}):</p><table><tr><th>id</th><th>status</th><th>reason</th></tr>"
                   + "".join(f"<tr><td>{_e(x.get('id'))}</td><td>{_e(x.get('status'))}</td><td>{_e(x.get('reason'))}"
                             "</td></tr>" for x in unused) + "</table>")
    else:
        out.append("<p>Not used: none.</p>")
    res = rep.get("residuals")
    if res:
        rows = "".join(f"<tr><td>{_e(x['id'])}</td><td class=num>{_f(x['du_px'], '+.4f')}</td><td class=num>"
                       f"{_f(x['dv_px'], '+.4f')}</td><td class=num>{_f(math.hypot(x['du_px'], x['dv_px']), '.4f')}"
                       "</td></tr>" for x in res)
        out.append(f"<details><summary>Used ({len(res)}), with their residuals (detected &minus; true, px)</summary>"
                   f"<table><tr><th>id</th><th>du</th><th>dv</th><th>|r|</th></tr>{rows}</table></details>")
    if t.get("notes"):
        out.append("<p>Notes:</p><ul>" + "".join(f"<li>{_e(n)}</li>" for n in t["notes"]) + "</ul>")
    return "\n".join(out)


def page(rep, files=()) -> str:
    """The HTML of report dict ``rep``; ``files``: the names written beside report.html
    (overlay.png, projection.png, render.png, failure.txt), which it links where present."""
    files = set(files)
    verdict = "PASS" if rep.get("pass") else "FAIL"
    sections = [_parameters(rep), _overlay(rep, files), _projection(rep, files), _correlation(rep),
                _render_and_timing(rep), _targets(rep)]
    nav = "".join(f'<a href="#{k}">{v}</a>' for k, v in (
        ("parameters", "parameters"), ("overlay", "overlay"), ("projection", "projection"),
        ("correlation", "correlations"), ("render", "render and timings"), ("targets", "targets")))
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        # an empty icon: the browser asks for no favicon.ico, which would log an error
        '<link rel="icon" href="data:,">',
        f"<title>dltlab check: {_e(rep.get('scene', '?'))}: {verdict}</title>",
        f"<style>{STYLE}</style>", "</head>", "<body>", _header(rep, files), f"<nav>{nav}</nav>", *sections,
        "</body>", "</html>", ""])


def minimal_page(rep, command="check", name_key="scene", where="report.json and report.md") -> str:
    """The page of a report that ``page`` cannot format (a bug of ours), or of a run a stage
    of which failed: the name, the verdict and the failures, each read as defensively as it
    can be. ``command`` and ``name_key``: whose report (``dltlab rig`` passes its own);
    ``where``: what holds the rest."""
    name = _e(rep.get(name_key, "?"))
    fails = "".join(f"<li>{_e(f)}</li>" for f in (rep.get("failures") or []))
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><link rel=\"icon\" href=\"data:,\">"
            f"<title>dltlab {command}: {name}</title></head><body>"
            f"<h1>dltlab {command}: {name}</h1><p><b>{'PASS' if rep.get('pass') else 'FAIL'}</b></p>"
            f"<ul>{fails}</ul><p>The full report is in {where}.</p></body></html>\n")


def write(path, rep, files=()):
    """Write ``page(rep, files)`` to ``path``."""
    return write_text(path, page(rep, files))
