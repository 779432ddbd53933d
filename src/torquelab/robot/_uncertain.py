"""Models that are wrong on purpose: payloads, random physical perturbations, physical checks.

Physical consistency of one rigid body (m, c, I_c), I_c the inertia about the
centre of mass: m >= 0 and I_c = R diag(l1, l2, l3) R' with principal moments
that satisfy the triangle inequality l_i <= l_j + l_k (Traversaro et al.;
equivalently the pseudo-inertia matrix is positive semi-definite). In terms of
the second moments of the mass distribution about its centre along the
principal axes, s_i = integral of x_i^2 dm = (l_j + l_k - l_i) / 2, this is
s_i >= 0 with l_i = s_j + s_k. :func:`perturbed` perturbs m, c and the s_i,
never the moments directly, so every perturbed body stays physical.

Some published data break the triangle inequality (Corke's Puma 560 gives link
1 only I_yy, lumping motor and link; its link 3 has I_3 > I_1 + I_2): such a
"lumped" link is checked for positive semi-definiteness only, and perturbed by
scaling its principal moments.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import check_finite_scalar, check_matrix, check_vector

__all__ = ["check_body", "payload_model", "perturbed_parameters"]

_TRIANGLE_TOL = 1e-9  # relative round-off allowed on l_j + l_k - l_i (moments computed by eigh)


def principal(I_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (ascending) and axes (columns) of a symmetric 3 x 3 inertia."""
    return np.linalg.eigh(0.5 * (I_c + I_c.T))


def is_lumped(inertia: pin.Inertia) -> bool:
    """True for a link whose inertia about its centre of mass breaks the triangle inequality."""
    problem = inertia_problem(np.array(inertia.inertia))
    return problem is not None and "triangle" in problem


def inertia_problem(I_c: np.ndarray, triangle: bool = True) -> str | None:
    """Why ``I_c`` cannot be a body's inertia about its centre of mass, or None."""
    lam, _ = principal(I_c)
    scale = max(1.0, float(np.abs(lam).max())) * _TRIANGLE_TOL
    if lam[0] < -scale:
        return f"is not positive semi-definite (principal moments {lam.tolist()})"
    if triangle and lam[2] > lam[0] + lam[1] + scale:
        return (f"violates the triangle inequality: principal moments {lam.tolist()} have "
                f"I_3 = {lam[2]:.6g} > I_1 + I_2 = {lam[0] + lam[1]:.6g}")
    return None


def check_body(p: np.ndarray, where: str, link: str, triangle: bool = True) -> None:
    """Refuse the 10 dynamic parameters ``p`` of link ``link`` when they describe no rigid body."""
    m, mc = p[0], p[1:4]
    I_o = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    c = mc / m if m > 0 else np.zeros(3)
    I_c = I_o - m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    problem = inertia_problem(I_c, triangle)
    if problem is not None:
        raise ValueError(f"{where} (Ixx..Izz of link {link!r}): the inertia about the centre of mass {problem}")


def payload_model(robot, mass, com, inertia, frame) -> pin.Model:
    """A copy of ``robot``'s Pinocchio model with a rigid payload added to ``frame``'s body (checked)."""
    mass = check_finite_scalar(mass, "mass", nonnegative=True)
    com = check_vector(com, "com", 3)
    if inertia is None:
        I_c = np.zeros((3, 3))
    else:
        try:
            vector = np.ndim(inertia) == 1
        except (TypeError, ValueError):
            vector = False
        if vector:  # principal moments along the frame's axes
            I_c = np.diag(check_vector(inertia, "inertia", 3))
        else:
            I_c = check_matrix(inertia, "inertia", (3, 3))
        if not np.allclose(I_c, I_c.T, rtol=1e-12, atol=1e-15):
            raise ValueError(f"inertia: expected a symmetric 3 x 3 matrix, got {I_c.tolist()}")
        problem = inertia_problem(I_c)
        if problem is not None:
            raise ValueError(f"inertia: the payload's inertia about its centre of mass {problem}")
    fid = robot._frame_id(frame, "frame")
    model = pin.Model(robot._model)
    f = model.frames[fid]
    joint = int(f.parentJoint)
    if joint == 0:
        raise ValueError(f"frame: {model.frames[fid].name!r} is fixed to the base, so a payload there "
                         "changes no dynamics; expected a frame on a moving link")
    body = pin.Inertia(mass, com, I_c)
    # the payload's inertia in the frame, moved into the parent joint's frame by the frame's placement
    model.inertias[joint] = model.inertias[joint] + f.placement.act(body)
    return model


def _uniform(rng: np.random.Generator, relative: float, size) -> np.ndarray:
    return 1.0 + relative * rng.uniform(-1.0, 1.0, size)


def perturbed_parameters(robot, relative: float, seed: int, which: str) -> np.ndarray:
    """theta of ``robot`` with each physical quantity scaled by 1 + U(-relative, relative)."""
    rng = np.random.default_rng(seed)
    n = robot.n
    theta = robot.parameters.copy()
    for k in range(n):
        inertia = robot._model.inertias[k + 1]
        m, c, I_c = float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia)
        lam, R = principal(I_c)
        lam = np.maximum(lam, 0.0)
        s = np.maximum(0.5 * (lam.sum() - 2.0 * lam), 0.0)  # second moments along the principal axes
        m2 = m * _uniform(rng, relative, None)
        c2 = c * _uniform(rng, relative, 3)
        scale = _uniform(rng, relative, 3)
        if is_lumped(inertia):  # no mass distribution has these moments: scale them as they are
            lam2 = lam * scale
        else:
            s2 = s * scale
            lam2 = s2.sum() - s2  # l_i = s_j + s_k: the triangle inequality holds by construction
        I_c2 = R @ np.diag(lam2) @ R.T
        theta[10 * k : 10 * k + 10] = pin.Inertia(m2, c2, 0.5 * (I_c2 + I_c2.T)).toDynamicParameters()
    if which == "all":
        theta[10 * n :] *= _uniform(rng, relative, 3 * n)
    return theta
