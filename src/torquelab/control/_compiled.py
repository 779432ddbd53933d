"""The compiled-law protocol: a law written once, as a numba step, run by the general and the compiled loop.

A :class:`CompiledLaw` declares its step, a numba function (decorate it with
``numba.njit``; ``cache=True`` keeps it compiled across processes)::

    step(t, q, qd, ref, z, p, K, u, z_out) -> None

with, at one sample of the run,

``t`` : float
    time [s];
``q``, ``qd`` : (n,)
    the measured joint positions and velocities;
``ref`` : (3, m)
    the reference sample, m = max(n, 16): a joint reference's rows q, qd, qdd
    (columns 0..n-1), or a task reference's pose (row 0, the 4 x 4 matrix
    row-major) and its twist and twist rate (rows 1 and 2, six entries,
    world axes);
``z`` : (n_states,)
    the controller state;
``p`` : tuple
    the law's parameters, what :meth:`CompiledLaw.parameters` returns: float64
    (or int64, bool) arrays, numbers, nested tuples, and other laws' steps,
    each followed by its own parameters (a law around a law calls it);
``K`` : tuple
    the kernel of the law's own model (``torquelab.robot.compiled``: call
    ``inverse(K, ...)``, ``gravity(K, ...)``, ``mass(K, ...)`` ... on it; a
    law without a ``model`` gets a massless arm's, whose dynamics are zero:
    a law is built with its own model), with scratch space;
``u`` : (n,), written
    the command: joint torques [N m], or motor voltages [V] for a law whose
    ``output`` is ``"voltage"``;
``z_out`` : (n_states,), written
    z_dot, or the next state for a law whose ``state_update`` is ``"discrete"``.

All arrays are float64 and C-contiguous. The law's Python ``controller(t, q,
qd, ref, z)`` is that same function, called through numba's dispatcher (one
definition: the general loop, :func:`check_controller` and the compiled loop
run the same code). Where a run takes the compiled loop (``Result.path ==
"fast"``), the step is called from compiled code with no Python in between;
the loop is compiled once per layout of ``p`` (the types of its entries) and
each step once by itself, when a run first uses it, and both are cached on
disk.

A step that raises keeps the samples before the failure (the run ends there
with ``success=False`` and the message); a non-finite output ends the run as in
the general loop. Out-of-bounds writes are not checked inside compiled code:
:func:`check_compiled` runs a step once as Python (``step.py_func``) on a trial
state so that an index error names the law before any run.
"""

from __future__ import annotations

import pickle
import threading
from typing import Any

import numpy as np

from ._base import Controller

__all__ = ["CompiledLaw", "check_compiled", "compiled_pair", "law_signature", "reference_rows", "ref_width",
           "dummy_kernel", "dummy_model", "is_step", "patched", "runs_the_step", "normalized", "user_law"]


def ref_width(n: int) -> int:
    """Columns m of a reference sample (3, m): room for n joints and a 4 x 4 pose.

    Parameters
    ----------
    n : int
        Joints.
    """
    return max(int(n), 16)


def is_step(obj: Any) -> bool:
    """Is ``obj`` a numba njit function (a dispatcher with its Python function)?"""
    return hasattr(obj, "py_func") and hasattr(obj, "compile") and callable(obj)


def reference_rows(ref: Any, kind: str, n: int, out: np.ndarray | None = None) -> np.ndarray:
    """The (3, m) sample a step reads from a Reference (joint) or TaskReference (task).

    Parameters
    ----------
    ref : Reference or TaskReference
    kind : {"joint", "task"}
    n : int
        Joints.
    out : ndarray, shape (3, m), optional
        Filled and returned (zeros outside the reference's entries).

    Returns
    -------
    ndarray, shape (3, m)
    """
    rows = np.zeros((3, ref_width(n))) if out is None else out
    if kind == "task":
        rows[0, :16] = np.asarray(ref.pose, dtype=float).reshape(16)
        rows[1, :6] = ref.velocity
        rows[2, :6] = ref.acceleration
    else:
        rows[0, :n] = ref.q
        rows[1, :n] = ref.qd
        rows[2, :n] = ref.qdd
    return rows


