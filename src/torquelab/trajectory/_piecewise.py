"""Piecewise-polynomial joint trajectories: the one evaluator behind cubic,
quintic, minimum-jerk, trapezoidal and via-point references."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import check_finite_scalar, check_vector
from ._reference import Reference, Trajectory

__all__ = ["PiecewisePolynomial", "MAX_SEGMENTS"]

#: The most segments a piecewise-polynomial trajectory (and so a via-point one, one segment per pair
#: of points) may have, checked before its tables are built. Each segment of degree d for n joints
#: keeps about 64 (d + 1) n bytes of tables (the coefficients, their derivatives and the compiled
#: evaluator's copy), so at the cap a cubic for 6 joints takes ~150 MB; a planned path has tens to
#: thousands of via points, and 10^5 is a 100 s recording at 1 kHz. 10^7 points would need GiB.
MAX_SEGMENTS = 100_000


def check_segments(count: int, name: str, what: str) -> None:
    """Refuse more than ``MAX_SEGMENTS`` segments before anything of their size is allocated."""
    if count > MAX_SEGMENTS:
        raise ValueError(f"{name}: expected at most MAX_SEGMENTS = {MAX_SEGMENTS} {what}, got {count} "
                         "(the trajectory's tables grow as 64 (d + 1) n bytes per segment)")


def _kind(value) -> str:
    """What a value is, briefly, for a message."""
    dtype = getattr(value, "dtype", None)
    return f"a {type(value).__name__}" + (f" of dtype {dtype}" if dtype is not None else f" ({value!r:.40})")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


class PiecewisePolynomial(Trajectory):
    """A joint trajectory made of polynomial segments.

    On segment ``k``, ``breaks[k] <= t <= breaks[k + 1]``, joint ``j`` follows
    ``q_j(t) = sum_i coefficients[k, i, j] * (t - breaks[k])**i``. Before
    ``breaks[0]`` the trajectory holds the position at ``breaks[0]`` and after
    ``breaks[-1]`` (its ``duration``) the position at ``breaks[-1]``, both with
    zero velocity and acceleration. The segments themselves are evaluated on
    the closed interval, so ``traj(breaks[0])`` and ``traj(duration)`` return
    the polynomial's boundary velocity and acceleration even where they are
    not zero.

    Most users get one from :func:`cubic`, :func:`quintic`,
    :func:`minimum_jerk`, :func:`trapezoidal` or :func:`via_points`.

    Parameters
    ----------
    breaks : array_like, shape (K + 1,)
        Segment boundaries [s], strictly increasing, ``breaks[0] >= 0``;
        K <= ``MAX_SEGMENTS`` (100,000).
    coefficients : array_like, shape (K, d + 1, n)
        Polynomial coefficients in ascending powers of the time since the
        start of the segment [rad / s^i or m / s^i]; ``d`` is the degree.
        They are refused (``ValueError``) where q, qd or qdd could exceed
        ``float64``'s largest value over 16 somewhere on a segment, or a
        segment is so long that its ``d``-th power of time overflows: no
        evaluation returns inf or NaN.
    label : str, optional
        What ``repr`` shows (the factories put the call that built it here).

    Attributes
    ----------
    n : int
        Number of joints.
    degree : int
        Polynomial degree ``d``.
    duration : float
        ``breaks[-1]`` [s]: the end point is held from then on.
    breaks : ndarray, shape (K + 1,)
        Read-only copy of ``breaks``.
    coefficients : ndarray, shape (K, d + 1, n)
        Read-only copy of ``coefficients``.
    q_start, q_end : ndarray, shape (n,)
        Positions at ``breaks[0]`` and at ``duration`` [rad or m].
    """

    def __init__(self, breaks, coefficients, *, label: str | None = None) -> None:
        if np.ndim(breaks) == 1:
            check_segments(len(breaks) - 1, "breaks", "segments (boundaries minus one)")
        breaks = check_vector(breaks, "breaks")
        try:
            raw = np.asarray(coefficients)
            if raw.dtype.kind not in "fiuO":  # booleans, strings, complex numbers
                raise TypeError(f"dtype {raw.dtype}")
            c = np.array(raw, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f"coefficients: expected a (K, d + 1, n) array of real numbers, got {_kind(coefficients)}"
            ) from None
        if label is not None and not isinstance(label, str):
            raise ValueError(f"label: expected a str or None, got {_kind(label)}")
        if breaks.shape[0] < 2:
            raise ValueError(f"breaks: expected at least 2 segment boundaries, got {breaks.shape[0]}")
        if breaks[0] < 0:
            raise ValueError(f"breaks: expected breaks[0] >= 0 (time starts at 0), got {breaks[0]}")
        if np.any(np.diff(breaks) <= 0):
            raise ValueError(f"breaks: expected strictly increasing times, got {breaks.tolist()}")
        K = breaks.shape[0] - 1
        if c.ndim != 3 or c.shape[0] != K or c.shape[1] < 1 or c.shape[2] < 1:
            raise ValueError(f"coefficients: expected shape ({K}, d + 1, n), got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError(f"coefficients: expected finite values, got {np.count_nonzero(~np.isfinite(c))} that are not")
        deriv = _derivatives(c)
        problem = _overflow(breaks, deriv)
        if problem is not None:
            raise ValueError(f"coefficients: expected {problem.expected('segments')}, got {problem.came}")
        self.n = c.shape[2]
        self.degree = c.shape[1] - 1
        self.breaks = _readonly(breaks)
        self.coefficients = _readonly(c)
        self.duration = float(breaks[-1])
        self._label = label
        self.label = label  # the constructor argument, kept so that spec() can rebuild the trajectory
        self._breaks = breaks.tolist()
        self._t0 = self._breaks[0]
        self._K = K
        # Per segment, one (3 n, d + 1) matrix whose row r n + j holds the
        # coefficients of the r-th derivative of joint j (ascending powers,
        # zero-padded), for the end value held after the last segment; the
        # evaluation is the compiled evaluator's (trajectory._compiled.piecewise).
        d = self.degree
        self._stacked = np.ascontiguousarray(deriv.transpose(1, 0, 3, 2).reshape(K, 3 * self.n, d + 1))
        self._powers = np.arange(d + 1, dtype=np.float64)
        q_start = c[0, 0]
        q_end = self._segment(K - 1, self._breaks[-1] - self._breaks[-2])[0]
        self.q_start = _readonly(q_start)
        self.q_end = _readonly(q_end)

    def _segment(self, k: int, tau: float) -> np.ndarray:
        return self._stacked[k].dot(tau ** self._powers).reshape(3, self.n)

    def compiled(self, n: int, t_final: float):
        """``(evaluate, data)`` for the compiled loop (see ``trajectory._compiled``), or None: not compiled."""
        from . import _compiled

        if not _compiled.exact(self, PiecewisePolynomial):
            return None
        return self._evaluator()

    def _evaluator(self):
        from . import _compiled

        return _compiled.piecewise, _compiled.piecewise_data(self.coefficients, self.breaks, self.q_start, self.q_end)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(q, qd, qdd)``, each of shape ``(n,)``, at time ``t`` [s] (new arrays).

        Before the start and after the end the first and last positions are
        held at rest.
        """
        out = self._rows(t, self.n)
        return out[0], out[1], out[2]

    def __call__(self, t: float) -> Reference:
        """The :class:`Reference` at ``t`` [s]; its ``.qddd`` and ``.qdddd`` (jerk and snap) are computed when read."""
        if not (isinstance(t, float) and math.isfinite(t)):  # as Trajectory.__call__: a finite float skips it
            t = check_finite_scalar(t, "t")
        q, qd, qdd = self.evaluate(t)
        return _Smooth(q, qd, qdd, self, t)

    def higher_derivatives(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Jerk and snap ``(qddd, qdddd)``, each of shape ``(n,)``, at time ``t`` [s].

        Zero before the start and after the end (held at rest). At a segment
        boundary, the later segment's (as for q, qd, qdd).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        qddd : ndarray, shape (n,)
            [rad/s^3 or m/s^3]
        qdddd : ndarray, shape (n,)
            [rad/s^4 or m/s^4]
        """
        t = float(t)
        zero = np.zeros(self.n)
        if not math.isfinite(t) or t < self._t0 or t > self._breaks[-1]:
            return zero, zero.copy()
        k = min(int(np.searchsorted(self.breaks, t, side="right")) - 1, self._K - 1)
        tau = t - self._breaks[k]
        c = self.coefficients[k]
        out = []
        for r in (3, 4):
            acc = np.zeros(self.n)
            for i in range(r, self.degree + 1):
                acc = acc + math.perm(i, r) * c[i] * tau ** (i - r)
            out.append(acc)
        return out[0], out[1]

    def __repr__(self) -> str:
        if self._label is not None:
            return self._label
        return f"PiecewisePolynomial(n={self.n}, degree={self.degree}, segments={self._K}, duration={self.duration:g})"


@dataclass(frozen=True, eq=False)
class _Smooth(Reference):
    """A polynomial's Reference: q, qd, qdd, and its jerk and snap when a law reads them (none pays otherwise)."""

    source: PiecewisePolynomial = None  # type: ignore[assignment]
    t: float = 0.0

    @property
    def qddd(self) -> np.ndarray:
        """Desired jerk, shape (n,)."""
        return self.source.higher_derivatives(self.t)[0]

    @property
    def qdddd(self) -> np.ndarray:
        """Desired snap, shape (n,)."""
        return self.source.higher_derivatives(self.t)[1]


# The largest magnitude a builder lets q, qd or qdd reach anywhere on a
# segment, and the largest power of the time into a segment it evaluates:
# float64's largest value over 16. A value bounded by it cannot be carried
# past float64's range by the rounding of an evaluation (a few ulps), and the
# difference of two such values (q_end - q_start) is still finite.
VALUE_LIMIT = float(np.finfo(np.float64).max / 16)

_ORDERS = ("q", "qd", "qdd")


def _derivatives(c: np.ndarray) -> np.ndarray:
    """(3, K, d + 1, n): coefficients of q, qd and qdd (ascending powers, zero-padded)."""
    K, d1, n = c.shape
    deriv = np.zeros((3, K, d1, n))
    deriv[0] = c
    with np.errstate(over="ignore", invalid="ignore"):  # what overflows, _overflow reports
        for r in (1, 2):
            for i in range(r, d1):
                deriv[r, :, i - r] = math.perm(i, r) * c[:, i]
    return deriv


@dataclass(frozen=True)
class Overflow:
    """Why a piecewise polynomial cannot be evaluated in float64 without overflow."""

    #: "span": a segment is so long that ``tau**degree`` overflows; "value":
    #: q, qd or qdd can exceed :data:`VALUE_LIMIT` on a segment.
    kind: str
    #: the longest segment [s] the degree allows (kind "span")
    longest: float
    #: what happens, e.g. "qdd of joint 0 reaching 2e+307 on segment 0 (1e-150 s)"
    came: str

    def expected(self, what: str) -> str:
        """What was expected of ``what`` (e.g. "a duration"), for a message."""
        if self.kind == "span":
            return f"{what} of at most {self.longest:.4g} s (longer ones overflow float64 in the powers of t)"
        return f"{what} for which q, qd and qdd stay within +-{VALUE_LIMIT:.4g} (finite in float64)"


def _overflow(breaks: np.ndarray, deriv: np.ndarray) -> Overflow | None:
    """The first way evaluating ``deriv`` (from :func:`_derivatives`) over ``breaks`` overflows, or None.

    On a segment of length ``L`` every term of ``sum_i c_i tau**i`` is at
    most ``|c_i| L**i`` for ``0 <= tau <= L``, so the sum of those bounds
    (finite, at most :data:`VALUE_LIMIT`) bounds what the evaluator returns.
    The evaluator forms ``tau**i`` for every power, whatever the coefficient,
    so ``L**d`` must be finite too (``0 * inf`` is NaN).
    """
    d = deriv.shape[2] - 1
    lengths = np.diff(breaks)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        powers = lengths[:, None] ** np.arange(d + 1)
        too_long = ~(powers[:, -1] <= VALUE_LIMIT)
        if np.any(too_long):
            k = int(np.argmax(too_long))
            longest = VALUE_LIMIT ** (1.0 / d)
            return Overflow("span", longest, f"segment {k} of {lengths[k]:.4g} s (degree {d})")
        terms = np.abs(deriv) * powers[None, :, :, None]
        terms[deriv == 0] = 0.0
        bound = terms.sum(axis=2)  # (3, K, n)
    bad = ~(bound <= VALUE_LIMIT)  # NaN (inf * 0 from an inf coefficient) is bad too
    if np.any(bad):
        r, k, j = (int(i) for i in np.argwhere(bad)[0])
        reach = f"reaching {bound[r, k, j]:.4g}" if np.isfinite(bound[r, k, j]) else "overflowing float64"
        return Overflow("value", math.inf, f"{_ORDERS[r]} of joint {j} {reach} on segment {k} ({lengths[k]:.4g} s)")
    return None


def build(breaks, coefficients: np.ndarray, *, label: str, argument: str, what: str, got: str) -> "PiecewisePolynomial":
    """A builder's :class:`PiecewisePolynomial`; an overflow names the builder's ``argument``.

    ``what`` says what the argument should be ("a duration"), ``got`` what
    came (its value, and the inputs it was combined with). The coefficients
    may hold inf or NaN (the builders compute them with warnings silenced):
    they are refused here, before the constructor sees them.
    """
    breaks = np.asarray(breaks, dtype=np.float64)
    c = np.asarray(coefficients, dtype=np.float64)
    problem = _overflow(breaks, _derivatives(c))
    if problem is not None:
        raise ValueError(f"{argument}: expected {problem.expected(what)}, got {got}, with {problem.came}")
    return PiecewisePolynomial(breaks, c, label=label)


def joint_vector(value, name: str, n: int | None = None) -> np.ndarray:
    """A float64 joint vector of at least one joint; a scalar means one joint when ``n`` is not yet known.

    Its entries are at most :data:`VALUE_LIMIT` in magnitude, so that a
    builder's arithmetic on them (differences, powers of a time) stays finite
    or is refused with the argument that caused it.
    """
    if n is None:
        try:
            n = 1 if np.ndim(value) == 0 else None
        except (TypeError, ValueError):  # a ragged list: check_vector says so
            pass
    v = check_vector(value, name, n)
    if v.shape[0] == 0:
        raise ValueError(f"{name}: expected at least one joint, got an empty vector")
    if np.any(np.abs(v) > VALUE_LIMIT):
        raise ValueError(
            f"{name}: expected entries of magnitude at most {VALUE_LIMIT:.4g} (room for float64 "
            f"arithmetic), got {v.tolist()}"
        )
    return v


def fmt(a: np.ndarray) -> str:
    """A short list for a repr."""
    return "[" + ", ".join(f"{x:.6g}" for x in a) + "]"
