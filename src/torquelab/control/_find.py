"""A control law by the name an experiment file gives it: built in, an installed package's, or ``module:Class``.

Three kinds of name, tried in this order:

``PD``, ``ComputedTorque``, ...
    torquelab's own laws (:func:`torquelab.control.available`).
``SlidingMode``
    a law an installed package declares in the ``torquelab.controllers``
    entry point group (``[project.entry-points."torquelab.controllers"]``
    ``SlidingMode = "my_laws:SlidingMode"`` in its ``pyproject.toml``). A
    built-in name is never taken from a package.
``my_laws:SlidingMode``
    the class ``SlidingMode`` of the module ``my_laws``: the file
    ``my_laws.py`` (or the package ``my_laws/``) in the experiment's folder
    where there is one, else the module of that name on ``sys.path``.

Naming a law of the last two kinds runs its module's code, as importing it
does: that is the user's own code, and it is imported only when a file (or
``--set``, ``--controllers``) names it; no other name imports anything.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from typing import Any

__all__ = ["ENTRY_POINT_GROUP", "find_law", "installed_laws", "law_file"]

ENTRY_POINT_GROUP = "torquelab.controllers"
_MODULE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_CLASS = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def installed_laws() -> dict[str, Any]:
    """The entry points of the ``torquelab.controllers`` group, by name (nothing is imported).

    Returns
    -------
    dict
        Name to ``importlib.metadata.EntryPoint`` (its ``value`` is ``module:attr``);
        where two packages give the same name, the first found.
    """
    from importlib.metadata import entry_points

    found: dict[str, Any] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(ep.name, ep)
    return dict(sorted(found.items()))


class _Clash(ValueError):
    """Two files of one module name: the one imported, and the one beside the experiment."""


def _checked(obj: Any, name: str) -> type:
    if not isinstance(obj, type):
        raise ValueError(f"name: {name!r} is not a class of control law (got {type(obj).__name__})")
    if not callable(getattr(obj, "controller", None)):
        raise ValueError(f"name: {name!r} ({obj.__module__}.{obj.__qualname__}) has no controller(t, q, qd, ref, z) "
                         "method: not a control law (see torquelab.control.Controller)")
    return obj


def _user_error(name: str, where: str, exc: BaseException) -> ValueError:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return ValueError(f"name: importing {name!r} ({where}) failed: {type(exc).__name__}: {text[:300]}")


def law_file(module: str, folder: str | os.PathLike | None) -> str | None:
    """The file that ``module`` names next to an experiment in ``folder``, or None.

    ``a.b`` is ``folder/a/b.py`` (or ``folder/a/b/__init__.py``) where
    ``folder/a`` exists; ``a`` is ``folder/a.py`` or ``folder/a/__init__.py``.

    Parameters
    ----------
    module : str
        A dotted module name.
    folder : str or path-like or None
        The experiment's folder.

    Returns
    -------
    str or None
    """
    if folder is None:
        return None
    base = os.path.join(os.fspath(folder), *module.split("."))
    for path in (base + ".py", os.path.join(base, "__init__.py")):
        if os.path.isfile(path):
            return os.path.abspath(path)
    return None


def _import_beside(module: str, path: str, folder: str):
    """Import ``module`` from ``folder`` (its file is ``path``); one already imported from elsewhere is refused."""
    top = module.split(".")[0]
    loaded = sys.modules.get(module)
    if loaded is not None:
        where = getattr(loaded, "__file__", None)
        if where is not None and os.path.abspath(where) == path:
            return loaded
        if where is not None and os.path.isfile(where):
            with open(where, "rb") as a, open(path, "rb") as b:
                if a.read() == b.read():  # a copy of the same file (a run's folder keeps one): the same law
                    return loaded
        raise _Clash(f"name: the module {module!r} is already imported from {where!r}, and the experiment's "
                     f"folder has another {path!r}: rename one of them")
    folder = os.path.abspath(os.fspath(folder))
    sys.path.insert(0, folder)
    try:
        mod = importlib.import_module(module)
    finally:
        try:
            sys.path.remove(folder)
        except ValueError:
            pass
    where = getattr(sys.modules.get(top), "__file__", None)
    if where is not None and not os.path.abspath(where).startswith(folder + os.sep):
        raise _Clash(f"name: the module {top!r} is already imported from {where!r}, and the experiment's folder "
                     f"has another {path!r}: rename one of them")
    return mod


def find_law(name: str, *, folder: str | os.PathLike | None = None) -> type:
    """The class of the control law ``name`` (see the module docstring for the three kinds of name).

    Parameters
    ----------
    name : str
        ``PD`` (built in), an installed package's law (entry point group
        ``torquelab.controllers``), or ``module:Class``.
    folder : str or path-like, optional
        The experiment's folder: ``module:Class`` looks for ``module.py``
        there first.

    Returns
    -------
    type
        The law's class (its constructor takes the gains as keyword arguments,
        and ``model`` where it has such a parameter).

    Raises
    ------
    ValueError
        ``name: ...``: an unknown name (listing the known ones), a malformed
        ``module:Class``, a module that does not import (the exception it
        raised), an attribute that is missing or not a law's class.
    """
    from . import available

    if not isinstance(name, str):
        raise ValueError(f"name: expected a law's name, got {type(name).__name__}")
    builtin = available()
    if name in builtin:
        return builtin[name]
    if ":" not in name:
        installed = installed_laws()
        if name in installed:
            ep = installed[name]
            try:
                obj = ep.load()
            except Exception as exc:  # noqa: BLE001 - the user's package: any failure is theirs, said in one line
                raise _user_error(name, f"entry point {ep.value} of {ENTRY_POINT_GROUP}", exc) from None
            return _checked(obj, name)
        from .._validation import close_match

        extra = f"; installed packages' laws: {sorted(installed)}" if installed else ""
        raise ValueError(f"name: no control law {name!r}; expected one of {sorted(builtin)}{extra}, or a law of "
                         f"your own as module:Class{close_match(name, [*builtin, *installed])}")
    module, _, attr = name.partition(":")
    if not _MODULE.match(module) or not _CLASS.match(attr):
        raise ValueError(f"name: expected module:Class (e.g. my_laws:SlidingMode), got {name!r}")
    path = law_file(module, folder)
    try:
        if path is not None:
            mod = _import_beside(module, path, folder)
        else:
            mod = importlib.import_module(module)
    except _Clash:
        raise
    except ModuleNotFoundError as exc:
        if exc.name is not None and module.startswith(exc.name):
            beside = f" nor {os.path.join(os.fspath(folder), module.replace('.', os.sep))}.py" if folder else ""
            raise ValueError(f"name: no module {module!r} on the Python path{beside} (for {name!r})") from None
        raise _user_error(name, path or "from the Python path", exc) from None
    except Exception as exc:  # noqa: BLE001 - the user's module raised while it was imported
        raise _user_error(name, path or "from the Python path", exc) from None
    if not hasattr(mod, attr):
        raise ValueError(f"name: the module {module!r} ({getattr(mod, '__file__', '?')}) has no {attr!r}")
    return _checked(getattr(mod, attr), name)