def dummy_model(n: int) -> tuple:
    """The model arrays of a law with no model: n massless revolute joints on the base (its dynamics are zero).

    Parameters
    ----------
    n : int
        Joints.
    """
    rot = np.tile(np.eye(3), (n, 1, 1))
    return (np.full(n, -1, dtype=np.int64), np.zeros(n, dtype=np.int64), rot.copy(), rot, np.zeros((n, 3)),
            np.zeros((n, 21)), np.zeros(n), np.zeros(6), np.zeros(n), np.zeros(n))


def dummy_kernel(n: int) -> tuple:
    """The kernel of :func:`dummy_model` (a law without a model of its own).

    Parameters
    ----------
    n : int
        Joints.
    """
    from ..robot.compiled import make_kernel

    return make_kernel(dummy_model(n))


def normalized(params: Any) -> Any:
    """The parameters as numba should see them: a read-only or strided array copied writable and C-contiguous.

    (numba types a read-only array apart from a writable one: without this a
    law with vector gains, stored read-only, and one with scalar gains would
    compile two loops.) Anything else is returned as it is.

    Parameters
    ----------
    params : object
        What ``parameters(n)`` returned (or an entry of it).

    Returns
    -------
    object
    """
    if isinstance(params, tuple):
        return tuple(normalized(p) for p in params)
    if isinstance(params, np.ndarray) and (not params.flags.writeable or not params.flags.c_contiguous):
        return np.array(params, order="C", copy=True)
    return params


def _numba_type(value: Any, kernel_type: Any, where: str):
    """numba's type of a parameter entry, a step (followed by its parameters) as a first-class function."""
    from numba import typeof, types

    if isinstance(value, tuple):
        out = []
        for i, item in enumerate(value):
            if is_step(item):
                if i + 1 >= len(value):
                    raise ValueError(f"{where}[{i}]: a step must be followed by its parameters")
                inner = _numba_type(value[i + 1], kernel_type, f"{where}[{i + 1}]")
                sig = _signature(inner, kernel_type)
                _compile(item, sig, f"the step {getattr(item, '__name__', item)} inside {where}")
                out.append(types.FunctionType(sig))
            else:
                out.append(_numba_type(item, kernel_type, f"{where}[{i}]"))
        return types.Tuple(out) if len(set(out)) != 1 or not out else types.UniTuple(out[0], len(out))
    if isinstance(value, np.ndarray):
        if value.dtype not in (np.float64, np.int64, np.bool_):
            raise ValueError(f"{where}: expected a float64, int64 or bool array, got dtype {value.dtype}")
        if not value.flags.c_contiguous:
            raise ValueError(f"{where}: expected a C-contiguous array (np.ascontiguousarray), got a strided one")
        return typeof(value)
    if isinstance(value, (bool, np.bool_)):
        return types.boolean
    if isinstance(value, (int, np.integer)):
        return types.int64
    if isinstance(value, (float, np.floating)):
        return types.float64
    raise ValueError(f"{where}: expected arrays, numbers, tuples and steps, got {type(value).__name__}")


def _signature(p_type: Any, kernel_type: Any):
    from numba import types

    arr, mat = types.float64[::1], types.float64[:, ::1]
    return types.void(types.float64, arr, arr, mat, arr, p_type, kernel_type, arr, arr)


def law_signature(params: tuple, kernel: tuple, where: str = "parameters"):
    """The numba signature of a step with these parameters and kernel (checks their entries).

    Parameters
    ----------
    params : tuple
        What the law's ``parameters(n)`` returned.
    kernel : tuple
        A kernel tuple (``torquelab.robot.compiled.kernel``).
    where : str
        The parameters' name in messages.

    Returns
    -------
    numba signature

    Raises
    ------
    ValueError
        Naming the entry that is not an array, number, tuple or step.
    """
    from numba import typeof

    if not isinstance(params, tuple):
        raise ValueError(f"{where}: expected a tuple of arrays, got {type(params).__name__}")
    return _signature(_numba_type(params, typeof(kernel), where), typeof(kernel))


