"""The inertial parameter vector and the regressor: Y(q, qd, qdd) theta = u.

theta stacks, for each link i = 1..n (Pinocchio's dynamic parameters, about
the joint frame origin, in the joint frame):

    m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz

then the rotor inertias r_k^2 J_mk (n), the total viscous damping B_kk (n)
and the Coulomb friction magnitudes F_ck (n): 13 n numbers in all, so that

    Y = [Y_rigid(q, qd, qdd) | diag(qdd) | diag(qd) | diag(sign qd)]

reproduces the full ``inverse_dynamics`` exactly.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["parameter_names", "parameters", "regressor", "with_parameters"]

_LINK_FIELDS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
_PSD_TOL = 1e-9  # relative round-off allowed on the inertia about the centre of mass


def parameter_names(robot) -> tuple[str, ...]:
    names = [f"{f}_{j}" for j in robot.joint_names for f in _LINK_FIELDS]
    for prefix in ("armature", "damping", "coulomb"):
        names += [f"{prefix}_{j}" for j in robot.joint_names]
    return tuple(names)


def parameters(robot) -> np.ndarray:
    model = robot._model
    rigid = [np.asarray(model.inertias[i].toDynamicParameters()) for i in range(1, model.njoints)]
    return np.concatenate(rigid + [np.asarray(model.armature, dtype=float), robot._b, robot._fc])


def regressor(robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    Y = np.asarray(pin.computeJointTorqueRegressor(robot._model, robot._data, q, qd, qdd)).reshape(robot.n, -1)
    return np.hstack([Y, np.diag(qdd), np.diag(qd), np.diag(np.sign(qd))])


def _inertia_from_parameters(p: np.ndarray, name: str) -> pin.Inertia:
    """Pinocchio's FromDynamicParameters, also for a massless link (c undefined)."""
    m, mc = p[0], p[1:4]
    I_o = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    if m > 0:
        return pin.Inertia.FromDynamicParameters(p)
    if np.abs(mc).max() > 0:
        raise ValueError(f"{name}: a massless link must have m c = 0, got {mc.tolist()}")
    return pin.Inertia(0.0, np.zeros(3), I_o)


def with_parameters(robot, theta: np.ndarray):
    """A copy of ``robot`` whose dynamics are those of ``theta`` (already shape-checked)."""
    from ._robot import Robot

    n = robot.n
    names = parameter_names(robot)
    model = pin.Model(robot._model)
    for k in range(n):
        p = theta[10 * k : 10 * k + 10]
        if p[0] < 0:
            raise ValueError(f"theta[{10 * k}] ({names[10 * k]}): expected a mass >= 0, got {p[0]}")
        inertia = _inertia_from_parameters(p, f"theta[{10 * k}:{10 * k + 10}]")
        I_c = np.asarray(inertia.inertia)
        eig = np.linalg.eigvalsh(0.5 * (I_c + I_c.T))
        if eig.min() < -_PSD_TOL * max(1.0, np.abs(eig).max()):
            raise ValueError(
                f"theta[{10 * k}:{10 * k + 10}] (link {robot.joint_names[k]!r}): the inertia about the centre "
                f"of mass is not positive semi-definite (eigenvalues {eig.tolist()})"
            )
        model.inertias[k + 1] = inertia
    tail = theta[10 * n :]
    for block, label in enumerate(("armature", "damping", "coulomb")):
        values = tail[block * n : (block + 1) * n]
        if np.any(values < 0):
            k = int(np.argmin(values))
            raise ValueError(f"theta[{10 * n + block * n + k}] ({label}_{robot.joint_names[k]}): expected >= 0, got {values[k]}")
    return Robot._from_parts(robot, model, armature=tail[:n], damping=tail[n : 2 * n], coulomb=tail[2 * n :])
