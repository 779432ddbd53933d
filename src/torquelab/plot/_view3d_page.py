"""The page of a 3-D view: meshcat's viewer script inlined, the packed commands, the controls and the probe.

See :mod:`._view3d` for the scene; this module only writes the HTML around it.
"""

from __future__ import annotations

import json
import os
from html import escape

from ._style import PALETTE, SATURATED_COLOR

__all__ = ["view3d_page", "PATH_COLORS", "LIMIT_COLOR"]

PATH_COLORS = (PALETTE[0], "#404040")  # actual, reference: as the plots draw a run and its reference
LIMIT_COLOR = int(SATURATED_COLOR.lstrip("#"), 16)  # a joint at a position limit: the plots' colour of a limit


def _viewer_js() -> str:
    import meshcat

    path = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist", "main.min.js")
    with open(path, encoding="utf-8") as fh:
        return fh.read().replace("</script", "<\\/script")


_CSS = """
html, body { margin: 0; height: 100%; overflow: hidden; font-family: system-ui, sans-serif; font-size: 14px; }
#tl-bar { display: flex; gap: 0.6em; align-items: center; padding: 0.3em 0.6em; background: #f4f4f4;
          border-bottom: 1px solid #ddd; flex-wrap: wrap; }
#tl-time { flex: 1; min-width: 10em; } #tl-label { font-variant-numeric: tabular-nums; min-width: 7em; }
.tl-key { display: inline-block; width: 1.4em; height: 0.25em; vertical-align: middle; margin-right: 0.2em; }
#tl-notes { padding: 0.2em 0.6em; color: #8a3b00; } #tl-notes:empty { display: none; }
#meshcat-pane { position: relative; width: 100%; height: calc(100% - 2.6em); overflow: hidden; }
#tl-bar { border-top: 1px solid #ddd; border-bottom: none; }
#tl-probe { display: none; }
"""

_SCRIPT = """
(function () {
  var pane = document.getElementById("meshcat-pane");
  var viewer = new MeshCat.Viewer(pane);
  window.torquelabViewer = viewer;
  var INFO = JSON.parse(document.getElementById("tl-info").textContent);
  COMMANDS.forEach(function (b64) {
    var s = atob(b64), bytes = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) { bytes[i] = s.charCodeAt(i); }
    viewer.handle_command_bytearray(bytes);
  });
  viewer.controls.target.fromArray(INFO.target);  // turn about the middle of the motion, not the world origin
  viewer.controls.update();
  var anim = viewer.animator, slider = document.getElementById("tl-time");
  var label = document.getElementById("tl-label"), button = document.getElementById("tl-play");
  anim.pause();
  function show(t) { slider.value = t; label.textContent = "t = " + (t + INFO.t0).toFixed(3) + " s"; }
  function seek(t) {
    t = Math.max(0, Math.min(INFO.duration, t));
    anim.actions.forEach(function (a) { a.enabled = true; a.paused = false; a.play(); });
    anim.seek(t);
    show(t);
  }
  function now() { return anim.actions.reduce(function (m, a) { return Math.max(m, a.time); }, 0); }
  var wasPlaying = false;
  function tick() {
    if (anim.playing) { show(now()); }
    else if (wasPlaying) { seek(INFO.duration); button.textContent = "play"; }
    wasPlaying = anim.playing;
    requestAnimationFrame(tick);
  }
  button.addEventListener("click", function () {
    if (anim.playing) { anim.pause(); button.textContent = "play"; return; }
    if (parseFloat(slider.value) >= INFO.duration - 1e-9) { seek(0); }
    anim.actions.forEach(function (a) { a.paused = false; });
    anim.play();
    button.textContent = "pause";
  });
  slider.addEventListener("input", function () { if (anim.playing) { anim.pause(); button.textContent = "play"; }
                                                 seek(parseFloat(slider.value)); });
  var hash = {};
  location.hash.replace(/^#/, "").split("&").forEach(function (kv) {
    var p = kv.split("="); if (p[0]) { hash[p[0]] = decodeURIComponent(p[1] || ""); }
  });
  var start = hash.t !== undefined ? parseFloat(hash.t) : (INFO.live ? INFO.duration : 0);
  seek(start);
  if (INFO.live) {  // a live page reloads every second: keep the camera where the user turned it
    try {
      var kept = JSON.parse(sessionStorage.getItem("torquelab-live-camera") || "null");
      if (kept) { viewer.camera.position.fromArray(kept.p); viewer.controls.target.fromArray(kept.t);
                  viewer.controls.update(); viewer.set_dirty(); }
      window.addEventListener("beforeunload", function () {
        sessionStorage.setItem("torquelab-live-camera", JSON.stringify(
          {p: viewer.camera.position.toArray(), t: viewer.controls.target.toArray()}));
      });
    } catch (e) { /* no session storage (a file: page in some browsers): the camera resets */ }
  }
  if (hash.probe !== undefined) {
    var out = {};
    hash.probe.split(",").forEach(function (text) {
      var t = parseFloat(text);
      seek(t);
      viewer.scene.updateMatrixWorld(true);
      // in the world frame of the run (meshcat turns its whole scene to three.js's y-up: undo that)
      var inv = new MeshCat.THREE.Matrix4().copy(viewer.scene.matrixWorld).invert();
      out[text] = INFO.runs.map(function (run) {
        var p = new MeshCat.THREE.Vector3().setFromMatrixPosition(viewer.scene_tree.find(run.tool).object.matrixWorld);
        p.applyMatrix4(inv);
        var shown = Object.keys(run.limits || {}).filter(function (k) {
          return viewer.scene_tree.find(run.limits[k]).object.visible;
        });
        return {tool: [p.x, p.y, p.z], at_limit: shown.map(Number)};
      });
    });
    seek(start);
    document.getElementById("tl-probe").textContent = JSON.stringify(out);
  }
  requestAnimationFrame(tick);
  document.body.setAttribute("data-view3d", "ready");
  if (window.parent !== window) { window.parent.postMessage({torquelabView3d: "ready"}, "*"); }
})();
"""


