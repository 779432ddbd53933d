"""The fast path's compiled RNEA and ABA equal Pinocchio's on every robot it covers.

Pinocchio stays the one source of dynamics truth: the kernels of
``torquelab.robot._compiled_dynamics`` and ``_compiled_kinematics`` are our own code, so they are compared with it at
random states on every built-in robot, a prismatic DH robot and a robot with
every joint type the compiled model reads (RX, RY, RZ, PX, PY, PZ,
RevoluteUnaligned, PrismaticUnaligned), in a branching tree: M column by
column (unit accelerations), g, the inverse dynamics with damping and Coulomb
friction (against ``Kernel.inverse``) and the forward dynamics (``Kernel.forward``).
"""

import numpy as np
import pinocchio as pin
import pytest

import torquelab as tl
from torquelab import _compiled_linalg as L
from torquelab.robot import _compiled_dynamics as D
from torquelab.robot import _compiled_kinematics as Kin
from torquelab.robot import compiled as _fast

# Both sides evaluate the same sums in another order (Pinocchio's ABA works in
# world axes, ours in joint axes): round-off of a few ulp per operation over
# a chain of at most 7 bodies, measured at <= 5e-16 relative. 1e-12 leaves
# three decades for the worst-conditioned states and still catches any
# missing or wrong term (those are >= 1e-6 relative).
REL = 1e-12
STATES = 6

BUILT_IN = tuple(tl.robots.names())


def _rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1.0)


def every_joint_type() -> tl.Robot:
    """A tree of eight bodies, one per joint type the compiled model reads, with random inertias."""
    rng = np.random.default_rng(7)
    model = pin.Model()
    unit = rng.normal(size=3)
    unit /= np.linalg.norm(unit)
    joints = [pin.JointModelRX(), pin.JointModelRY(), pin.JointModelRZ(), pin.JointModelPX(),
              pin.JointModelPY(), pin.JointModelPZ(), pin.JointModelRevoluteUnaligned(unit),
              pin.JointModelPrismaticUnaligned(-unit)]
    parents = [0, 1, 2, 3, 2, 5, 6, 1]  # a branch at joint 2 and one at joint 1
    for k, (joint, parent) in enumerate(zip(joints, parents)):
        placement = pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3)), rng.uniform(-0.3, 0.3, 3))
        jid = model.addJoint(parent, joint, placement, f"j{k + 1}")
        L = rng.normal(size=(3, 3))
        model.appendBodyToJoint(jid, pin.Inertia(rng.uniform(0.5, 3.0), rng.uniform(-0.2, 0.2, 3),
                                                 L @ L.T + 0.1 * np.eye(3)), pin.SE3.Identity())
    model.gravity = pin.Motion(np.array([0.3, -1.2, -9.81]), np.zeros(3))
    tool = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.7, 1.1), np.array([0.05, -0.1, 0.2]))
    model.addFrame(pin.Frame("tool", 7, tool, pin.FrameType.OP_FRAME))  # on the unaligned revolute joint
    return tl.Robot(model, name="every-joint", joint_viscous=rng.uniform(0, 2, 8),
                    joint_coulomb=rng.uniform(0, 1, 8), joint_armature=rng.uniform(0, 0.5, 8))


def prismatic_dh() -> tl.Robot:
    """A DH arm with prismatic and revolute joints (a cylindrical-style arm)."""
    inertia = {"Ixx": 0.02, "Iyy": 0.03, "Izz": 0.01, "Ixy": 0.001}
    return tl.robot.from_dh([
        tl.DHLink(a=0.1, alpha=np.pi / 2, mass=2.0, com=(0.0, 0.05, 0.1), inertia=inertia),
        tl.DHLink(joint="prismatic", alpha=-np.pi / 2, d=0.2, mass=1.5, com=(0.02, 0.0, -0.1), inertia=inertia),
        tl.DHLink(a=0.3, mass=1.0, com=(-0.1, 0.0, 0.0), inertia=inertia),
        tl.DHLink(joint="prismatic", offset=0.4, mass=0.5, com=(0.0, 0.0, -0.05), inertia=inertia),
    ])


ROBOTS = {name: (lambda name=name: tl.robots.load(name)) for name in BUILT_IN}
ROBOTS["prismatic-dh"] = prismatic_dh
ROBOTS["every-joint"] = every_joint_type


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return ROBOTS[request.param]()


def test_the_joint_types_of_the_robots_are_the_ones_read():
    """Every joint type of the built-in robots and the test robots is one the compiled model reads."""
    seen = set()
    for make in ROBOTS.values():
        r = make()
        seen.update(j.shortname() for j in r.pinocchio_model().joints[1:])
        assert _fast.model_arrays(r) is not None, r.name
    assert {"JointModelRZ", "JointModelRY", "JointModelRX", "JointModelPZ", "JointModelPX", "JointModelPY",
            "JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"} <= seen


def test_mass_gravity_inverse_forward_equal_pinocchio(robot):
    arrays = _fast.model_arrays(robot)
    ws = D.workspace(robot.n)
    model = robot.pinocchio_model()
    data = model.createData()
    kernel = robot.kernel()
    n = robot.n
    rng = np.random.default_rng(3)
    zero, out, tau = np.zeros(n), np.empty(n), np.empty(n)
    for _ in range(STATES):
        q, qd, qdd = rng.uniform(-2, 2, (3, n))
        D.rnea(arrays, ws, q, zero, zero, out)
        g = out.copy()
        assert _rel(g, pin.computeGeneralizedGravity(model, data, q)) < REL
        M = np.empty((n, n))
        for k in range(n):  # M e_k = rnea(q, 0, e_k) - g(q)
            D.rnea(arrays, ws, q, zero, np.eye(n)[k], out)
            M[:, k] = out - g
        assert _rel(M, pin.crba(model, data, q)) < REL
        D.rnea(arrays, ws, q, qd, qdd, out)
        assert _rel(out, pin.rnea(model, data, q, qd, qdd)) < REL
        D.inverse(arrays, ws, q, qd, qdd, out)
        assert _rel(out, kernel.inverse(q, qd, qdd)) < REL
        u = rng.uniform(-5, 5, n)
        D.aba(arrays, ws, q, qd, u, out)
        assert _rel(out, pin.aba(model, data, q, qd, u)) < REL
        D.forward(arrays, ws, q, qd, u, tau, out)
        assert _rel(out, kernel.forward(q, qd, u)) < REL


