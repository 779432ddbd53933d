"""Checks at the public boundary.

Every public function turns its array arguments into float64 arrays through
these helpers, so that a wrong shape or a non-finite value is reported with the
argument's name, what was expected and what came, never as a traceback from
deep inside NumPy or Pinocchio.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np

F = TypeVar("F", bound=Callable[..., Any])

__all__ = [
    "UnknownArgumentError",
    "strict_kwargs",
    "check_vector",
    "check_matrix",
    "check_positive",
    "check_gain",
    "check_diagonal_gain",
    "check_joint_gain",
    "gain_matrix",
    "check_finite_scalar",
    "check_int",
    "check_kwargs",
    "close_match",
]

_CLOSE_CUTOFF = 0.6  # difflib's default similarity ratio: 'bandwith' -> 'bandwidth', 'PDGravty' -> 'PDGravity'


def close_match(name: Any, options: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the option closest to a mistyped ``name``, or ``""`` when none is close.

    The one "did you mean" of torquelab (fields, laws, robots, poses,
    parameters, keyword arguments): ``difflib.get_close_matches`` with its
    default cutoff, case-insensitively.

    Parameters
    ----------
    name : object
        What was given (anything that is not a string gets ``""``).
    options : iterable of str
        The valid names.

    Returns
    -------
    str
    """
    import difflib

    if not isinstance(name, str):
        return ""
    options = [str(o) for o in options]
    lowered = {o.lower(): o for o in options}
    hit = difflib.get_close_matches(name.lower(), list(lowered), n=1, cutoff=_CLOSE_CUTOFF)
    return f"; did you mean {lowered[hit[0]]!r}?" if hit and lowered[hit[0]] != name else ""


def _describe(value: Any) -> str:
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_vector(value: Any, name: str, n: int | None = None, *, finite: bool = True) -> np.ndarray:
    """Return ``value`` as a new float64 vector of length ``n`` (always a copy).

    A scalar is accepted only when ``n`` is 1. Raises ``ValueError`` naming
    ``name`` when the shape is wrong, an entry is not a real number (booleans
    and strings are refused) or not finite.
    """
    try:
        arr = _real_array(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}: expected a vector of {n if n is not None else 'any number of'} real numbers, "
            f"got {_describe(value)}"
        ) from None
    if arr.ndim == 0 and n == 1:
        arr = arr.reshape(1)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        expected = f"({n},)" if n is not None else "(k,)"
        raise ValueError(f"{name}: expected shape {expected}, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, got {arr.tolist()}")
    return arr


