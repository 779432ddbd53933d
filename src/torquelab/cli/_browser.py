"""Opening a page in the user's browser, and saying so plainly where there is none (a headless machine)."""

from __future__ import annotations

import os
import sys

__all__ = ["has_display", "open_page"]


def has_display(environ=None) -> bool:
    """Whether a browser window can open here: a desktop session (macOS, Windows) or an X/Wayland display.

    Parameters
    ----------
    environ : mapping, optional
        The environment (default ``os.environ``).

    Returns
    -------
    bool
    """
    env = os.environ if environ is None else environ
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def open_page(path: str, what: str, *, environ=None) -> bool:
    """Open ``path`` in the browser (``webbrowser``); with no display, or no browser, print where it is instead.

    Never raises for want of a display or a browser: it says so on stderr.

    Parameters
    ----------
    path : str
        An HTML file.
    what : str
        What the page is, for the message ("the 3-D view").
    environ : mapping, optional
        The environment (default ``os.environ``).

    Returns
    -------
    bool
        True when a browser was asked to open it.
    """
    import pathlib
    import webbrowser

    page = os.path.abspath(path)
    if not has_display(environ):
        print(f"no display here (headless: neither DISPLAY nor WAYLAND_DISPLAY is set): {what} is {page}; "
              "open it in a browser on a machine with a screen (it is one self-contained file)", file=sys.stderr)
        return False
    try:
        opened = webbrowser.open(pathlib.Path(page).as_uri())
    except webbrowser.Error:
        opened = False
    if not opened:
        print(f"no web browser found to open {what}: it is {page}", file=sys.stderr)
        return False
    print(f"{what} opened in your browser: {page}")
    return True
