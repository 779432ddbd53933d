"""One full run (plots, animation, report) of a gallery experiment: the files, a bit-identical rerun
from the folder alone, and report.html in a real headless browser (Debian's chromium)."""

import html.parser
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pytest
import yaml

import torquelab as tl
from torquelab.cli.main import main

ROOT = pathlib.Path(__file__).resolve().parents[2]
BROWSER = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
BROWSER_TIMEOUT_S = 120  # a cold chromium start on a loaded 2-core machine


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "run"
    src = ROOT / "examples" / "experiments" / "two_link_urdf.yaml"
    assert main(["run", str(src), "-o", str(out), "--animate", "--set", "duration=0.6",
                 "--set", "reference.duration=0.5"]) == 0
    return out


def test_the_folder_has_every_plot_and_the_animation(full_run):
    for name in ("tracking.png", "torques.png", "voltages.png", "animation.gif", "robot.urdf", "report.html"):
        assert (full_run / name).stat().st_size > 1000, name
    from PIL import Image

    with Image.open(full_run / "animation.gif") as gif:
        assert gif.n_frames > 10
    page = (full_run / "report.html").read_text()
    assert page.count('src="data:image/png;base64,') == 3 and 'src="data:image/gif;base64,' in page
    # nothing to fetch: the only URL is the XHTML namespace name inside the 3-D viewer's script (a name, not a link)
    assert set(re.findall(r"https?://[^\s\"'<>&;]*", page)) <= {"http://www.w3.org/1999/xhtml"}
    assert page.count('<iframe class="torquelab-view3d" srcdoc="') == 1 and (full_run / "view3d.html").is_file()


def test_a_rerun_from_the_folder_alone_is_bit_identical(full_run, tmp_path):
    alone = tmp_path / "alone"
    shutil.copytree(full_run, alone)  # the resolved experiment and its copy of the URDF, nothing else
    assert main(["run", str(alone / "experiment.yaml"), "-o", str(tmp_path / "again"), "--no-plots"]) == 0
    a, b = tl.Result.load(full_run / "result.npz"), tl.Result.load(tmp_path / "again" / "result.npz")
    for name in ("t", "q", "qd", "u", "u_commanded"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    resolved = yaml.safe_load((alone / "experiment.yaml").read_text())
    assert resolved["robot"]["urdf"] == "robot.urdf" and len(resolved["controller"]["kp"]) == 2


class _Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.body, self.rows, self.images, self.in_metrics = {}, 0, 0, False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "body":
            self.body = attrs
        if tag == "table" and attrs.get("id") == "metrics":
            self.in_metrics = True
        if tag == "tr" and self.in_metrics:
            self.rows += 1
        if tag == "img":
            self.images += 1

    def handle_endtag(self, tag):
        if tag == "table":
            self.in_metrics = False


def browse(page: pathlib.Path):
    """(parsed DOM after load, console messages) from headless chromium."""
    out = subprocess.run(
        [BROWSER, "--headless", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox", "--no-first-run", "--disable-extensions",
         "--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000", "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S)
    assert out.returncode == 0, out.stderr[-2000:]
    dom = _Page()
    dom.feed(out.stdout)
    console = [line for line in out.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
    return dom, console


@pytest.mark.skipif(BROWSER is None, reason="no chromium installed (.ci/run installs Debian's)")
def test_the_report_loads_in_a_browser_with_no_errors_and_every_image_decoded(full_run):
    dom, console = browse(full_run / "report.html")
    assert console == []
    assert dom.body.get("data-images") == "decoded", dom.body
    assert dom.body.get("data-views-ready") == "1", dom.body  # the embedded 3-D view built its scene
    assert dom.images == 4 and dom.rows == 1 + 2  # header + one row per joint


@pytest.mark.skipif(BROWSER is None, reason="no chromium installed (.ci/run installs Debian's)")
def test_the_browser_check_catches_a_broken_image_and_a_script_error(full_run, tmp_path):
    page = (full_run / "report.html").read_text()
    page = re.sub(r'src="data:image/png;base64,[^"]{20}', 'src="data:image/png;base64,AAAAAAAAAAAAAAAAAAAA', page,
                  count=1)
    page = page.replace("</body>", "<script>undefinedFunction();</script></body>")
    broken = tmp_path / "broken.html"
    broken.write_text(page)
    dom, console = browse(broken)
    assert dom.body.get("data-images") == "broken"
    assert any("undefinedFunction" in line for line in console), console
