"""report.html: one self-contained page (no network: images inline as base64, styles and script inline).

The page's Content-Security-Policy allows nothing from outside (``default-src
'none'``), so it opens the same offline. A 3-D view (``view3d.html``) is
embedded whole, as an ``<iframe srcdoc>``; once its scene is built it posts a
message, and ``<body data-views-ready>`` counts them. A small inline script checks, once
the page has loaded, that every image decoded (``naturalWidth > 0``) and sets
``data-images="decoded"`` (or ``"broken"``) on ``<body>``: the browser test
reads it back.
"""

from __future__ import annotations

import base64
import math
from html import escape
from typing import Any

__all__ = ["run_report", "compare_report", "table_html"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1100px;
       padding: 0 1em; color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2em; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
.table-wrap { max-width: 100%; overflow-x: auto; }
th, td.text { overflow-wrap: anywhere; } td.text { text-align: left; min-width: 12em; }
.status { padding: 0.6em 0.9em; border-radius: 4px; }
.ok { background: #e6f2ea; border-left: 5px solid #009E73; }
.failed { background: #fbeee6; border-left: 5px solid #D55E00; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9em; color: #555; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
"""

_SCRIPT = """
window.addEventListener("load", function () {
  var images = document.images, ok = true;
  for (var i = 0; i < images.length; i++) {
    if (!(images[i].complete && images[i].naturalWidth > 0)) { ok = false; }
  }
  document.body.setAttribute("data-images", ok ? "decoded" : "broken");
  document.getElementById("image-check").textContent = ok ? "all " + images.length + " images decoded" : "an image failed to decode";
});
window.addEventListener("message", function (event) {  // a 3-D view says when its scene is built
  if (event.data && event.data.torquelabView3d === "ready") {
    var n = parseInt(document.body.getAttribute("data-views-ready") || "0", 10) + 1;
    document.body.setAttribute("data-views-ready", String(n));
  }
});
"""


def _number(x: Any) -> str:
    if isinstance(x, str):
        return escape(x)
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "&ndash;"
    return f"{x:.3g}" if isinstance(x, float) else escape(str(x))


def _cell(v: Any) -> str:
    # text (a command, a message) may wrap anywhere: a long path is one unbreakable word otherwise
    return f'<td class="text">{_number(v)}</td>' if isinstance(v, str) and " " in v else f"<td>{_number(v)}</td>"


def table_html(columns: list[str], rows: list[list[Any]], table_id: str) -> str:
    """An HTML table (numbers to 3 significant digits; nan and inf as a dash) in a box as wide as the page.

    Headers and text cells wrap (a sweep's worst-runs table has a dozen
    columns and its rerun commands); whatever still does not fit scrolls
    inside the box instead of widening the page.
    """
    head = "".join(f"<th>{escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(_cell(v) for v in row) + "</tr>" for row in rows)
    return (f'<div class="table-wrap"><table id="{escape(table_id)}"><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table></div>")


def _image(name: str, caption: str, data: bytes, mime: str = "image/png") -> str:
    b64 = base64.b64encode(data).decode()
    return (f'<figure><img src="data:{mime};base64,{b64}" alt="{escape(caption)}" data-name="{escape(name)}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def _page(title: str, body: str) -> str:
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
        "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">"
        f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{escape(title)}</title>"
        f"<style>{_CSS}</style></head>\n<body data-images=\"pending\">\n{body}\n"
        f"<p id=\"image-check\" class=\"muted\"></p><script>{_SCRIPT}</script></body></html>\n"
    )


def summary_labels(summary: list[dict[str, Any]]) -> list[str]:
    """The controllers of a comparison's summary rows, in order."""
    return [s["controller"] for s in summary]


def _view_section(view, caption_html: str) -> list[str]:
    """The 3-D view in an iframe (its page whole in ``srcdoc``: the report stays one file)."""
    if view is None:
        return []
    notes = "".join(f'<p class="note">{escape(n)}</p>' for n in view.notes)
    return ["<h2>3-D view</h2>", f'<figure id="view3d">{view.iframe(height=520)}'
            f"<figcaption>{caption_html}</figcaption></figure>{notes}"]


def _status(result, failure: str | None) -> str:
    if failure is None:
        return f'<p id="status" class="status ok">Completed: {escape(result.message)}</p>'
    return (f'<div id="status" class="status failed"><b>The run did not complete.</b> '
            f'<span id="failure">{escape(failure)}</span></div>')


def run_report(name: str, description: str, result, rows: list[list[Any]], failure: str | None,
               images: list[tuple[str, str, bytes]], gif: bytes | None, experiment_yaml: str, *,
               notes: list[str] = (), view=None) -> str:
    """The HTML page of one run.

    Parameters
    ----------
    name, description : str
        The experiment's.
    result : Result
        The run.
    rows : list of list
        ``metrics_rows(result)``.
    failure : str or None
        Where and why it failed.
    images : list of (name, caption, png bytes)
        The plots.
    gif : bytes or None
        The animation.
    experiment_yaml : str
        The resolved experiment.
    notes : list of str
        Lines under the metrics (the PD gravity offset prediction).
    view : View3D, optional
        The 3-D view (:func:`torquelab.plot.view3d`), embedded whole.

    Returns
    -------
    str
    """
    from ._run import metric_columns

    columns = metric_columns(result)
    parts = [f"<h1>{escape(name)}</h1>"]
    if description:
        parts.append(f'<p class="description">{escape(description)}</p>')
    parts.append(_status(result, failure))
    span = f"{result.t[0]:g} to {result.t[-1]:g} s" if len(result.t) else "no samples"
    parts.append(f"<p>{len(result.t)} samples, {span}, {escape(result.mode)} mode"
                 + (f", control period {result.control_period:g} s" if result.control_period else "")
                 + f"; {result.nfev} dynamics evaluations.</p>")
    parts.append("<h2>Metrics</h2>")
    if rows:
        parts.append(table_html(columns, rows, "metrics"))
    else:
        parts.append('<table id="metrics"><tr><td>no samples to measure</td></tr></table>')
    parts += [f'<p class="note">{escape(n)}</p>' for n in notes]
    parts += _view_section(view, "The arm along the run: its tool path, the reference path, a red sphere on a "
                           "joint at a position limit. Drag to turn, scroll to zoom; the page is also "
                           "<code>view3d.html</code> in this folder.")
    parts.append("<h2>Plots</h2>")
    parts += [_image(n, c, d) for n, c, d in images]
    if gif is not None:
        parts.append("<h2>Animation</h2>")
        parts.append(_image("animation.gif", "The arm along the run, with the tool's reference path", gif,
                            "image/gif"))
    parts.append("<h2>Experiment</h2><p>The resolved experiment (every default written in); "
                 "<code>torquelab run experiment.yaml</code> in this folder runs it again.</p>")
    parts.append(f"<pre id=\"experiment\">{escape(experiment_yaml)}</pre>")
    return _page(name, "\n".join(parts))


def compare_report(name: str, description: str, summary: list[dict[str, Any]], failures: dict[str, str],
                   images: list[tuple[str, str, bytes]], experiment_yaml: str, *, view=None) -> str:
    """The HTML page of a comparison: one table (a row per controller), overlaid plots.

    Parameters
    ----------
    name, description : str
        The experiment's.
    summary : list of dict
        ``summary_row`` per controller.
    failures : dict
        Label to failure text, for the runs that failed.
    images : list of (name, caption, png bytes)
        The overlaid plots.
    experiment_yaml : str
        The comparison's resolved experiment (every law's block in ``compare``).
    view : View3D, optional
        The runs in one 3-D view (:func:`torquelab.plot.view3d`), embedded whole.

    Returns
    -------
    str
    """
    from ._run import METRIC_COLUMNS

    columns = ["controller", "status"] + [f"worst {c} [{u}]" for c, u in METRIC_COLUMNS[1:]]
    rows = [[s["controller"], s["status"]] + [s[c] for c, _ in METRIC_COLUMNS[1:]] for s in summary]
    parts = [f"<h1>{escape(name)}: comparison</h1>"]
    if description:
        parts.append(f'<p class="description">{escape(description)}</p>')
    if failures:
        items = "".join(f"<li><b>{escape(k)}</b>: {escape(v)}</li>" for k, v in failures.items())
        parts.append(f'<div id="status" class="status failed"><b>Some runs did not complete.</b>'
                     f'<ul id="failure">{items}</ul></div>')
    else:
        parts.append(f'<p id="status" class="status ok">All {len(summary)} runs completed.</p>')
    parts.append("<h2>Metrics</h2><p>The worst joint of each metric; each controller's folder has the "
                 "per-joint table.</p>")
    parts.append(table_html(columns, rows, "metrics"))
    if view is not None:
        labels = ", ".join(escape(str(k)) for k in summary_labels(summary))
        parts += _view_section(view, f"The runs together ({labels}): the first drawn solid, the others "
                               "translucent, each with its tool path. The page is also <code>view3d.html</code> "
                               "in this folder.")
    parts.append("<h2>Plots</h2>")
    parts += [_image(n, c, d) for n, c, d in images]
    parts.append("<h2>Experiment</h2><p>The comparison resolved (every law as it ran, in <code>compare</code>); "
                 "<code>torquelab compare experiment.yaml</code> in this folder runs it again, and each law's "
                 "folder has its own <code>experiment.yaml</code>.</p>")
    parts.append(f"<pre id=\"experiment\">{escape(experiment_yaml)}</pre>")
    return _page(f"{name}: comparison", "\n".join(parts))
