"""The sweep report fits a 1200 px page (issue 19, item 6): in a real headless browser (Debian's chromium),
its tables sit in boxes no wider than the page, and the page itself does not scroll sideways."""

import json
import os
import subprocess
import sys

import pytest

from sweep_helpers import write_sweep

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "cli"))
from test_run_report import BROWSER, BROWSER_TIMEOUT_S  # noqa: E402 - the run report's harness

PAGE_PX = 1200  # the window width the report overflowed
# Reads the layout once loaded and writes it on <body> for --dump-dom (the page's CSP allows inline scripts).
_MEASURE = """<script>
window.addEventListener("load", function () {
  var out = {page: document.documentElement.scrollWidth, view: window.innerWidth, tables: {}};
  var tables = document.getElementsByTagName("table");
  for (var i = 0; i < tables.length; i++) {
    var t = tables[i], box = t.parentElement;
    out.tables[t.id] = {right: t.getBoundingClientRect().right, box: box.getBoundingClientRect().right,
                        overflow: getComputedStyle(box).overflowX};
  }
  document.body.setAttribute("data-layout", JSON.stringify(out));
});
</script></body>"""


def layout(page):
    measured = page.with_name("measured.html")
    measured.write_text(page.read_text().replace("</body>", _MEASURE))
    out = subprocess.run([BROWSER, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run",
                          "--disable-extensions", f"--window-size={PAGE_PX},900", "--virtual-time-budget=10000",
                          "--dump-dom", measured.as_uri()], capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S)
    assert out.returncode == 0, out.stderr[-2000:]
    start = out.stdout.index('data-layout="') + len('data-layout="')
    raw = out.stdout[start:out.stdout.index('"', start)]
    return json.loads(raw.replace("&quot;", '"').replace("&amp;", "&"))


@pytest.mark.skipif(BROWSER is None, reason="no chromium installed (.ci/run installs Debian's)")
def test_the_worst_runs_table_fits_a_1200_px_page(tmp_path):
    from torquelab.cli.main import main

    # every metric, two long parameter names, and rerun commands with a long path: the widest table there is
    path = write_sweep(tmp_path, {"grid": {"controller.bandwidth": [6.0, 12.0],
                                           "controller.damping_ratio": [0.7, 1.0]},
                                  "metrics": ["rms_error", "max_error", "final_error", "settling_time", "overshoot",
                                              "saturation", "effort", "energy", "peak_torque"]}, duration=0.3)
    deep = tmp_path / ("a_long_folder_name_for_the_sweep_output_" * 2)
    assert main(["sweep", str(path), "-o", str(deep / "out"), "--workers", "1"]) == 0
    got = layout(deep / "out" / "report.html")
    assert got["view"] == PAGE_PX
    assert got["page"] <= got["view"], got  # no sideways scroll of the page
    assert "worst" in got["tables"], got
    for name, t in got["tables"].items():
        assert t["box"] <= got["view"], (name, t)  # the table's box ends inside the page
        assert t["overflow"] == "auto", (name, t)  # and whatever does not fit scrolls inside it
    assert got["tables"]["worst"]["right"] <= got["view"], got  # its headers and commands wrap: it fits whole