def check_matrix(value: Any, name: str, shape: tuple[int, int], *, finite: bool = True) -> np.ndarray:
    """Return ``value`` as a new float64 matrix of the given shape (always a copy)."""
    try:
        arr = _real_array(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a {shape} matrix of real numbers, got {_describe(value)}") from None
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got shape {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, got {arr.tolist()}")
    return arr


def _real_array(value: Any) -> np.ndarray:
    """A float64 copy of ``value``; TypeError for booleans, strings and complex numbers."""
    raw = np.asarray(value)
    if raw.dtype.kind == "O":
        # an object array converts "1" and None to numbers: only real numbers may come through
        for item in raw.flat:
            if isinstance(item, (bool, np.bool_)) or not isinstance(item, (int, float, np.integer, np.floating)):
                raise TypeError(f"an entry of type {type(item).__name__}")
    elif raw.dtype.kind not in "fiu":
        raise TypeError(f"dtype {raw.dtype}")
    return np.array(raw, dtype=np.float64)


def check_finite_scalar(value: Any, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a finite float, optionally required > 0 or >= 0."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not np.isscalar(value) and np.ndim(value) != 0:
        raise ValueError(f"{name}: expected a real number, got {_describe(value)}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a real number, got {_describe(value)}") from None
    if not np.isfinite(x):
        raise ValueError(f"{name}: expected a finite number, got {x}")
    if positive and x <= 0:
        raise ValueError(f"{name}: expected a number > 0, got {x}")
    if nonnegative and x < 0:
        raise ValueError(f"{name}: expected a number >= 0, got {x}")
    return x


def check_int(value: Any, name: str, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``value`` as an int (booleans, floats and strings refused), within the bounds given."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected an int, got {_describe(value)}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name}: expected an int >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name}: expected an int <= {maximum}, got {value}")
    return value


def check_positive(value: Any, name: str, n: int | None = None, *, allow_zero: bool = False) -> np.ndarray:
    """Return a float64 vector whose entries are all > 0 (or >= 0)."""
    arr = check_vector(value, name, n)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        rel = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}: expected every entry {rel}, got {arr.tolist()}")
    return arr


def check_gain(value: Any, name: str, n: int | None = None, *, allow_zero: bool = False) -> np.ndarray:
    """Return a diagonal gain as a float64 vector.

    A scalar is broadcast to every joint (to length ``n``, or length 1 when
    ``n`` is not known yet); a vector must have length ``n``.
    """
    try:
        arr = _real_array(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a positive scalar or a vector of gains, got {_describe(value)}") from None
    if arr.ndim == 0:
        arr = np.full(n if n is not None else 1, float(arr))
    return check_positive(arr, name, n, allow_zero=allow_zero)


_OFF_DIAGONAL_TOL = 1e-12  # relative to the largest diagonal entry: round-off of a product, not a coupling


def check_diagonal_gain(value: Any, name: str, n: int | None = None) -> np.ndarray:
    """Return an independent-joint gain as a float64 vector, shape (n,): a scalar, a vector or a diagonal matrix.

    The lecture writes K_P and K_D as matrices; laws that close one loop per
    joint (PD, PD + gravity, PID, computed torque) take a diagonal one as its
    diagonal. A matrix with off-diagonal entries (beyond round-off,
    ``_OFF_DIAGONAL_TOL``) is refused: such a gain couples the joints, which
    these laws' compiled steps (one gain per joint) do not do; the robust,
    adaptive and passivity-based laws and the task-space laws take full
    symmetric positive definite gains.

    Parameters
    ----------
    value : float, array_like shape (n,), or array_like shape (n, n)
        The gain, every entry of its diagonal > 0.
    name : str
        The argument's name, for messages.
    n : int, optional
        The number of joints, when known.

    Returns
    -------
    ndarray, shape (n,) (shape (1,) for a scalar when ``n`` is None)
    """
    try:
        arr = _real_array(value)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.ndim == 2:
        m = arr.shape[0]
        if arr.shape != (m, m) or (n is not None and m != n):
            size = n if n is not None else "n"
            raise ValueError(f"{name}: expected a scalar, a vector of {size} gains or a diagonal ({size}, {size}) "
                             f"matrix, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: expected finite values, got {arr.tolist()!r:.80}")
        diag = np.diag(arr).copy()
        off = np.abs(arr - np.diag(diag)).max() if m > 1 else 0.0
        if off > _OFF_DIAGONAL_TOL * max(float(np.abs(diag).max()), np.finfo(float).tiny):
            raise ValueError(f"{name}: expected a diagonal matrix (one gain per joint: this law closes independent "
                             f"joint loops), got off-diagonal entries up to {off:.3g}; PD, PDGravity, "
                             "ComputedTorque and the robust, adaptive and passivity-based laws take coupled "
                             "(symmetric positive definite) gains")
        value = diag
    return check_gain(value, name, n)


def check_joint_gain(value: Any, name: str, n: int | None = None) -> np.ndarray:
    """Return a joint-space gain: a vector, shape (n,), or a symmetric positive definite matrix, shape (n, n).

    A scalar, a vector or a diagonal matrix is one gain per joint and comes
    back as the vector (:func:`check_diagonal_gain`); a matrix with
    off-diagonal entries (beyond round-off) couples the joints and must be
    symmetric (to ``_OFF_DIAGONAL_TOL`` of its largest entry; it is then
    symmetrised) and positive definite, as the lecture's K_P and K_D are.

    Parameters
    ----------
    value : float, array_like shape (n,), or array_like shape (n, n)
    name : str
        The argument's name, for messages.
    n : int, optional
        The number of joints, when known.

    Returns
    -------
    ndarray, shape (n,) or (n, n)
    """
    try:
        arr = _real_array(value)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] < 2 \
            or not np.all(np.isfinite(arr)):
        return check_diagonal_gain(value, name, n)
    m = arr.shape[0]
    scale = float(np.abs(arr).max())
    if np.abs(arr - np.diag(np.diag(arr))).max() <= _OFF_DIAGONAL_TOL * max(scale, np.finfo(float).tiny):
        return check_diagonal_gain(value, name, n)
    if n is not None and m != n:
        raise ValueError(f"{name}: expected a scalar, a vector of {n} gains or an ({n}, {n}) matrix, got shape "
                         f"{arr.shape}")
    asym = float(np.abs(arr - arr.T).max())
    if asym > _OFF_DIAGONAL_TOL * scale:
        raise ValueError(f"{name}: expected a symmetric positive definite matrix, got one with |K - K'| up to "
                         f"{asym:.3g}")
    sym = 0.5 * (arr + arr.T)
    low = float(np.linalg.eigvalsh(sym)[0])
    if not low > 0.0:
        raise ValueError(f"{name}: expected a symmetric positive definite matrix, got smallest eigenvalue {low:.3g}")
    return np.ascontiguousarray(sym)


def gain_matrix(gain: np.ndarray, n: int) -> np.ndarray:
    """The (n, n) matrix of a gain from :func:`check_joint_gain` (a vector or a scalar-length one: diagonal)."""
    gain = np.asarray(gain, dtype=float)
    if gain.ndim == 2:
        return gain
    return np.diag(np.broadcast_to(gain, (n,)).astype(float))


class UnknownArgumentError(ValueError, TypeError):
    """An unknown keyword argument (a ``ValueError``, and a ``TypeError`` as Python raises)."""


def check_kwargs(kwargs: dict[str, Any], allowed: Iterable[str], where: str) -> None:
    """Raise ``UnknownArgumentError`` for keyword arguments that ``where`` does not take."""
    allowed = set(allowed)
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise UnknownArgumentError(
            f"{where}: unknown keyword argument(s) {unknown}; expected some of {sorted(allowed)}"
            + "".join(close_match(u, allowed) for u in unknown)
        )


def strict_kwargs(func: F) -> F:
    """Make an unknown keyword argument raise ``UnknownArgumentError`` naming it.

    Python itself raises a bare ``TypeError``; torquelab promises a
    ``ValueError`` that lists what the function accepts.
    """
    sig = inspect.signature(func)
    names = frozenset(
        p.name for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    )
    where = func.__qualname__

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if kwargs and not names.issuperset(kwargs):
            check_kwargs(kwargs, names - {"self", "cls"}, where)
        return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


MAX_NAME = 100  # characters of a name that becomes a file or folder name (labels, experiment and sweep names)


def check_plain_name(value: Any, name: str) -> str:
    """Return ``value``, a name that becomes one plain file or folder name, or raise naming ``name``.

    Refused: not text, empty, ``.`` or ``..``, a ``/`` or ``\\``, a control
    character (NUL, newline), leading or trailing spaces, longer than
    ``MAX_NAME`` characters. So nothing named by it is ever written outside
    the folder it is meant for.
    """
    if not isinstance(value, str):
        raise ValueError(f"{name}: expected a name (text), got {_describe(value)}")
    bad = None
    if not value:
        bad = "it is empty"
    elif value in (".", ".."):
        bad = "it names a folder"
    elif "/" in value or "\\" in value:
        bad = "it has a path separator"
    elif any(ord(c) < 32 or ord(c) == 127 for c in value):
        bad = "it has a control character"
    elif value != value.strip():
        bad = "it starts or ends with a space"
    elif len(value) > MAX_NAME:
        bad = f"it is longer than {MAX_NAME} characters"
    if bad is not None:
        raise ValueError(f"{name}: expected a plain name (it becomes a file or folder name: no '/' or '\\', "
                         f"not '.' or '..', at most {MAX_NAME} characters), got {value[:60]!r}: {bad}")
    return value
