"""What a resolved experiment names beside itself, copied where it is written: the files of the user's laws.

A controller named ``module:Class`` whose module is a file beside the
experiment (:func:`torquelab.control.find_law`) is found beside the resolved
experiment too once that file is copied there: a run's folder then reruns
the run without the original folder.
"""

from __future__ import annotations

import os

from .._io import atomic_write
from ._build import Built

__all__ = ["copy_law_files"]


def _law_names(block) -> list[str]:
    names = [block.name]
    if block.torque_controller is not None:
        names += _law_names(block.torque_controller)
    return names


def copy_law_files(built: Built, folder: str) -> list[str]:
    """Copy the files of the user's laws that sit beside the experiment (``module:Class``) into ``folder``.

    So that the resolved experiment written there, which names them the same
    way, finds them beside itself: a run's folder reruns without the original
    one. Only single-file modules (``module.py``) are copied; a package beside
    the experiment must be on the Python path to rerun elsewhere.

    Parameters
    ----------
    built : Built
    folder : str
        Existing folder.

    Returns
    -------
    list of str
        The names written in ``folder``.
    """
    from ..control._find import law_file

    written = []
    for name in _law_names(built.experiment.controller):
        module = name.partition(":")[0] if ":" in name else None
        path = law_file(module, built.source_dir) if module else None
        if path is None or os.path.basename(path) == "__init__.py":
            continue
        target = os.path.join(folder, os.path.basename(path))
        if os.path.abspath(target) != path:
            with open(path, "rb") as fh:
                data = fh.read()
            atomic_write(target, lambda fh: fh.write(data))
        written.append(os.path.basename(path))
    return written