def view3d_page(commands: list[str], runs: list[dict], notes: list[str], duration: float, t0: float,
                title: str, *, live: bool = False, target=(0.0, 0.0, 0.0)) -> str:
    """The HTML page: meshcat's viewer, the packed commands, the controls.

    Parameters
    ----------
    commands : list of str
        base64 msgpack meshcat commands, replayed in order.
    runs : list of dict
        ``{"label", "tool": meshcat path entries of its tool triad, "frames", "limits": {joint index: path
        entries of its at-a-limit sphere}}`` per run.
    notes : list of str
        Shown above the view.
    duration : float
        [s] the animation's length.
    t0 : float
        [s] the run time at animation time 0 (shown in the time label).
    title : str
    target : sequence of 3 float
        Where the camera looks and turns about, in three.js's y-up frame [m].
    live : bool
        A page of a run still simulating (``torquelab run --live``): it reloads
        itself every second, opens at its last sample and keeps the camera
        across reloads.

    Returns
    -------
    str
    """
    info = json.dumps({"duration": duration, "t0": t0, "runs": runs, "live": bool(live),
                       "target": [float(x) for x in target]}).replace("</", "<\\/")
    legend = (f'<span><span class="tl-key" style="background:{PATH_COLORS[0]}"></span>tool path</span>'
              f'<span><span class="tl-key" style="background:{PATH_COLORS[1]}"></span>reference</span>'
              f'<span><span class="tl-key" style="background:#{LIMIT_COLOR:06x}"></span>joint at a limit</span>')
    if len(runs) > 1:
        legend += "<span>runs: " + ", ".join(escape(r["label"]) for r in runs) + "</span>"
    note_html = "".join(f"<div class=\"tl-note\">{escape(n)}</div>" for n in notes)
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data: blob:; "
        "style-src 'unsafe-inline'; script-src 'unsafe-inline'\">"
        + ('<meta http-equiv="refresh" content="1">' if live else "") +
        f"<title>{escape(title)}</title><style>{_CSS}</style></head>\n<body data-view3d=\"loading\">\n"
        f'<div id="tl-notes">{note_html}</div>\n<div id="meshcat-pane"></div>\n'
        f'<div id="tl-bar"><button id="tl-play" type="button">play</button>'
        f'<input id="tl-time" type="range" min="0" max="{duration!r}" step="any" value="0" '
        f'aria-label="time"><span id="tl-label">t = {t0:.3f} s</span>{legend}</div>\n'
        '<pre id="tl-probe"></pre>\n'
        f'<script type="application/json" id="tl-info">{info}</script>\n'
        f"<script>{_viewer_js()}</script>\n"
        f"<script>var COMMANDS = {json.dumps(commands)};</script>\n<script>{_SCRIPT}</script>\n"
        "</body></html>\n"
    )
