"""The references drive the simulator: computed torque on the true model tracks them."""

import numpy as np
import pytest

import torquelab as tl
from torquelab import trajectory as tr

# Computed torque with the plant's own model makes e'' + kd e' + kp e = 0 in
# continuous time; what remains is the zero-order hold over a 1 ms period,
# an error of order period * |qddd| / kp ~ 1e-4 rad for these motions.
TRACKING_ATOL = 2e-3


@pytest.mark.parametrize(
    "traj",
    [
        tr.quintic([0.0, 0.0], [1.0, -0.5], 2.0),
        tr.trapezoidal([0.0, 0.0], [1.0, -0.5], qd_max=1.0, qdd_max=2.0),
        tr.via_points([[0.0, 0.0], [0.5, 0.3], [1.0, -0.5]], [0.0, 1.0, 2.0]),
        tr.sinusoid([0.3, 0.2], 0.5),
    ],
    ids=["quintic", "trapezoidal", "via_points", "sinusoid"],
)
def test_computed_torque_tracks(traj):
    robot = tl.robots.load("planar2")
    ctrl = tl.control.ComputedTorque(robot, kp=100.0, kd=20.0)
    start = traj(0.0)
    res = tl.simulate(robot, ctrl, traj, t_final=3.0, q0=start.q, qd0=start.qd, control_period=1e-3)
    assert res.success, res.message
    np.testing.assert_allclose(res.q_des, traj.sample(res.t)[0], atol=1e-15)
    assert np.max(np.abs(res.q - res.q_des)) < TRACKING_ATOL
