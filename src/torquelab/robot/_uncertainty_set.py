"""A set of plants the controller's model may be wrong about: a zonotope of parameter vectors.

The plant's parameters theta (13 n, :attr:`Robot.parameters`) lie in

    Theta = { c + G s : s in [-1, 1]^k },

a centre c and k generators (the columns of G). A box of per-parameter
intervals is the zonotope with one generator per uncertain entry; a relative
error on every parameter is the box ``theta_i (1 +- f)``; an unknown payload
of mass in ``[m_lo, m_hi]`` at a known place adds one generator (its
parameters are affine in the mass); sets add (the Minkowski sum) by
concatenating generators. Every quantity the robust designs need is either
affine in theta (the regressor ``Y theta``, the mass matrix ``M(q; theta)``)
or a norm of one, so its extremes over Theta are at vertices (a convex
function of s) and a triangle inequality over the generators bounds it when
the vertices are too many to visit.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .._validation import check_finite_scalar, check_int, check_vector, strict_kwargs

__all__ = ["UncertaintySet", "MAX_VERTEX_GENERATORS"]

MAX_VERTEX_GENERATORS = 12  # 4096 vertices: above it the extremes are bounded by the triangle inequality
_MAX_TRIES = 1000  # rejection sampling of physical plants


def _robot(model, name="model"):
    from ._robot import check_robot

    return check_robot(model, name)


@dataclass(frozen=True, eq=False)
class UncertaintySet:
    """Where the plant's parameter vector theta may be: ``{center + generators @ s : |s_j| <= 1}``.

    Build one with :meth:`exact`, :meth:`relative`, :meth:`box`, then
    :meth:`with_payload` or ``+`` to add more uncertainty.

    Attributes
    ----------
    model : Robot
        The robot whose kinematics every plant in the set shares (the
        controller's model, usually).
    center : ndarray, shape (13 n,)
        c, as :attr:`Robot.parameters`.
    generators : ndarray, shape (13 n, k)
        G; k = 0 for a set of one plant.
    labels : tuple of str
        What each generator is (k of them).
    """

    model: object
    center: np.ndarray
    generators: np.ndarray
    labels: tuple

    def __post_init__(self):
        for arr in (self.center, self.generators):
            arr.setflags(write=False)

    # -- construction -----------------------------------------------------------------------------

    @classmethod
    def exact(cls, model) -> "UncertaintySet":
        """The set of one plant: ``model`` itself.

        Parameters
        ----------
        model : Robot

        Returns
        -------
        UncertaintySet
        """
        model = _robot(model)
        p = model.parameters.size
        return cls(model, model.parameters.copy(), np.zeros((p, 0)), ())

    @classmethod
    @strict_kwargs
    def relative(cls, model, fraction, *, which="inertial", per="parameter") -> "UncertaintySet":
        """Each parameter within ``theta_i (1 +- fraction)`` of the model's (zeros stay zero).

        ``per="parameter"`` is the box of every entry on its own (it holds
        parameters that are no mass distribution; :meth:`plant` draws only
        physical ones). ``per="link"`` scales each link's ten rigid-body
        parameters by one factor in ``1 +- fraction`` (a link of the same
        shape, denser or lighter: always physical, n generators), and each
        armature, damping and Coulomb entry on its own.

        Parameters
        ----------
        model : Robot
            The nominal model.
        fraction : float
            The relative error, in [0, 1).
        which : {"inertial", "all"}
            The 10 n rigid-body parameters, or the armature, damping and
            Coulomb friction too.
        per : {"parameter", "link"}
            One generator per entry, or one per link for the rigid-body part.

        Returns
        -------
        UncertaintySet
        """
        model = _robot(model)
        fraction = check_finite_scalar(fraction, "fraction", nonnegative=True)
        if fraction >= 1.0:
            raise ValueError(f"fraction: expected a relative error in [0, 1) (masses stay positive), got {fraction!r}")
        if not isinstance(which, str) or which not in ("inertial", "all"):
            raise ValueError(f"which: expected 'inertial' or 'all', got {which!r}")
        if not isinstance(per, str) or per not in ("parameter", "link"):
            raise ValueError(f"per: expected 'parameter' or 'link', got {per!r}")
        theta = model.parameters
        half = fraction * np.abs(theta)
        if which == "inertial":
            half[10 * model.n:] = 0.0
        if per == "parameter":
            return cls._from_half_widths(model, theta.copy(), half, f"{fraction:g} relative")
        n = model.n
        rest = np.where(np.arange(theta.size) >= 10 * n, half, 0.0)
        tail = cls._from_half_widths(model, theta.copy(), rest, f"{fraction:g} relative")
        G = np.zeros((theta.size, n))
        for i in range(n):
            G[10 * i:10 * i + 10, i] = fraction * theta[10 * i:10 * i + 10]
        keep = np.flatnonzero(np.any(G != 0, axis=0))
        labels = tuple(f"link {model.joint_names[i]} scale ({fraction:g} relative)" for i in keep)
        return cls(model, theta.copy(), np.column_stack([G[:, keep], tail.generators]), labels + tail.labels)

    @classmethod
    def box(cls, model, lower, upper) -> "UncertaintySet":
        """Per-parameter intervals ``lower <= theta <= upper``.

        Parameters
        ----------
        model : Robot
            Gives the kinematics and the parameter names.
        lower, upper : array_like, shape (13 n,)
            Finite, ``lower <= upper``, in the order of :attr:`Robot.parameter_names`.

        Returns
        -------
        UncertaintySet
        """
        model = _robot(model)
        p = model.parameters.size
        lo, hi = check_vector(lower, "lower", p), check_vector(upper, "upper", p)
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            names = [model.parameter_names[i] for i in bad[:5]]
            raise ValueError(f"lower, upper: expected lower <= upper, got lower > upper for {names}")
        return cls._from_half_widths(model, 0.5 * (lo + hi), 0.5 * (hi - lo), "interval")

    @classmethod
    def _from_half_widths(cls, model, center, half, what):
        idx = np.flatnonzero(half > 0)
        G = np.zeros((center.size, idx.size))
        G[idx, np.arange(idx.size)] = half[idx]
        names = model.parameter_names
        return cls(model, center, G, tuple(f"{names[i]} ({what})" for i in idx))

    @strict_kwargs
    def with_payload(self, mass, *, com=(0.0, 0.0, 0.0), inertia=None, frame=None) -> "UncertaintySet":
        """This set with an unknown payload of mass in ``[m_lo, m_hi]`` added (:meth:`Robot.with_payload`).

        The payload's parameters are affine in its mass (its shape fixed), so
        the set gains one generator.

        Parameters
        ----------
        mass : float or (float, float)
            The mass [kg], or its range ``(m_lo, m_hi)``, ``0 <= m_lo <= m_hi``.
        com : array_like, shape (3,)
            Its centre of mass in ``frame`` [m], as :meth:`Robot.with_payload`.
        inertia : array_like, shape (3, 3) or (3,), optional
            Its inertia about its centre of mass [kg m^2], as :meth:`Robot.with_payload`.
        frame : str, optional
            Where it is fixed; default the tool frame.

        Returns
        -------
        UncertaintySet
        """
        if np.ndim(mass) == 0:
            lo = hi = check_finite_scalar(mass, "mass", nonnegative=True)
        else:
            pair = check_vector(mass, "mass", 2)
            lo, hi = float(pair[0]), float(pair[1])
            if lo < 0 or lo > hi:
                raise ValueError(f"mass: expected a range (m_lo, m_hi) with 0 <= m_lo <= m_hi [kg], got {mass!r}")
        base = self.model.parameters
        at = [self.model.with_payload(m, com=com, inertia=inertia, frame=frame).parameters - base for m in (lo, hi)]
        center = self.center + 0.5 * (at[0] + at[1])
        g = 0.5 * (at[1] - at[0])
        if hi == lo:
            return UncertaintySet(self.model, center, self.generators.copy(), self.labels)
        return UncertaintySet(self.model, center, np.column_stack([self.generators, g]),
                              self.labels + (f"payload {lo:g}..{hi:g} kg",))

    def __add__(self, other: "UncertaintySet") -> "UncertaintySet":
        """The Minkowski sum about the same model: errors that add (centres' offsets from the model add)."""
        if not isinstance(other, UncertaintySet):
            return NotImplemented
        if other.center.size != self.center.size:
            raise ValueError(f"other: expected a set of the same robot ({self.center.size} parameters), "
                             f"got one of {other.center.size}")
        center = self.center + other.center - other.model.parameters
        return UncertaintySet(self.model, center, np.column_stack([self.generators, other.generators]),
                              self.labels + other.labels)

    # -- what is in it ----------------------------------------------------------------------------

    @property
    def k(self) -> int:
        """The number of generators."""
        return self.generators.shape[1]

    def vertices(self) -> np.ndarray:
        """Every vertex ``c + G s``, ``s in {-1, 1}^k``: shape (2^k, 13 n); k <= :data:`MAX_VERTEX_GENERATORS`.

        Returns
        -------
        ndarray, shape (2^k, 13 n)
        """
        if self.k > MAX_VERTEX_GENERATORS:
            raise ValueError(f"the set has {self.k} generators; its 2^k vertices are listed up to "
                             f"k = {MAX_VERTEX_GENERATORS}")
        return self.center + _signs(self.k) @ self.generators.T

    def sample(self, size, *, seed) -> np.ndarray:
        """Parameter vectors drawn uniformly in s: shape (size, 13 n) (they may not all be physical).

        Parameters
        ----------
        size : int
            How many, 1 .. 1,000,000.
        seed : int
            For ``numpy.random.default_rng``, >= 0.

        Returns
        -------
        ndarray, shape (size, 13 n)
        """
        size = check_int(size, "size", minimum=1, maximum=1_000_000)
        rng = np.random.default_rng(check_int(seed, "seed", minimum=0))
        return self.center + rng.uniform(-1.0, 1.0, (size, self.k)) @ self.generators.T

    def plant(self, *, seed) -> object:
        """A physical plant drawn from the set (rejection: parameters that are no mass distribution are redrawn).

        Parameters
        ----------
        seed : int
            >= 0.

        Returns
        -------
        Robot
            ``model.with_parameters(theta)`` for theta in the set.
        """
        seed = check_int(seed, "seed", minimum=0)
        rng = np.random.default_rng(seed)
        for _ in range(_MAX_TRIES):
            theta = self.center + self.generators @ rng.uniform(-1.0, 1.0, self.k)
            try:
                return self.model.with_parameters(theta)
            except ValueError:
                continue
        raise ValueError(f"seed: no physical plant in {_MAX_TRIES} draws from the set; its box is mostly "
                         "outside the physical parameters (use a smaller relative error or a payload range)")

    def max_distance(self, theta0) -> float:
        """``max |theta0 - theta|`` over the set (Euclidean, over the 13 n parameters): exact where it can be.

        Generators whose parameter entries do not overlap form independent
        groups; within a group the maximum is at a vertex (visited when the
        group has at most :data:`MAX_VERTEX_GENERATORS` generators; else the
        triangle inequality bounds it from above).

        Parameters
        ----------
        theta0 : array_like, shape (13 n,)

        Returns
        -------
        float
            An upper bound, exact for boxes, payload ranges and small groups.
        """
        return self._max_distance(check_vector(theta0, "theta0", self.center.size))[0]

    def _max_distance(self, theta0: np.ndarray) -> tuple[float, bool]:
        """(:meth:`max_distance`, whether it is exact: every group visited at its vertices)."""
        d = theta0 - self.center
        total, exact = 0.0, True
        used = np.zeros(d.size, dtype=bool)
        for group, rows in _groups(self.generators):
            used[rows] = True
            dg, Gg = d[rows], self.generators[np.ix_(rows, group)]
            if len(group) <= MAX_VERTEX_GENERATORS:
                total += float(np.max(np.sum((dg - _signs(len(group)) @ Gg.T) ** 2, axis=1)))
            else:
                total += (np.linalg.norm(dg) + np.sum(np.linalg.norm(Gg, axis=0))) ** 2
                exact = False
        total += float(np.sum(d[~used] ** 2))
        return float(np.sqrt(total)), exact

    def __repr__(self) -> str:
        return f"UncertaintySet({self.model.name!r}, {self.k} generators)"


def _signs(k: int) -> np.ndarray:
    return np.array(list(itertools.product((-1.0, 1.0), repeat=k))).reshape(2**k, k)


def _groups(G: np.ndarray):
    """The generators split into groups that share parameter entries (connected components), with their rows."""
    k = G.shape[1]
    support = [set(np.flatnonzero(G[:, j])) for j in range(k)]
    seen = [False] * k
    for j in range(k):
        if seen[j]:
            continue
        group, rows, stack = [], set(), [j]
        seen[j] = True
        while stack:
            a = stack.pop()
            group.append(a)
            rows |= support[a]
            for b in range(k):
                if not seen[b] and support[b] & support[a]:
                    seen[b] = True
                    stack.append(b)
        yield sorted(group), np.array(sorted(rows), dtype=int)
