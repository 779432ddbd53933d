"""The 3-D view of a run's (or a comparison's) folder: ``view3d.html``, and the same page in report.html."""

from __future__ import annotations

import os
from typing import Any

__all__ = ["VIEW_FILE", "write_view"]

VIEW_FILE = "view3d.html"


def write_view(folder: str, results: dict[str, Any], robots: dict[str, Any] | None = None, *,
               layout: str = "ghost"):
    """Write ``view3d.html`` (:func:`torquelab.plot.view3d`) into ``folder``; None where no arm can be drawn.

    A run with no sample of finite joint positions, or whose robot neither is
    given nor can be rebuilt from its spec (a robot built from a bare
    Pinocchio model), has no view; the others are drawn.

    Parameters
    ----------
    folder : str
    results : dict of str to Result
    robots : dict of str to Robot, optional
        Each run's plant (default: rebuilt from its spec).
    layout : {"ghost", "side"}

    Returns
    -------
    View3D or None
    """
    import numpy as np

    from ..plot import view3d

    robots = dict(robots or {})
    drawable = {}
    for label, res in results.items():
        if len(res.t) < 2 or not np.any(np.all(np.isfinite(res.q), axis=1)):
            continue
        if label not in robots and (res.spec is None or "robot" not in res.spec):
            continue
        drawable[label] = res
    if not drawable:
        return None
    view = view3d(drawable, {k: v for k, v in robots.items() if k in drawable} or None, layout=layout)
    view.save(os.path.join(folder, VIEW_FILE))
    return view