_MEMOS = ("_bound_cache", "_frame_cache")  # what a law keeps for calls from Python (not its parameters)


class CompiledLaw(Controller):
    """Base class of laws written once as a compiled step (see the module docstring).

    Subclass it, set the class attribute ``step`` to a numba function of the
    protocol's signature, and define :meth:`parameters`. A law with its own
    model of the robot keeps it in the attribute ``model`` (a Robot); its
    step then gets that model's kernel. ``controller(t, q, qd, ref, z)`` calls
    the step; so does the compiled loop.

    Example
    -------
    ::

        import numba, numpy as np
        from torquelab.control import CompiledLaw
        from torquelab.robot.compiled import gravity

        @numba.njit(cache=True)
        def pd_ff_step(t, q, qd, ref, z, p, K, u, z_out):
            kp, kd, kff = p
            gravity(K, q, u)
            for j in range(q.shape[0]):
                u[j] += -kp[j] * (q[j] - ref[0, j]) - kd[j] * (qd[j] - ref[1, j]) + kff[j] * ref[2, j]

        class PDFeedForward(CompiledLaw):
            step = pd_ff_step
            def __init__(self, model, kp, kd, kff):
                self.model, self.n = model, model.n
                self.kp, self.kd, self.kff = (np.array(x, float) for x in (kp, kd, kff))
            def parameters(self, n):
                return (self.kp, self.kd, self.kff)
    """

    listed = False

    step: Any = None

    def parameters(self, n: int) -> tuple:
        """The step's parameters ``p`` for a robot of ``n`` joints.

        Parameters
        ----------
        n : int
            Joints of the plant.

        Returns
        -------
        tuple
            float64 (int64, bool) C-contiguous arrays, numbers, nested tuples,
            and other laws' steps each followed by its parameters.
        """
        raise NotImplementedError(f"{type(self).__name__}.parameters(n)")

    def compiled(self, n: int) -> tuple[Any, tuple]:
        """``(step, parameters)`` of this law for ``n`` joints: the class's ``step`` and :meth:`parameters`.

        A law whose options choose between steps overrides this (PID's
        anti-windup); a law around a law puts the inner law's ``compiled``
        pair in its parameters.

        Parameters
        ----------
        n : int
            Joints of the plant.

        Returns
        -------
        tuple of (numba function, tuple)
        """
        return type(self).step, self.parameters(n)

    def law_robot(self) -> Any:
        """The Robot whose kernel the step gets (the law's ``model``), or None (the plant's)."""
        return getattr(self, "model", None)

    def _state_key(self) -> tuple:
        """The law's attribute values (held, so that identities stay unique): a change means new parameters."""
        return tuple(v for k, v in self.__dict__.items() if k not in _MEMOS)

    def _bound(self, n: int):
        """``(key, step, parameters, kernel, ref rows, n_states)`` for calls from Python, per thread and n.

        Made again when an attribute of the law was replaced since (the
        compiled loop reads the parameters at the start of every run; this
        keeps the general loop's answers the same).
        """
        key = self._state_key()
        cache = self.__dict__.setdefault("_bound_cache", {})
        slot = (threading.get_ident(), n)
        found = cache.get(slot)
        if found is not None and len(found[0]) == len(key) and all(a is b for a, b in zip(found[0], key)):
            return found
        pair = self.compiled(n)
        if pair is None:  # no compiled form for these options: controller asks _without_step
            found = (key, None, None, None, None, int(self.n_states))
        else:
            K, rows = self._kernel_for(n)
            found = (key, pair[0], normalized(pair[1]), K, rows, int(self.n_states))
        if len(cache) > 64:  # threads come and go: keep the memo small
            cache.clear()
        cache[slot] = found
        return found

    def _kernel_for(self, n: int):
        """The kernel the step gets from Python: the law's model's, else a massless arm's (made per call of _bound)."""
        robot = self.law_robot()
        if robot is not None and robot.n != n:
            raise ValueError(f"controller: {type(self).__name__}'s model {robot.name!r} has {robot.n} joints, the run "
                             f"{n}")
        if robot is not None:
            from ..robot.compiled import kernel

            K = kernel(robot)
        else:
            K = dummy_kernel(n)
        return K, np.zeros((3, ref_width(n)))

    def controller(self, t, q, qd, ref, z):
        """The law's step at one sample (see the module docstring); returns new arrays ``(u, z_out)``.

        The step's parameters are the law's as they are now (made again when
        an attribute was replaced since the last call, as the compiled loop
        reads them at the start of a run); its kernel is the law's ``model``'s
        (a law without a model gets a massless arm's, whose dynamics are zero,
        on either loop: a law is built with its own model).

        Parameters
        ----------
        t : float
            Time [s].
        q, qd : ndarray, shape (n,)
            Measured joint positions and velocities.
        ref : Reference or TaskReference
            The reference at t (of the law's ``reference_kind``).
        z : ndarray, shape (n_states,)
            Controller state.

        Returns
        -------
        u : ndarray, shape (n,)
        z_out : ndarray, shape (n_states,)
        """
        q = np.array(q, dtype=float)
        n = q.shape[0]
        if getattr(self, "measures", "output") == "state":  # around a flexible-joint law: q = [q1; q2]
            n //= 2
        if self.n_states is None or (self.n is not None and self.n != n):
            sized = self.sized(n) if callable(getattr(self, "sized", None)) else self
            if sized is self:
                raise ValueError(f"controller: {type(self).__name__} is built for {self.n} joints, called with {n}")
            return sized.controller(t, q, qd, ref, z)
        _, step, params, K, rows, n_z = self._bound(n)
        if step is None:
            return self._without_step(t, q, qd, ref, z)
        reference_rows(ref, self.reference_kind, n, rows)
        u, z_out = np.full(n, np.nan), np.full(n_z, np.nan)  # what the step does not write is NaN
        step(float(t), q, np.array(qd, dtype=float), rows, np.array(z, dtype=float), params, K, u, z_out)
        return u, z_out

    def _without_step(self, t, q, qd, ref, z):
        """``controller`` where ``compiled(n)`` gave None (a law around a law overrides it: the Python form)."""
        raise ValueError(f"controller: {type(self).__name__} has no compiled step for these options")

    def __getstate__(self):
        state = dict(self.__dict__)
        for memo in _MEMOS:  # kernel scratch and read-once arrays: made again where it lands
            state.pop(memo, None)
        return state


