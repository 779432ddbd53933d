"""Laws around a law, under the compiled-law protocol: disturbance torques and corrupted measurements.

Each passes the inner law's declarations (state, output, reference kind,
state update, model) through, and its step calls the inner law's step
(carried in its parameters, followed by the inner's own), so a disturbed or
noisy run of a compiled law runs the compiled loop, and its Python
``controller`` is the same step. Around a law of Python's own (a user's
``Controller`` with no compiled step), ``controller`` calls the inner law and
applies the same compiled part (``disturbance_into``, ``measure_into``) to its
output or input: each formula is written once.

:class:`Disturbed`
    Adds a disturbance torque d(t) to the law's output: an input disturbance,
    ``u = u_law + d``, applied before the plant's limits (so it shows in
    ``Result.u_commanded`` and is clipped with the command). For a law that
    commands voltages, d is turned into volts with the *plant's* gain,
    ``V = V_law + d / (r K_m / R)``, so the torque is again ``u_law + d``.
:class:`Measured`
    Hands the law ``q + n_q`` and ``qd + n_qd`` (white Gaussian noise, one
    draw per sample, from the experiment's seed), then rounded to the
    encoder's resolution. The noise is indexed by the sample number
    ``k = round(t / T)``, not drawn at each call, so the run is the same
    whichever way it is evaluated, and the same seed gives the same run bit
    for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._jit import jit
from ._base import check_protocol
from ._compiled import CompiledLaw, compiled_pair

__all__ = ["Around", "Disturbance", "Disturbed", "Measured", "disturbance_into", "measure_into", "pass_through"]


def pass_through(law: Any, inner: Any) -> None:
    """Give ``law``, a law around ``inner``, the inner law's declarations (state, output, kind, update, names).

    Parameters
    ----------
    law : object
        The law around (set here: ``inner``, ``n``, ``n_states``, ``output``,
        ``reference_kind``, ``state_update``, and where the inner law has them
        ``state_names``, a task law's ``frame`` and ``position_only``).
    inner : object
        The law inside (checked against the Controller protocol).
    """
    n_states, output, kind, update = check_protocol(inner, "controller")
    law.inner = inner
    law.n = getattr(inner, "n", None)
    law.n_states = n_states
    law.output, law.reference_kind, law.state_update = output, kind, update
    if getattr(inner, "measures", "output") != "output":
        law.measures = inner.measures  # a flexible-joint law's full state reaches it through the wrapper
    names = getattr(inner, "state_names", None)
    if names is not None:
        law.state_names = names  # the law's names for its state (estimates, integrals) reach the Result
    for name in ("frame", "position_only"):  # a task law's: the run logs the frame it controls, its rows
        if hasattr(inner, name):
            setattr(law, name, getattr(inner, name))


class Around(CompiledLaw):
    """A law around ``inner``: its declarations pass through; compiled where the inner law is.

    Subclasses set ``step`` (which calls ``p[0](..., p[1], ...)``, the inner
    step and its parameters) and define :meth:`own_parameters` and
    :meth:`python_controller` (the same formula around an inner law that has
    no compiled step).
    """

    listed = False

    def __init__(self, inner: Any) -> None:
        pass_through(self, inner)

    def initial_state(self) -> np.ndarray:
        return np.asarray(self.inner.initial_state(), dtype=float)

    def law_robot(self) -> Any:
        """The inner law's model (its step gets that kernel)."""
        robot = getattr(self.inner, "law_robot", None)
        return robot() if callable(robot) else None

    def _state_key(self) -> tuple:
        """This law's attribute values and the inner law's (a change inside changes the parameters too)."""
        inner = getattr(self.inner, "_state_key", None)
        return CompiledLaw._state_key(self) + (inner() if callable(inner) else ())

    def own_parameters(self, n: int) -> tuple | None:
        """This law's own parameters, after the inner step's pair (None: no compiled form)."""
        raise NotImplementedError

    def compiled(self, n: int):
        """``(step, (inner step, inner parameters, *own))``, or None when the inner law has no compiled form."""
        pair = compiled_pair(self.inner, n)
        own = self.own_parameters(n)
        if pair is None or own is None:
            return None
        return type(self).step, (pair[0], pair[1], *own)

    def python_controller(self, t, q, qd, ref, z):
        """The law around an inner law that runs as Python."""
        raise NotImplementedError

    def _without_step(self, t, q, qd, ref, z):
        """No compiled form (the inner law is Python's, or this law's part is): the Python form."""
        return self.python_controller(t, q, qd, ref, z)

    def spec(self) -> dict[str, Any] | None:
        """None: the experiment file, not a law's spec, rebuilds a disturbed or noisy run."""
        return None


class Disturbance:
    """A sum of joint torques d(t): constant, step (or pulse) and sinusoidal terms.

    Parameters
    ----------
    terms : list of tuple
        ``("constant", torque)``, ``("step", torque, start, end)`` (end None:
        never) and ``("sinusoid", amplitude, frequency, phase)``, each vector
        shape (n,) in [N m], [s], [Hz], [rad].
    n : int
        Number of joints.
    """

    def __init__(self, terms: list[tuple], n: int) -> None:
        self.terms = list(terms)
        self.n = n

    def rows(self) -> np.ndarray:
        """The terms as ``disturbance_into``'s rows (m, 4, n): kind (0 constant, 1 step, 2 sinusoid), torque or
        amplitude, start or frequency, end (inf: none) or phase."""
        rows = np.zeros((len(self.terms), 4, self.n))
        for m, term in enumerate(self.terms):
            kind = term[0]
            rows[m, 1] = term[1]
            if kind == "constant":
                rows[m, 0] = 0.0
            elif kind == "step":
                rows[m, 0] = 1.0
                rows[m, 2] = term[2]
                rows[m, 3] = np.inf if term[3] is None else term[3]
            else:
                rows[m, 0] = 2.0
                rows[m, 2], rows[m, 3] = term[2], term[3]
        return rows

    def __call__(self, t: float) -> np.ndarray:
        """d(t), shape (n,) [N m]."""
        if "_table" not in self.__dict__:  # the terms as rows, made once (a Disturbance is constant)
            self._table = (self.rows(), np.ones(self.n))
        d = np.zeros(self.n)
        disturbance_into(float(t), *self._table, d)
        return d

    def sample(self, t: np.ndarray) -> np.ndarray:
        """d at each time, shape (T, n) [N m].

        Parameters
        ----------
        t : array_like, shape (T,)
            Times [s].
        """
        out = np.zeros((np.size(t), self.n))
        for k, s in enumerate(np.asarray(t, dtype=float).ravel()):
            out[k] = self(float(s))
        return out


@jit
def disturbance_into(t, rows, scale, u):
    """u += scale * d(t), d the sum of the terms ``rows`` (m, 4, n) (see :meth:`Disturbance.rows`)."""
    n = u.shape[0]
    for j in range(n):
        d = 0.0
        for m in range(rows.shape[0]):
            kind = rows[m, 0, 0]
            if kind == 0.0:
                d += rows[m, 1, j]
            elif kind == 1.0:
                if t >= rows[m, 2, 0] and t < rows[m, 3, 0]:
                    d += rows[m, 1, j]
            else:
                d += rows[m, 1, j] * math.sin(2 * math.pi * rows[m, 2, j] * t + rows[m, 3, j])
        u[j] = u[j] + scale[j] * d


@jit
def disturbed_step(t, q, qd, ref, z, p, K, u, z_out):
    """The inner law's output plus scale d(t); p = (inner step, inner parameters, rows, scale)."""
    inner, ip, rows, scale = p
    inner(t, q, qd, ref, z, ip, K, u, z_out)
    disturbance_into(t, rows, scale, u)


class Disturbed(Around):
    """The inner law's output plus a disturbance torque (see the module docstring).

    Parameters
    ----------
    inner : Controller
        The law, sized for the plant.
    disturbance : Disturbance or callable
        d(t) [N m], shape (n,). A :class:`Disturbance` is compiled; any other
        callable runs on the general loop.
    plant_gain : ndarray, shape (n,), or None
        The plant's ``r K_m / R`` [N m/V], for a law that commands voltages.
    """

    listed = False

    step = disturbed_step

    def __init__(self, inner: Any, disturbance: Any, plant_gain: np.ndarray | None = None) -> None:
        super().__init__(inner)
        self.disturbance = disturbance
        self._scale = None if self.output == "torque" else 1.0 / np.asarray(plant_gain, dtype=float)

    def own_parameters(self, n: int) -> tuple | None:
        """``(rows, scale)`` of an exact :class:`Disturbance`, else None (a callable of the user's: Python)."""
        d = self.disturbance
        if type(d) is not Disturbance or any(name in vars(d) for name in ("__call__", "sample", "rows")):
            return None
        scale = np.ones(n) if self._scale is None else np.ascontiguousarray(self._scale, dtype=float)
        return d.rows(), scale

    def python_controller(self, t, q, qd, ref, z):
        """The law around an inner law that runs as Python."""
        u, z_out = self.inner.controller(t, q, qd, ref, z)
        d = self.disturbance(t)
        return np.asarray(u, dtype=float) + (d if self._scale is None else self._scale * d), z_out


@jit
def measure_into(t, q, qd, noise_q, noise_qd, enc, T, qm, qdm):
    """qm, qdm = q + noise_q[k], qd + noise_qd[k] (k = round(t / T)), rounded to multiples of enc[0], enc[1] (> 0)."""
    last = noise_q.shape[0] - 1
    k = min(max(int(np.rint(t / T)), 0), last)
    for j in range(q.shape[0]):
        qm[j], qdm[j] = q[j] + noise_q[k, j], qd[j] + noise_qd[k, j]
        if enc[0] > 0:
            qm[j] = enc[0] * np.rint(qm[j] / enc[0])
            qdm[j] = enc[1] * np.rint(qdm[j] / enc[1])


@jit
def measured_step(t, q, qd, ref, z, p, K, u, z_out):
    """The inner law on noisy, quantised measurements; p = (inner step, inner parameters, n_q, n_qd, enc, T)."""
    inner, ip, noise_q, noise_qd, enc, T = p
    n = q.shape[0]
    qm, qdm = np.empty(n), np.empty(n)
    measure_into(t, q, qd, noise_q, noise_qd, enc, T, qm, qdm)
    inner(t, qm, qdm, ref, z, ip, K, u, z_out)


class Measured(Around):
    """The inner law fed noisy, quantised measurements of q and qd (see the module docstring).

    Parameters
    ----------
    inner : Controller
        The law, sized for the plant.
    control_period : float
        T [s]: sample k is at ``t = k T``.
    samples : int
        Number of samples of the run (noise is drawn for each). The two
        tables (16 n bytes a sample) must fit the run budget
        (``torquelab._budget.RUN_BYTES``, 4 GiB, the simulator's log limit):
        checked from the shape before anything is drawn.
    q_noise, qd_noise : ndarray, shape (n,)
        Standard deviations [rad], [rad/s].
    encoder_counts : int or None
        Counts per revolution: q to multiples of ``2 pi / N``, qd to multiples
        of ``2 pi / (N T)``.
    rng : numpy.random.Generator
        The draws, made once here.
    """

    listed = False

    step = measured_step

    def __init__(self, inner: Any, control_period: float, samples: int, q_noise: np.ndarray,
                 qd_noise: np.ndarray, encoder_counts: int | None, rng: np.random.Generator) -> None:
        super().__init__(inner)
        if getattr(self, "measures", "output") == "state":
            raise ValueError(f"inner: {type(inner).__name__} measures a flexible-joint arm's full state; sensor "
                             "noise is modelled for laws given q and qd only")
        from .._budget import check_run_bytes

        n = q_noise.shape[0]
        # the two tables, from their shape, before a number is drawn (drawn in place: no temporaries)
        check_run_bytes(16 * int(samples) * n, f"samples: {samples} samples of sensor noise for {n} joints",
                        "fewer samples (a shorter run or a longer control period)")
        self.control_period = control_period
        self.encoder_counts = encoder_counts
        self._nq = np.empty((samples, n))
        self._nqd = np.empty((samples, n))
        for table, sd in ((self._nq, q_noise), (self._nqd, qd_noise)):
            rng.standard_normal(out=table)  # the same stream as standard_normal((samples, n))
            table *= sd
        if encoder_counts is None:
            self._enc = np.zeros(2)
        else:
            dq = 2 * math.pi / encoder_counts
            self._enc = np.array([dq, dq / control_period])

    def own_parameters(self, n: int) -> tuple:
        """``(n_q (K, n), n_qd (K, n), encoder steps (2,), T)``."""
        return self._nq, self._nqd, self._enc, float(self.control_period)

    def measure(self, t: float, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the sensors report at t for the true (q, qd): shapes (n,), (n,).

        Parameters
        ----------
        t : float
            Time [s] (sample ``round(t / T)``).
        q, qd : ndarray, shape (n,)
            The true joint positions and velocities.
        """
        n = np.shape(q)[0]
        qm, qdm = np.empty(n), np.empty(n)
        measure_into(float(t), np.asarray(q, dtype=float), np.asarray(qd, dtype=float), self._nq, self._nqd,
                     self._enc, float(self.control_period), qm, qdm)
        return qm, qdm

    def python_controller(self, t, q, qd, ref, z):
        """The law around an inner law that runs as Python."""
        qm, qdm = self.measure(t, q, qd)
        return self.inner.controller(t, qm, qdm, ref, z)
