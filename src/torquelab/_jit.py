"""numba for torquelab's compiled code: one decorator, and a cache that knows what a function calls.

Every compiled function of torquelab (the rigid-body kernels, the laws' steps,
the references, the loop) is decorated with :data:`jit`: ``numba.njit`` with
``cache=True`` and ``nogil=True``. numba's on-disk cache keys a function on the
content of the file that defines it, not on the files of the functions it
calls, so a loop cached in one file would keep an old copy of a kernel changed
in another. a cache locator of its own (``_stamped``) closes that gap: for a function whose
module uses torquelab's compiled code (torquelab's own modules and a user's
law module that imports the kernels), the cache's source stamp is the file's
own stamp plus a digest of every torquelab file that holds compiled code
(:data:`COMPILED_MODULES`), so a change in any of them recompiles everything
that may have inlined or linked it. A user's law in a file of its own is keyed
on its file and on torquelab's kernels alike.

The compiled loop calls a law's step and a reference's evaluator through
numba's first-class function type, so the loop is compiled once per layout of
a law's parameters and each law, reference and kernel once by itself: only
what a run uses is compiled (``docs/speed.md`` says what each first call costs).
"""

from __future__ import annotations

import functools
import hashlib
import os
import warnings

__all__ = ["jit", "COMPILED_MODULES", "locator_active"]

try:  # numba is a dependency; a broken install still leaves the general loop
    import numba
    from numba import njit
    from numba.core import caching as _caching
    from numba.core.errors import NumbaExperimentalFeatureWarning
except ImportError:  # pragma: no cover - numba is in the install command
    numba = None

_HERE = os.path.dirname(os.path.abspath(__file__))
# every file of torquelab that defines compiled code (relative to the package); tests check the list is complete
COMPILED_MODULES = (
    "_jit.py",
    "_compiled_linalg.py",
    "robot/_compiled_dynamics.py",
    "robot/_compiled_kinematics.py",
    "robot/_compiled_euler.py",
    "robot/compiled.py",
    "trajectory/_compiled.py",
    "control/_compiled.py",
    "control/_compiled_projection.py",
    "control/_task.py",
    "control/pd.py",
    "control/pid.py",
    "control/computed_torque.py",
    "control/open_loop.py",
    "control/voltage.py",
    "control/robust.py",
    "control/adaptive.py",
    "control/task_space.py",
    "control/combinators.py",
    "sim/_compiled_loop.py",
)


@functools.cache
def _digest() -> str:
    """sha256 of the compiled files' contents (read once per process)."""
    h = hashlib.sha256()
    for rel in COMPILED_MODULES:
        path = os.path.join(_HERE, rel)
        h.update(rel.encode())
        try:
            with open(path, "rb") as f:
                h.update(f.read())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()


def _uses_torquelab(py_func) -> bool:
    """Is ``py_func`` torquelab's, or does its module hold a torquelab compiled function or module?"""
    module = getattr(py_func, "__module__", "") or ""
    if module == "torquelab" or module.startswith("torquelab."):
        return True
    for value in list(getattr(py_func, "__globals__", {}).values()):
        owner = getattr(getattr(value, "py_func", None), "__module__", None) or getattr(value, "__name__", None)
        if isinstance(owner, str) and (owner == "torquelab" or owner.startswith("torquelab.")):
            return True
    return False


if numba is not None:
    warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning)

    def _stamped(base):
        """``base`` (a numba locator class) for torquelab's functions, its stamp with the compiled sources' digest."""

        class Locator(base):
            def get_source_stamp(self):
                return (super().get_source_stamp(), _digest())

            @classmethod
            def from_function(cls, py_func, py_file):
                if not _uses_torquelab(py_func):
                    return None
                return super().from_function(py_func, py_file)

        Locator.__name__ = Locator.__qualname__ = "Dependency" + base.__name__
        return Locator

    # numba's own order: a NUMBA_CACHE_DIR first, then __pycache__ beside the file, then the per-user folder
    _LOCATORS = [_stamped(c) for c in (_caching.UserProvidedCacheLocator, _caching.InTreeCacheLocator,
                                       _caching.UserWideCacheLocator)]
    _impl = getattr(_caching, "CacheImpl", getattr(_caching, "_CacheImpl", None))
    _classes = getattr(_impl, "_locator_classes", None)
    if isinstance(_classes, list) and not any(c.__name__.startswith("Dependency") for c in _classes):
        _classes[0:0] = _LOCATORS

    jit = functools.partial(njit, cache=True, nogil=True)
else:  # pragma: no cover
    def jit(*args, **kwargs):
        def wrap(f):
            return f
        return wrap(args[0]) if args and callable(args[0]) else wrap


def locator_active() -> bool:
    """Is torquelab's dependency-aware cache locator installed in numba (tests check it)?"""
    if numba is None:
        return False
    classes = getattr(getattr(_caching, "CacheImpl", getattr(_caching, "_CacheImpl", None)), "_locator_classes", [])
    return any(c.__name__ == "DependencyInTreeCacheLocator" for c in classes)