def check_compiled(law: Any, n: int, kernel: tuple, *, trial: tuple | None = None) -> tuple[Any, tuple, Any]:
    """Check a compiled law's declaration for ``n`` joints and compile its step; ``(step, params, signature)``.

    Parameters
    ----------
    law : CompiledLaw
    n : int
        Joints of the plant.
    kernel : tuple
        The kernel the step will get (its type enters the signature).
    trial : tuple, optional
        ``(t, q, qd, ref rows, z)``: run the step once as Python
        (``step.py_func``) on these, so that an index past an output's end is
        an error naming the law (compiled code does not check bounds).

    Returns
    -------
    tuple
        The step, its parameters and its numba signature.

    Raises
    ------
    ValueError
        Naming the law and what is wrong: a step that is not a numba function,
        parameters that are not arrays of numbers, a step that does not
        compile for them, or one that indexes outside its arrays.
    """
    name = type(law).__name__
    try:
        pair = law.compiled(n)
    except ValueError as exc:
        raise ValueError(f"controller: {name}.compiled({n}): {str(exc).removeprefix('controller: ')}") from None
    if not isinstance(pair, tuple) or len(pair) != 2:
        raise ValueError(f"controller: {name}.compiled({n}): expected a pair (step, parameters), got {pair!r:.60}")
    step, params = pair[0], normalized(pair[1])
    if not is_step(step):
        raise ValueError(f"controller: {name}.step: expected a numba.njit function step(t, q, qd, ref, z, p, K, u, "
                         f"z_out), got {type(step).__name__}")
    try:
        sig = law_signature(params, kernel, f"{name}.parameters({n})")
    except ValueError as exc:
        raise ValueError(f"controller: {exc}") from None
    _compile(step, sig, f"the step of {name} ({getattr(step, '__name__', step)})")
    if trial is not None:
        t, q, qd, rows, z = trial
        u, z_out = np.full(n, np.nan), np.full(int(law.n_states), np.nan)
        try:
            _py(step)(float(t), q.copy(), qd.copy(), rows.copy(), z.copy(), _as_python(params), kernel, u, z_out)
        except IndexError as exc:
            raise ValueError(f"controller: the step of {name} indexes outside an array on a trial call at t = {t:g} s "
                             f"(u has {n} entries, z_out {int(law.n_states)}): {exc}") from None
        except Exception:  # noqa: BLE001 - any other failure shows in the run itself, at its sample
            pass
        else:
            for label, out in (("u", u), ("z_out", z_out)):
                unwritten = np.nonzero(np.isnan(out))[0]
                if unwritten.size:
                    raise ValueError(f"controller: the step of {name} left {label}{unwritten.tolist()} unwritten on a "
                                     f"trial call at t = {t:g} s (it must write all {out.shape[0]} entries; n_states "
                                     f"= {int(law.n_states)})")
    return step, params, sig


