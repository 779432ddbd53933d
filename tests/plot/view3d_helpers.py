"""Runs to view (built directly: the view reads only t, q, the reference and the robot's spec) and headless chromium."""

import pathlib
import shutil
import subprocess

import numpy as np

import torquelab as tl

BROWSER = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
BROWSER_TIMEOUT_S = 120  # a cold chromium start on a loaded 2-core machine
# No network: every host name resolves nowhere and every connection goes to a closed port (the page's own
# Content-Security-Policy already forbids fetching; this makes a page that tried fail loudly, not slowly).
OFFLINE = ["--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9", "--proxy-bypass-list=<-loopback>"]
# WebGL without a GPU: chromium's software rasterizer (SwiftShader, through ANGLE)
WEBGL = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def joint_run(robot, q, t, *, q_des=None):
    """A Result of ``robot`` along ``q`` at ``t`` (its spec names the robot, as a simulated run's does)."""
    T, n = q.shape
    zeros = np.zeros((T, n))
    q_des = q if q_des is None else q_des
    return tl.Result(t=t, q=q, qd=zeros, u=zeros, u_commanded=zeros, z=np.zeros((T, 0)),
                     reference={"q": q_des, "qd": zeros, "qdd": zeros}, success=True, message="",
                     spec={"robot": robot.spec()})


def sweep_q(robot, t, *, amplitude=0.6):
    """Joint motions that differ per joint: q_k(t) = amplitude sin(omega_k t + phase_k) around the mid pose."""
    n = robot.n
    lower, upper = robot.position_limits
    finite = np.isfinite(lower) & np.isfinite(upper)
    mid = np.zeros(n)
    mid[finite] = (lower[finite] + upper[finite]) / 2  # a joint without limits turns about 0
    k = np.arange(n)
    return mid + amplitude * np.sin(np.outer(t, 1.0 + 0.3 * k) + 0.5 * k)


def chromium(page: pathlib.Path, fragment: str = "", *, screenshot: pathlib.Path | None = None,
             size=(800, 600)) -> subprocess.CompletedProcess:
    """Headless chromium on ``page#fragment``, offline, with WebGL: its DOM after load (or a screenshot)."""
    what = [f"--screenshot={screenshot}", f"--window-size={size[0]},{size[1]}"] if screenshot else ["--dump-dom"]
    url = page.as_uri() + (f"#{fragment}" if fragment else "")
    out = subprocess.run(
        [BROWSER, "--headless", "--no-sandbox", "--no-first-run", "--disable-extensions", "--enable-logging=stderr",
         "--v=0", "--virtual-time-budget=10000", *WEBGL, *OFFLINE, *what, url],
        capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S)
    assert out.returncode == 0, out.stderr[-2000:]
    return out


def console_errors(stderr: str) -> list[str]:
    """The page's console messages and uncaught errors in chromium's log."""
    return [line for line in stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