def test_friction_at_rest_and_damping_enter_as_the_kernel_has_them():
    """sign(0) = 0: a joint at rest feels no Coulomb torque; B qd is added (every-joint robot has both)."""
    robot = every_joint_type()
    arrays = _fast.model_arrays(robot)
    ws = D.workspace(robot.n)
    q = np.linspace(-1, 1, robot.n)
    qd = np.zeros(robot.n)
    qd[::2] = [0.5, -0.5, 1e-300, -2.0]
    a, out = np.zeros(robot.n), np.empty(robot.n)
    D.inverse(arrays, ws, q, qd, a, out)
    assert _rel(out, robot.kernel().inverse(q, qd, a)) < REL


def test_an_unsupported_joint_is_not_compiled():
    """A joint of another kind (here a 3-dof translation) gives no compiled model: the general loop runs."""
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "xyz")
    model.appendBodyToJoint(jid, pin.Inertia.FromSphere(1.0, 0.1), pin.SE3.Identity())
    robot = tl.Robot(model, name="translation")
    assert _fast.model_arrays(robot) is None


def test_reference_regressor_kernels_equal_the_kernel(robot):
    """Y(q, qd, v, a) theta and Y' r of the compiled passivity kernels equal Kernel.reference_regressor's.

    An independent path: the kernel builds Y from three Pinocchio regressor
    calls; the compiled side never forms Y (three RNEA motions, one backward
    pass, and r' tau = sum_i rho_i' f_i per body). theta is random (not the
    robot's own parameters), so the inertias built from it are checked too.
    """
    rng = np.random.default_rng(11)
    kernel = robot.kernel()
    arrays = _fast.model_arrays(robot)
    ws = D.workspace(robot.n)
    n = robot.n
    theta = rng.normal(size=13 * n)
    out, w = np.empty(n), np.empty(13 * n)
    for _ in range(STATES):
        q, qd, v, a, r = (rng.uniform(-2, 2, n) for _ in range(5))
        qd[0] = 0.0  # sign(0) = 0 in both
        Y = kernel.reference_regressor(q, qd, v, a)
        Kin.passivity_kinematics(arrays, ws, q, qd, v, a, r)
        Kin.passivity_torque(arrays, ws, theta, qd, v, a, out)
        assert _rel(out, Y @ theta) < REL
        Kin.passivity_transpose(arrays, ws, qd, v, a, r, w)
        assert _rel(w, Y.T @ r) < REL


def test_crba_and_frame_kinematics_equal_the_kernel(robot):
    """The task-space laws' compiled M (CRBA) and frame kinematics against Pinocchio (Kernel.mass, .kinematics).

    The frame is the robot's tool frame (the last joint's for the test trees),
    given to the kernel in the joint's turned axes as the fast path does.
    """
    rng = np.random.default_rng(5)
    kernel = robot.kernel()
    arrays = _fast.model_arrays(robot)
    ws = D.workspace(robot.n)
    n = robot.n
    model = robot.pinocchio_model()
    fid = robot.frame_id(None)
    frame = model.frames[fid]
    assert frame.parentJoint > 0, frame.name
    joint = int(frame.parentJoint) - 1
    Q = arrays[2][joint]
    Rf, pf = Q.T @ frame.placement.rotation, Q.T @ frame.placement.translation
    oR, op, pose, J, jdq, M = D.task_workspace(n)
    for _ in range(STATES):
        q, qd = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        D.crba(arrays, ws, q, M)
        assert _rel(M, kernel.mass(q)) < REL
        Kin.frame_kinematics(arrays, ws, q, qd, joint, Rf, pf, oR, op, pose, J, jdq)
        P, J_ref, a_ref = kernel.kinematics(q, qd, fid)
        assert _rel(pose, P) < REL
        assert _rel(J, J_ref) < REL
        assert _rel(jdq, a_ref) < REL


def test_log3_and_exp3_equal_pinocchio():
    """Rotation vectors of random rotations, tiny ones and ones near a half turn (the three branches of log3)."""
    rng = np.random.default_rng(9)
    out, E = np.empty(3), np.empty((3, 3))
    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    angles = np.concatenate([rng.uniform(0, np.pi, 10), 10.0 ** rng.uniform(-9, -4, 10),
                             np.pi - 10.0 ** rng.uniform(-7, -3, 10), [0.0, 1e-300, 0.05, np.pi - 1e-3] * 2 + [3.0, 1.0]])
    for axis, angle in zip(axes, angles):
        phi = angle * axis
        L.exp3(*phi, E)
        R = pin.exp3(phi)
        np.testing.assert_allclose(E, R, rtol=0, atol=1e-15)
        L.log3(R, out)
        ref = pin.log3(R)
        # near a half turn the rotation vector is ill-conditioned (d phi ~ dR / sin(theta)): compare the rotations
        tol = 1e-12 if angle < np.pi - 1e-3 else 1e-7
        np.testing.assert_allclose(out, ref, rtol=0, atol=tol)
        np.testing.assert_allclose(pin.exp3(out), R, rtol=0, atol=1e-14)