def _compile(step, sig, what: str) -> None:
    """Compile ``step`` for ``sig``, or a ValueError saying ``what`` does not compile (numba's first lines)."""
    try:
        try:
            step.compile(sig)
        except (ImportError, AttributeError, EOFError, pickle.UnpicklingError):
            # numba could not load the step from its disk cache (e.g. compiled by a module run under another name,
            # or a file executed without a module): compile it again, without the cache
            from numba.core.caching import NullCache

            step._cache = NullCache()
            step.compile(sig)
    except Exception as exc:  # numba's TypingError and friends: say which law, keep numba's first lines
        text = str(exc).strip().splitlines()
        head = " ".join(line.strip() for line in text[:6] if line.strip())
        raise ValueError(f"controller: {what} does not compile for its parameters: {head[:600]}") from None


def _as_python(params):
    """The parameters with every step inside replaced by its Python function (a trial call checks them all)."""
    if isinstance(params, tuple):
        return tuple(_as_python(p) for p in params)
    return _py(params) if is_step(params) else params


def _py(step):
    """The Python function of a step (its dispatcher's ``py_func``)."""
    return getattr(step, "py_func", step)


def runs_the_step(method):
    """Mark a ``controller`` method as one that runs the law's compiled step (so the compiled loop may run it)."""
    method.runs_the_step = True
    return method


CompiledLaw.controller = runs_the_step(CompiledLaw.controller)


def patched(obj: Any) -> bool:
    """Does an instance attribute of ``obj`` replace a method (or property) of its class?

    The compiled loop runs the class's step, so an instance whose
    ``controller`` (or ``task_acceleration``, ``measure``, ...) was replaced is
    a user's law: the general loop runs it.
    """
    cls = type(obj)
    return any(callable(getattr(cls, name, None)) or isinstance(getattr(cls, name, None), property)
               for name in vars(obj))


def compiled_pair(law: Any, n: int) -> tuple[Any, tuple] | None:
    """``law.compiled(n)`` where the compiled loop may run the law, else None.

    It may where the law is a :class:`CompiledLaw` whose ``controller`` runs
    its step (a subclass that overrides ``controller`` is a law of its own), no
    method is replaced on the instance, and ``compiled(n)`` gives a pair (an
    option without a compiled form gives None).

    Parameters
    ----------
    law : object
    n : int
        Joints of the plant.

    Returns
    -------
    tuple of (numba function, tuple) or None
    """
    if not isinstance(law, CompiledLaw) or not getattr(type(law).controller, "runs_the_step", False) or patched(law):
        return None
    pair = law.compiled(n)
    return None if pair is None else (pair[0], normalized(pair[1]))


def user_law(law: Any) -> bool:
    """Is ``law``, or a law inside it (``inner``, a drive's ``torque_controller``), not one of torquelab's own?

    Parameters
    ----------
    law : object

    Returns
    -------
    bool
    """
    seen = 0
    while law is not None and seen < 64:
        if not type(law).__module__.startswith("torquelab."):
            return True
        law = getattr(law, "inner", None)
        seen += 1
    return False
